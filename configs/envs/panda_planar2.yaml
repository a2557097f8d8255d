# Panda, shoulder q2 and elbow q4 in the camera's plane (base q1 = 0); Δt = 0.25 s (the
# environment's; why: data_gen/panda.py).
# Status: MEASURED, 3 seeds: results/study/RESULTS.md; the recipe over seeds, with its refit decoder against
# the one before: results/panda_planar2_seeds/results.md. The settings: configs/envs/base/panda.yaml.
# Why Δt = 0.25 s and not 0.5 s: at 0.5 s a full-torque step moves the elbow so far that P control
# jitters around the goals (Kp·δ/R = 2; the runs: docs/notes/2026-12-lab-notebook.md).
data:
  env: panda_planar2
