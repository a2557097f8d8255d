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
   (:data:`VARIANTS`, or a named variant's), then TRAIN_ARGS, from an empty dataset cache.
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
panda_base3 and panda, with the posterior's correlation and ``eval.observability`` of seed 0.
Named variants run only when ``--variants`` names them, so a plain run makes the claims'
variants alone; a row that is a claim's own run (the baselines' NVAE, the diagonal posterior)
shares that run instead of making it again. Each comparison's latent maps are drawn side by side
in ``OUT/figures``.

A run already in results.json is not run again (one that ran with other training arguments is
an error; one recorded at another Δt than the environment's now, or with other settings of its
``configs/envs`` file, is run again), so the study can be completed over several sittings, and
a results.json committed part-way is valid. RESULTS.md states the machine, the dates and each run's wall time, and holds
one row per claim: each seed's numbers, their mean ± sd, the verdict of the claim's rule (with the
thresholds of :data:`THRESHOLDS`) and links to the figures; HEADLINE.md holds one short row per
claim (its verdict and each seed's key numbers), for the README. OUT defaults to ``results/study``.

``--split`` picks the seeds and the control evaluation's start/goal pairs of the held-out
protocol (:mod:`experiments.protocol`): the development seeds (the default), on which the
settings were chosen, or the report seeds, on which none was, into ``results/study_report`` by
default.
"""

import inspect
import json
import math
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import yaml
from PIL import Image

from benchmarks.machine import machine
from controllers.axes import Axes
from controllers.latent import PAPER_GAINS
from data_gen.datamodule import data_dt
from data_gen.registry import env_class
from eval.common import load_model_and_env, save_figure, validation_episodes
from eval.control import run_control
from eval.observability import run_observability
from experiments.protocol import SPLITS, checked_seeds, split
from experiments.seeds import (
    ROOT,
    best_checkpoint,
    copy_figures,
    env_settings,
    error_text,
    figure_prefix,
    final_errors,
    finished_run,
    machine_marks,
    protocol_record,
    protocol_text,
    ran_on,
    run_seed,
    training_precision,
)
from nvae.errors import OneLineArgumentParser, UserError, exit_on_user_error
from nvae.figures import side_by_side_figure
from nvae.metrics import binned_scores, correlation_matrix, off_diagonal_share

RESULTS_JSON, RESULTS_MD, HEADLINE_MD = "results.json", "RESULTS.md", "HEADLINE.md"
README = ROOT / "README.md"
README_RESULTS = ROOT / "results" / "study"  # the results whose headline table the README embeds
HEADLINE_BEGIN, HEADLINE_END = "<!-- headline:begin -->", "<!-- headline:end -->"  # its markers there
PI_EVAL = "control_pi"  # the PI evaluation's folder under the run's eval/
P_ACTIONS_EVAL = "control_p_actions"  # that of P on the axes matched to the actions (evaluate_p_on_action_axes)
PI_FIGURES = [(f"{PI_EVAL}/trajectories.png", "pi_trajectories.png"), (f"{PI_EVAL}/errors.png", "pi_errors.png")]
OBSERVABILITY_FIGURE = ("observability/observability.png", "observability.png")

# ----- what is run ------------------------------------------------------------------------

# The variants of each environment, in the study's order: extra `train.py fit` arguments where a
# claim compares settings, applied after configs/envs/ENV.yaml and before the command's TRAIN_ARGS.
VARIANTS: dict[str, dict[str, list[str]]] = {
    "pointmass": {"default": []},
    "pointmass_gravity": {"default": [], "acceleration_bias": ["--model.acceleration_bias", "true"]},
    "reacher2": {"future": ["--model.reconstruction", "future"], "present": ["--model.reconstruction", "present"]},
    "reacher3": {"default": []},
    "double_reacher": {"default": []},
    "fetch": {"default": []},
    "panda": {"default": []},
    "panda_planar2": {"default": []},
    "panda_base3": {"default": []},
    "panda_base45": {"default": []},
    "panda_base_elbow": {"default": []},
}
BASE_AXIS = {"panda_base3": "joint1"}  # environments whose claim is scored per bin of the base angle

# Beside the claims' variants, the named variants of the comparisons (:data:`COMPARISONS`: the
# paper's baselines, richer posteriors), which run only when --variants names them.
MATCHED = ["--eval_axes", "matched"]  # P control on the latent axes matched to the actions (eval.control)


NO_WARMUP = ["--model.transition_warmup_steps", "0"]  # A, B, C trained from the first step (the paper has no warm-up)


# reacher2's recipe holds A, B, C for its whole run; full ones held would stay at the diagonal
# ones' initial values (A = 0, B = −d, C = 1), the NVAE itself, so its Full-NVAE releases them
# after the point-mass recipe's warm-up of 200 steps.
RELEASED_AT_200 = ("--model.transition_warmup_steps", "200")


def baseline_variants(nvae: str, full_warmup: tuple[str, ...] = ()) -> dict[str, list[str] | str]:
    """The paper's baselines on an environment whose NVAE is its claim variant ``nvae``: the NVAE
    with fixed and with full A, B, C (with ``full_warmup`` arguments), the VAE, VRNN and E2C, whose
    latent axes no action is tied to (so their P control acts on the axes matched to the actions),
    and the NVAE and Full-NVAE without the transition's warm-up (whose A, B, C learn from the first
    step: the paper describes no warm-up)."""
    return {"nvae": nvae, "nvae_fixed": ["--model.transition", "fixed"],
            "nvae_full": ["--model.transition", "full", *full_warmup],
            "vae": ["--config", "configs/vae.yaml", *MATCHED], "vrnn": ["--config", "configs/vrnn.yaml", *MATCHED],
            "e2c": ["--config", "configs/e2c.yaml", *MATCHED], "nvae_no_warmup": NO_WARMUP,
            "nvae_full_no_warmup": ["--model.transition", "full", *NO_WARMUP]}


OBSERVED_SEED = 0  # the seed whose checkpoint eval.observability evaluates, where a comparison asks for it
# A decoder Jacobian says which latent directions the image shows only where the decoder draws the robot: an
# observability number stands for the model only where its decoder's held-out reconstruction gain reaches this.
OBSERVING_DECODER_GAIN = 0.5


def named_variants() -> dict[str, dict[str, list[str] | str]]:
    """The named variants of every environment (:class:`Comparison`), in table order: those of
    every comparison the environment is in, in the comparisons' order.

    Raises:
        ValueError: two comparisons give one name of an environment different arguments.
    """
    named: dict[str, dict[str, list[str] | str]] = {}
    for comparison in COMPARISONS:
        for env, variants in comparison.variants.items():
            for name, arguments in variants.items():
                if named.setdefault(env, {}).setdefault(name, arguments) != arguments:
                    raise ValueError(f"{env}: the variant {name!r} has two meanings")
    return named


def shared_variant(env: str, variant: str) -> str:
    """The variant whose runs ``variant`` of ``env`` is: the claim variant that a named variant
    shares, else ``variant`` itself."""
    named = named_variants().get(env, {}).get(variant)
    return named if isinstance(named, str) else variant


def variant_args(env: str, variant: str) -> list[str]:
    """The ``train.py fit`` arguments of a run's variant, a claim variant or a named one."""
    return VARIANTS[env][variant] if variant in VARIANTS[env] else named_variants()[env][variant]


def run_key(env: str, variant: str, seed: int) -> str:
    """The key of a run in results.json: ``ENV/VARIANT/seedS``."""
    return f"{env}/{variant}/seed{seed}"


def planned_runs(envs: list[str], variants: list[str] | None, seeds: list[int]) -> list[tuple[str, str, int]]:
    """The ``(env, variant, seed)`` runs to make, in the order that fills the tables row by row:
    environments in the study's order, then each one's variants (the claims' in :data:`VARIANTS`
    order, then the named ones of :data:`COMPARISONS`), then seeds. A named variant that shares a
    claim variant's runs plans those (once, in the claim variant's place).

    Arguments:
        envs: environment names, keys of :data:`VARIANTS`.
        variants: variant names to run (None: every claim variant, and no named one); an
            environment none of whose variants is named is left out.
        seeds: the seeds.

    Raises:
        UserError: an unknown environment, or a variant that none of ``envs`` has.
    """
    unknown = [e for e in envs if e not in VARIANTS]
    if unknown:
        raise UserError(f"unknown environment {unknown[0]!r}; valid: {', '.join(VARIANTS)}")
    named = named_variants()
    names = list(dict.fromkeys(v for e in envs for v in [*VARIANTS[e], *named.get(e, {})]))
    unknown = [v for v in variants or [] if v not in names]
    if unknown:
        raise UserError(f"unknown variant {unknown[0]!r} for {', '.join(envs)}; valid: {', '.join(names)}")
    plan = []
    for env in (e for e in VARIANTS if e in envs):
        order = [*VARIANTS[env], *named.get(env, {})]
        chosen = {shared_variant(env, v) for v in (VARIANTS[env] if variants is None else variants) if v in order}
        plan += [(env, variant, seed) for variant in order if variant in chosen for seed in dict.fromkeys(seeds)]
    return plan


# ----- evaluating a trained run -------------------------------------------------------------


