# Panda, shoulder q2 and elbow q4 in the camera's plane (base q1 = 0); Δt = 0.25 s (the
# environment's; why: data_gen/panda.py).
# Status: MEASURED, 3 seeds: results/study/RESULTS.md. reacher2's future-frame settings
# (configs/envs/reacher2.yaml) with the prior's damping d = 2/s = 0.5/Δt, so that its initial
# velocity decay per step, 1 − Δt·d, is 0.5 as on reacher2. Why Δt = 0.25 s and not 0.5 s: at
# 0.5 s a full-torque step moves the elbow so far that P control jitters around the goals
# (Kp·δ/R = 2; the runs: docs/notes/2026-12-lab-notebook.md).
data:
  env: panda_planar2
model:
  transition_warmup_steps: 1000
  initial_damping: 2.0
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 50
