# Point mass under gravity (g = -0.1 m/s^2 in y), dt = 0.5 s.
# Status: MEASURED ONCE. With the point-mass settings one seed gave |r| 0.989 / 0.979 and 100% P
# success; P leaves a steady-state bias that PI removes. Add --model.acceleration_bias true to
# learn latent gravity.
data:
  env: pointmass_gravity
