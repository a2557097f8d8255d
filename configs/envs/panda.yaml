# The 7-joint Panda with its real joint limits; Δt = 0.25 s (the environment's; why:
# data_gen/panda.py).
# Status: MEASURED, and it fails as the study says (results/study/RESULTS.md, 3 seeds): only the
# elbow partly found (|r| 0.61-0.74), affine R² 0.04, P 0%, 7.4-8.0 min a run. reacher2's
# future-frame settings (configs/envs/reacher2.yaml) with the prior's damping d = 2/s, so that its
# initial velocity decay per step, 1 − Δt·d, is 0.5 as on reacher2; a full-torque step turns a
# moving joint by 6-12% of its range.
data:
  env: panda
model:
  transition_warmup_steps: 1000
  initial_damping: 2.0
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 50
