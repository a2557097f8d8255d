"""Every claim of the study, tested with numbers on every robot over seeds: one command, one table.

    python -m experiments.study [--envs NAME ...] [--split development|report] [--seeds 0 1 2]
        [--variants NAME ...] [--out results/study] [TRAIN_ARGS ...]     # e.g. --trainer.max_steps 1000
    python -m experiments.study --report            # rebuild RESULTS.md and HEADLINE.md from results.json alone
    python -m experiments.study --envs pointmass reacher2 --variants nvae nvae_fixed nvae_full vae vrnn e2c
        nvae_no_warmup nvae_full_no_warmup         # one command
    python -m experiments.study --envs reacher3 panda_base3 panda --variants diagonal full flow

The study (*On the Limitations of Proportional Control from Pixels via Physical Latent Spaces*)
backs each claim with a picture; :data:`CLAIMS` states each one with the numbers that test it
and a verdict rule. For every (environment, variant, seed), environments in the study's order
and every seed of one environment before the next (so that the table fills row by row), this

1. trains with :func:`experiments.seeds.run_seed`: ``python train.py fit --data.env ENV`` with
   the environment's settings (``configs/envs/ENV.yaml``), then the variant's arguments
   (``configs/study/variants.yaml``: :data:`VARIANTS`, or a named variant's), then TRAIN_ARGS,
   from an empty dataset cache.
   ``train.py`` evaluates the best checkpoint: the latent map (|r| per axis after axis matching,
   affine R², local smoothness, reconstruction gain, posterior correlation) and P control from
   pixels;
2. evaluates that checkpoint further, in this process: PI control from pixels and the
   true-state oracle on the same start/goal pairs as the P evaluation (:func:`evaluate_pi`), and,
   where a claim speaks of the base angle, the latent map's smoothness and |r| per bin of it
   (:func:`base_angle_bins`) and whether it folds the angle onto its magnitude
   (:func:`base_angle_fold`);
3. adds the run to ``OUT/results.json`` (keyed ``ENV/VARIANT/seedS``), rebuilds ``OUT/RESULTS.md``
   and ``OUT/HEADLINE.md`` (for ``results/study``, also the README's copy of the headline table,
   between its ``<!-- headline:begin -->`` and ``<!-- headline:end -->`` lines) and keeps the
   latent map, reconstructions and the P and PI control figures in ``OUT/figures``.

Beside the claims, :data:`COMPARISONS` compare named variants on the same data, budget and
evaluation, each in a table of its own: the paper's baselines on pointmass and reacher2 (the NVAE,
its fixed and full A, B, C, the VAE, VRNN and E2C, and the NVAE and Full-NVAE with A, B, C
learned from the first step; the VAE, VRNN and E2C P-controlled on the latent axes
matched to the actions, ``eval.control --axes matched``, and every row again on axes matched
without the true state, ``--axes actions``, with a verdict on the paper's claim that only the NVAE
is P-controllable) and richer posteriors (diagonal, full, flow) on reacher3,
panda_base3 and panda, with the posterior's correlation and ``eval.observability`` of seed 0, and
remedies for the robots that fail (uniform random actions, the searched and the chosen camera) on fetch,
panda_base3 and panda.
Named variants run only when ``--variants`` names them, so a plain run makes the claims'
variants alone; a row that is a claim's own run (the baselines' NVAE, the diagonal posterior)
shares that run instead of making it again. Each comparison's latent maps are drawn side by side
in ``OUT/figures``.

A run already in results.json is not run again (one that ran with other training arguments is
an error; one recorded at another Δt than the environment's now, or with other settings of its
``configs/envs`` file, is run again), so the study can be completed over several sittings, and
a results.json committed part-way is valid. RESULTS.md states the machine, the dates and each run's wall time,
and holds one row per claim: each seed's numbers, their mean ± sd, the verdict of the claim's rule (with the
thresholds of :data:`THRESHOLDS`) and links to the figures; HEADLINE.md holds one short row per
claim (its verdict and each seed's key numbers), for the README. OUT defaults to ``results/study``.

``--split`` picks the seeds and the control evaluation's start/goal pairs of the held-out
protocol (:mod:`eval.protocol`): the development seeds (the default), on which the
settings were chosen, or the report seeds, on which none was, into ``results/study_report`` by
default.

The package: :mod:`~experiments.study.plan` (the variants, read from ``configs/study/variants.yaml``, and the
runs to make), :mod:`~experiments.study.runs` (training and evaluating one run),
:mod:`~experiments.study.verdicts` (the thresholds, the claims, their rules and the comparisons),
:mod:`~experiments.study.report` (RESULTS.md, HEADLINE.md and the README's copy of the headline table) and
:mod:`~experiments.study.cli` (the command); each imports only modules listed before it, and the report
none of the runs.
"""

