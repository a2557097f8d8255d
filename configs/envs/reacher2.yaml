# Two-link reacher (study Table 1): shoulder ±160°, elbow 0..160°, dt = 0.1 s.
# Status: NOT YET WORKING. No setting tried makes it P-controllable from pixels: with these
# settings the elbow is lost on 3 of 3 seeds and P succeeds in 26-46% (results/reacher2_seeds;
# other settings, one seed each: docs/results.md, "reacher2"). These are the point-mass
# settings with a control horizon of 100 steps (10 s: a full-torque joint turns about 1 rad/s).
data:
  env: reacher2
eval_horizon: 100