def control_numbers(metrics: dict) -> dict:
    """The numbers of an ``eval.control`` summary that the study reports: success rate, median
    final error, steady-state error (mean error over the last 10% of the horizon), the mean final
    error per axis (``final_bias``) and, for arms, the median end-effector final error."""
    keys = ("success_rate", "final_error_median", "steady_state_error", "final_bias", "ee_final_error_median",
            "success_by_tolerance", "success_per_axis_by_tolerance")
    return {**{key: metrics[key] for key in keys if key in metrics}, "final_errors": final_errors(metrics)}


def evaluate_pi(run_dir: Path, env: str) -> tuple[dict, dict]:
    """PI control from pixels and the true-state oracle, for the run's best checkpoint, on the
    start/goal pairs of ``train.py``'s P evaluation (the same episodes, horizon, tolerance, seed
    and latent axes, ``--eval_axes``), into ``run_dir/eval/control_pi``.

    The gains are the paper's, Kp = 8 and Ki = 2 per latent width; the oracle is that of
    :func:`controllers.oracle.make_oracle` with PI terms (resolved motion rate control on the arms).

    Returns:
        ``(pi, oracle)``: the :func:`control_numbers` of each (the oracle's with its ``kind``).
    """
    metrics = control_again(run_dir, env, PI_EVAL, "pi", None, oracle=True)
    oracle = metrics["oracle"]
    return control_numbers(metrics), {"kind": oracle["oracle_kind"], **control_numbers(oracle)}


def evaluate_p_on_action_axes(run: dict, out: Path) -> dict:
    """P control from pixels of a run's best checkpoint on the pairs of ``train.py``'s P
    evaluation, on the latent axes matched to the actions without the true state
    (``eval.control --axes actions``: on the validation episodes' images and actions), into its
    ``eval/control_p_actions``: the oracle-free counterpart of ``--eval_axes matched``.

    Returns:
        The run with ``p_actions``: the :func:`control_numbers` with the matching's record,
        ``axes``, and ``seconds``.
    """
    start = time.perf_counter()
    metrics = control_again(out / run["run_dir"], run["env"], P_ACTIONS_EVAL, "p", "actions", oracle=False)
    return {**run, "p_actions": {**control_numbers(metrics), "axes": metrics["axes"],
                                 "seconds": round(time.perf_counter() - start, 1)}}


def held_out_encoding(run_dir: Path) -> dict[str, torch.Tensor]:
    """The held-out frames' latent means (``"latents"``) and, where kept, true states (``"states"``)
    that the run's latent map encoded, from ``eval/latent_map/latents.npz``, as tensors."""
    with np.load(run_dir / "eval" / "latent_map" / "latents.npz") as encoded:
        return {name: torch.as_tensor(encoded[name]) for name in encoded.files}


def base_index(env: str) -> int:
    """The index of the environment's base joint (``BASE_AXIS``) in its true state."""
    return list(env_class(env).state_names).index(BASE_AXIS[env])


def full_transition(arguments: list[str]) -> bool:
    """Whether ``train.py`` arguments train the NVAE with full A, B, C (``--model.transition full``)."""
    return any(a == "--model.transition" and b == "full" for a, b in zip(arguments, arguments[1:]))


def evaluate_coupling(run: dict, out: Path) -> dict:
    """How far a Full-NVAE's learned A, B, C are from diagonal: f_ψ of the run's best checkpoint
    at each held-out latent mean of ``eval/latent_map/latents.npz``, at rest (v = 0, u = 0),
    averaged over the states, and each average's :func:`nvae.metrics.off_diagonal_share` (C's
    alone is square only where the latent has as many axes as the actions).

    Returns:
        The run with ``coupling``: the shares of ``"A"``, ``"B"`` and ``"C"`` (None for a C that
        is not square), the average ``"C_matrix"`` as nested lists, and ``"seconds"``.
    """
    start, run_dir = time.perf_counter(), out / run["run_dir"]
    model, environment, _ = load_model_and_env(best_checkpoint(run_dir))
    environment.close()
    if getattr(model.transition, "mode", None) != "full":
        raise ValueError(f"{run_dir}: the coupling of A, B, C is measured on a full transition only")
    x = held_out_encoding(run_dir)["latents"].float()
    with torch.no_grad():
        mean = [c.mean(0) for c in model.transition.coefficients(x, torch.zeros_like(x), torch.zeros(len(x), model.action_dim))]
    shares = {name: None if m.shape[0] != m.shape[1] else round(float(off_diagonal_share(m)), 4)
              for name, m in zip("ABC", mean)}
    return {**run, "coupling": {**shares, "C_matrix": [[round(float(c), 4) for c in row] for row in mean[2]],
                                "seconds": round(time.perf_counter() - start, 1)}}


def control_again(run_dir: Path, env: str, folder: str, controller: str, axes: Axes | None, oracle: bool) -> dict:
    """:func:`eval.control.run_control` of the run's best checkpoint with ``controller`` (the
    paper's gains) on ``axes`` (None: those of ``train.py``'s P evaluation, ``--eval_axes``), over
    the episodes, horizon, tolerance and seed of that evaluation, into ``run_dir/eval/FOLDER``;
    returns its metrics. Matched axes are matched on the validation episodes recorded again (the
    study removes each run's dataset; they are the same episodes,
    :func:`eval.common.validation_episodes`)."""
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    axes = config.get("eval_axes", "model") if axes is None else axes
    seed = config.get("eval_seed", 0)  # runs configured before train.py had --eval_seed evaluated seed 0
    model, environment, data_hparams = load_model_and_env(best_checkpoint(run_dir))
    try:
        validation = validation_episodes(environment, data_hparams) if axes != "model" else None
        return run_control(model, environment, run_dir / "eval" / folder, controller=controller,
                           episodes=config["eval_episodes"], horizon=config["eval_horizon"],
                           ki=PAPER_GAINS["ki"] if "i" in controller else 0.0, gif=False, env_name=env, axes=axes,
                           validation=validation, oracle=oracle, seed=seed)
    finally:
        environment.close()


def base_angle_bins(run_dir: Path, env: str) -> dict:
    """Local smoothness and |r| of the run's latent map per bin of the base angle: the held-out
    states and latent means of ``eval/latent_map/latents.npz`` split into ``BASE_BINS`` equal bins
    of the base joint's range (:func:`nvae.metrics.binned_scores`, the latent map's k).

    Returns:
        ``{"axis", "edges", "counts", "smoothness", "pearson" (per bin, per true axis)}`` as plain
        lists, None for a bin without a score.
    """
    cls, axis, index = env_class(env), BASE_AXIS[env], base_index(env)
    encoded = held_out_encoding(run_dir)
    k = json.loads((run_dir / "eval" / "latent_map" / "metrics.json").read_text())["local_smoothness_k"]
    binned = binned_scores(encoded["latents"], encoded["states"], index,
                           float(cls.state_low[index]), float(cls.state_high[index]), int(BASE_BINS.value), k)

    def plain(values: torch.Tensor) -> list:
        return [plain(v) if v.dim() else (None if torch.isnan(v) else round(float(v), 4)) for v in values]

    return {"axis": axis, "edges": [round(float(e), 4) for e in binned.edges], "counts": binned.counts.tolist(),
            "smoothness": plain(binned.smoothness), "pearson": plain(binned.abs_r)}


def base_angle_fold(run_dir: Path, env: str) -> dict:
    """Whether the run's latent map folds the base angle q onto its magnitude |q|: the best |r| of
    any latent axis with q and with |q|, over the held-out states and latent means of
    ``eval/latent_map/latents.npz``. Over a base range symmetric about 0, q and |q| are
    uncorrelated, so a latent that puts mirrored angles ±q together scores high on |q| and near 0
    on q.

    Returns:
        ``{"axis", "abs_r" (with q), "abs_r_magnitude" (with |q|)}``.
    """
    encoded = held_out_encoding(run_dir)
    angle = encoded["states"][:, base_index(env)]
    best = correlation_matrix(encoded["latents"], torch.stack([angle, angle.abs()], 1)).abs().amax(0)
    return {"axis": BASE_AXIS[env], "abs_r": round(float(best[0]), 4), "abs_r_magnitude": round(float(best[1]), 4)}


def add_base_angle_fold(run: dict, out: Path) -> dict:
    """The run with ``base_fold`` (:func:`base_angle_fold`) measured on its kept run directory."""
    return {**run, "base_fold": base_angle_fold(out / run["run_dir"], run["env"])}


def run_study_seed(env: str, variant: str, seed: int, out: Path, train_args: list[str], control_seed: int = 0) -> dict:
    """Train and evaluate one (env, variant, seed) as the module doc says, its control on the
    start/goal pairs of ``control_seed``; returns its results."""
    name = f"{env}-{variant}"
    result = run_seed(env, seed, out, name, train_args, control_seed)
    run_dir = out / result["run_dir"]
    start = time.perf_counter()
    pi, oracle = evaluate_pi(run_dir, env)
    result["figures"].update(copy_figures(run_dir / "eval", PI_FIGURES, out, figure_prefix(name, seed)))
    extra = ({"base_bins": base_angle_bins(run_dir, env), "base_fold": base_angle_fold(run_dir, env)}
             if env in BASE_AXIS else {})
    return {**result, "env": env, "variant": variant, "state_unit": env_class(env).state_unit,
            "pi": pi, "oracle": oracle, **extra,
            "evaluation_seconds": round(time.perf_counter() - start, 1), "machine": machine()}


