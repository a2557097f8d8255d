# Two two-link reachers on one pivot (study Table 1): shoulders 15..105°, elbows 0..120°,
# Δt = 0.4 s (the environment's; why: data_gen/reacher.py).
# Status: UNTESTED GUESS, measured by the study (results/study). reacher2's settings (configs/envs/
# reacher2.yaml); a full-torque step turns a joint by 19-25% of its range (reacher2: 9-18%), so
# any goal is at most 5 steps away and the control horizon is 50.
data:
  env: double_reacher
model:
  transition_warmup_steps: 1000
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 50
