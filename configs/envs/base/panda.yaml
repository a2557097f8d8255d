# The training settings every Panda shares (data_gen.panda.PandaEnv.config_base), read before the
# environment's own file: reacher2's future-frame settings (configs/envs/reacher2.yaml) at the
# Pandas' Δt = 0.25 s (why: data_gen/panda.py); the prior's damping is the default d = 0.5/Δt
# (nvae/transition.py: its velocity halves per step at any Δt, as on reacher2).
model:
  transition_warmup_steps: 1000
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 50
