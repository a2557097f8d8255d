# dm_control's reacher (data_gen.dmc): shoulder and wrist within ±160°, dt = 0.1 s,
# far less damped than reacher2 (a full torque drives the shoulder towards 5 rad/s).
# Applied by `python train.py fit --data.env dmc:reacher`, before any other --config.
# Status: UNTESTED. The settings of our reacher2 (the point-mass settings with a control horizon
# of 100 steps, 10 s); Δt comes from the environment.
data:
  env: dmc:reacher
eval_horizon: 100
