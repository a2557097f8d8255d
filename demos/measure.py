"""The measured run of goal identification: demonstrations recorded for a trained run, their goals
identified and executed from pixels, and the table of what came out.

    python -m demos.measure --run RUN_DIR [--demos 50] [--goals 3] [--demo-seed 1] [--seed 0]
        [--out results/demos/goals]

RUN_DIR is a run directory of ``python train.py fit`` (``.../nvae/version_N``); its best
checkpoint (the one ``train.py`` evaluated, with the refit decoder) is used. Records ``--demos``
demonstrations of ``--goals`` via-points (``demos.record``, the default expert) into
``OUT/cache-demos-.../`` (reused when there and recorded by today's expert; not committed), runs
:func:`demos.goals.run_goals` on every one of them and writes its ``metrics.json`` and
``goals.png`` to ``OUT/ENV-seedS/goals/``. ``OUT/results.json`` keeps one entry per trained run
(a measured one is not redone, unless its demonstrations' expert, the fit's near-goal ε or goal
estimate or the execution's hold or patience differs from today's: then it is measured again and
replaced): the machine, the training precision, seeds and split of the held-out protocol (from
the run's ``config.yaml``), the run's wall time (from the times of its files: ``config.yaml``,
written when fit starts, to the newest file of the run), the time of each step here, and the
scores against the issue's target (every goal visited in order on at least 90% of the
demonstrations).
``OUT/results.md`` is the table over all runs.
"""

import argparse
import json
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import yaml

from benchmarks.machine import machine, write_results
from controllers.latent import latent_width_of_frames
from demos.goals import GOAL_ESTIMATE, HOLD, NEAR_GOAL, PATIENCE, run_goals, write_outputs
from demos.record import cached_demonstrations, expert_settings, read_demonstrations
from eval.common import error_text, load_model_and_env, validation_episodes
from eval.protocol import split_of_run
from eval.tables import markdown_table
from models import best_checkpoint
from nvae.errors import UserError, exit_on_user_error

ROOT = Path(__file__).resolve().parents[1]


def shown(path: Path) -> str:
    """``path`` relative to the repository root where it lies inside it, so that results show no
    machine's directories."""
    path = Path(path).resolve()
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)
SHOWN_MISSES = 5  # missed demonstrations listed in a run's row
TARGET = 0.9  # the target: every goal visited in order on >= 90% of the demonstrations


def run_record(run_dir: Path) -> dict:
    """What the run's directory says of it: precision, seeds, max steps, the split of the held-out
    protocol it belongs to (:func:`eval.protocol.split_of_run`) and its wall time."""
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    files = [p for p in run_dir.rglob("*") if p.is_file()]
    seconds = max(p.stat().st_mtime for p in files) - (run_dir / "config.yaml").stat().st_mtime
    seed, eval_seed = config.get("seed_everything"), config.get("eval_seed")
    return {"run": shown(run_dir), "precision": str(config["trainer"]["precision"]),
            "seed_everything": seed, "data_seed": config["data"].get("seed"), "eval_seed": eval_seed,
            "split": split_of_run(seed, eval_seed), "env": config["data"].get("env"),
            "max_steps": config["trainer"]["max_steps"], "wall_minutes": round(seconds / 60, 1)}


def run_name(training: dict) -> str:
    """The key of a trained run in the results: ``ENV-seedS``."""
    return f"{training['env']}-seed{training['seed_everything']}"


def measured(results: dict, key: str, training: dict, settings: dict | None = None) -> bool:
    """Whether ``key`` of ``results`` is measured, from the same run directory as ``training``'s
    and with ``settings`` (each as :func:`recorded_settings` reads it; one measured with other
    settings counts as not measured).

    Raises:
        UserError: it was measured from another run of that environment and seed (remove its
            entry, or write to another ``--out``).
    """
    done = results["runs"].get(key)
    if done is not None and done["training"]["run"] != training["run"]:
        raise UserError(f"{key} was measured from {done['training']['run']}, not {training['run']}: remove its "
                        "entry from results.json or give another --out")
    if done is not None and settings:
        recorded = recorded_settings(done)
        other = {name: recorded.get(name) for name, value in settings.items() if recorded.get(name) != value}
        if other:
            print(f"{key}: measured with other settings ({other}), measuring again", flush=True)
            return False
    return done is not None


def recorded_settings(entry: dict) -> dict:
    """What an entry of ``results.json`` was measured with: the ``expert`` of its demonstrations
    (goal identification keeps it under ``demonstrations``, the primitives at the top), the
    settings its ``results`` record (goal identification's fit and execution) and a primitive's
    ``settle``."""
    expert = entry["expert"] if "expert" in entry else entry["demonstrations"]["expert"]
    before = {"hold": 0, "goal_estimate": "near the law's fixed point"}  # of entries from before each was recorded
    settle = {"settle": entry["settle"]} if "settle" in entry else {}
    return {**before, **entry.get("results", {}), **settle, "expert": expert}


