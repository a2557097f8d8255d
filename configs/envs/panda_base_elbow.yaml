# Panda, base q1 (±90°) and elbow q4, the shoulder fixed upright (a dynamic perspective);
# Δt = 0.25 s (the environment's; why: data_gen/panda.py).
# Status: MEASURED, 3 seeds: results/study/RESULTS.md. The settings: configs/envs/base/panda.yaml.
data:
  env: panda_base_elbow