def evaluate_observability(run: dict, out: Path) -> dict:
    """``eval.observability`` of a run's best checkpoint (the decoder Jacobian's rank and
    condition over held-out states) into its ``eval/observability``, the figure copied to
    ``OUT/figures``.

    Returns:
        The run with its figure added and ``observability``: ``full_rank_fraction``,
        ``condition_median``, ``rank_histogram`` and ``seconds``.
    """
    run_dir, start = out / run["run_dir"], time.perf_counter()
    model, environment, _ = load_model_and_env(best_checkpoint(run_dir))
    try:
        metrics = run_observability(model, environment, run_dir / "eval" / "observability", env_name=run["env"])
    finally:
        environment.close()
    figures = copy_figures(run_dir / "eval", [OBSERVABILITY_FIGURE], out,
                           figure_prefix(f"{run['env']}-{run['variant']}", run["seed"]))
    numbers = {key: metrics[key] for key in ("full_rank_fraction", "condition_median", "rank_histogram")}
    return {**run, "figures": {**run["figures"], **figures},
            "observability": {**numbers, "seconds": round(time.perf_counter() - start, 1)}}


# ----- verdict rules ----------------------------------------------------------------------


@dataclass(frozen=True)
class Threshold:
    """A named constant of the verdict rules, and why it has this value."""

    name: str
    value: float
    reason: str


P_CONTROLLABLE = Threshold(
    "P_CONTROLLABLE", 0.9, "P-control success from pixels (random start/goal pairs, tolerance 5% of the state "
    "box's largest side) that makes a latent P-controllable: a controller that misses more than one goal in ten is "
    "not one to rely on, and the point mass clears it with room (100% on every seed, results/pointmass_seeds)")
DISENTANGLED = Threshold(
    "DISENTANGLED", 0.9, "worst-axis |r| (after axis matching) of a disentangled latent: every true axis has its own "
    "latent axis that follows it almost linearly (at most 19% of its variance unexplained); public reproductions "
    "report 0.98-0.99, a lost joint scores about 0.1 (results/reacher2_seeds_dt0.1)")
SMOOTH = Threshold(
    "SMOOTH", 0.6, "local smoothness (k = 10 nearest neighbours) of a smooth latent map: on average 6 of a state's "
    "10 true neighbours stay its latent neighbours; P-controllable point-mass maps score 0.84-0.91 (ties on the "
    "held-out grid keep even an exact map below 1), reacher2's map that folds the elbow away 0.28-0.34 "
    "(results/pointmass_seeds*, results/reacher2_seeds*)")
PI_REMOVES = Threshold(
    "PI_REMOVES", 0.5, "PI removes P's steady-state error where its own steady-state error (mean error over the "
    "last 10% of the horizon) on the same pairs is at most this share of P's: the integral term must take away "
    "most of the offset, not a difference of noise")
BASE_BINS = Threshold(
    "BASE_BINS", 5, "bins of the base angle for panda_base3: 36° each over its ±90°, so the middle bin "
    "(|base| < 18°) is near base = 0 and the two outermost (|base| > 54°) are far from it, about 800 of the "
    "4096 held-out states each")
THRESHOLDS = (P_CONTROLLABLE, DISENTANGLED, SMOOTH, PI_REMOVES, BASE_BINS)

REPRODUCED, NOT_REPRODUCED, MIXED, NOT_RUN = "reproduced", "not reproduced", "mixed", "not yet run"


@dataclass(frozen=True)
class Verdict:
    """A claim's verdict (reproduced, not reproduced, mixed, not yet run) and the reason, in words."""

    verdict: str
    reason: str


def p_controllable(run: dict) -> bool:
    """P success from pixels ≥ P_CONTROLLABLE."""
    return run["success_rate"] >= P_CONTROLLABLE.value


def disentangled(run: dict) -> bool:
    """Worst-axis |r| ≥ DISENTANGLED."""
    return min(run["pearson"]) >= DISENTANGLED.value


def smooth(run: dict) -> bool:
    """Local smoothness ≥ SMOOTH."""
    return run["local_smoothness"] >= SMOOTH.value


def pi_removes_offset(run: dict) -> bool:
    """PI's steady-state error ≤ PI_REMOVES × P's, on the same pairs."""
    return run["pi"]["steady_state_error"] <= PI_REMOVES.value * run["steady_state_error"]


def zero_bin(edges: list[float]) -> int | None:
    """The index of the bin of ``edges`` that holds 0 (None if none does)."""
    return next((b for b in range(len(edges) - 1) if edges[b] <= 0 < edges[b + 1]), None)


def middle_bin_smoothness(run: dict) -> float | None:
    """Local smoothness of the base-angle bin that holds base = 0 (None if not measured)."""
    bins = run.get("base_bins")
    index = None if bins is None else zero_bin(bins["edges"])
    return None if index is None else bins["smoothness"][index]


def outer_bin_smoothness(run: dict) -> float | None:
    """The higher local smoothness of the two outermost base-angle bins (None if not measured)."""
    bins = run.get("base_bins")
    scored = [] if bins is None else [s for s in (bins["smoothness"][0], bins["smoothness"][-1]) if s is not None]
    return max(scored) if scored else None


def smooth_only_near_zero(run: dict) -> bool:
    """Smoothness ≥ SMOOTH in the bin that holds base = 0 and < SMOOTH in both outermost bins."""
    middle, outer = middle_bin_smoothness(run), outer_bin_smoothness(run)
    return middle is not None and outer is not None and middle >= SMOOTH.value > outer


P_TEXT = f"P success ≥ {P_CONTROLLABLE.value:.0%}"
NOT_P_TEXT = f"P success < {P_CONTROLLABLE.value:.0%}"
SMOOTH_TEXT = f"smoothness ≥ {SMOOTH.value}"
R_TEXT = f"worst |r| ≥ {DISENTANGLED.value}"


def seeds_text(count: int) -> str:
    """``1 seed``, ``3 seeds``."""
    return f"{count} seed" + ("" if count == 1 else "s")


def every_seed(runs: list[dict], test: Callable[[dict], bool], what: str) -> Verdict:
    """Reproduced if ``test`` holds on every seed's run, not reproduced if on none, mixed if on
    some; not yet run without runs. The reason says on how many seeds ``what`` held, and which
    seeds it did not hold on."""
    if not runs:
        return Verdict(NOT_RUN, "no seed has run")
    failed = [str(r["seed"]) for r in runs if not test(r)]
    held = len(runs) - len(failed)
    verdict = REPRODUCED if not failed else NOT_REPRODUCED if held == 0 else MIXED
    reason = f"{what} on {held} of {seeds_text(len(runs))}"
    if failed and held:
        reason += f" (not on seed {', '.join(failed)})"
    return Verdict(verdict, reason)


def pointmass_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if the latent is P-controllable (P_CONTROLLABLE) and smooth (SMOOTH) on every
    seed, not reproduced if on none, mixed otherwise."""
    return every_seed(runs.get("default", []), lambda r: p_controllable(r) and smooth(r), f"{P_TEXT} and {SMOOTH_TEXT}")


def gravity_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if, without acceleration_bias, the latent forms (worst |r| ≥ DISENTANGLED) and
    PI's steady-state error is at most PI_REMOVES × P's on every seed, not reproduced if on none,
    mixed otherwise; the acceleration_bias variant is reported beside it, not judged (the study
    has no latent gravity)."""
    return every_seed(runs.get("default", []), lambda r: disentangled(r) and pi_removes_offset(r),
                      f"{R_TEXT} and PI steady-state error ≤ {PI_REMOVES.value} × P's")


def future_frame_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if reconstruction=future is P-controllable (P_CONTROLLABLE) on every seed, not
    reproduced if on none, mixed otherwise."""
    return every_seed(runs.get("future", []), p_controllable, P_TEXT)


def present_frame_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if reconstruction=present is not P-controllable (separate patches) on every seed,
    not reproduced if it is P-controllable on every seed, mixed otherwise."""
    return every_seed(runs.get("present", []), lambda r: not p_controllable(r), NOT_P_TEXT)


def map_and_control(map_verdict: Verdict, control: Verdict) -> Verdict:
    """One verdict where a claim's map rule and its consequence for control agree (or control has
    not run); where they disagree, both: ``map: V1; control: V2``."""
    if control.verdict in (map_verdict.verdict, NOT_RUN) or map_verdict.verdict == NOT_RUN:
        return map_verdict
    return Verdict(f"map: {map_verdict.verdict}; control: {control.verdict}",
                   f"map: {map_verdict.reason}; control: {control.reason}")


def reacher3_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """The map: reproduced if the latent is neither smooth (smoothness < SMOOTH) nor disentangled
    (worst |r| < DISENTANGLED) on every seed, not reproduced if on none, mixed otherwise; and its
    consequence, that P control fails (P success < P_CONTROLLABLE), judged alike: where the two
    disagree the verdict states both (:func:`map_and_control`)."""
    chosen = runs.get("default", [])
    return map_and_control(every_seed(chosen, lambda r: not smooth(r) and not disentangled(r),
                                      f"smoothness < {SMOOTH.value} and worst |r| < {DISENTANGLED.value}"),
                           every_seed(chosen, lambda r: not p_controllable(r), NOT_P_TEXT))


