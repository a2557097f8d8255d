"""P, PI and PID control from pixels, and the true-state oracle, on the trained point-mass seeds.

    python -m experiments.pointmass_controllers [--runs results/pointmass_seeds] [--episodes 50]

For every seed run that ``experiments.seeds`` left in ``RUNS/runs/VARIANT/seedS/version_0``,
evaluates its best checkpoint with ``eval.control`` (the paper's gains Kp = 8, Ki = 2, Kd = 0.5
per latent width, horizon 100, the same 50 start/goal pairs for every controller, and the
true-state oracle on those pairs), and writes ``RUNS/controllers.{json,md}`` with the machine
and the duration. Each evaluation's own ``metrics.json`` and figures go to
``RUNS/runs/VARIANT/seedS/version_0/eval/control_<controller>/``.
"""

import argparse
import json
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from benchmarks.machine import machine, write_results
from controllers.latent import PAPER_GAINS
from eval.common import load_model_and_env
from eval.control import run_control
from eval.tables import markdown_table
from models import best_checkpoint

ROOT = Path(__file__).resolve().parents[1]
CONTROLLERS = ("p", "pi", "pid")
GAINS = {name: tuple(PAPER_GAINS[f"k{term}"] if term in name else 0.0 for term in "pid") for name in CONTROLLERS}


def main(argv: list[str] | None = None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=ROOT / "results" / "pointmass_seeds")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--horizon", type=int, default=100)
    args = parser.parse_args(argv)
    started = time.perf_counter()
    rows = []
    for run_dir in sorted((args.runs / "runs").glob("*/seed*/version_0")):
        checkpoint = best_checkpoint(run_dir)
        model, env, data_hparams = load_model_and_env(checkpoint)
        for controller in CONTROLLERS:
            kp, ki, kd = GAINS[controller]
            metrics = run_control(model, env, run_dir / "eval" / f"control_{controller}", controller=controller,
                                  episodes=args.episodes, horizon=args.horizon, kp=kp, ki=ki, kd=kd, gif=False,
                                  env_name=data_hparams["env"])
            rows.append({"run": f"{run_dir.parent.parent.name}/{run_dir.parent.name}", "checkpoint": checkpoint.name, "controller": controller,
                         **{k: metrics[k] for k in ("success_rate", "final_error_median", "steady_state_error",
                                                    "within_tolerance_pct")},
                         "oracle_success_rate": metrics["oracle"]["success_rate"],
                         "oracle_final_error_median": metrics["oracle"]["final_error_median"]})
            print(json.dumps(rows[-1]), flush=True)
    summary = {"machine": machine(), "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
               "minutes": round((time.perf_counter() - started) / 60, 1),
               "command": "python -m experiments.pointmass_controllers " + " ".join(sys.argv[1:] if argv is None else argv),
               "episodes": args.episodes, "horizon": args.horizon, "rows": rows}
    write_results(args.runs, "controllers", summary, table(summary))
    return rows


def table(summary: dict) -> list[str]:
    """The lines of ``controllers.md``, from ``summary`` alone."""
    def row(r: dict) -> list[str]:
        return [r["run"], r["controller"].upper(), f"{r['success_rate']:.0%}",
                f"{r['final_error_median'] * 1000:.1f} mm", f"{r['steady_state_error'] * 1000:.1f} mm",
                f"{r['within_tolerance_pct']:.0f}%", f"{r['oracle_success_rate']:.0%}",
                f"{r['oracle_final_error_median'] * 1000:.1f} mm"]

    return [
        f"Measured {summary['date']} on {summary['machine']} ({summary['minutes']} min in all).",
        f"Command: `{summary['command'].strip()}`; {summary['episodes']} start/goal pairs, horizon "
        f"{summary['horizon']}, gains per latent width (oracle: per state-box width), the same pairs for every "
        "controller.",
        "",
        *markdown_table(["run", "controller", "success", "median final error", "steady-state error",
                         "steps within tolerance", "oracle success", "oracle median final error"],
                        map(row, summary["rows"])),
    ]


if __name__ == "__main__":
    main()