@exit_on_user_error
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
    results_path = args.out / "results.json"
    results = json.loads(results_path.read_text()) if results_path.exists() else {"runs": {}}
    training = run_record(args.run)
    name = run_name(training)
    expert = expert_settings("goals")
    settings = {"expert": expert, "hold": HOLD, "patience": PATIENCE, "near_goal": NEAR_GOAL,
                "goal_estimate": GOAL_ESTIMATE}
    if measured(results, name, training, settings):
        print(f"{name}: done, skipped")
        return results
    started = time.perf_counter()
    checkpoint = best_checkpoint(args.run)
    model, env, data_hparams = load_model_and_env(checkpoint)
    cache = args.out / f"cache-demos-{data_hparams['env']}-e{args.demos}-k{args.goals}-s{args.demo_seed}"
    tick = time.perf_counter()
    cached_demonstrations(data_hparams["env"], "goals", args.demos, args.goals * expert["max_steps"], args.demo_seed,
                          cache, expert=expert, goals=args.goals, image_size=data_hparams["image_size"],
                          camera=data_hparams.get("camera"))
    record_seconds = time.perf_counter() - tick
    data, meta, truth = read_demonstrations(cache)
    tick = time.perf_counter()
    width = latent_width_of_frames(model, validation_episodes(env, data_hparams).pixels.flatten(0, 1).numpy())
    metrics = run_goals(model, env, data, truth, width, seed=args.seed)
    goals_seconds = time.perf_counter() - tick
    runs = metrics.pop("_runs")
    metrics = {"checkpoint": shown(checkpoint), "demos_path": shown(cache), **metrics}
    write_outputs(metrics, runs, env, args.out / name / "goals")
    headline = {k: v for k, v in metrics.items() if k != "per_demo"}
    headline["failures"] = [{"demo": row["demo"], "first_missed_goal": row["visited"].index(False) + 1,
                             "closest_m": row["closest"][row["visited"].index(False)]}
                            for row in metrics["per_demo"] if not row["success"]]
    results["runs"][name] = {
        "machine": machine(), "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": "python -m demos.measure " + " ".join(sys.argv[1:] if argv is None else argv),
        "training": training, "checkpoint": checkpoint.name, "files": shown(args.out / name / "goals"),
        "demonstrations": {"count": args.demos, "goals": args.goals, "seed": args.demo_seed,
                           "steps": meta["steps"], "expert": truth["expert"]},
        "seconds": {"record": round(record_seconds, 1), "identify_and_execute": round(goals_seconds, 1),
                    "all": round(time.perf_counter() - started, 1)},
        "target": TARGET, "target_met": metrics["success_rate"] >= TARGET, "results": headline}
    write_results(args.out, "results", results, table(results))
    return results


SPLIT_ORDER = ("report", "development", "other")  # of the tables' per-split summaries


def split_of(run: dict) -> str:
    """The held-out protocol's split of a measured run's training (``"other"`` where it was not
    recorded)."""
    return run["training"].get("split", "other")


def unit(results: dict) -> str:
    """The state unit of a run's goal results (metres where an older record did not say)."""
    return results.get("state_unit", "m")


def split_summary(results: dict) -> list[str]:
    """One line per split of the held-out protocol: on how many runs the target was met, and the
    lowest rate of every goal visited in order."""
    lines = []
    for split_name in SPLIT_ORDER:
        runs = [r for r in results["runs"].values() if split_of(r) == split_name]
        if runs:
            met = sum(r["target_met"] for r in runs)
            lowest = min(r["results"]["success_rate"] for r in runs)
            lines.append(f"- {split_name} runs: target met on {met} of {len(runs)}; lowest rate of every goal visited "
                         f"in order {lowest:.0%}.")
    return lines