def smooth_disentangled_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if the latent is smooth (SMOOTH) and disentangled (worst |r| ≥ DISENTANGLED) on
    every seed, not reproduced if on none, mixed otherwise."""
    return every_seed(runs.get("default", []), lambda r: smooth(r) and disentangled(r), f"{SMOOTH_TEXT} and {R_TEXT}")


def p_controllable_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if P success reaches P_CONTROLLABLE on every seed, not reproduced if on none,
    mixed otherwise."""
    return every_seed(runs.get("default", []), p_controllable, P_TEXT)


def fails_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if P success stays below P_CONTROLLABLE on every seed (the latent fails at its
    purpose), not reproduced if on none, mixed otherwise."""
    return every_seed(runs.get("default", []), lambda r: not p_controllable(r), NOT_P_TEXT)


def base3_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if, on every seed, the latent map is smooth (SMOOTH) in the base-angle bin that
    holds base = 0 and not in either outermost bin (BASE_BINS bins), not reproduced if on none,
    mixed otherwise; not yet run while a run lacks the binned scores."""
    default = runs.get("default", [])
    if any("base_bins" not in r for r in default):
        return Verdict(NOT_RUN, "smoothness by base angle not yet measured on every seed")
    return every_seed(default, smooth_only_near_zero,
                      f"smoothness ≥ {SMOOTH.value} in the bin holding base = 0 and < {SMOOTH.value} in both "
                      "outermost")


def smooth_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if the latent is smooth (SMOOTH) on every seed, not reproduced if on none,
    mixed otherwise."""
    return every_seed(runs.get("default", []), smooth, SMOOTH_TEXT)


BASELINE_RIVALS = ("nvae_full", "vae", "vrnn", "e2c")  # the models that the paper finds not P-controllable


def baselines_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if the NVAE (diagonal A, B, C) reaches P_CONTROLLABLE on every seed and the
    Full-NVAE, VAE, VRNN and E2C on none; not reproduced if the NVAE reaches it on no seed or one
    of the others on every seed; mixed otherwise; not yet run until each of the five has a seed.
    The NVAE with fixed A, B, C and the two NVAEs without the transition's warm-up are reported
    beside them, not judged (the paper's claim does not name the first; the others test this
    recipe's warm-up, not the claim)."""
    judged = {"nvae": every_seed(runs.get("nvae", []), p_controllable, P_TEXT),
              **{name: every_seed(runs.get(name, []), lambda r: not p_controllable(r), NOT_P_TEXT)
                 for name in BASELINE_RIVALS}}
    reason = "; ".join(f"{name}: {verdict.reason}" for name, verdict in judged.items())
    verdicts = [verdict.verdict for verdict in judged.values()]
    for decisive in (NOT_RUN, NOT_REPRODUCED):
        if decisive in verdicts:
            return Verdict(decisive, reason)
    return Verdict(REPRODUCED if set(verdicts) == {REPRODUCED} else MIXED, reason)


def overall_verdict(verdicts: dict[str, Verdict]) -> Verdict:
    """The verdict over environments: not yet run if it is on one of them, else the common
    verdict where all agree, else mixed."""
    reason = "; ".join(f"{env}: {verdict.verdict}" for env, verdict in verdicts.items())
    kinds = {verdict.verdict for verdict in verdicts.values()}
    return Verdict(NOT_RUN if NOT_RUN in kinds else kinds.pop() if len(kinds) == 1 else MIXED, reason)


# ----- the claims and their numbers -----------------------------------------------------------


@dataclass(frozen=True)
class Number:
    """A number of a run shown in the claims table: its label, how it is read from a run's
    results, and its format (``"ratio"``, ``"percent"`` or ``"error"``, in the state's unit);
    ``per_axis`` numbers are lists, one value per true axis."""

    label: str
    value: Callable[[dict], float | list[float] | None]
    kind: str = "ratio"
    per_axis: bool = False


NUMBERS = {
    "|r|": Number("|r|", lambda r: r["pearson"], per_axis=True),
    "worst |r|": Number("worst |r|", lambda r: min(r["pearson"])),
    "R²": Number("affine R²", lambda r: r["r2"]),
    "smoothness": Number("smoothness", lambda r: r["local_smoothness"]),
    "P": Number("P success", lambda r: r["success_rate"], "percent"),
    "P steady": Number("P steady-state error", lambda r: r["steady_state_error"], "error"),
    "PI": Number("PI success", lambda r: r["pi"]["success_rate"], "percent"),
    "PI steady": Number("PI steady-state error", lambda r: r["pi"]["steady_state_error"], "error"),
    "middle bin": Number("smoothness, bin holding base 0", middle_bin_smoothness),
    "outer bins": Number("smoothness, better outermost bin", outer_bin_smoothness),
    "reconstruction gain": Number("reconstruction gain", lambda r: r["reconstruction_gain"]),
    "P error": Number("P median final error", lambda r: r["final_error_median"], "error"),
    "oracle": Number("oracle success", lambda r: r["oracle"]["success_rate"], "percent"),
    "oracle error": Number("oracle median final error", lambda r: r["oracle"]["final_error_median"], "error"),
    "P actions": Number("P success, axes matched to the actions",
                        lambda r: (r.get("p_actions") or {}).get("success_rate"), "percent"),
    "posterior correlation": Number("posterior correlation", lambda r: r.get("posterior_correlation")),
    "C coupling": Number("off-diagonal share of the learned C", lambda r: (r.get("coupling") or {}).get("C")),
}


@dataclass(frozen=True)
class Claim:
    """One claim of the study: its environment, the claim in words, the keys of :data:`NUMBERS`
    that test it, its verdict rule (a function of ``{variant: [run of each seed]}``) and the
    variants of :data:`VARIANTS` whose runs test it (all of the environment's where empty). A
    claim of two parts is two claims, one row each."""

    env: str
    claim: str
    numbers: tuple[str, ...]
    verdict: Callable[[dict[str, list[dict]]], Verdict]
    variants: tuple[str, ...] = ()


# The study's protocol, against which each claim's runs state their differences (protocol_differences): its
# sampling period per environment (its Table 1; the constrained Pandas are its Panda's), its data (uniformly
# sampled random actuations, its Appendix 7.1.1), A, B, C learned throughout, and the frame one step ahead
# reconstructed (its Section 4, as the NVAE's authors advised).
STUDY_DT = {"pointmass": 0.5, "pointmass_gravity": 0.5, "reacher2": 0.1, "reacher3": 0.1, "double_reacher": 0.1,
            "fetch": 0.1, "panda": 0.01, "panda_planar2": 0.01, "panda_base3": 0.01, "panda_base45": 0.01,
            "panda_base_elbow": 0.01}
STUDY_ACTIONS, STUDY_RECONSTRUCTION = "uniform", "future"


def run_setting(run: dict, key: str) -> object:
    """The value of the ``train.py fit`` option ``key`` (``"data.actions"``, ``"model.reconstruction"``, ...) that
    a run trained with: the last one its ``train_args`` give, else its ``configs/envs`` settings', else the
    default of the NVAE or the DataModule."""
    from data_gen import SequenceDataModule
    from models import NVAE

    args = run.get("train_args") or []
    given = [args[i + 1] for i, arg in enumerate(args[:-1]) if arg == f"--{key}"]
    if given:
        return given[-1]
    section, name = key.split(".", 1)
    value = ((run.get("env_settings") or {}).get(section) or {}).get(name)
    if value is not None:
        return value
    owner = SequenceDataModule if section == "data" else NVAE
    return inspect.signature(owner.__init__).parameters[name].default


def protocol_differences(run: dict) -> list[str]:
    """How a run's protocol differs from the study's, read off its record: its Δt, its data's action
    scheme, A, B, C held for the whole run or fixed, and the frame it reconstructs (a record without
    its Δt or its step count says nothing of them)."""
    differences = []
    if run.get("dt") is not None and not math.isclose(run["dt"], STUDY_DT[run["env"]]):
        differences.append(f"Δt {run['dt']:g} s (study {STUDY_DT[run['env']]:g} s)")
    actions = run_setting(run, "data.actions")
    if actions != STUDY_ACTIONS:
        differences.append(f"{str(actions).replace('_', '-')} actions (study {STUDY_ACTIONS})")
    if run_setting(run, "model.transition") == "fixed":
        differences.append("A, B, C fixed")
    elif int(run_setting(run, "model.transition_warmup_steps")) >= run.get("optimizer_steps", float("inf")):
        differences.append("A, B, C held at their initial values")
    reconstruction = run_setting(run, "model.reconstruction")
    if reconstruction != STUDY_RECONSTRUCTION:
        differences.append(f"{reconstruction} frame reconstructed (study {STUDY_RECONSTRUCTION})")
    return differences


def protocol_cell(by_variant: dict[str, list[dict]]) -> str:
    """The protocol differences of a claim's variants (each variant's first run), or ``none``."""
    lines = []
    for variant, chosen in by_variant.items():
        if chosen:
            differences = protocol_differences(chosen[0])
            lines.append(f"{variant_name(variant, by_variant)}{'; '.join(differences) or 'none'}")
    return "<br>".join(lines) or "n/a"


