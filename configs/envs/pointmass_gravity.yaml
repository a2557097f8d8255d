# Point mass under gravity (g = -0.1 m/s^2 in y), dt = 0.5 s.
# Status: MEASURED, 3 seeds, with and without --model.acceleration_bias true (which learns latent
# gravity): results/study/RESULTS.md. The point-mass settings.
data:
  env: pointmass_gravity
