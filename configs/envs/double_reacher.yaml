# Two two-link reachers on one pivot (study Table 1): shoulders 15..105°, elbows 0..120°, Δt = 0.2 s
# (the environment's; why: data_gen/reacher.py).
# Status: MEASURED (results/study/RESULTS.md, 3 seeds): P control from pixels 100% of 50 pairs on
# every seed, worst |r| 0.945-0.965, smoothness 0.75, 6.4-7.1 min a run. reacher2's future-frame
# settings (configs/envs/reacher2.yaml) with the prior's damping d = 2.5/s, so that its initial
# velocity decay per step, 1 − Δt·d, is 0.5 as on reacher2; a full-torque step turns a joint by
# 9-12% of its range.
data:
  env: double_reacher
model:
  transition_warmup_steps: 1000
  initial_damping: 2.5
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 50
