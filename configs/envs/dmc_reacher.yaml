# dm_control's reacher (data_gen.dmc): shoulder and wrist within ±160°, dt = 0.1 s,
# far less damped than reacher2 (a full torque drives the shoulder towards 5 rad/s).
# Applied by `python train.py fit --data.env dmc:reacher`, before any other --config.
# Status: UNTESTED. The point-mass settings with a control horizon of 100 steps (10 s); Δt comes
# from the environment. (Our reacher2 learned only once its Δt went from 0.1 s to 0.5 s:
# data_gen/reacher.py.)
data:
  env: dmc:reacher
eval_horizon: 100
