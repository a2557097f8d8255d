# Two two-link reachers on one pivot (study Table 1): shoulders 15..105°, elbows 0..120°, Δt = 0.2 s
# (the environment's; why: data_gen/reacher.py).
# Status: MEASURED, 3 seeds: results/study/RESULTS.md. reacher2's future-frame settings
# (configs/envs/reacher2.yaml); the prior's damping is the default d = 0.5/Δt (nvae/transition.py:
# its velocity halves per step, as on reacher2).
data:
  env: double_reacher
model:
  transition_warmup_steps: 1000
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 50