from experiments.study.cli import main
from experiments.study.plan import (
    BASE_AXIS,
    COMPARISON_VARIANTS,
    OBSERVABILITY_FIGURE,
    OBSERVED_SEED,
    P_ACTIONS_EVAL,
    PI_EVAL,
    PI_FIGURES,
    VARIANTS,
    full_transition,
    named_variants,
    planned_runs,
    run_key,
    shared_variant,
    variant_args,
)
from experiments.study.report import (
    HEADLINE_BEGIN,
    HEADLINE_END,
    HEADLINE_MD,
    README,
    README_REPORT_RESULTS,
    README_RESULTS,
    RESULTS_JSON,
    RESULTS_MD,
    embedded,
    embedded_block,
    headline,
    latent_maps_path,
    markdown,
    observability_text,
    readme_block,
    readme_headline,
    write,
    write_reports,
)
from experiments.study.runs import (
    base_angle_bins,
    base_angle_fold,
    control_again,
    evaluate_coupling,
    evaluate_observability,
    evaluate_p_on_action_axes,
    evaluate_pi,
    run_study_seed,
)
from experiments.study.verdicts import (
    BASE_BINS,
    BASELINE_RIVALS,
    CLAIMS,
    COMPARISONS,
    DISENTANGLED,
    MIXED,
    NOT_REPRODUCED,
    NOT_RUN,
    NUMBERS,
    P_CONTROLLABLE,
    PI_REMOVES,
    REPRODUCED,
    SMOOTH,
    THRESHOLDS,
    Claim,
    Comparison,
    Number,
    Threshold,
    Verdict,
    base3_verdict,
    baselines_verdict,
    claim_runs,
    fails_verdict,
    future_frame_verdict,
    gravity_verdict,
    overall_verdict,
    p_controllable_verdict,
    pointmass_verdict,
    present_frame_verdict,
    protocol_differences,
    reacher3_verdict,
    smooth_disentangled_verdict,
    smooth_verdict,
)

__all__ = [
    "BASELINE_RIVALS", "BASE_AXIS", "BASE_BINS", "CLAIMS", "COMPARISONS", "COMPARISON_VARIANTS", "Claim",
    "Comparison", "DISENTANGLED", "HEADLINE_BEGIN", "HEADLINE_END", "HEADLINE_MD", "MIXED", "NOT_REPRODUCED",
    "NOT_RUN", "NUMBERS", "Number", "OBSERVABILITY_FIGURE", "OBSERVED_SEED", "PI_EVAL", "PI_FIGURES", "PI_REMOVES",
    "P_ACTIONS_EVAL", "P_CONTROLLABLE", "README", "README_REPORT_RESULTS", "README_RESULTS", "REPRODUCED", "RESULTS_JSON", "RESULTS_MD",
    "SMOOTH", "THRESHOLDS", "Threshold", "VARIANTS", "Verdict", "base3_verdict", "base_angle_bins",
    "base_angle_fold", "baselines_verdict", "claim_runs", "control_again", "embedded", "embedded_block",
    "evaluate_coupling", "evaluate_observability", "evaluate_p_on_action_axes", "evaluate_pi", "fails_verdict",
    "full_transition", "future_frame_verdict", "gravity_verdict", "headline", "latent_maps_path", "main",
    "readme_block", "readme_headline",
    "markdown", "named_variants", "observability_text", "overall_verdict", "p_controllable_verdict",
    "planned_runs", "pointmass_verdict", "present_frame_verdict", "protocol_differences", "reacher3_verdict",
    "run_key", "run_study_seed", "shared_variant", "smooth_disentangled_verdict", "smooth_verdict", "variant_args",
    "write", "write_reports",
]