CLAIMS = (
    Claim("pointmass", "smooth latent, P-controllable (with KL annealing)", ("worst |r|", "R²", "smoothness", "P"),
          pointmass_verdict),
    Claim("pointmass_gravity", "the latent forms despite gravity; P leaves a steady-state error, PI removes it",
          ("worst |r|", "P", "P steady", "PI", "PI steady"), gravity_verdict),
    Claim("reacher2", "P-controllable when the frame one step ahead is reconstructed", ("|r|", "smoothness", "P"),
          future_frame_verdict, ("future",)),
    Claim("reacher2", "reconstructing the present frame instead gives separate locally smooth patches, not "
          "P-controllable", ("|r|", "smoothness", "P"), present_frame_verdict, ("present",)),
    Claim("reacher3", "fails: little local smoothness, no disentanglement", ("|r|", "smoothness", "P"),
          reacher3_verdict),
    Claim("double_reacher", "smooth and disentangled (two arms, 4 joints)", ("|r|", "smoothness", "P"),
          smooth_disentangled_verdict),
    Claim("fetch", "P-controllable (end-effector coordinates)", ("|r|", "P"), p_controllable_verdict),
    Claim("panda", "fails (7 joints)", ("|r|", "P"), fails_verdict),
    Claim("panda_planar2", "P-controllable (shoulder and elbow, orthogonal camera)", ("|r|", "P"),
          p_controllable_verdict),
    Claim("panda_base3", "smooth only near base = 0", ("middle bin", "outer bins", "worst |r|"), base3_verdict),
    Claim("panda_base45", "smooth (static perspective is fine)", ("|r|", "smoothness", "P"), smooth_verdict),
    Claim("panda_base_elbow", "smooth (dynamic perspective is fine)", ("|r|", "smoothness", "P"), smooth_verdict),
)


@dataclass(frozen=True)
class Comparison:
    """Named variants compared on the same data, training budget and evaluation, in a table of
    their own. They run only when ``--variants`` names them; a plain run makes the claims'
    variants alone.

    Attributes:
        title: the table's heading.
        about: what the table compares and how, a paragraph of RESULTS.md.
        variants: ``{env: {variant: arguments}}`` in the table's order; the arguments are
            ``train.py fit`` arguments as in :data:`VARIANTS`, or the name of the claim variant
            whose runs the row shares (the claim's run is the row's, and is not run twice).
        labels: each variant in words.
        numbers: keys of :data:`NUMBERS`, the table's columns.
        claim: the claim its runs test, in words, or None.
        verdict: the claim's rule, a function of ``{variant: [runs in seed order]}`` of one
            environment, or None.
        observability: also run ``eval.observability`` on each row's checkpoint of seed
            :data:`OBSERVED_SEED`.
    """

    title: str
    about: str
    variants: dict[str, dict[str, list[str] | str]]
    labels: dict[str, str]
    numbers: tuple[str, ...]
    claim: str | None = None
    verdict: Callable[[dict[str, list[dict]]], Verdict] | None = None
    observability: bool = False


# One factor changed per row against the claim's run, on the robots that fail: the data's coverage and the camera,
# the two causes that experiments.view_diagnosis and experiments.camera_search measure before training.
REMEDY_VARIANTS = {"random_walk": "default", "uniform_actions": ["--data.actions", "uniform"],
                   "searched_camera": ["--data.camera", "searched"]}
POSTERIOR_VARIANTS = {"diagonal": "default", "full": ["--model.posterior", "full"], "flow": ["--model.posterior", "flow"]}
COMPARED = ("worst |r|", "R²", "smoothness", "reconstruction gain", "P", "P error", "oracle", "oracle error")
COMPARISONS = (
    Comparison(
        "Baselines",
        "The NVAE against the paper's baselines, on the same data, training budget and evaluation "
        "(`configs/envs/ENV.yaml`). P control of the VAE, VRNN and E2C, whose latent axes no action is tied to, "
        "acts on the latent axes matched to the actions (`--eval_axes matched`, `eval.control --axes matched`): "
        "each action drives one state axis (measured in the simulator, `controllers.axes.driven_state_axes`), and "
        "latent axes are assigned to those state axes by Hungarian matching of |r| between the latent means and the "
        "true states of the run's validation episodes (`nvae.metrics.match_axes`), with the sign of the matched "
        "correlation. This matching uses the true state, which the NVAE's P control does not: the NVAE rows use "
        "the model's own axes (latent axis i drives action i). Without the true state (P success, axes matched "
        "to the actions; `eval.control --axes actions`): the same P law on the same pairs, on latent axes assigned "
        "to the actions by Hungarian matching of |r| between each action and the step of the latent means it is "
        "taken in, mu(I_t+1) - mu(I_t), on the same validation episodes, with the sign of that r. The NVAE rows "
        "are measured so too, to check that matching against the model's own axes (n/a where the run's "
        "checkpoint was made on another machine and is not kept). Off-diagonal share of the learned C (the "
        "Full-NVAE rows): sum |C_ij| over i != j over sum |C_ii| of f_psi's C averaged over the held-out latent "
        "means at rest (v = 0, u = 0), 0 where C is diagonal (`evaluate_coupling`).",
        {"pointmass": baseline_variants("default"), "reacher2": baseline_variants("present", RELEASED_AT_200)},
        {"nvae": "NVAE (diagonal A, B, C)", "nvae_fixed": "NVAE, fixed A = 0, B = 0, C = 1",
         "nvae_full": "Full-NVAE (full A, B, C)", "vae": "VAE", "vrnn": "VRNN", "e2c": "E2C",
         "nvae_no_warmup": "NVAE, A, B, C learned from step 0",
         "nvae_full_no_warmup": "Full-NVAE, A, B, C learned from step 0"},
        (*COMPARED[:6], "P actions", *COMPARED[6:], "C coupling"),
        "only the NVAE gives a latent space that is P-controllable from pixels (Jaques et al. 2021)",
        baselines_verdict),
    Comparison(
        "Posteriors",
        "The NVAE with richer posteriors where its diagonal one fails. Posterior correlation: the mean "
        "|off-diagonal correlation| of Cov q(x | I) over held-out frames of the latent map "
        "(`eval.latent_map.posterior_correlation`): exact for the Gaussians (0 for the diagonal one), from 1024 "
        "samples per frame for the flow (whose floor for uncoupled axes is about 0.025), to show whether the "
        "posterior used its extra freedom. Observability: `eval.observability` of the checkpoint of seed 0, the "
        "share of held-out states where the decoder Jacobian has full rank and its median condition number.",
        {env: POSTERIOR_VARIANTS for env in ("reacher3", "panda_base3", "panda")},
        {"diagonal": "diagonal Gaussian", "full": "full-covariance Gaussian",
         "flow": "normalising flow (2 MAF transforms)"},
        (*COMPARED, "posterior correlation"), observability=True),
    Comparison(
        "Remedies for the robots that fail",
        "One factor changed per row against the claim's run (the study's camera, this project's random-walk "
        "actions), on the robots whose P control fails: uniform random actions in the data (`--data.actions "
        "uniform`, the study's own scheme, its Appendix 7.1.1, and the change that made reacher3 P-controllable), "
        "and the camera chosen before training by the criterion of "
        "`python -m experiments.camera_search` (`--data.camera searched`: the pose in `configs/cameras/ENV.yaml`, "
        "its scores in `results/camera_search/results.md`). The diagnosis that chose them, measured before any "
        "training: `results/view_diagnosis/results.md`.",
        {env: REMEDY_VARIANTS for env in ("fetch", "panda_base3", "panda")},
        {"random_walk": "the study's camera, random-walk actions (the claim's run)",
         "uniform_actions": "the study's camera, uniform random actions",
         "searched_camera": "the searched camera, random-walk actions"},
        COMPARED),
)


def claim_runs(claim: Claim, runs: dict[str, dict]) -> dict[str, list[dict]]:
    """The finished runs of a claim: ``{variant: [runs in seed order]}`` for each of its variants
    (an empty list where none has run)."""
    return {variant: sorted((r for r in runs.values() if r["env"] == claim.env and r["variant"] == variant),
                            key=lambda r: r["seed"]) for variant in claim.variants or VARIANTS[claim.env]}


# ----- RESULTS.md --------------------------------------------------------------------------


def table_row(cells: list[str]) -> str:
    """A Markdown table row, with the ``|`` inside cells (as in \\|r\\|) escaped."""
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def formatted(value: float | None, kind: str, unit: str) -> str:
    """A number as the tables show it: ``0.997``, ``98%``, ``8.4 mm`` / ``0.125 rad``; n/a for None."""
    if value is None:
        return "n/a"
    return error_text(value, unit) if kind == "error" else f"{value:.0%}" if kind == "percent" else f"{value:.3f}"


def seed_cell(values: list[float | None], kind: str, unit: str, spread: bool = True) -> str:
    """``v0, v1, v2 (mean ± sd)``: each seed's value, and over seeds their mean and sample
    standard deviation (left out for fewer than two measured seeds, or without ``spread``); n/a
    where no seed has the value."""
    measured = [v for v in values if v is not None]
    text = ", ".join(formatted(v, kind, unit) for v in values) if measured else "n/a"
    if spread and len(measured) >= 2:
        mean, sd = statistics.mean(measured), statistics.stdev(measured)
        text += f" ({formatted(mean, kind, unit)} ± {formatted(sd, kind, unit)})"
    return text


def seed_values(label: str, values: list[float | None], kind: str, unit: str, spread: bool = True) -> str:
    """``LABEL: v0, v1, v2 (mean ± sd)``, see :func:`seed_cell`."""
    return f"{label}: {seed_cell(values, kind, unit, spread)}"


