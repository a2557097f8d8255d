# Panda, shoulder q2 and elbow q4 with the base fixed at 45° (a static perspective); Δt = 0.25 s
# (the environment's; why: data_gen/panda.py).
# Status: MEASURED, 3 seeds: results/study/RESULTS.md. reacher2's future-frame settings
# (configs/envs/reacher2.yaml) with the prior's damping d = 2/s = 0.5/Δt, so that its initial
# velocity decay per step, 1 − Δt·d, is 0.5 as on reacher2.
data:
  env: panda_base45
model:
  transition_warmup_steps: 1000
  initial_damping: 2.0
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 50
