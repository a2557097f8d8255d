# Panda, base q1 (±90°), shoulder q2 and elbow q4; Δt = 0.25 s (the environment's; why:
# data_gen/panda.py).
# Status: MEASURED, and it fails (results/study/RESULTS.md, 3 seeds): the base lost (|r| 0.00-0.08),
# smoothness 0.18-0.27 at every base angle, P 4-16%, 6.0-6.7 min a run. reacher2's future-frame
# settings (configs/envs/reacher2.yaml) with the prior's damping d = 2/s, so that its initial
# velocity decay per step, 1 − Δt·d, is 0.5 as on reacher2; a full-torque step turns a moving joint
# by 6-12% of its range.
data:
  env: panda_base3
model:
  transition_warmup_steps: 1000
  initial_damping: 2.0
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 50
