"""The measured run of goal identification: demonstrations recorded for a trained run, their goals
identified and executed from pixels, and the table of what came out.

    python -m demos.measure --run RUN_DIR [--demos 50] [--goals 3] [--demo-seed 1] [--seed 0]
        [--out results/demos/goals]

RUN_DIR is a run directory of ``python train.py fit`` (``.../nvae/version_N``); its best
checkpoint (the one ``train.py`` evaluated, with the refit decoder) is used. Records ``--demos``
demonstrations of ``--goals`` via-points (``demos.record``, the default expert) into
``OUT/cache-demos-.../`` (reused when there; not committed), runs :func:`demos.goals.run_goals`
on every one of them, writes its ``metrics.json`` and ``goals.png`` to ``OUT/goals/`` and then
``OUT/results.json`` and ``OUT/results.md``: the machine, the training precision and seed (from
the run's ``config.yaml``), the run's wall time (from the times of its files: ``config.yaml``,
written when fit starts, to the newest file of the run), the time of each step here, and the
scores against the issue's target (every goal visited in order on at least 90% of the
demonstrations).
"""

import argparse
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import yaml

from benchmarks.machine import machine, write_results
from controllers.latent import latent_width_of_frames
from demos.goals import run_goals, write_outputs
from demos.record import expert_settings, read_demonstrations, record_demonstrations
from eval.common import load_model_and_env, validation_episodes

ROOT = Path(__file__).resolve().parents[1]


def shown(path: Path) -> str:
    """``path`` relative to the repository root where it lies inside it, so that results show no
    machine's directories."""
    path = Path(path).resolve()
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)
TARGET = 0.9  # the target: every goal visited in order on >= 90% of the demonstrations


def best_checkpoint(run_dir: Path) -> Path:
    """The run's ``best-step=K.ckpt`` with the largest K (``last.ckpt`` where there is none)."""
    best = sorted((run_dir / "checkpoints").glob("best-step=*.ckpt"), key=lambda p: int(p.stem.split("=")[1]))
    return best[-1] if best else run_dir / "checkpoints" / "last.ckpt"


def run_record(run_dir: Path) -> dict:
    """What the run's directory says of it: precision, seeds, max steps and its wall time."""
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    files = [p for p in run_dir.rglob("*") if p.is_file()]
    seconds = max(p.stat().st_mtime for p in files) - (run_dir / "config.yaml").stat().st_mtime
    return {"run": shown(run_dir), "precision": str(config["trainer"]["precision"]),
            "seed_everything": config.get("seed_everything"), "data_seed": config["data"].get("seed"),
            "env": config["data"].get("env"), "max_steps": config["trainer"]["max_steps"],
            "wall_minutes": round(seconds / 60, 1)}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, required=True, help="run directory of train.py (.../nvae/version_N)")
    parser.add_argument("--demos", type=int, default=50)
    parser.add_argument("--goals", type=int, default=3)
    parser.add_argument("--demo-seed", type=int, default=1, help="seed of the demonstrations (default: 1; the "
                        "training data's is 0, whose episode i would start where demonstration i does)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the execution's new starts")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "demos" / "goals")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    checkpoint = best_checkpoint(args.run)
    model, env, data_hparams = load_model_and_env(checkpoint)
    cache = args.out / f"cache-demos-{data_hparams['env']}-e{args.demos}-k{args.goals}-s{args.demo_seed}"
    tick = time.perf_counter()
    if not (cache / "meta.json").exists():
        steps = args.goals * expert_settings("goals")["max_steps"]
        record_demonstrations(data_hparams["env"], "goals", args.demos, steps, args.demo_seed, cache, goals=args.goals,
                              image_size=data_hparams["image_size"], camera=data_hparams.get("camera"))
    record_seconds = time.perf_counter() - tick
    data, meta, truth = read_demonstrations(cache)
    tick = time.perf_counter()
    width = latent_width_of_frames(model, validation_episodes(env, data_hparams).pixels.flatten(0, 1).numpy())
    metrics = run_goals(model, env, data, truth, width, seed=args.seed)
    goals_seconds = time.perf_counter() - tick
    runs = metrics.pop("_runs")
    metrics = {"checkpoint": shown(checkpoint), "demos_path": shown(cache), **metrics}
    write_outputs(metrics, runs, env, args.out / "goals")
    headline = {k: v for k, v in metrics.items() if k != "per_demo"}
    headline["failures"] = [{"demo": row["demo"], "first_missed_goal": row["visited"].index(False) + 1,
                             "closest_m": row["closest"][row["visited"].index(False)]}
                            for row in metrics["per_demo"] if not row["success"]]
    summary = {"machine": machine(), "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
               "command": "python -m demos.measure " + " ".join(sys.argv[1:] if argv is None else argv),
               "training": run_record(args.run), "checkpoint": checkpoint.name,
               "demonstrations": {"count": args.demos, "goals": args.goals, "seed": args.demo_seed,
                                  "steps": meta["steps"], "expert": truth["expert"]},
               "seconds": {"record": round(record_seconds, 1), "identify_and_execute": round(goals_seconds, 1),
                           "all": round(time.perf_counter() - started, 1)},
               "target": TARGET, "target_met": metrics["success_rate"] >= TARGET, "results": headline}
    write_results(args.out, "results", summary, table(summary))
    return summary


