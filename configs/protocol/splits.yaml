# The held-out protocol of experiments.seeds and experiments.study (--split).
#
# Settings (configs/envs/*.yaml, the study's variants) are chosen on the development seeds. The
# report seeds are frozen here with the configs and are never used to choose a setting: the
# headline numbers come from them. Each split draws the start/goal pairs of the control evaluated
# after fit (train.py --eval_seed) from its own stream; the training-time check
# (models.callbacks.ControlLogger, seed 0) draws the development stream's, so no report pair is
# seen during training or tuning.
development:
  seeds: [0, 1, 2]
  control_seed: 0
report:
  seeds: [10, 11, 12]
  control_seed: 20261223
