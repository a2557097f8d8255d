# Point mass (study Table 1): x, y in a 0.6 m square, dt = 0.5 s.
# Applied by `python train.py fit --data.env pointmass` (the default), before any other --config;
# every option given on the command line overrides it.
# Status: MEASURED, 3 seeds: results/pointmass_seeds/results.md. The code's defaults are the
# point-mass settings (1000 episodes x 30 steps, 500 steps of 32 windows of 10 transitions in bf16
# where the CPU has it, KL annealed over steps 100-400, transition held for 200 steps and then
# learned at a tenth of the rate, control horizon 100), but for the decoder refit: here it is
# solved in closed form (models.decoder_refit.solve_decoder) in place of the code's default of
# 3000 Adam steps; on seeds 0-2 it drew the validation frames better in half the time, the latent
# and P unchanged (variant solved-refit of results/pointmass_transition_refit/results.md), at the
# cost of a larger checkpoint (the decoder's 1024 x 3 x 64 x 64 weights).
data:
  env: pointmass
decoder_refit_method: solve
