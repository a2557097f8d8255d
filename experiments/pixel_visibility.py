"""How much of the image does each state axis move? A pixel-space reason for a lost axis.

    python -m experiments.pixel_visibility [--envs fetch reacher2 ...] [--states 20] [--seed 0]
        [--image-size 64] [--out results/pixel_visibility]

The models learn their latent by reconstructing frames under a Gaussian likelihood, whose loss is
the squared pixel error: a state axis that changes few pixels weighs little in it, whatever its
role in control. For each environment, at ``--states`` states s drawn uniformly from its state
box, each axis a is set to a quarter and to three quarters of its range, the other axes kept, and
both poses are rendered at rest (:func:`data_gen.rendering.render_states`). The axis's
visibility at s is

    V_a(s) = Σ_pixels ‖I(s | s_a = q_¼) − I(s | s_a = q_¾)‖² / 255²,

the squared error that confusing the two poses costs a decoder (in the [0, 1] colour scale of
the likelihood), and the number of pixels whose colour changes. Each axis reports the median of
both over the states and its visibility relative to the environment's most visible axis.
:func:`direction_visibility` gives the same for the least visible combination of small moves of
several axes (where two axes move the image alike, it falls while each V stays high); the camera
search (``experiments.camera_search``) scores views by it. :func:`small_move_visibility` gives
each axis's share of a small move and its weight in that least visible direction.
Writes ``OUT/results.json``, ``OUT/results.md`` (with the machine and the time taken) and
``OUT/visibility.png`` (the relative visibilities, log scale).
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from benchmarks.machine import machine, write_results
from data_gen.mujoco_env import MujocoEnv
from data_gen.registry import ENVS, NAME_FORMS, UnknownEnvError, make_env
from data_gen.rendering import render_states
from eval.common import save_figure
from eval.tables import markdown_table

ROOT = Path(__file__).resolve().parents[1]
QUARTERS = (0.25, 0.75)  # the two values of the moved axis, as fractions of its range
STEP = 0.1  # the small move of move_gram, as a fraction of each axis's range
UNSEEABLE = 0.1  # relative V below which a view does not show an axis at its image size


def axis_visibility(env: MujocoEnv, states: np.ndarray, progress: str | None = None) -> list[dict]:
    """Per state axis: the medians over ``states`` ``(N, S)`` of V_a(s) (see the module
    docstring) and of the pixels it changes, and V_a relative to the largest median V; with a
    progress bar per axis labelled ``progress`` and the axis (none if None)."""
    low, high = env.state_low, env.state_high
    axes = []
    for a, name in enumerate(env.state_names):
        poses = [states.copy() for _ in QUARTERS]
        for pose, fraction in zip(poses, QUARTERS):
            pose[:, a] = low[a] + fraction * (high[a] - low[a])
        label = None if progress is None else f"{progress} {name}"
        first, second = (render_states(env, pose, label).astype(np.float64) / 255 for pose in poses)
        squared = ((first - second) ** 2).sum(-1)  # (N, H, W)
        axes.append({"axis": name, "squared_error": float(np.median(squared.sum((1, 2)))),
                     "pixels_changed": float(np.median((squared > 0).sum((1, 2))))})
    most = max(axis["squared_error"] for axis in axes)
    for axis in axes:
        axis["relative"] = axis["squared_error"] / most if most > 0 else 0.0
    return axes


def move_gram(env: MujocoEnv, states: np.ndarray, axes: list[int], step: float = STEP) -> np.ndarray:
    """The Gram matrix of the image changes of small moves of the state ``axes`` at each of
    ``states`` ``(N, S)``,

        G(s) = Dᵀ D,   D_{:,a} = (I(s + h e_a) − I(s − h e_a)) / 255,   h = ``step`` / 2 × range_a,

    (the central difference of each axis over ``step`` of its range, the other axes kept, the
    moved one kept in its box), float64 ``(N, A, A)``: G_aa is the squared pixel change of a small
    move of axis a alone, G_ab / √(G_aa G_bb) the cosine between the image changes of a and b."""
    low, high = env.state_low, env.state_high
    half = step / 2 * (high - low)
    changes = []
    for a in axes:
        ends = []
        for sign in (1, -1):
            moved = states.copy()
            moved[:, a] = np.clip(moved[:, a] + sign * half[a], low[a], high[a])
            ends.append(render_states(env, moved).astype(np.float64) / 255)
        changes.append((ends[0] - ends[1]).reshape(len(states), -1))
    d = np.stack(changes, axis=-1)  # (N, pixels·3, A)
    return np.einsum("npa,npb->nab", d, d)


def direction_visibility(env: MujocoEnv, states: np.ndarray, axes: list[int], step: float = STEP,
                         quantile: float = 0.5) -> float:
    """How well the image tells every direction of a small move of the state ``axes`` apart: the
    ``quantile`` (default the median) over ``states`` of the least eigenvalue of :func:`move_gram`,

        W(s) = λ_min(G(s)).

    W is the squared pixel change of the least visible unit combination of the axes' moves: V
    measures each axis alone, W also falls where two axes move the image the same way (a move
    along the camera's view in one axis and across it in another can look alike), which a single
    V never shows. A low quantile is W at the states the view shows worst (an arm pointing along
    the optical axis), which the median passes over.

    Returns:
        The quantile of W(s); 0 for no axes.
    """
    if not axes:
        return 0.0
    return float(np.quantile(np.linalg.eigvalsh(move_gram(env, states, axes, step))[:, 0], quantile))


def small_move_visibility(env: MujocoEnv, states: np.ndarray, seen: list[int] | None = None,
                          step: float = STEP) -> list[dict]:
    """Per state axis a, from :func:`move_gram` of every axis at ``states``: the median over the
    states of G_aa, the squared pixel change of a move of ``step`` of a's range alone (a local V:
    V_a moves the axis by half its range, where a move along the optical axis also changes the
    robot's apparent size), relative to the largest of these medians; and, for the axes ``seen``
    (default: all), a's weight in their least visible direction, the median |v_a| of the unit
    eigenvector v of λ_min of G(s) restricted to them: the axis that a small W comes from (None
    for an axis not in ``seen``)."""
    names = list(env.state_names)
    seen = list(range(len(names))) if seen is None else list(seen)
    gram = move_gram(env, states, list(range(len(names))), step)
    local = np.median(np.einsum("naa->na", gram), axis=0)
    weights = dict(zip(seen, np.median(np.abs(np.linalg.eigh(gram[:, seen][:, :, seen])[1][:, :, 0]), axis=0)))
    most = local.max()
    return [{"axis": name, "squared_error": float(v), "relative": float(v / most) if most > 0 else 0.0,
             "least_direction_weight": float(weights[a]) if a in weights else None}
            for a, (name, v) in enumerate(zip(names, local))]


def measure(env_name: str, states: int, seed: int, image_size: int) -> dict:
    """:func:`axis_visibility` of ``states`` uniform states of the environment ``env_name``."""
    env = make_env(env_name, image_size=image_size)
    try:
        rng = np.random.default_rng(seed)
        sampled = np.stack([env.sample_state(rng) for _ in range(states)])
        return {"env": env_name, "image_size": image_size, "states": states, "axes": axis_visibility(env, sampled, env_name)}
    finally:
        env.close()


def markdown(summary: dict) -> str:
    lines = [f"Measured on {summary['machine']} in {summary['minutes']:.1f} min: `{summary['command']}`.", "",
             "Visibility V of a state axis: the summed squared colour difference (0-1 scale) between two renders "
             "of a state with that axis at a quarter and at three quarters of its range; medians over "
             f"{summary['runs'][0]['states']} uniform states. Relative: V over the environment's most visible axis.",
             "", *markdown_table(["environment", "axis", "V", "pixels changed", "relative V"],
                                 ([run["env"], axis["axis"], f"{axis['squared_error']:.3g}",
                                   f"{axis['pixels_changed']:.0f} of {run['image_size'] ** 2}",
                                   f"{axis['relative']:.3f}"] for run in summary["runs"] for axis in run["axes"]))]
    return "\n".join(lines) + "\n"


def figure(summary: dict, path: Path) -> None:
    """Bars of each axis's relative visibility, one group per environment, log scale."""
    runs = summary["runs"]
    fig = Figure(figsize=(max(4.0, 0.45 * sum(len(r["axes"]) for r in runs) + 1), 3.4), layout="constrained")
    ax = fig.subplots()
    position, ticks, labels = 0, [], []
    for run in runs:
        for axis in run["axes"]:
            ax.bar(position, max(axis["relative"], 1e-4), color="tab:blue")
            ticks.append(position)
            labels.append(f"{run['env']}\n{axis['axis']}" if axis is run["axes"][0] else axis["axis"])
            position += 1
        position += 1
    ax.set_yscale("log")
    ax.set_xticks(ticks, labels, rotation=90, fontsize=7)
    ax.set_ylabel("visibility / most visible axis")
    ax.set_title("how much of the image each state axis moves")
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=list(ENVS), metavar="NAME",
                        help=f"environments: {NAME_FORMS} (default: every built-in one)")
    parser.add_argument("--states", type=int, default=20, help="uniform states per environment")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--image-size", type=int, default=64)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "pixel_visibility")
    args = parser.parse_args(argv)
    if args.states < 1:
        parser.error("--states must be at least 1")
    started = time.perf_counter()
    try:
        runs = [measure(env, args.states, args.seed, args.image_size) for env in args.envs]
    except UnknownEnvError as error:
        parser.error(str(error))
    command = "python -m experiments.pixel_visibility " + " ".join(sys.argv[1:] if argv is None else argv)
    summary = {"machine": machine(), "command": command.strip(), "minutes": round((time.perf_counter() - started) / 60, 1),
               "runs": runs}
    write_results(args.out, "results", summary, markdown(summary).splitlines())
    figure(summary, args.out / "visibility.png")
    return summary


if __name__ == "__main__":
    main()
