# Panda, base q1 (±90°), shoulder q2 and elbow q4; Δt = 0.25 s (the environment's; why:
# data_gen/panda.py).
# Status: MEASURED, and it fails, 3 seeds: results/study/RESULTS.md; measured before training:
# results/view_diagnosis/results.md.
# The settings: configs/envs/base/panda.yaml.
data:
  env: panda_base3
