# dm_control's reacher (data_gen.dmc): shoulder and wrist within ±160°, Δt = 0.1 s (the
# environment's), far less damped than reacher2.
# Applied by `python train.py fit --data.env dmc:reacher`, before any other --config.
# Status: MEASURED, 3 development seeds (results/dmc_reacher_seeds/results.md, variant
# per-step-prior-of-0.5s-3000-steps, these settings; python -m experiments.seeds --env dmc:reacher),
# report seeds in results/dmc_reacher_seeds_report/results.md. reacher2's recipe
# (configs/envs/reacher2.yaml: uniform random actions, the present frame reconstructed, A, B, C
# held at their initial values for the whole run, an MLP-stem decoder refit on every training
# frame), with a third of its refit steps, a control horizon of 100 steps (10 s), and two changes
# that the latent needs to find the wrist, each measured against its absence in the same table:
# - C starts at (0.5 / 0.1)² = 25 (--model.initial_gain): the prior's latent step per unit action
#   from rest is Δt² C, a 25th of reacher2's at 0.1 s with C = 1; with C = 1 the latent finds the
#   shoulder and loses the wrist (variants c1-1000-steps and 3000-steps);
# - 3000 steps, A, B, C held throughout: at 1000 steps with C = 25 the wrist is found in part and
#   P reaches a minority of the goals (variant per-step-prior-of-0.5s).
# A damping per axis matched to each joint's measured share of its last step changed nothing
# (variant per-axis-damping).
# Why it carries over although the physics differ (simulated, data_gen/dmc.py's MJCF):
# - a full torque drives a joint towards 5 rad/s, so a step of 0.1 s at that speed turns it by
#   0.5 rad, 9% of its 320° range (Kp·δ/R = 0.72 at Kp = 8: P converges without overshoot; the
#   rule of data_gen/reacher.py);
# - the shoulder keeps 0.52 of its velocity over a step (the wrist 0.05); the prior's default
#   damping d = 0.5/Δt halves its velocity per step, the shoulder's own decay;
# - before training (results/view_diagnosis/dmc_reacher/results.md, `python -m
#   experiments.view_diagnosis --envs dmc:reacher reacher2 --out results/view_diagnosis/dmc_reacher`):
#   no far pair of states looks alike, the wrist moves about half the shoulder's pixels, as
#   reacher2's elbow does, and with uniform actions the frames at each face of the joint box are
#   near a uniform draw's share; the random walk, as on reacher2, piles them at the faces
#   (results/state_coverage/dmc_reacher/results.md, `python -m experiments.state_coverage --envs
#   dmc:reacher --out results/state_coverage/dmc_reacher`).
data:
  env: dmc:reacher
  actions: uniform
model:
  initial_gain: 25.0
  transition_warmup_steps: 3000
  reconstruction: present
trainer:
  max_steps: 3000
decoder_refit_steps: 10000
decoder_refit_lr: 3.0e-3
decoder_refit_stem_hidden: 256
decoder_refit_frames: 0
eval_horizon: 100
