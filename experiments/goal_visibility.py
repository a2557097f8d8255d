"""After control: are the goals that P control misses the ones its camera shows worst?

    python -m experiments.goal_visibility RUN [RUN ...] [--controller control] [--out DIR]

Each RUN is a trained run's directory (the ``version_N`` folder that ``train.py`` writes, with
``config.yaml`` and ``eval/CONTROLLER/metrics.json``), typically the seeds of one study row: they
must share the environment, the camera and the evaluation's start/goal pairs. At every goal state
g of those pairs, rendered from the runs' camera at rest, the image changes of small moves of each
state axis (:func:`experiments.pixel_visibility.move_gram`, a tenth of the axis's range) give

    G_aa(g)  the squared pixel change of a small move of axis a alone, and
    W(g) = λ_min(G(g))  that of the least visible direction of a small move,

the local visibility a decoder, and so the encoder, has to resolve that goal with. A goal's miss
count is the number of runs whose episode towards it ended outside the tolerance. The report
gives, per measure, P success over the goals in each quartile of the measure (from the least
visible quarter to the most visible) and Spearman's rank correlation of the measure with the
miss count (— where every goal is missed as often): a success rate that rises with the quartile
says the misses come from what the view shows at the goal, not from the controller. Where in the
state box the misses lie: P success over the goals in the lower and in the upper half of each
axis's range. Then the goals missed on most runs, with their states and measures. Writes
``OUT/results.json``, ``OUT/results.md`` (machine, time) and ``OUT/goal_visibility.png`` (success
against each measure).
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np
import yaml
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter
from scipy.stats import spearmanr

# data_gen first: it sets MUJOCO_GL, which MuJoCo reads on import
from data_gen.registry import make_env

from benchmarks.machine import machine, write_results
from eval.common import save_figure
from eval.tables import markdown_table
from experiments.pixel_visibility import STEP, move_gram
from nvae.errors import UserError, exit_on_user_error

QUARTILES = 4
MISSED_SHOWN = 8  # goals listed in the report, most missed first


def run_control(run: Path, controller: str) -> dict:
    """A run's environment name, camera and image size (``config.yaml``) and its control
    metrics (``eval/CONTROLLER/metrics.json``).

    Raises:
        UserError: a file is missing.
    """
    config_path, metrics_path = run / "config.yaml", run / "eval" / controller / "metrics.json"
    for path in (config_path, metrics_path):
        if not path.is_file():
            raise UserError(f"{run}: no {path.relative_to(run)} (a run directory of train.py, evaluated with "
                            f"eval/{controller}, is expected)")
    data = yaml.safe_load(config_path.read_text())["data"]
    metrics = json.loads(metrics_path.read_text())
    return {"run": str(run), "env": data["env"], "camera": data.get("camera"), "image_size": data["image_size"],
            "goals": np.array([episode["goal"] for episode in metrics["per_episode"]], dtype=np.float64),
            "success": np.array([episode["success"] for episode in metrics["per_episode"]], dtype=bool),
            "tolerance": metrics.get("tolerance")}


def shared(runs: list[dict]) -> dict:
    """The environment, camera, image size and goals the runs share.

    Raises:
        UserError: two runs differ in one of them.
    """
    first = runs[0]
    for run in runs[1:]:
        for key in ("env", "camera", "image_size"):
            if run[key] != first[key]:
                raise UserError(f"{run['run']} has {key} {run[key]!r}, {first['run']} {first[key]!r}: "
                                "the runs must share it")
        if run["goals"].shape != first["goals"].shape or not np.allclose(run["goals"], first["goals"]):
            raise UserError(f"{run['run']} and {first['run']} were evaluated on different start/goal pairs")
    return {key: first[key] for key in ("env", "camera", "image_size", "goals")}


def quartile_success(measure: np.ndarray, successes: np.ndarray, runs: int) -> list[float | None]:
    """P success over the goals in each quartile of ``measure`` (least first): successes over
    episodes, the goals ranked by the measure and cut into ``QUARTILES`` groups of (nearly) equal
    size (None for a group left empty by fewer goals than quartiles)."""
    groups = np.array_split(np.argsort(measure, kind="stable"), QUARTILES)
    return [float(successes[group].sum() / (runs * len(group))) if len(group) else None for group in groups]


def half_success(env, goals: np.ndarray, successes: np.ndarray, runs: int) -> list[dict]:
    """Per state axis, P success over the goals in the lower and in the upper half of its range
    (None for a half that holds no goal) and the goals in each."""
    centre = (env.state_low + env.state_high) / 2
    rows = []
    for a, name in enumerate(env.state_names):
        halves = [goals[:, a] < centre[a], goals[:, a] >= centre[a]]
        rows.append({"axis": name, "goals": [int(h.sum()) for h in halves],
                     "success": [float(successes[h].sum() / (runs * h.sum())) if h.any() else None for h in halves]})
    return rows


def measure_goals(env, goals: np.ndarray, successes: np.ndarray, runs: int) -> dict:
    """G_aa and W at each goal (the module docstring) and, per measure, the success by quartile
    and the rank correlation with the miss count; the success by half of each axis's range."""
    gram = move_gram(env, goals, list(range(len(env.state_names))), STEP)
    measures = {"W": np.linalg.eigvalsh(gram)[:, 0],
                **{f"G {name}": gram[:, a, a] for a, name in enumerate(env.state_names)}}
    misses = runs - successes
    rows = []
    for name, values in measures.items():
        rho = spearmanr(values, misses).statistic if np.ptp(misses) > 0 else float("nan")
        rows.append({"measure": name, "quartile_success": quartile_success(values, successes, runs),
                     "spearman_with_misses": float(rho), "median": float(np.median(values))})
    return {"measures": rows, "halves": half_success(env, goals, successes, runs),
            "per_goal": {name: values.tolist() for name, values in measures.items()}}


