# The training settings every Panda shares (data_gen.panda.PandaEnv.config_base), read before the
# environment's own file: reacher2's future-frame settings (configs/envs/reacher2.yaml) at the
# Pandas' Δt = 0.25 s (why: data_gen/panda.py), with the prior's damping d = 2/s = 0.5/Δt, so that
# its initial velocity decay per step, 1 − Δt·d, is 0.5 as on reacher2.
model:
  transition_warmup_steps: 1000
  initial_damping: 2.0
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 50
