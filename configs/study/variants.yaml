# The variants of experiments.study (and, in the last two blocks, of experiments.seeds and of
# benchmarks.step_variants; eval/variants.py reads them): named blocks of `train.py fit` arguments,
# each applied after configs/envs/ENV.yaml and before the command's TRAIN_ARGS. In a block, a
# variant is a list of arguments, or the name of the claim variant of the environment whose runs
# it shares (then it is not run twice). Values that YAML would read as numbers or booleans are
# quoted: arguments are strings.

# The claim variants of each environment, in the study's order: extra arguments where a claim
# compares settings. Every environment of the study is a key here.
claims:
  pointmass: {default: []}
  pointmass_gravity:
    default: []
    acceleration_bias: [--model.acceleration_bias, "true"]
  reacher2:
    future: [--model.reconstruction, future]
    present: [--model.reconstruction, present]
  reacher3: {default: []}
  double_reacher: {default: []}
  fetch: {default: []}
  panda: {default: []}
  panda_planar2: {default: []}
  panda_base3: {default: []}
  panda_base45: {default: []}
  panda_base_elbow: {default: []}

# The named variants of the comparisons, which run only when --variants names them.
named:
  # The paper's baselines on an environment: the NVAE (its claim variant), the NVAE with fixed and with full
  # A, B, C, the VAE, VRNN and E2C, whose latent axes no action is tied to (so their P control acts on the
  # axes matched to the actions, --eval_axes matched), and the NVAE and Full-NVAE without the transition's
  # warm-up (whose A, B, C learn from the first step: the paper describes no warm-up).
  baselines_pointmass:
    nvae: default
    nvae_fixed: [--model.transition, fixed]
    nvae_full: [--model.transition, full]
    vae: [--config, configs/vae.yaml, --eval_axes, matched]
    vrnn: [--config, configs/vrnn.yaml, --eval_axes, matched]
    e2c: [--config, configs/e2c.yaml, --eval_axes, matched]
    nvae_no_warmup: [--model.transition_warmup_steps, "0"]
    nvae_full_no_warmup: [--model.transition, full, --model.transition_warmup_steps, "0"]
  # The same on reacher2, whose NVAE is its present-frame claim variant. reacher2's recipe holds A, B, C for
  # its whole run; full ones held would stay at the diagonal ones' initial values (A = 0, B = -d, C = 1), the
  # NVAE itself, so its Full-NVAE releases them after the point-mass recipe's warm-up of 200 steps.
  baselines_reacher2:
    nvae: present
    nvae_fixed: [--model.transition, fixed]
    nvae_full: [--model.transition, full, --model.transition_warmup_steps, "200"]
    vae: [--config, configs/vae.yaml, --eval_axes, matched]
    vrnn: [--config, configs/vrnn.yaml, --eval_axes, matched]
    e2c: [--config, configs/e2c.yaml, --eval_axes, matched]
    nvae_no_warmup: [--model.transition_warmup_steps, "0"]
    nvae_full_no_warmup: [--model.transition, full, --model.transition_warmup_steps, "0"]
  # Richer posteriors where the diagonal one fails.
  posteriors:
    diagonal: default
    full: [--model.posterior, full]
    flow: [--model.posterior, flow]
  # One factor changed per row against the claim's run, on the robots that fail: the data's coverage and the
  # camera, the two causes that experiments.view_diagnosis and experiments.camera_search measure before training.
  # searched_camera is the first search's choice (the largest least visibility of any single axis, which
  # the invisible gripper opening and joint7 decided); chosen_camera the search's stated criterion today
  # (the least visible direction of the axes some view shows, single views and pairs side by side).
  remedies:
    random_walk: default
    uniform_actions: [--data.actions, uniform]
    searched_camera: [--data.camera, searched]
    chosen_camera: [--data.camera, chosen]
    # against uniform_actions, its camera: the search's mirror criterion, since every side view puts the base's turn
    # along the optical axis (results/camera_search_mirrors)
    uniform_actions_mirrors_apart: [--data.actions, uniform, --data.camera, mirrors_apart]
    # against it, twice the steps (A, B, C still held for the whole run), since its base's |r| still rose at the end
    uniform_actions_mirrors_apart_2000_steps: [--data.actions, uniform, --data.camera, mirrors_apart,
                                               --trainer.max_steps, "2000", --model.transition_warmup_steps, "2000"]
    # against it, half as many steps again, since on every seed its control success and least |r| still rose over
    # its last 400 steps (the learning rate is constant and the KL weight's ramp ends at step 400); 3000 steps are
    # about as many as a run fits in the issue's 30 minutes on 2 CPU cores
    uniform_actions_mirrors_apart_3000_steps: [--data.actions, uniform, --data.camera, mirrors_apart,
                                               --trainer.max_steps, "3000", --model.transition_warmup_steps, "3000"]
    # against it, the camera of the worst-state criterion (results/camera_search_worst), a pair of views 90° apart:
    # its P control missed the goals of the half of the base's range where the arm points at the camera, at
    # which its view showed the elbow's small moves half as strongly (results/goal_visibility/panda_base3)
    uniform_actions_worst_states_3000_steps: [--data.actions, uniform, --data.camera, worst_states,
                                              --trainer.max_steps, "3000", --model.transition_warmup_steps, "3000"]
  # The same on fetch, and fetch with its gripper held closed (data_gen.fetch.FetchReachEnv: the opening is the
  # axis no camera tried shows at 64 px), its reaching task alone, from the study's camera and from the chosen
  # pair of views (both causes removed at once: the pair was chosen on x, y, z, as the opening is unseeable).
  remedies_fetch:
    random_walk: default
    uniform_actions: [--data.actions, uniform]
    searched_camera: [--data.camera, searched]
    chosen_camera: [--data.camera, chosen]
    reach_only: [--config, configs/envs/fetch.yaml, --data.env, "data_gen.fetch:FetchReachEnv"]
    reach_only_chosen_camera: [--config, configs/envs/fetch.yaml, --data.env, "data_gen.fetch:FetchReachEnv",
                               --data.camera, chosen]
    # against it, uniform random actions (the study's own scheme), the change that made reacher3 and
    # panda_base3 learnable and that raised fetch's P success from the study's camera (its uniform_actions row)
    reach_only_chosen_camera_uniform_actions: [--config, configs/envs/fetch.yaml, --data.env,
                                               "data_gen.fetch:FetchReachEnv", --data.camera, chosen,
                                               --data.actions, uniform]
    # against it, three times the steps (A, B, C held for the whole run), the lever that raised panda_base3's least
    # |r| on every seed with its data and camera unchanged (its 2000- and 3000-step rows); fetch's control success and least |r| were still
    # rising at step 1000
    reach_only_chosen_camera_uniform_actions_3000_steps: [--config, configs/envs/fetch.yaml, --data.env,
                                                          "data_gen.fetch:FetchReachEnv", --data.camera, chosen,
                                                          --data.actions, uniform, --trainer.max_steps, "3000",
                                                          --model.transition_warmup_steps, "3000"]
    # against it, the latent's axes renamed at step 400 where the actions move other axes or move them backwards
    # (models.axis_alignment): on two seeds of six its latent was laid out against the actions from the first
    # validation on, and the four others agreed by step 400 (results/fetch_action_check*)
    reach_only_chosen_camera_uniform_actions_3000_steps_aligned_axes: [--config, configs/envs/fetch.yaml, --data.env,
                                                                       "data_gen.fetch:FetchReachEnv", --data.camera,
                                                                       chosen, --data.actions, uniform,
                                                                       --trainer.max_steps, "3000",
                                                                       --model.transition_warmup_steps, "3000",
                                                                       --align_axes.step, "400"]
    # against the 3000-step row instead, its training unchanged, P control driving the actions through the inverse
    # of the latent's response to them, measured on the validation episodes' images and actions (--eval_axes
    # response, controllers.axes.control_axes): a latent whose axes are reordered, reversed or rotated mixtures of
    # the actions' directions is driven towards its goal on every axis at once
    reach_only_chosen_camera_uniform_actions_3000_steps_response_mixing: [--config, configs/envs/fetch.yaml, --data.env,
                                                                          "data_gen.fetch:FetchReachEnv", --data.camera,
                                                                          chosen, --data.actions, uniform,
                                                                          --trainer.max_steps, "3000",
                                                                          --model.transition_warmup_steps, "3000",
                                                                          --eval_axes, response]
  # The same on the 7-joint Panda, and its flange with a marker that shows joint 7 (its size:
  # experiments.flange_marker), trained with every Panda's settings (configs/envs/base/panda.yaml, its class's base).
  remedies_panda:
    random_walk: default
    uniform_actions: [--data.actions, uniform]
    searched_camera: [--data.camera, searched]
    chosen_camera: [--data.camera, chosen]
    flange_marker: [--data.env, "data_gen.panda:PandaMarkerEnv"]
    # against uniform_actions, A, B, C learned after the point-mass recipe's 200-step warm-up: held at their initial
    # values, the prior pushes each axis by Δt² u per action while its latent moves a fraction of that on every axis
    # (results/transition_fit/panda)
    uniform_actions_transition_learned: [--data.actions, uniform, --model.transition_warmup_steps, "200"]
    # every remedy at once, as panda_base3 became controllable only with several stacked: uniform actions, the
    # flange marker, the pair of views of the worst-state criterion searched on the marker arm
    # (results/camera_search_marker_worst) and 3000 steps with A, B, C held throughout
    all_remedies_3000_steps: [--data.env, "data_gen.panda:PandaMarkerEnv", --data.actions, uniform, --data.camera,
                              marker_worst_states, --trainer.max_steps, "3000", --model.transition_warmup_steps,
                              "3000"]