def markdown(summary: dict) -> list[str]:
    runs, goals = summary["runs"], summary["goals"]
    lines = [f"Measured on {summary['machine']} in {summary['seconds']:.0f} s: `{summary['command']}`.", "",
             f"{summary['env']}, camera `{summary['camera'] or 'own'}`, {len(goals)} goals, {len(runs)} "
             f"run{'s' if len(runs) > 1 else ''} "
             f"(P control `{summary['controller']}`, success overall {summary['success']:.0%}). G a: the squared "
             f"pixel change (0-1 colour scale, summed over the image) of a move of {STEP:.0%} of axis a's range at "
             "the goal; W: that of the least visible direction of such a move. Success: of the episodes towards the "
             "goals in each quartile of the measure, least visible first; ρ: Spearman's rank correlation of the "
             "measure with a goal's miss count (negative: the less visible, the more missed; — where every goal is "
             "missed as often).", ""]
    def share(value: float | None) -> str:
        return "—" if value is None else f"{value:.0%}"

    quartiles = [f"success, quartile {q + 1}" for q in range(QUARTILES)]
    lines += markdown_table(["measure", "median at the goals", *quartiles, "ρ with misses"],
                            ([row["measure"], f"{row['median']:.3g}",
                              *(share(value) for value in row["quartile_success"]),
                              "—" if np.isnan(row["spearman_with_misses"]) else f"{row['spearman_with_misses']:.2f}"]
                             for row in summary["measures"]))
    lines += ["", "Where the goals lie: P success over the goals in each half of an axis's range (goals in it):", ""]
    lines += markdown_table(["axis", "lower half", "upper half"],
                            ([row["axis"], *(f"{share(v)} ({n})" for v, n in zip(row["success"], row["goals"]))]
                             for row in summary["halves"]))
    names, per_goal = summary["state_names"], summary["per_goal"]
    missed = [k for k in np.argsort(summary["misses"], kind="stable")[::-1] if summary["misses"][k] > 0][:MISSED_SHOWN]
    if missed:
        lines += ["", f"The goals missed most often (of {len(runs)} run{'s' if len(runs) > 1 else ''}):", ""]
        lines += markdown_table(["pair", "missed", *names, *per_goal],
                                ([k, summary["misses"][k], *(f"{v:.2f}" for v in goals[k]),
                                  *(f"{per_goal[name][k]:.3g}" for name in per_goal)] for k in missed))
    lines += ["", "Runs: " + ", ".join(f"`{run}`" for run in runs) + "."]
    return lines


def figure(summary: dict, path: Path) -> None:
    """Per measure, each goal's success share over the runs against the measure (log scale)."""
    per_goal, runs = summary["per_goal"], len(summary["runs"])
    share = 1 - np.array(summary["misses"]) / runs
    fig = Figure(figsize=(2.6 * len(per_goal), 2.4), layout="constrained")
    for ax, (name, values) in zip(np.atleast_1d(fig.subplots(1, len(per_goal))), per_goal.items()):
        ax.scatter(np.maximum(values, 1e-6), share + np.random.default_rng(0).uniform(-0.02, 0.02, len(share)), s=10)
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())  # a range of one decade would print every minor tick
        ax.set_xlabel(name)
        ax.set_ylim(-0.08, 1.08)
    fig.axes[0].set_ylabel(f"P success over {runs} runs")
    save_figure(fig, path)


@exit_on_user_error
def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m experiments.goal_visibility", description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run directories (version_N) sharing env, camera and pairs")
    parser.add_argument("--controller", default="control", help="the evaluation folder: control (P) or control_pi")
    parser.add_argument("--out", type=Path, default=None, help="output directory (default: OUT of the first run's "
                                                               "eval folder, eval/goal_visibility)")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    runs = [run_control(run, args.controller) for run in args.runs]
    common = shared(runs)
    successes = np.sum([run["success"] for run in runs], axis=0)
    env = make_env(common["env"], camera=common["camera"], image_size=common["image_size"])
    try:
        found = measure_goals(env, common["goals"], successes, len(runs))
        names = list(env.state_names)
    finally:
        env.close()
    out = args.out or args.runs[0] / "eval" / "goal_visibility"
    Path(out).mkdir(parents=True, exist_ok=True)
    summary = {"machine": machine(), "command": "python -m experiments.goal_visibility " + " ".join(
                   [str(run) for run in args.runs] + (["--controller", args.controller] if args.controller != "control"
                                                      else []) + (["--out", str(args.out)] if args.out else [])),
               "env": common["env"], "camera": common["camera"], "controller": args.controller,
               "runs": [run["run"] for run in runs], "state_names": names, "goals": common["goals"].tolist(),
               "misses": (len(runs) - successes).tolist(),
               "success": float(successes.sum() / (len(runs) * len(successes))),
               **found, "seconds": time.perf_counter() - started}
    figure(summary, Path(out) / "goal_visibility.png")
    write_results(out, "results", summary, markdown(summary))
    return summary


if __name__ == "__main__":
    main()
