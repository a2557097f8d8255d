# Fetch-style arm (study Table 1): end-effector x, y, z and the gripper's opening, velocity servos,
# Δt = 0.1 s (the environment's: a full action moves x, y, z by 4-8% of their ranges and the gripper
# by 12.5% of its 16 cm, so P control's loop gain Kp·δ/R is at most 1 at Kp = 8).
# Status: MEASURED, and failing (python -m experiments.study --envs fetch --seeds 0 1 2, 3 seeds,
# 5.9-7.1 min a run): x, y, z |r| 0.34-0.36, 0.80-0.87, 0.60-0.78, the opening lost (0.013-0.018),
# P 0-2% (the oracle 98%). The opening moves 2% of the pixels' squared error that the position does
# (python -m experiments.pixel_visibility). reacher2's future-frame settings (configs/envs/reacher2.yaml) with the Newtonian prior's damping d = 5/s, so that its initial
# velocity decay per step, 1 − Δt·d, is 0.5 as on the point mass and reacher2 (at d = 1/s it would
# be 0.9, the decay at which reacher2 lost its elbow); a control horizon of 100 steps (10 s, 4
# crossings of y).
data:
  env: fetch
model:
  transition_warmup_steps: 1000
  initial_damping: 5.0
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 100