def number_lines(number: Number, runs: list[dict], spread: bool = True) -> list[str]:
    """The lines of one number of a claim's row over its runs (one line per true axis for a
    per-axis number); without ``spread``, each seed's value alone."""
    unit = runs[0]["state_unit"]
    values = [number.value(r) for r in runs]
    if not number.per_axis:
        return [seed_values(number.label, values, number.kind, unit, spread)]
    return [seed_values(f"{number.label} {name}", [v[i] for v in values], number.kind, unit, spread)
            for i, name in enumerate(runs[0]["state_names"])]


def links(runs: list[dict], source: str) -> str:
    """Links to one figure of each run, labelled by seed."""
    return " ".join(f"[{r['seed']}]({r['figures'][source]})" for r in runs if source in r["figures"])


def variant_name(variant: str, by_variant: dict[str, list[dict]]) -> str:
    """``VARIANT, `` before a variant's numbers where its claim has several variants, else ''."""
    return f"{variant}, " if len(by_variant) > 1 else ""


def claim_numbers(by_variant: dict[str, list[dict]], keys: tuple[str, ...], spread: bool = True) -> str:
    """The numbers cell of a claim: for each variant that has run, its seeds, then one line per
    number of ``keys`` (:data:`NUMBERS`) over them (see :func:`number_lines`); n/a where none has run."""
    lines = []
    for variant, chosen in by_variant.items():
        if not chosen:
            continue
        seed_list = ", ".join(str(r["seed"]) for r in chosen)
        lines.append(f"*{variant_name(variant, by_variant)}{'seed' if len(chosen) == 1 else 'seeds'} {seed_list}:*")
        lines += [line for key in keys for line in number_lines(NUMBERS[key], chosen, spread)]
    return "<br>".join(lines) or "n/a"


def claim_row(claim: Claim, runs: dict[str, dict]) -> str:
    """The claims table's row of one claim: its numbers per variant and seed, verdict, reason, figures."""
    by_variant = claim_runs(claim, runs)
    verdict = claim.verdict(by_variant)
    figures = [f"{variant_name(variant, by_variant)}latent map {links(chosen, 'latent_map/latent_map.png')}; "
               f"P {links(chosen, 'control/trajectories.png')}; PI {links(chosen, PI_FIGURES[0][0])}"
               for variant, chosen in by_variant.items() if chosen]
    return table_row([claim.env, claim.claim, claim_numbers(by_variant, claim.numbers), f"**{verdict.verdict}**",
                      verdict.reason, protocol_cell(by_variant), "<br>".join(figures) or "n/a"])


def run_order(run: dict) -> tuple:
    """Sort key of a run: the study's order of environments and variants (the claims', then the
    named ones), then the seed."""
    envs = list(VARIANTS)
    env_index = envs.index(run["env"]) if run["env"] in envs else len(envs)
    variants = [*VARIANTS.get(run["env"], {}), *named_variants().get(run["env"], {})]
    variant_index = variants.index(run["variant"]) if run["variant"] in variants else len(variants)
    return env_index, run["env"], variant_index, run["variant"], run["seed"]


def run_row(run: dict, machine_mark: str) -> str:
    """The runs table's row of one run, its wall time followed by ``machine_mark``."""
    unit, pi, oracle = run["state_unit"], run["pi"], run["oracle"]
    minutes = (run["wall_seconds"] + run["evaluation_seconds"]) / 60
    figures = " ".join(f"[{label}]({run['figures'][source]})" for label, source in (
        ("map", "latent_map/latent_map.png"), ("reconstructions", "latent_map/reconstructions.png"),
        ("P", "control/trajectories.png"), ("PI", PI_FIGURES[0][0])) if source in run["figures"])
    cells = [
        run["env"], run["variant"], str(run["seed"]), f"{run['dt']:g} s" if "dt" in run else "n/a",
        f"{minutes:.1f} min ({run['wall_seconds'] / 60:.1f} in train.py){machine_mark}",
        run["finished"], str(run["optimizer_steps"]), ", ".join(f"{p:.3f}" for p in run["pearson"]),
        f"{run['r2']:.3f}", f"{run['local_smoothness']:.3f}", f"{run['reconstruction_gain']:.3f}",
        *(f"{c['success_rate']:.0%}, {error_text(c['final_error_median'], unit)}, "
          f"{error_text(c['steady_state_error'], unit)}" for c in (run, pi)),
        f"{oracle['kind']}: {oracle['success_rate']:.0%}, {error_text(oracle['final_error_median'], unit)}",
        figures,
    ]
    return table_row(cells)


def bins_table(run: dict) -> list[str]:
    """Lines of the base-angle table of one run: each bin's range, states, smoothness and |r|."""
    bins, names = run["base_bins"], run["state_names"]
    lines = [f"{run['env']}/{run['variant']}, seed {run['seed']}:", "",
             f"| {bins['axis']} (°) | states | smoothness | " + " | ".join(f"\\|r\\| {n}" for n in names) + " |",
             "|" + "---|" * (3 + len(names))]
    for b, count in enumerate(bins["counts"]):
        low, high = (np.degrees(bins["edges"][b + i]) for i in (0, 1))
        cells = [f"{low:.0f} to {high:.0f}", str(count), formatted(bins["smoothness"][b], "ratio", ""),
                 *(formatted(r, "ratio", "") for r in bins["pearson"][b])]
        lines.append(table_row(cells))
    fold = run.get("base_fold")
    if fold is not None:
        lines += ["", f"Best \\|r\\| of a latent axis with {fold['axis']}: {fold['abs_r']:.2f}; with \\|{fold['axis']}\\| "
                      f"(mirrored angles put together): {fold['abs_r_magnitude']:.2f}."]
    return lines + [""]


def comparison_rows(comparison: Comparison, env: str, runs: dict[str, dict]) -> dict[str, list[dict]]:
    """``{variant: its runs in seed order}`` of one environment of a comparison, every variant of
    it (an empty list where none has run); a row that shares a claim variant has that one's runs."""
    return {variant: sorted((r for r in runs.values() if r["env"] == env and r["variant"] == shared_variant(env, variant)),
                            key=lambda r: r["seed"]) for variant in comparison.variants[env]}


def axes_text(run: dict) -> str:
    """The latent axis of each action in a run's P control: ``model's``, or the matched one with
    its sign and |r|, ``fx ← −x1 (|r| 0.99)``, then those matched to the actions where measured
    (``actions: fx ← −x1 (|r| 0.62)``)."""
    axes = run.get("control_axes") or {"mode": "model"}
    text = matching_text(axes) if axes["mode"] == "matched" else "model's"
    return text if "p_actions" not in run else f"{text}; actions: {matching_text(run['p_actions']['axes'])}"


def matching_text(axes: dict) -> str:
    """Each action's latent axis, sign and |r| in a record of :func:`eval.control.control_axes`."""
    return ", ".join(f"{a['action']} ← {'+' if a['sign'] > 0 else '−'}x{a['latent_axis']} (|r| {abs(a['r']):.2f})"
                     for a in axes["per_action"])


def observability_text(runs: list[dict]) -> str:
    """Full-rank share and median condition number of the decoder Jacobian of the run of seed
    :data:`OBSERVED_SEED`, with a link to its figure; n/a where not measured."""
    run = next((r for r in runs if r["seed"] == OBSERVED_SEED and "observability" in r), None)
    if run is None:
        return "n/a"
    numbers, condition = run["observability"], run["observability"]["condition_median"]
    figure = run["figures"].get(OBSERVABILITY_FIGURE[0])
    text = (f"full rank {numbers['full_rank_fraction']:.0%}, median condition "
            f"{'n/a' if condition is None else f'{condition:.3g}'}" + ("" if figure is None else f" ([figure]({figure}))"))
    gain = run.get("reconstruction_gain")
    if gain is None or gain < OBSERVING_DECODER_GAIN:
        text += (f"; the decoder's held-out reconstruction gain, {'n/a' if gain is None else f'{gain:.3f}'}, is under "
                 f"{OBSERVING_DECODER_GAIN}: it cannot support a conclusion on observability")
    return text


def arguments_text(env: str, variant: str, comparison: Comparison) -> str:
    """A row's ``train.py fit`` arguments, or the claim variant whose runs it shares."""
    named = comparison.variants[env][variant]
    if isinstance(named, str):
        given = VARIANTS[env][named]
        return f"the claim's `{named}` runs" + (f" (`{' '.join(given)}`)" if given else "")
    return f"`{' '.join(named)}`"


def matches_axes(comparison: Comparison) -> bool:
    """Whether a variant of the comparison controls on matched axes (then its table shows each
    run's axes)."""
    return any(MATCHED[0] in named for variants in comparison.variants.values() for named in variants.values()
               if not isinstance(named, str))


def comparison_row(comparison: Comparison, env: str, variant: str, chosen: list[dict]) -> str:
    """The row of one variant of one environment in a comparison's table."""
    unit = chosen[0]["state_unit"] if chosen else ""
    numbers = [seed_cell([NUMBERS[key].value(r) for r in chosen], NUMBERS[key].kind, unit) for key in comparison.numbers]
    axes = ["<br>".join(f"seed {r['seed']}: {axes_text(r)}" for r in chosen) or "n/a"] if matches_axes(comparison) else []
    observed = [observability_text(chosen)] if comparison.observability else []
    figures = (f"latent map {links(chosen, 'latent_map/latent_map.png')}; P {links(chosen, 'control/trajectories.png')}"
               if chosen else "n/a")
    return table_row([env, f"`{variant}`", comparison.labels[variant], arguments_text(env, variant, comparison),
                      ", ".join(str(r["seed"]) for r in chosen) or "not yet run", *numbers, *axes, *observed, figures])


