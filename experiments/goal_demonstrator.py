"""Is the demonstrator the law that goal identification inverts? The switching P fit on true states.

    python -m experiments.goal_demonstrator [--envs pointmass reacher2 reacher3 double_reacher] [--demos 50]
        [--seed 1] [--out results/goal_demonstrator]

Goal identification (``demos.goals``) fits u_t = clip(K_p (x*_k − x_t)) piecewise to a
demonstration's latents. Before any model, this fits the same law
(:func:`demos.segmentation.fit_switching_p`) to the demonstrations' true states in widths of the
state box, s_t / (high − low), for each expert that could record them (:func:`demos.record.
record_demonstration`, ``--kind goals`` settings, the demonstration seed of ``demos.measure``):

* ``joint``: the switching P controller on the true state error, u = clip(K_p (s*_k − s_t) / (high − low));
* ``auto``: the environment's own oracle (:func:`controllers.oracle.make_oracle`), on the arms
  resolved motion rate control along a constant-speed joint ramp, elsewhere the same P law.

Where the fit on true states misses the goals, no latent can do better: the demonstrator is not a
switching P controller. Per robot and expert: the share of demonstrations whose expert reached
every goal, the share of saturated action entries, the fitted gain per box width beside the
expert's, the identified goals' error in box widths (median, max, share within 0.05, the
execution's visiting radius) and the switching times found exactly. Writes ``OUT/results.json``
and ``OUT/results.md``. Nothing is trained; frames are rendered at 16 px, which the fit never sees.
"""

import argparse
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from benchmarks.machine import machine, write_results
from data_gen.registry import make_env
from demos.record import expert_settings, record_demonstration
from demos.segmentation import fit_switching_p
from eval.tables import markdown_table
from nvae.errors import exit_on_user_error

ROOT = Path(__file__).resolve().parents[1]
EXPERTS = ("joint", "auto")
GOALS = 3
RADIUS = 0.05  # the execution's visiting radius, fraction of the box's largest side (demos.goals)


def fit_on_true_states(env_name: str, space: str, demos: int, seed: int) -> dict:
    """The switching P fit on the true states of ``demos`` via-point demonstrations recorded by the
    expert of oracle space ``space`` (module doc)."""
    env = make_env(env_name, image_size=16)
    expert = {**expert_settings("goals"), "oracle_space": space}
    box = np.asarray(env.state_high - env.state_low, dtype=np.float64)
    goal_errors, switch_errors, gains, reached, saturated = [], [], [], [], []
    for index in range(demos):
        arrays, truth = record_demonstration(env, "goals", seed, index, GOALS * expert["max_steps"], GOALS, expert)
        fit = fit_switching_p(arrays["state"].astype(np.float64) / box, arrays["action"], GOALS)
        goal_errors.append(np.linalg.norm(fit.goals - np.asarray(truth["goals"]) / box, axis=-1))
        switch_errors.append(np.abs(fit.switches - np.asarray(truth["switch_steps"])))
        gains.append(fit.gain)
        reached.append(all(truth["reached"]))
        saturated.append(fit.saturated)
    goal_errors, switch_errors = np.concatenate(goal_errors), np.concatenate(switch_errors)
    return {"env": env_name, "expert": space, "demonstrations": demos,
            "expert_reached_every_goal": float(np.mean(reached)), "saturated": float(np.mean(saturated)),
            "gain_per_box_width": np.mean(gains, 0).round(3).tolist(), "expert_kp": expert["kp"],
            "goal_error_box_widths": {"median": float(np.median(goal_errors)), "max": float(goal_errors.max()),
                                      "within_radius": float(np.mean(goal_errors < RADIUS))},
            "switches_exact": float(np.mean(switch_errors == 0))}


def table(summary: dict) -> list[str]:
    """The lines of ``results.md``, from ``summary`` alone."""
    rows = []
    for r in summary["rows"]:
        error = r["goal_error_box_widths"]
        rows.append([r["env"], r["expert"], f"{r['expert_reached_every_goal']:.0%}", f"{r['saturated']:.0%}",
                     ", ".join(f"{g:.2f}" for g in r["gain_per_box_width"]) + f" (expert {r['expert_kp']:g})",
                     f"{error['median']:.4f} / {error['max']:.3f}", f"{error['within_radius']:.0%}",
                     f"{r['switches_exact']:.0%}"])
    header = ["robot", "expert", "expert reached every goal", "saturated actions", "fitted gain per box width",
              "goal error, median / max (box widths)", f"goals within {RADIUS:g}", "switching times exact"]
    return [f"# The switching P fit on the true states of via-point demonstrations ({summary['demonstrations']} "
            f"per row, {GOALS} goals, seed {summary['seed']})", "",
            f"Measured on {summary['machine']}, {summary['date']}, in {summary['seconds']:.0f} s of wall time (not an "
            f"idle-machine timing): "
            f"`{summary['command']}`. What each column is: `experiments/goal_demonstrator.py`. `joint`: a switching "
            "P controller on the true state; `auto`: the environment's own oracle (on arms, resolved motion rate "
            "control along a constant-speed joint ramp; elsewhere the same P law).", "",
            *markdown_table(header, rows)]


@exit_on_user_error
def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=["pointmass", "reacher2", "reacher3", "double_reacher"])
    parser.add_argument("--demos", type=int, default=50)
    parser.add_argument("--seed", type=int, default=1, help="demonstration seed (default: 1, as demos.measure)")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "goal_demonstrator")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    rows = [fit_on_true_states(env, space, args.demos, args.seed) for env in args.envs for space in EXPERTS]
    summary = {"machine": machine(), "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
               "command": "python -m experiments.goal_demonstrator " + " ".join(sys.argv[1:] if argv is None else argv),
               "demonstrations": args.demos, "seed": args.seed, "seconds": round(time.perf_counter() - started, 1),
               "rows": rows}
    write_results(args.out, "results", summary, table(summary))
    return summary


if __name__ == "__main__":
    main()
