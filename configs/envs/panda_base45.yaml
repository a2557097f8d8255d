# Panda, shoulder q2 and elbow q4 with the base fixed at 45° (a static perspective); Δt = 0.25 s
# (the environment's; why: data_gen/panda.py).
# Status: MEASURED, 3 seeds: results/study/RESULTS.md. The settings: configs/envs/base/panda.yaml.
data:
  env: panda_base45