def latent_maps_path(comparison: Comparison, env: str) -> str:
    """Where the side-by-side latent maps of one environment of a comparison are, under OUT."""
    return f"figures/{comparison.title.lower()}-{env}_latent_maps.png"


def has_named_runs(comparison: Comparison, env: str, runs: dict[str, dict]) -> bool:
    """Whether a row of ``env`` that has runs of its own (not a claim variant's) has run: then the
    side-by-side latent maps are drawn and linked."""
    return any(chosen for variant, chosen in comparison_rows(comparison, env, runs).items()
               if not isinstance(comparison.variants[env][variant], str))


def latent_maps_figure(comparison: Comparison, env: str, runs: dict[str, dict], out: Path) -> Path | None:
    """One latent map per row of a comparison side by side, each of its lowest seed (the saved
    ``latent_map.png`` of the run, from ``OUT/figures``), into :func:`latent_maps_path`; None
    (and no file) where no row has one."""
    images, source = {}, "latent_map/latent_map.png"
    for variant, chosen in comparison_rows(comparison, env, runs).items():
        run = next((r for r in chosen if (out / r["figures"].get(source, "missing")).is_file()), None)
        if run is not None:
            label = f"{comparison.labels[variant]}, seed {run['seed']}"
            images[label] = np.asarray(Image.open(out / run["figures"][source]))
    if not images:
        return None
    path = out / latent_maps_path(comparison, env)
    save_figure(side_by_side_figure(images, f"{env}: latent map of each model"), path)
    return path


def comparison_verdicts(comparison: Comparison, runs: dict[str, dict]) -> dict[str, Verdict]:
    """``{env: verdict}`` of a comparison that tests a claim, each environment's by its rule."""
    return {env: comparison.verdict(comparison_rows(comparison, env, runs)) for env in comparison.variants}


def comparison_section(comparison: Comparison, runs: dict[str, dict]) -> list[str]:
    """The lines of a comparison in RESULTS.md: what it compares, the command, the table (each
    seed's numbers, then mean ± sd), the side-by-side latent maps and, where it tests a claim, the
    verdict per environment and over all of them."""
    envs = list(comparison.variants)
    names = list(dict.fromkeys(v for variants in comparison.variants.values() for v in variants))
    extra = [*(["control axes (per seed)"] if matches_axes(comparison) else []),
             *([f"observability (seed {OBSERVED_SEED})"] if comparison.observability else [])]
    lines = [f"## {comparison.title}", "", comparison.about, "",
             f"`python -m experiments.study --envs {' '.join(envs)} --variants {' '.join(names)}`", "",
             table_row(["environment", "variant", "model", "arguments", "seeds",
                        *(NUMBERS[key].label for key in comparison.numbers), *extra, "figures (by seed)"]),
             "|" + "---|" * (6 + len(comparison.numbers) + len(extra))]
    lines += [comparison_row(comparison, env, variant, chosen) for env in envs
              for variant, chosen in comparison_rows(comparison, env, runs).items()]
    drawn = [env for env in envs if has_named_runs(comparison, env, runs)]
    if drawn:
        lines += ["", "Latent maps side by side (each row's lowest seed): "
                  + ", ".join(f"[{env}]({latent_maps_path(comparison, env)})" for env in drawn) + "."]
    if comparison.verdict is not None:
        verdicts = comparison_verdicts(comparison, runs)
        overall = overall_verdict(verdicts)
        lines += ["", f"Verdict on the claim that {comparison.claim}:", "",
                  *(f"- {env}: **{v.verdict}**: {v.reason}" for env, v in verdicts.items()),
                  f"- over {', '.join(envs)}: **{overall.verdict}**"]
    return lines + [""]


def first_paragraph(function: Callable) -> str:
    """The first paragraph of a function's docstring, on one line."""
    return " ".join(inspect.getdoc(function).split("\n\n")[0].split())


def markdown(summary: dict) -> str:
    """RESULTS.md from the runs of results.json alone (the same JSON gives the same bytes): where
    and when, the claims table, every run, the base-angle bins, the variants and the verdict rules."""
    runs = summary["runs"]
    ordered = sorted(runs.values(), key=run_order)
    if ordered:
        minutes = sum(r["wall_seconds"] + r["evaluation_seconds"] for r in ordered) / 60
        where, marks = machine_marks(ordered)
        when = (f"Measured on {where}. {len(ordered)} runs finished between {min(r['finished'] for r in ordered)} "
                f"and {max(r['finished'] for r in ordered)} ({minutes:.0f} min in all).")
    else:
        when, marks = "No run has finished yet.", {}
    lines = [
        "# The study, reproduced with numbers",
        "",
        "Every claim of *On the Limitations of Proportional Control from Pixels via Physical Latent Spaces*, tested "
        "on its robot over seeds by `python -m experiments.study`; this file is rebuilt from `results.json` alone by "
        "`python -m experiments.study --report` and never edited by hand.",
        "",
        when + " A run's wall time is `python train.py fit` from an empty dataset cache to its printed summary "
        "(dataset, training, decoder refit, latent map, P control) plus the PI and oracle evaluation.",
        "",
        *([protocol_text(summary).strip(), ""] if summary.get("protocol") else []),
        "## Claims",
        "",
        "| environment | the study's claim | numbers (each seed, then mean ± sd) | verdict | why | protocol, where it "
        "differs from the study's | figures (by seed) |",
        "|---|---|---|---|---|---|---|",
        *(claim_row(claim, runs) for claim in CLAIMS),
        "",
        "## Runs",
        "",
        "P, PI and oracle: success, median final error and steady-state error (mean error over the last 10% of the "
        "horizon) on the same start/goal pairs; the oracle drives the true state (resolved motion rate control on "
        "the arms, PI on the state elsewhere).",
        "",
        "| environment | variant | seed | Δt | wall time | finished | steps | \\|r\\| per axis | affine R² | smoothness | "
        "reconstruction gain | P | PI | oracle | figures |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        *(run_row(r, marks[ran_on(r)]) for r in ordered),
        "",
    ]
    lines += [line for comparison in COMPARISONS for line in comparison_section(comparison, runs)]
    binned = [r for r in ordered if "base_bins" in r]
    if binned:
        lines += ["## Smoothness and |r| by base angle", "",
                  "Held-out states of the latent map in bins of the base angle; a bin's smoothness is the mean "
                  "neighbour overlap of its states (neighbours among all states), its |r| that of its states alone.",
                  "", *(line for r in binned for line in bins_table(r))]
    lines += ["## Variants", "", "`train.py fit` arguments after `configs/envs/ENV.yaml` (then those given to the "
              "command, listed per run in results.json):", ""]
    plain = [env for env, variants in VARIANTS.items() if variants == {"default": []}]
    lines += [f"- {env} `{variant}`: " + (f"`{' '.join(args)}`" if args else "none")
              for env, variants in VARIANTS.items() if env not in plain for variant, args in variants.items()]
    lines += [f"- {', '.join(plain)}: `default`, none", "", "Named variants, run only when `--variants` names them:", ""]
    for comparison in COMPARISONS:
        for variant in dict.fromkeys(v for variants in comparison.variants.values() for v in variants):
            given = {env: variants[variant] for env, variants in comparison.variants.items() if variant in variants}
            shared = [f"{env} `{named}`" for env, named in given.items() if isinstance(named, str)]
            text = (f"the runs of {', '.join(shared)}" if shared else
                    ", ".join(dict.fromkeys(f"`{' '.join(named)}`" for named in given.values())))
            lines.append(f"- {', '.join(given)} `{variant}` ({comparison.title}): {text}")
    lines += ["", "## Verdict rules", "",
              "A verdict is *reproduced* where the claim's test holds on every seed, *not reproduced* where it holds "
              "on none, *mixed* in between, and *not yet run* without results. Thresholds:", ""]
    lines += [f"- `{t.name}` = {t.value:g}: {t.reason}." for t in THRESHOLDS]
    lines += ["", "Rules:", ""] + [f"- {c.env}: {first_paragraph(c.verdict)}" for c in CLAIMS]
    lines += [f"- {c.title}, per environment: {first_paragraph(c.verdict)} Over environments: "
              f"{first_paragraph(overall_verdict)}" for c in COMPARISONS if c.verdict is not None]
    return "\n".join(lines) + "\n"


def headline_numbers(claim: Claim) -> tuple[str, ...]:
    """The keys of :data:`NUMBERS` that the headline table shows for a claim: the claim's own,
    per-axis |r| given as the worst axis's, then P success where the claim has none."""
    return tuple(dict.fromkeys(["worst |r|" if key == "|r|" else key for key in claim.numbers] + ["P"]))


