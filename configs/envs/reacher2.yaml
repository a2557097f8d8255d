# Two-link reacher (study Table 1): shoulder ±160°, elbow 0..160°, Δt = 0.5 s (the environment's;
# why 0.5 s and not 0.1 s: data_gen/reacher.py).
# Status: MEASURED, 3 seeds: results/reacher2_seeds/results.md and results/study/RESULTS.md. The
# point-mass recipe with uniform random actions in the data, 1000 training steps, the NVAE's A, B,
# C held at their initial values (A = 0, B = -1/s, C = 1) for the whole run, the present frame
# reconstructed, a decoder refit of 30000 steps with an MLP stem on every training frame, and a
# control horizon of 50 steps (25 s; a full-torque step turns a joint by 0.5 rad, so any goal is at
# most 11 steps away). Each choice was measured against its alternative on seeds 0-2 (the
# development seeds); the runs and the reasoning: docs/notes/2026-12-lab-notebook.md ("reacher2").
# Why uniform actions (data.actions): the random walk's persistent pushes pile the frames against
# the joint limits (python -m experiments.state_coverage), so the data do not cover the joint box
# that the held-out grid and the control pairs are drawn from (variant random-walk of
# results/reacher2_seeds).
# Why the present frame: the two frames are within a seed's spread on P control (the study's
# reacher2 rows); with the random walk the present frame gave the better latent. A likely
# reason, not tested: with A, B, C held, the future frame is decoded from the prior's prediction,
# so its image error reaches the encoder through a fixed model of the motion.
# Why the refit decoder has an MLP stem on every training frame (decoder_refit_*): the place of a
# thin arm in the image is a nonlinear function of its joint angles; 30000 steps of 36 frames
# learn 10000 frames by heart; a linear stem at 1e-2 diverges when run longer and the MLP stem
# collapses at 1e-2, so it runs at 3e-3 (variants linear-stem-refit, mlp-stem-10k-frames).
# Why the transition is held: released at step 200 (variant learned-abc, in the lab notebook's
# future-frame runs), C falls and the latent shrinks, and P control degrades. A, B, C are instead fitted
# after training, on the frozen latent (train.py's transition refit, on by default; its prediction gains
# against the held ones: variant no-transition-refit of results/reacher2_seeds).
data:
  env: reacher2
  actions: uniform
model:
  transition_warmup_steps: 1000
  reconstruction: present
trainer:
  max_steps: 1000
decoder_refit_steps: 30000
decoder_refit_lr: 3.0e-3
decoder_refit_stem_hidden: 256
decoder_refit_frames: 0
eval_horizon: 50
