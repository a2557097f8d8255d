# Three-link reacher (study Table 1): shoulder ±160°, elbow and wrist 0..110°, Δt = 0.25 s (the
# environment's; why: data_gen/reacher.py).
# Status: MEASURED, and it fails as the study says (results/study/RESULTS.md, 3 seeds): elbow |r|
# 0.57-0.85, wrist 0.29-0.60, smoothness 0.15-0.29, P 40-90%, 5.6-6.6 min a run. reacher2's
# future-frame settings (configs/envs/reacher2.yaml: 1000 steps, A, B, C held for the whole run, a
# 10000-step decoder refit, a control horizon of 50 steps) with the prior's damping d = 2/s, so that
# its initial velocity decay per step, 1 − Δt·d, is 0.5 as on reacher2. At Δt = 0.5 s (3 seeds, in
# the history of results/study): shoulder |r| >= 0.998, elbow 0.77-0.88, wrist 0.45-0.53, local
# smoothness 0.24-0.29, P control 42-50% of 50 pairs, where a full-torque step of 26% of the elbow's
# and wrist's range kept P from converging on them whatever the latent.
data:
  env: reacher3
model:
  transition_warmup_steps: 1000
  initial_damping: 2.0
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 50
