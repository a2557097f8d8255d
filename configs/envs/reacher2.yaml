# Two-link reacher (study Table 1): shoulder ±160°, elbow 0..160°, Δt = 0.5 s (the environment's;
# why 0.5 s and not 0.1 s: data_gen/reacher.py).
# Status: MEASURED (results/reacher2_seeds). The point-mass recipe with 1000 training steps, the
# NVAE's A, B, C held at their initial values (A = 0, B = -1/s, C = 1) for the whole run, a
# decoder refit of 10000 steps, and a control horizon of 50 steps (25 s; a full-torque step turns
# a joint by 0.5 rad, so any goal is at most 11 steps away).
# Why the transition is held: released at step 200 (the point-mass default, variant learned-abc of
# the table), C fell on every seed (to 0.15 on seed 0, with the spread of the latent means from
# 0.45 to 0.03 by step 1000), and seed 0's P control from pixels fell from 100% to 50% of the
# validation rollouts (70% of 50 pairs in the evaluation; docs/results.md, "reacher2").
data:
  env: reacher2
model:
  transition_warmup_steps: 1000
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 50
