# The 7-joint Panda with its real joint limits; Δt = 0.25 s (the environment's; why:
# data_gen/panda.py).
# Status: MEASURED, and it fails as the study says, 3 seeds: results/study/RESULTS.md; why,
# measured before training: results/view_diagnosis/results.md.
# The settings: configs/envs/base/panda.yaml.
data:
  env: panda
