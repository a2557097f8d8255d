# Point mass under gravity (g = -0.1 m/s^2 in y), dt = 0.5 s.
# Status: MEASURED (results/study/RESULTS.md, 3 seeds, with and without --model.acceleration_bias
# true, which learns latent gravity): the point-mass settings give worst |r| 0.988-0.999 and 100% P
# success on every seed; P leaves a steady-state error of 7.6-7.9 mm that PI brings to 1.8-2.7 mm.
data:
  env: pointmass_gravity
