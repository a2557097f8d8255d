# Two-link reacher (study Table 1): shoulder ±160°, elbow 0..160°, dt = 0.1 s.
# Status: UNDER MEASUREMENT; see results/reacher2_seeds/results.md. Until it is settled these are
# the point-mass settings with a control horizon of 100 steps (10 s).
data:
  env: reacher2
eval_horizon: 100
