# Two-link reacher (study Table 1): shoulder ±160°, elbow 0..160°, Δt = 0.5 s (the environment's;
# why 0.5 s and not 0.1 s: data_gen/reacher.py).
# Status: MEASURED (results/reacher2_seeds). The point-mass recipe with uniform random actions in
# the data, 1000 training steps, the NVAE's A, B, C held at their initial values (A = 0, B = -1/s,
# C = 1) for the whole run, the present frame reconstructed, a decoder refit of 30000 steps with
# an MLP stem on every training frame, and a control horizon of 50 steps (25 s; a full-torque
# step turns a joint by 0.5 rad, so any goal is at most 11 steps away). On 3 seeds: P control
# from pixels 100%, elbow |r| 0.967-0.991, held-out reconstruction gain 0.821-0.835.
# Why the present frame: the study's reacher2 rows (variants future and present, 3 seeds each,
# these settings; results/study/RESULTS.md) put the two frames within a seed's spread: P control
# from pixels 100% on every seed against 98%, 100%, 100%, local smoothness 0.83-0.84 against
# 0.81-0.83, elbow |r| 0.990, 0.967, 0.991 against 0.992, 0.991, 0.956. With the random walk and
# the linear-stem refit (in the history of results/study/results.json) the present frame gave the
# better latent on every seed: elbow |r| 0.965-0.980 against 0.926-0.964. A likely reason, not
# tested: with A, B, C held, the future frame is decoded from the prior's prediction, so its image
# error reaches the encoder through a fixed model of the motion, while the present frame's reaches
# it directly.
# The table of the future frame, ablations included: results/reacher2_seeds_future.
# Why uniform actions (data.actions): the random walk's persistent pushes leave 43-55% of the
# frames within 5% of a joint limit (python -m experiments.state_coverage), uniform actions
# 12-21%, so the data cover the joint box as the held-out grid does. Measured on 3 seeds against
# the random walk (results/reacher2_seeds, variant random-walk): reconstruction gain 0.724-0.746
# against 0.644-0.668, P control from pixels 100% on every seed against 96-100%, local
# smoothness 0.81-0.84 against 0.78-0.80, elbow |r| 0.992/0.960/0.996 against 0.980/0.965/0.978.
# Why the refit decoder has an MLP stem (decoder_refit_*): measured on 3 seeds against the refit
# before (results/reacher2_seeds, variant linear-stem-refit: 10000 linear-stem steps at 1e-2),
# held-out reconstruction gain 0.763, 0.764, 0.758 against 0.735, 0.746, 0.724; the same latents,
# so every other number is the same; about 7 min of refit instead of 2.5 (Intel Xeon, bf16; 11.5
# min on an AMD EPYC in fp32). Chosen in scratch runs on one checkpoint (docs/results.md,
# "reacher2"): longer linear-stem refits at 1e-2 diverge, and the MLP stem collapses at 1e-2, so
# it runs at 3e-3.
# Why the refit fits every training frame (decoder_refit_frames: 0, 29,450 frames; the default
# is 10000 random ones): 30000 steps of 36 frames pass over 10000 frames 108 times, and the MLP
# stem learns them by heart. On one checkpoint (seed 1, a scratch run) all frames gave a
# held-out gain of 0.811 (validation frames 0.827) where 10000 gave 0.776 (0.795); on 3 seeds
# 0.821, 0.835, 0.823 (on 10000 frames, variant mlp-stem-10k-frames: 0.763, 0.764, 0.758).
# Why the transition is held: released at step 200 (the point-mass default, variant learned-abc of
# results/reacher2_seeds_future), C fell on every seed (to 0.15 on seed 0, with the spread of the
# latent means from 0.45 to 0.03 by step 1000), and seed 0's P control from pixels fell from 100%
# to 50% of the validation rollouts (70% of 50 pairs in the evaluation; docs/results.md,
# "reacher2").
data:
  env: reacher2
  actions: uniform
model:
  transition_warmup_steps: 1000
  reconstruction: present
trainer:
  max_steps: 1000
decoder_refit_steps: 30000
decoder_refit_lr: 3.0e-3
decoder_refit_stem_hidden: 256
decoder_refit_frames: 0
eval_horizon: 50
