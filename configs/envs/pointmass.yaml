# Point mass (study Table 1): x, y in a 0.6 m square, dt = 0.5 s.
# Applied by `python train.py fit --data.env pointmass` (the default), before any other --config;
# every option given on the command line overrides it.
# Status: MEASURED. The code's defaults are the point-mass settings (1000 episodes x 30 steps,
# 1000 steps of 32 windows of 10 transitions, KL annealed over steps 200-600, warm-up 300,
# control horizon 100); 6 of 6 seeds reach 100% P-control success (results/pointmass_seeds,
# results/pointmass_seeds_3_5).
data:
  env: pointmass
