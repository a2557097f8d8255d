# Fetch-style arm (study Table 1): end-effector x, y, z and the gripper's opening, velocity servos,
# Δt = 0.1 s (the environment's: a full action moves each axis by a few percent of its range, so
# P control's loop gain Kp·δ/R stays at most 1 at Kp = 8).
# Status: MEASURED, and failing with the study's camera and the random walk, 3 seeds:
# results/study/RESULTS.md; why, measured before training: results/view_diagnosis/results.md.
# With the gripper held closed (no camera shows its opening at 64 px), the chosen pair of views,
# uniform actions, 3000 steps with A, B, C held and the latent's axes renamed at step 400 where the
# actions move other axes (models.axis_alignment), the study's variant
# reach_only_chosen_camera_uniform_actions_3000_steps_aligned_axes:
#   python train.py fit --config configs/envs/fetch.yaml --data.env data_gen.fetch:FetchReachEnv \
#       --data.camera chosen --data.actions uniform --trainer.max_steps 3000 \
#       --model.transition_warmup_steps 3000 --align_axes.step 400
# (the README's remedies table says on which development and report seeds it meets the targets,
# every axis |r| >= 0.9 and P >= 90%). The study's settings stay the default here, as its rows use
# them.
# reacher2's future-frame settings (configs/envs/reacher2.yaml), the prior's default damping
# d = 0.5/Δt (nvae/transition.py: its velocity halves per step, as on the point mass and reacher2)
# and a control horizon of 100 steps (10 s).
data:
  env: fetch
model:
  transition_warmup_steps: 1000
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 100