def headline(summary: dict, prefix: str = "") -> str:
    """HEADLINE.md from the runs of results.json alone (the same JSON gives the same bytes): the
    machines and dates, one row per claim (its verdict, the rule's reason and each seed's
    :func:`headline_numbers`, formatted as in RESULTS.md) and the verdict of each comparison that
    tests a claim. Its links to RESULTS.md start with ``prefix``, the path from where the table is
    read to ``OUT`` (``results/study/`` in the README's copy)."""
    runs = summary["runs"]
    ordered = sorted(runs.values(), key=run_order)
    results = f"{prefix}{RESULTS_MD}"
    when = "No run has finished yet."
    if ordered:
        machines = list(machine_marks(ordered)[1])
        when = (f"{len(ordered)} runs, finished between {min(r['finished'] for r in ordered)} and "
                f"{max(r['finished'] for r in ordered)}, on {'; '.join(machines)}.")
    lines = [
        f"Written by `python -m experiments.study --report` from `results.json` alone, never by hand; each seed's "
        f"numbers with their mean ± sd, every run with its wall time and figures, and the verdict rules are in "
        f"[{RESULTS_MD}]({results}). {when}",
        "",
        *([protocol_text(summary).strip(), ""] if summary.get("protocol") else []),
        table_row(["environment", "the study's claim", "verdict", "why", "key numbers (each seed)",
                   "protocol, where it differs from the study's"]),
        "|---|---|---|---|---|---|",
    ]
    for claim in CLAIMS:
        by_variant = claim_runs(claim, runs)
        verdict = claim.verdict(by_variant)
        lines.append(table_row([claim.env, claim.claim, f"**{verdict.verdict}**", verdict.reason,
                                claim_numbers(by_variant, headline_numbers(claim), spread=False),
                                protocol_cell(by_variant)]))
    for comparison in (c for c in COMPARISONS if c.verdict is not None):
        overall = overall_verdict(comparison_verdicts(comparison, runs))
        lines += ["", f"{comparison.title} ([table]({results}#{comparison.title.lower().replace(' ', '-')})), "
                      f"on the claim that {comparison.claim}: **{overall.verdict}** ({overall.reason})."]
    return "\n".join(lines) + "\n"


def embedded(text: str, block: str) -> str:
    """``text`` (the README) with what lies between its headline markers replaced by ``block``."""
    if text.count(HEADLINE_BEGIN) != 1 or text.count(HEADLINE_END) != 1 or text.index(HEADLINE_BEGIN) > text.index(
            HEADLINE_END):
        raise UserError(f"{README} needs one line {HEADLINE_BEGIN} and, after it, one line {HEADLINE_END}, "
                        "between which the headline table is written")
    before, rest = text.split(HEADLINE_BEGIN)
    return f"{before}{HEADLINE_BEGIN}\n{block}{HEADLINE_END}{rest.split(HEADLINE_END)[1]}"


def embedded_block(text: str) -> str:
    """What lies between the headline markers of ``text`` (the README), as :func:`embedded` writes it."""
    return text.split(HEADLINE_BEGIN)[1].split(HEADLINE_END)[0].removeprefix("\n")


def write_reports(summary: dict, out: Path) -> None:
    """RESULTS.md and HEADLINE.md from ``summary``, and, where ``out`` is :data:`README_RESULTS`,
    the README's copy of the headline table."""
    (out / RESULTS_MD).write_text(markdown(summary))
    (out / HEADLINE_MD).write_text(headline(summary))
    if out.resolve() == README_RESULTS.resolve() and README.is_file():
        prefix = README_RESULTS.relative_to(README.parent).as_posix() + "/"
        README.write_text(embedded(README.read_text(), headline(summary, prefix)))


def write(summary: dict, out: Path) -> None:
    """Write results.json, then the reports rebuilt from the written JSON (:func:`write_reports`)."""
    text = json.dumps(summary, indent=2) + "\n"
    (out / RESULTS_JSON).write_text(text)
    write_reports(json.loads(text), out)


# ----- the command -------------------------------------------------------------------------


def progress_line(key: str, run: dict) -> str:
    """One line on a finished run: time, worst |r|, smoothness, P, PI and oracle success."""
    return (f"{key}: {(run['wall_seconds'] + run['evaluation_seconds']) / 60:.1f} min, worst |r| "
            f"{min(run['pearson']):.3f}, smoothness {run['local_smoothness']:.3f}, P {run['success_rate']:.0%}, "
            f"PI {run['pi']['success_rate']:.0%}, oracle {run['oracle']['success_rate']:.0%}")


def requested_rows(comparisons: list[Comparison], variants: list[str] | None) -> set[tuple[str, str]]:
    """``(environment, variant)`` of each row of ``comparisons`` that ``variants`` (``--variants``)
    names, the variant being the claim variant whose runs a row shares (:func:`shared_variant`)."""
    return {(env, shared_variant(env, variant)) for comparison in comparisons
            for env, named in comparison.variants.items() for variant in named if variant in (variants or [])}


def add_precision(summary: dict, key: str, out: Path) -> None:
    """Add the training precision (:func:`experiments.seeds.training_precision`) to the run ``key``
    of ``summary`` where it lacks it (a run recorded before the field was) and its run directory
    is here, and write the results."""
    run = summary["runs"][key]
    if "precision" not in run and (out / run["run_dir"] / "config.yaml").is_file():
        run["precision"] = training_precision(out / run["run_dir"])
        write(summary, out)


def add_evaluation(summary: dict, key: str, out: Path, field: str, label: str,
                   evaluate: Callable[[dict, Path], dict], progress: str) -> None:
    """Add ``field`` to the run ``key`` of ``summary`` where it lacks it, by ``evaluate(run, out)``
    (which returns the run with it) on the run's checkpoints, and write the results; runs/ is not
    committed, so a run made on another machine is evaluated there, and is said to be."""
    run = summary["runs"][key]
    if field in run:
        return
    if (out / run["run_dir"] / "checkpoints").is_dir():
        print(f"{progress} {key}: {label} ...", flush=True)
        summary["runs"][key] = evaluate(run, out)
        write(summary, out)
    else:
        print(f"{progress} {key}: {label} not measured, its checkpoints are not in {out / 'runs'}", flush=True)


@exit_on_user_error
def main(argv: list[str] | None = None) -> dict:
    parser = OneLineArgumentParser(prog="python -m experiments.study", description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=list(VARIANTS), metavar="NAME",
                        help=f"environments (default: all, {' '.join(VARIANTS)})")
    parser.add_argument("--split", choices=SPLITS, default="development",
                        help="seeds and control pairs of the held-out protocol, configs/protocol/splits.yaml "
                             "(default: development)")
    parser.add_argument("--seeds", type=int, nargs="+", default=None, help="seeds (default: the split's)")
    parser.add_argument("--variants", nargs="+", default=None, metavar="NAME",
                        help="variants to run, the claims' or the comparisons' named ones (default: every claim "
                             "variant of each environment, no named one)")
    parser.add_argument("--out", type=Path, default=None,
                        help="results directory (default: results/study, results/study_report for the report split)")
    parser.add_argument("--report", action="store_true",
                        help=f"only rebuild {RESULTS_MD} and {HEADLINE_MD} (and, for results/study, the README's "
                             f"copy of it) from {RESULTS_JSON}")
    args, train_args = parser.parse_known_args(argv)
    chosen = split(args.split)
    plan = planned_runs(args.envs, args.variants, list(checked_seeds(chosen, args.seeds)))
    observed = requested_rows([c for c in COMPARISONS if c.observability], args.variants)
    action_axes = requested_rows([c for c in COMPARISONS if matches_axes(c)], args.variants)
    out = (args.out or ROOT / "results" / ("study" if chosen.name == "development" else "study_report")).resolve()
    out.mkdir(parents=True, exist_ok=True)
    path = out / RESULTS_JSON
    summary = json.loads(path.read_text()) if path.exists() else {"runs": {}}
    if chosen.name == "report":
        summary["protocol"] = protocol_record(chosen)
    if args.report:
        write_reports(summary, out)
        return summary
    for count, (env, variant, seed) in enumerate(plan, 1):
        key, arguments = run_key(env, variant, seed), [*variant_args(env, variant), *train_args]
        done = finished_run(summary["runs"], key, arguments, path, remedy=f"write to another --out than {out}",
                            dt=data_dt(env), settings=env_settings(env))
        if done is not None:
            print(f"[{count}/{len(plan)}] {key}: done, skipped", flush=True)
        else:
            print(f"[{count}/{len(plan)}] {key} ...", flush=True)
            summary["runs"][key] = run_study_seed(env, variant, seed, out, arguments, chosen.control_seed)
            write(summary, out)
            print(f"[{count}/{len(plan)}] {progress_line(key, summary['runs'][key])}", flush=True)
        add_precision(summary, key, out)
        if (env, variant) in action_axes:
            add_evaluation(summary, key, out, "p_actions", "P on the axes matched to the actions",
                           evaluate_p_on_action_axes, f"[{count}/{len(plan)}]")
        if (env, variant) in action_axes and full_transition(arguments):
            add_evaluation(summary, key, out, "coupling", "the learned A, B, C's coupling", evaluate_coupling,
                           f"[{count}/{len(plan)}]")
        if env in BASE_AXIS:
            add_evaluation(summary, key, out, "base_fold", "the base angle's fold", add_base_angle_fold,
                           f"[{count}/{len(plan)}]")
        if (env, variant) in observed and seed == OBSERVED_SEED:
            add_evaluation(summary, key, out, "observability", "observability", evaluate_observability,
                           f"[{count}/{len(plan)}]")
        for comparison in COMPARISONS:
            if env in comparison.variants and has_named_runs(comparison, env, summary["runs"]) and (
                    done is None or not (out / latent_maps_path(comparison, env)).is_file()):
                latent_maps_figure(comparison, env, summary["runs"], out)
    return summary


if __name__ == "__main__":
    main()
