"""Where do the random-action datasets put the robot? The share of frames at each joint limit.

    python -m experiments.state_coverage [--envs reacher2 ...] [--actions random_walk uniform]
        [--episodes 200] [--steps 30] [--seed 0] [--out results/state_coverage]

Episodes are recorded exactly as the training datasets are (:func:`data_gen.recording.record_episode`:
a uniformly drawn state at rest, then ``--steps`` actions of the scheme, the datamodule's default
length), at a small image size since only the states are used. For every state axis the frames
are binned into ten equal bins of its box [low, high]; the report gives the share of frames in
the outer 5% at each end (uniform coverage: 5% each) and the fullest and emptiest of the ten bins
(uniform: 10% each). A scheme that piles the frames against the limits leaves the interior, where
the held-out grid of :mod:`eval.latent_map` puts most of its states, with few frames to learn from.
Writes ``OUT/results.json``, ``OUT/results.md`` (with the machine and the time taken) and
``OUT/coverage.png`` (each axis's histogram per scheme).
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from benchmarks.machine import machine, write_results
from data_gen.policies import ACTION_SCHEMES
from data_gen.recording import record_episode
from data_gen.registry import NAME_FORMS, UnknownEnvError, make_env
from eval.common import save_figure
from eval.tables import markdown_table

ROOT = Path(__file__).resolve().parents[1]
BINS = 10
EDGE = 0.05  # the outer share of each side of the box counted as "at the limit"
IMAGE_SIZE = 16  # rendering is part of recording; the pixels are not used


def scaled_states(env_name: str, actions: str, episodes: int, steps: int, seed: int) -> tuple[np.ndarray, list[str]]:
    """Every frame's state of ``episodes`` recorded episodes, scaled to [0, 1] per axis of the
    state box: ``(episodes · (steps + 1), S)``, and the axis names."""
    env = make_env(env_name, image_size=IMAGE_SIZE)
    try:
        states = np.concatenate([record_episode(env, seed, episode, steps, actions)["state"] for episode in range(episodes)])
        return (states - env.state_low) / (env.state_high - env.state_low), list(env.state_names)
    finally:
        env.close()


def coverage(scaled: np.ndarray, names: list[str]) -> list[dict]:
    """Per axis: the shares of frames within :data:`EDGE` of the low and the high limit, and the
    shares in the fullest and the emptiest of :data:`BINS` equal bins, with the histogram."""
    axes = []
    for name, values in zip(names, scaled.T):
        counts, _ = np.histogram(np.clip(values, 0, 1), bins=BINS, range=(0, 1))
        shares = counts / len(values)
        axes.append({"axis": name, "at_low": float((values < EDGE).mean()), "at_high": float((values > 1 - EDGE).mean()),
                     "fullest_bin": float(shares.max()), "emptiest_bin": float(shares.min()),
                     "histogram": shares.round(4).tolist()})
    return axes


def markdown(summary: dict) -> str:
    lines = [f"Measured on {summary['machine']} in {summary['minutes']:.1f} min: `{summary['command']}`.", "",
             f"Shares of all frames of {summary['episodes']} episodes of {summary['steps']} actions. At a limit: "
             f"within {EDGE:.0%} of the box's side at that end (uniform coverage: {EDGE:.0%}). Bins: {BINS} equal "
             f"bins of the box (uniform: {1 / BINS:.0%} each).", "",
             *markdown_table(["environment", "actions", "axis", "at low limit", "at high limit", "fullest bin",
                              "emptiest bin"],
                             ([run["env"], run["actions"], axis["axis"],
                               *(f"{axis[key]:.1%}" for key in ("at_low", "at_high", "fullest_bin", "emptiest_bin"))]
                              for run in summary["runs"] for axis in run["axes"]))]
    return "\n".join(lines) + "\n"


def figure(summary: dict, path: Path) -> None:
    """One row per environment, one panel per axis: the share of frames per bin, a line per scheme."""
    envs = list(dict.fromkeys(run["env"] for run in summary["runs"]))
    names = {env: list(dict.fromkeys(a["axis"] for r in summary["runs"] if r["env"] == env for a in r["axes"]))
             for env in envs}
    columns = max(len(axes) for axes in names.values())
    fig = Figure(figsize=(2.2 * columns, 1.9 * len(envs)), layout="constrained")
    grid = fig.subplots(len(envs), columns, squeeze=False)
    centres = (np.arange(BINS) + 0.5) / BINS
    for row, env in zip(grid, envs):
        for column, ax in enumerate(row):
            if column >= len(names[env]):
                ax.set_axis_off()
                continue
            name = names[env][column]
            for run in (r for r in summary["runs"] if r["env"] == env):
                axis = next(a for a in run["axes"] if a["axis"] == name)
                ax.step(centres, axis["histogram"], where="mid", label=run["actions"])
            ax.axhline(1 / BINS, color="grey", lw=0.8, ls=":")
            ax.set_title(f"{env}: {name}", fontsize=8)
            ax.set_ylim(0, None)
            ax.tick_params(labelsize=7)
        row[0].set_ylabel("share of frames", fontsize=8)
    for ax in grid[-1]:
        if ax.axison:
            ax.set_xlabel("position in the state box", fontsize=8)
    grid[0, 0].legend(fontsize=7)
    save_figure(fig, path)


def episode_arguments(parser: argparse.ArgumentParser, argv: list[str] | None, out: Path,
                      least_steps: int = 1) -> argparse.Namespace:
    """``parser``'s arguments with ``--episodes``, ``--steps`` and ``--seed`` of the episodes a
    diagnosis records as the datasets do, and ``--out`` (default ``out``), parsed from ``argv``;
    fewer than 1 episode or ``least_steps`` steps is a usage error (this module's and
    :mod:`experiments.step_dynamics`'s)."""
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--steps", type=int, default=30, help="actions per episode (the datamodule's default)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=out)
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.steps < least_steps:
        parser.error(f"--episodes must be at least 1 and --steps at least {least_steps}")
    return args


def episodes_summary(module: str, argv: list[str] | None, started: float, args: argparse.Namespace,
                     runs: list[dict]) -> dict:
    """The summary a diagnosis of :func:`episode_arguments` writes: the machine, the command
    line (``python -m MODULE`` and ``argv``, else the process's arguments), the minutes since
    ``started`` (a ``time.perf_counter()``), the episodes and steps, and the ``runs``."""
    command = f"python -m {module} " + " ".join(sys.argv[1:] if argv is None else argv)
    return {"machine": machine(), "command": command.strip(), "minutes": round((time.perf_counter() - started) / 60, 1),
            "episodes": args.episodes, "steps": args.steps, "runs": runs}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=["pointmass", "reacher2", "reacher3", "fetch", "panda_base3", "panda"],
                        metavar="NAME", help=f"environments: {NAME_FORMS}")
    parser.add_argument("--actions", nargs="+", default=list(ACTION_SCHEMES), choices=ACTION_SCHEMES)
    args = episode_arguments(parser, argv, ROOT / "results" / "state_coverage")
    started = time.perf_counter()
    runs = []
    try:
        for env in args.envs:
            for actions in args.actions:
                scaled, names = scaled_states(env, actions, args.episodes, args.steps, args.seed)
                runs.append({"env": env, "actions": actions, "axes": coverage(scaled, names)})
    except UnknownEnvError as error:
        parser.error(str(error))
    summary = episodes_summary("experiments.state_coverage", argv, started, args, runs)
    write_results(args.out, "results", summary, markdown(summary).splitlines())
    figure(summary, args.out / "coverage.png")
    return summary


if __name__ == "__main__":
    main()
