# Panda, base q1 (±90°) and elbow q4, the shoulder fixed upright (a dynamic perspective); Δt = 0.5 s (the environment's; why: data_gen/panda.py).
# Status: UNTESTED GUESS, measured by the study (results/study). reacher2's settings (configs/envs/
# reacher2.yaml): the same Δt, and a full-torque step turns a moving joint by 13-25% of its range
# (reacher2: 9-18%), so the control horizon is reacher2's 50 steps.
data:
  env: panda_base_elbow
model:
  transition_warmup_steps: 1000
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 50
