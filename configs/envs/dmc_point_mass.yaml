# dm_control's point_mass (data_gen.dmc): x, y within ±0.29 m, a 1 cm ball, dt = 0.5 s.
# Applied by `python train.py fit --data.env dmc:point_mass`, before any other --config.
# Status: UNTESTED. The point-mass settings (the code's defaults, measured on our point mass);
# Δt comes from the environment.
data:
  env: dmc:point_mass