def table(summary: dict) -> list[str]:
    """The lines of ``results.md``, from ``summary`` alone."""
    r, t, d, sec = summary["results"], summary["training"], summary["demonstrations"], summary["seconds"]
    sw, ge = r.get("switch_error_steps", {}), r.get("goal_error_widths", {})
    n = r["demonstrations"]
    visits = ", ".join(f"goal {k + 1} {rate:.0%}" for k, rate in enumerate(r["goal_visit_rate"]))
    gain = ", ".join(f"{g:.2f}" for g in r["gain_per_width_mean"])
    verdict = "met" if summary["target_met"] else "not met"
    return [
        "# Goal identification from one demonstration, executed from pixels (issue 37, parts 1-2)",
        "",
        f"Measured {summary['date']} on {summary['machine']}; the model trained in {t['precision']} precision, "
        f"seed {t['seed_everything']} (data seed {t['data_seed']}; the development seed), {t['max_steps']} steps, "
        f"run wall time {t['wall_minutes']} min (`python train.py fit`: dataset, training, decoder refit, evaluation; "
        f"from the run's file times, on a machine shared with other jobs). Here: recording "
        f"{sec['record']} s, identification and execution {sec['identify_and_execute']} s, {sec['all']} s in all.",
        "",
        f"Command: `{summary['command'].strip()}`; checkpoint `{summary['checkpoint']}` of `{t['run']}`.",
        f"Demonstrations: {d['count']} of {d['goals']} via-points each, {d['steps']} steps, seed {d['seed']} "
        f"(`demos.record --kind goals`: the state-space P oracle, kp {d['expert']['kp']:g} per box width, switching "
        f"within {d['expert']['tolerance']:g} of the box after {d['expert']['hold']} held frames).",
        f"Execution: one new uniform start per demonstration (seed {r['seed']}), P from pixels at Kp {r['kp']:g} per "
        f"latent width, switching below {r['threshold']:g} latent widths, {r['horizon']} steps; visited: within "
        f"{r['tolerance']:g} of the box's largest side ({r['tolerance_m'] * 1000:.0f} mm).",
        "",
        "| measure | value |",
        "|---|---|",
        f"| every goal visited in order (target >= {summary['target']:.0%}: **{verdict}**) | "
        f"{r['success_rate']:.0%} of {n} |",
        f"| goal visited in order | {visits} |",
        f"| the expert on the true goals from the same starts | {r.get('oracle_success_rate', float('nan')):.0%} |",
        f"| demonstrations whose expert reached every goal | {r['demos_reaching_every_goal']} of {n} |",
        f"| switching times exact / within 1 step | {sw.get('exact', float('nan')):.0%} / "
        f"{sw.get('within_1', float('nan')):.0%} of {sw.get('switches', 0)} |",
        f"| switching-time error, mean / max | {sw.get('mean', float('nan')):.2f} / {sw.get('max', 'n/a')} steps |",
        f"| identified goal vs the goal image's latent, median / max | {ge.get('median', float('nan')):.3f} / "
        f"{ge.get('max', float('nan')):.3f} latent widths |",
        f"| fitted gain per latent width, mean per axis (expert: {r['expert_kp_per_box_width']:g} per box width) | "
        f"{gain} |",
        f"| fit residual, median RMSE | {r['fit_rmse_median']:.3f} action units |",
        "",
        "Missed: " + ("; ".join(f"demonstration {f['demo']}, goal {f['first_missed_goal']} (closest "
                                f"{f['closest_m'] * 1000:.1f} mm)" for f in r["failures"]) or "none") + ".",
        "",
        "Per demonstration: `goals/metrics.json`; the first demonstration's latents, fit and execution: "
        "`goals/goals.png`. Method: `demos/segmentation.py` (dynamic programming over segments, K_p diagonal and "
        "shared, saturated steps fitted by the clipped law).",
    ]


if __name__ == "__main__":
    main()
