# The training settings every Panda shares (data_gen.panda.PandaEnv.config_base), read before the
# environment's own file: reacher2's future-frame settings (configs/envs/reacher2.yaml) at the
# Pandas' Δt = 0.25 s (why: data_gen/panda.py); the prior's damping is the default d = 0.5/Δt
# (nvae/transition.py: its velocity halves per step at any Δt, as on reacher2).
model:
  transition_warmup_steps: 1000
trainer:
  max_steps: 1000
# The refit decoder has reacher2's MLP stem of 256 at 3e-3: the code's linear stem at 1e-2 diverged or
# drew less than the trained decoder on panda_planar2's development seeds, where the MLP stem drew the arm
# on each, in the same time (variant linear-stem-refit of results/panda_planar2_seeds).
decoder_refit_steps: 10000
decoder_refit_lr: 3.0e-3
decoder_refit_stem_hidden: 256
eval_horizon: 50
