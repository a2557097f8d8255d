# Panda, shoulder q2 and elbow q4 in the camera's plane (base q1 = 0); Δt = 0.25 s (the
# environment's; why: data_gen/panda.py).
# Status: MEASURED (results/study/RESULTS.md, 3 seeds): P control from pixels 100% of 50 pairs on
# every seed, worst |r| 0.968-0.972, 6.0-7.3 min a run. reacher2's future-frame settings
# (configs/envs/reacher2.yaml) with the prior's damping d = 2/s, so that its initial velocity decay
# per step, 1 − Δt·d, is 0.5 as on reacher2; a full-torque step turns a moving joint by 10-12% of
# its range. At Δt = 0.5 s (3 seeds, in the history of results/study) the latent was found (worst
# |r| 0.958-0.984, smoothness 0.84) but P control reached 92%, 84% and 74% of 50 pairs, jittering
# around the goals (Kp·δ/R = 2 on the elbow), and 98% on seed 2 with Kp = 4 (docs/results.md).
data:
  env: panda_planar2
model:
  transition_warmup_steps: 1000
  initial_damping: 2.0
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 50