def table(results: dict) -> list[str]:
    """The lines of ``results.md``, from ``results`` alone."""
    def row(name: str, summary: dict) -> list[str]:
        r = summary["results"]
        sw, ge = r.get("switch_error_steps", {}), r.get("goal_error_widths", {})
        visits = ", ".join(f"{rate:.0%}" for rate in r["goal_visit_rate"])
        missed = "; ".join(f"{f['demo']}: goal {f['first_missed_goal']} ({error_text(f['closest_m'], unit(r))})"
                           for f in r["failures"][:SHOWN_MISSES]) or "none"
        if len(r["failures"]) > SHOWN_MISSES:
            missed += f"; ... ({len(r['failures'])} in all: `{summary.get('files', 'RUN/goals')}/metrics.json`)"
        verdict = "met" if summary["target_met"] else "not met"
        return [name, split_of(summary), f"{r['success_rate']:.0%} of {r['demonstrations']} (**{verdict}**)", visits,
                f"{r.get('oracle_success_rate', float('nan')):.0%}",
                f"{sw.get('exact', float('nan')):.0%} / {sw.get('within_1', float('nan')):.0%} of "
                f"{sw.get('switches', 0)}", f"{sw.get('mean', float('nan')):.2f} / {sw.get('max', 'n/a')}",
                f"{ge.get('median', float('nan')):.3f} / {ge.get('max', float('nan')):.3f}",
                ", ".join(f"{g:.2f}" for g in r["gain_per_width_mean"]), f"{r['fit_rmse_median']:.3f}", missed]

    def run_line(name: str, summary: dict) -> str:
        t, sec, r = summary["training"], summary["seconds"], summary["results"]
        estimate = f"; {r['goal_estimate']}" if "goal_estimate" in r else ""
        near_goal = f", goals re-estimated near the law's fixed point (ε {r['near_goal']:g}{estimate})"
        return (f"- {name}: `{summary['command'].strip()}`, {summary['machine']}, {summary['date']}; checkpoint "
                f"`{summary['checkpoint']}` of `{t['run']}`, trained in {t['precision']} precision, {t['max_steps']} "
                f"steps, seed {t['seed_everything']} (data seed {t['data_seed']}, evaluation pairs seed "
                f"{t.get('eval_seed')}), run wall time {t['wall_minutes']} min; here: recording {sec['record']} s, "
                f"identification and execution {sec['identify_and_execute']} s, {sec['all']} s in all; Kp "
                f"{r['kp']:g} per latent width, switching below {r['threshold']:g} latent widths"
                + (f" held {r['hold']} more steps" if r.get("hold") else "")
                + (f" or after {r['patience']} steps without a new least error" if r.get("patience") else "")
                + (near_goal if r.get("near_goal") else "")
                + f", {r['horizon']} steps, starts seed {r['seed']}, visited within "
                f"{error_text(r['tolerance_m'], unit(r))}; outputs `{summary.get('files', '')}`.")

    first = next(iter(results["runs"].values()))
    d, r = first["demonstrations"], first["results"]
    return [
        "# Goal identification from one demonstration, executed from pixels (issue 37, parts 1-2)",
        "",
        f"Target: every goal visited in order on at least {first['target']:.0%} of the demonstrations. Per run: "
        f"{d['count']} demonstrations of {d['goals']} via-points each, {d['steps']} steps, seed {d['seed']} "
        f"(`demos.record --kind goals`: a switching P controller on the true state, kp {d['expert']['kp']:g} per box "
        f"width, switching within {d['expert']['tolerance']:g} of the box after {d['expert']['hold']} held frames; on "
        "the arms too, where the oracle of eval.control would track a joint ramp that no switching P law fits: "
        "[goal_demonstrator](../../goal_demonstrator/results.md)). Each demonstration's "
        "goals are identified from its frames and actions alone, then executed by P control from pixels from one new "
        f"uniform start; a goal is visited when the true state comes within {r['tolerance']:g} of the box's largest "
        "side (in state units: each run's below). Split: the held-out protocol's (`configs/protocol/splits.yaml`); "
        "the headline numbers are the report runs'.",
        "",
        *split_summary(results),
        "",
        *markdown_table(["run", "split", "every goal visited in order", "per goal",
                         "expert on the true goals, same starts", "switching times exact / within 1 step",
                         "switching error mean / max (steps)",
                         "identified goal vs the goal image's latent, median / max (latent widths)",
                         "fitted gain per latent width, per axis", "fit RMSE, median (action units)",
                         "missed (demonstration: first missed goal, closest)"],
                        (row(name, summary) for name, summary in results["runs"].items())),
        "",
        "Runs (the run wall time is from its files' times: dataset, training, decoder refit and evaluations, on a "
        "machine shared with other jobs):",
        "",
        *(run_line(name, summary) for name, summary in results["runs"].items()),
        "",
        "Per demonstration: `RUN/goals/metrics.json`; the first demonstration's latents, fit and execution: "
        "`RUN/goals/goals.png` (where a run's figures are kept: `results/README.md`). Method: "
        "`demos/segmentation.py` (dynamic programming over segments, K_p diagonal and shared, saturated steps fitted "
        "by the clipped law).",
    ]


if __name__ == "__main__":
    main()
