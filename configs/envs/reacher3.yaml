# Three-link reacher (study Table 1): shoulder ±160°, elbow and wrist 0..110°, Δt = 0.5 s (the
# environment's, as reacher2's: data_gen/reacher.py).
# Status: UNTESTED GUESS, measured by the study (results/study). reacher2's settings (configs/envs/
# reacher2.yaml: 1000 steps, A, B, C held for the whole run, a 10000-step decoder refit, a control
# horizon of 50 steps): the same links, motors and Δt with one more joint.
data:
  env: reacher3
model:
  transition_warmup_steps: 1000
trainer:
  max_steps: 1000
decoder_refit_steps: 10000
eval_horizon: 50
