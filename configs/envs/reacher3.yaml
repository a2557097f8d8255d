# Three-link reacher (study Table 1): shoulder ±160°, elbow and wrist 0..110°, Δt = 0.5 s (the
# environment's, as reacher2's: data_gen/reacher.py).
# Status: MEASURED (results/study/RESULTS.md, 3 seeds): the study's failure, reproduced. reacher2's
# settings (configs/envs/reacher2.yaml: 1000 steps, A, B, C held for the whole run, a 10000-step
# decoder refit, a control horizon of 50 steps): the same links, motors and Δt with one more joint.
# The shoulder is found (|r| >= 0.998), the elbow partly (0.77-0.88), the wrist not (0.45-0.53);
# local smoothness 0.24-0.29 and P control from pixels 42-50% of 50 pairs (the oracle: 100%).
data:
  env: reacher3
model:
  transition_warmup_steps: 1000
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 50
