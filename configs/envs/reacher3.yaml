# Three-link reacher (study Table 1): shoulder ±160°, elbow and wrist 0..110°, Δt = 0.25 s (the
# environment's; why: data_gen/reacher.py).
# Status: MEASURED (results/reacher3_seeds, 3 seeds): with uniform random actions in the data, as
# reacher2 (configs/envs/reacher2.yaml says why), P control from pixels reaches 98%, 92% and 94%
# of 50 pairs, elbow |r| 0.74/0.87/0.89, wrist 0.86/0.79/0.72, local smoothness 0.43-0.46, affine
# R² 0.96-0.98, 5.7-6.0 min a run. With the random walk it failed as the study says (the study's
# rows until then, in the history of results/study, 3 seeds): elbow |r| 0.57-0.85, wrist 0.29-0.60, smoothness 0.15-0.29, P 40-90%; the random walk
# left 47-48% of the elbow's and wrist's frames within 5% of a limit (python -m
# experiments.state_coverage). reacher2's future-frame settings (1000 steps, A, B, C held for the
# whole run, a 10000-step decoder refit, a control horizon of 50 steps) with the prior's damping
# d = 2/s, so that its initial velocity decay per step, 1 − Δt·d, is 0.5 as on reacher2. At Δt =
# 0.5 s (random walk, 3 seeds, in the history of results/study): shoulder |r| >= 0.998, elbow
# 0.77-0.88, wrist 0.45-0.53, local smoothness 0.24-0.29, P control 42-50% of 50 pairs, where a
# full-torque step of 26% of the elbow's and wrist's range kept P from converging on them
# whatever the latent.
data:
  env: reacher3
  actions: uniform
model:
  transition_warmup_steps: 1000
  initial_damping: 2.0
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 50
