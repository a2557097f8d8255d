# Fetch-style arm (study Table 1): end-effector x, y, z and the gripper's opening, velocity servos,
# Δt = 0.1 s (the environment's: a full action moves each axis by a few percent of its range, so
# P control's loop gain Kp·δ/R stays at most 1 at Kp = 8).
# Status: MEASURED, and failing with the study's camera and the random walk, 3 seeds:
# results/study/RESULTS.md (its "Remedies for the robots that fail" compares uniform actions and
# the searched camera); why it fails, measured before training: results/view_diagnosis/results.md.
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
