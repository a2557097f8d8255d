# Panda, base q1 (±90°), shoulder q2 and elbow q4; Δt = 0.25 s (the environment's; why:
# data_gen/panda.py).
# Status: MEASURED, 3 seeds: results/study/RESULTS.md. With the study's camera (these settings, the study's
# rows) it fails (measured before training: results/view_diagnosis/results.md). P-controllable from pixels on
# the development and report seeds (results/study_report/RESULTS.md) with uniform actions, the pair of
# views of the camera search's worst-state criterion and 3000 steps with A, B, C held, the study's
# variant uniform_actions_worst_states_3000_steps:
#   python train.py fit --data.env panda_base3 --data.actions uniform --data.camera worst_states \
#       --trainer.max_steps 3000 --model.transition_warmup_steps 3000
# (the study's camera stays the default here, as the study's rows use it).
# The settings: configs/envs/base/panda.yaml.
data:
  env: panda_base3
