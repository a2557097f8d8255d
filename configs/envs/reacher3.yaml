# Three-link reacher (study Table 1): shoulder ±160°, elbow and wrist 0..110°, Δt = 0.25 s (the
# environment's; why: data_gen/reacher.py).
# Status: MEASURED, 3 seeds: results/reacher3_seeds/results.md and results/study/RESULTS.md. With
# uniform random actions in the data, as reacher2 (configs/envs/reacher2.yaml says why): the
# random walk leaves the elbow's and wrist's frames piled at their limits (python -m
# experiments.state_coverage). reacher2's future-frame settings (1000 steps, A, B, C held for the
# whole run, a 10000-step decoder refit, a control horizon of 50 steps); the prior's damping is
# the default d = 0.5/Δt (nvae/transition.py: its velocity halves per step, as on reacher2).
# Why Δt = 0.25 s and not 0.5 s: at 0.5 s a full-torque step moves the elbow and wrist by a quarter
# of their range, which keeps P from converging on them (docs/notes/2026-12-lab-notebook.md).
data:
  env: reacher3
  actions: uniform
model:
  transition_warmup_steps: 1000
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 50
