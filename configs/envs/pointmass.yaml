# Point mass (study Table 1): x, y in a 0.6 m square, dt = 0.5 s.
# Applied by `python train.py fit --data.env pointmass` (the default), before any other --config;
# every option given on the command line overrides it.
# Status: MEASURED. These are the code's defaults, stated here; 3 + 3 seeds reach 100% P-control
# success (results/pointmass_seeds/results.md).
data:
  env: pointmass
  episodes: 1000
  steps: 30
  batch_size: 32
  seq_len: 10
trainer:
  max_steps: 1000
  val_check_interval: 100
eval_horizon: 100