# The named block of each environment of each comparison, in the comparisons' and the tables' order.
comparisons:
  baselines: {pointmass: baselines_pointmass, reacher2: baselines_reacher2}
  posteriors: {reacher3: posteriors, panda_base3: posteriors, panda: posteriors}
  remedies: {fetch: remedies_fetch, panda_base3: remedies, panda: remedies_panda}

# The named variants of experiments.seeds (one environment's recipe over seeds), per environment:
# `--variant NAME` runs NAME's arguments, then the command's TRAIN_ARGS. Each was measured against
# the environment's recipe (configs/envs/ENV.yaml) in results/ENV_seeds.
seeds:
  pointmass:
    600-steps: [--trainer.max_steps, "600", --model.kl_end_step, "500", --decoder_refit_steps, "5000"]
    # a decoder that learns to draw alongside training, on 128 frames of each batch, in place of the refit
    # after it (models.base.LatentModel.drawing_step)
    drawing-decoder: [--model.drawing_frames, "128", --decoder_refit_steps, "0"]
    # the decoder refit solved in closed form (a random-feature decoder by ridge regression,
    # models.decoder_refit.solve_decoder) in place of Adam steps
    solved-refit: [--decoder_refit_method, solve]
  reacher2:
    # the recipe without the transition refit after fit (models.transition_refit), A, B, C left at their held
    # initial values: the recipe's rows before that stage existed
    no-transition-refit: [--transition_refit_steps, "0"]
    # the random walk in place of uniform actions, with the linear-stem refit it was measured with
    random-walk: [--data.actions, random_walk, --decoder_refit_steps, "10000", --decoder_refit_lr, "1e-2",
                  --decoder_refit_stem_hidden, "0", --decoder_refit_frames, "10000"]
    linear-stem-refit: [--decoder_refit_steps, "10000", --decoder_refit_lr, "1e-2", --decoder_refit_stem_hidden, "0",
                        --decoder_refit_frames, "10000"]
    mlp-stem-10k-frames: [--decoder_refit_frames, "10000"]
    # a decoder that learns to draw alongside training (with the refit's MLP stem and learning rate), in place of
    # the refit after it
    drawing-decoder: [--model.drawing_frames, "128", --decoder_refit_steps, "0"]
    # the same with 24 Adam steps of 12 frames per training step (24,000 steps in all): on the frozen latents of a
    # finished seed-0 run a decoder at the refit's learning rate drew better at 20,000 steps of 12 frames than at
    # 10,000 of 36 or 30,000 of 6 in about the same time (python -m experiments.decoder_from_state --latents)
    drawing-decoder-24-steps-of-12: [--model.drawing_frames, "12", --model.drawing_updates, "24",
                                     --decoder_refit_steps, "0"]
    # the decoder refit solved in closed form on every training frame, in place of 30000 Adam steps
    solved-refit: [--decoder_refit_method, solve]
    # the refit's 30000 Adam steps on 12 frames each in place of 36: on frozen latents a step of 12 frames took
    # about half the time of one of 36 (results/decoder_from_state/reacher2_latent_budget), and the steps, not
    # the frames, set the gain there, so that a run may fit in 10 min in fp32
    refit-30000-steps-of-12: [--decoder_refit_batch, "12"]
  panda_planar2:
    # the Pandas' refit decoder before configs/envs/base/panda.yaml took reacher2's (an MLP stem of 256 at
    # 3e-3): the code's linear stem at 1e-2, at the same 10000 steps on 10000 frames
    linear-stem-refit: [--decoder_refit_lr, "1e-2", --decoder_refit_stem_hidden, "0"]
  "dmc:reacher":
    # each variant names every setting it changes from configs/envs/dmc_reacher.yaml (C0 = 25, 3000 steps,
    # A, B, C held throughout)
    # the settings before: C at the default 1 and 1000 steps, the transition held for all of them
    c1-1000-steps: [--model.initial_gain, "1", --trainer.max_steps, "1000", --model.transition_warmup_steps, "1000"]
    # the prior's damping per latent axis, d_a = (1 − ρ_a)/Δt, matched to the share ρ_a of its last step
    # that each joint keeps (results/step_dynamics/results.md, python -m experiments.step_dynamics): the
    # default 0.5/Δt keeps half on both, the shoulder's share and not the wrist's; otherwise c1-1000-steps
    per-axis-damping: [--model.initial_damping, "[4.6, 8.7]", --model.initial_gain, "1", --trainer.max_steps, "1000",
                       --model.transition_warmup_steps, "1000"]
    # reacher2's prior per step at the environment's 0.1 s: the latent's step per unit action from rest is
    # Δt² C, 0.01 here against reacher2's 0.25 at the same σ, so C starts at (0.5 / 0.1)² = 25 (with the default
    # d = 0.5/Δt both keep half the velocity per step); 1000 steps
    per-step-prior-of-0.5s: [--model.initial_gain, "25", --trainer.max_steps, "1000",
                             --model.transition_warmup_steps, "1000"]
    # the same with three times the steps, A, B, C held throughout (as fetch's 3000-step rows): the settings
    per-step-prior-of-0.5s-3000-steps: [--model.initial_gain, "25", --trainer.max_steps, "3000",
                                        --model.transition_warmup_steps, "3000"]
    # the steps alone: three times the steps with A, B, C held throughout, C at the default 1
    3000-steps: [--model.initial_gain, "1", --trainer.max_steps, "3000", --model.transition_warmup_steps, "3000"]

# The training steps of benchmarks.step_variants, each timed against the first (the fp32 default) in its bare
# training loop, which applies --trainer.precision and --model.* arguments; experiments.pointmass_variants trains
# the others on seeds. A torch thread count is a setting of the process and not a train.py argument: the benchmark
# times it beside these (benchmarks.step_variants.THREADS).
step:
  fp32, encoder 16-32-64-128, decoder 64-32-32-16 (the default network): []
  bf16-mixed: [--trainer.precision, bf16-mixed]
  decoder 32-16-16-8: [--model.decoder_channels, "[32, 16, 16, 8]"]
  encoder 8-16-32-64, decoder 32-16-16-8: [--model.encoder_channels, "[8, 16, 32, 64]",
                                           --model.decoder_channels, "[32, 16, 16, 8]"]
