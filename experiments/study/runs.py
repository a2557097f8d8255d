"""Running and evaluating one (environment, variant, seed) of the study: training and ``train.py``'s own evaluation
(:func:`experiments.seeds.run_seed`), then, on the run's best checkpoint, PI control and the true-state oracle, P
control on the axes matched to the actions, the coupling of a Full-NVAE's A, B, C, the latent map per bin of the
base angle and its fold, and the decoder's observability."""

import json
import time
from pathlib import Path

import numpy as np
import torch
import yaml

from benchmarks.machine import machine
from controllers.axes import Axes
from controllers.latent import PAPER_GAINS
from data_gen.registry import env_class
from eval.common import load_model_and_env, validation_episodes
from eval.control import run_control
from eval.latent_map import control_frame_pearson
from eval.observability import run_observability
from experiments.seeds import FIGURES, MAP_FIGURE, copy_figures, figure_prefix, final_errors, run_seed
from experiments.study.plan import (
    BASE_AXIS,
    BASE_BIN_COUNT,
    OBSERVABILITY_FIGURE,
    P_ACTIONS_EVAL,
    PI_EVAL,
    PI_FIGURES,
    keeps_every_figure,
)
from models import best_checkpoint
from nvae.metrics import binned_scores, correlation_matrix, off_diagonal_share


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


def evaluate_control_frame_pearson(run: dict, out: Path) -> dict:
    """The run with ``pearson_control_frame``: the |r| per axis of its latent map read in the frame
    of its P evaluation's response mixing (:func:`eval.latent_map.control_frame_pearson`), from its
    ``eval/latent_map`` and ``eval/control``."""
    eval_dir = out / run["run_dir"] / "eval"
    control = json.loads((eval_dir / "control" / "metrics.json").read_text())
    return {**run, "pearson_control_frame": control_frame_pearson(eval_dir / "latent_map", control)}


def held_out_encoding(run_dir: Path) -> dict[str, torch.Tensor]:
    """The held-out frames' latent means (``"latents"``) and, where kept, true states (``"states"``)
    that the run's latent map encoded, from ``eval/latent_map/latents.npz``, as tensors."""
    with np.load(run_dir / "eval" / "latent_map" / "latents.npz") as encoded:
        return {name: torch.as_tensor(encoded[name]) for name in encoded.files}


def base_index(env: str) -> int:
    """The index of the environment's base joint (``BASE_AXIS``) in its true state."""
    return list(env_class(env).state_names).index(BASE_AXIS[env])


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
        at_rest = model.transition.coefficients(x, torch.zeros_like(x), torch.zeros(len(x), model.action_dim))
        mean = [c.mean(0) for c in at_rest]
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
    states and latent means of ``eval/latent_map/latents.npz`` split into ``BASE_BIN_COUNT`` equal bins
    of the base joint's range (:func:`nvae.metrics.binned_scores`, the latent map's k).

    Returns:
        ``{"axis", "edges", "counts", "smoothness", "pearson" (per bin, per true axis)}`` as plain
        lists, None for a bin without a score.
    """
    cls, axis, index = env_class(env), BASE_AXIS[env], base_index(env)
    encoded = held_out_encoding(run_dir)
    k = json.loads((run_dir / "eval" / "latent_map" / "metrics.json").read_text())["local_smoothness_k"]
    binned = binned_scores(encoded["latents"], encoded["states"], index,
                           float(cls.state_low[index]), float(cls.state_high[index]), BASE_BIN_COUNT, k)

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
    """Train and evaluate one (env, variant, seed) as :mod:`experiments.study` says, its control on the
    start/goal pairs of ``control_seed``, its figures copied to ``OUT/figures`` as
    :func:`~experiments.study.plan.keeps_every_figure` says; returns its results."""
    name, every = f"{env}-{variant}", keeps_every_figure(seed)
    result = run_seed(env, seed, out, name, train_args, control_seed, figures=FIGURES if every else MAP_FIGURE)
    run_dir = out / result["run_dir"]
    start = time.perf_counter()
    pi, oracle = evaluate_pi(run_dir, env)
    if every:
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
