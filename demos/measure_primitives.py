"""The measured runs of latent movement primitives: for a trained run, demonstrations recorded of
every kind, their DMPs fitted, changed and executed from pixels, and one table over all runs.

    python -m demos.measure_primitives --run RUN_DIR [--demos 10] [--demo-seed 1] [--seed 0]
        [--kinds goals circle figure8] [--out results/demos/primitives]

RUN_DIR is a run directory of ``python train.py fit``; its best checkpoint is used (as
:mod:`demos.measure`). For each kind, ``--demos`` demonstrations are recorded with the default
expert into ``OUT/cache-demos-ENV-KIND-eN-sS/`` (reused when there; not committed), then
:func:`demos.primitives.run_primitives` writes ``metrics.json``, ``paths.png``, ``decoded.png``
and ``reproduction.gif`` to ``OUT/ENV-seedS/KIND/``. ``OUT/results.json`` keeps one entry per run
and kind (a finished one is not redone), with the machine, the training record and the time of
each step; ``OUT/results.md`` is the table over all of them, against the issue's targets:
discrete joint-space nMSE ≤ ``NMSE_TARGET`` and the changed goal reached on ≥ ``GOAL_TARGET``.
"""

import argparse
import json
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from benchmarks.machine import machine, write_results
from controllers.latent import latent_width_of_frames
from demos.experts import CURVES
from demos.measure import ROOT, best_checkpoint, run_record, shown
from demos.primitives import run_primitives, write_outputs
from demos.record import KINDS, expert_settings, read_demonstrations, record_demonstrations
from eval.common import load_model_and_env, validation_episodes

NMSE_TARGET = 0.05  # discrete primitives: joint-space nMSE of the reproduction
GOAL_TARGET = 0.9  # discrete primitives: changed goals reached
DEFAULT_OUT = ROOT / "results" / "demos" / "primitives"


def demonstration_steps(kind: str) -> int:
    """Steps of a recorded demonstration: 3 via-points of the expert's most steps each, or two periods."""
    expert = expert_settings(kind)
    return 3 * expert["max_steps"] if kind == "goals" else round(2 * expert["period"])


def measure_kind(model, env, data_hparams: dict, kind: str, args: argparse.Namespace, out: Path) -> dict:
    """Record (or reuse) the demonstrations of ``kind``, run the primitives, write their outputs
    under ``out/KIND``; returns the entry of ``results.json``."""
    cache = args.out / f"cache-demos-{data_hparams['env']}-{kind}-e{args.demos}-s{args.demo_seed}"
    tick = time.perf_counter()
    if not (cache / "meta.json").exists():
        record_demonstrations(data_hparams["env"], kind, args.demos, demonstration_steps(kind), args.demo_seed, cache,
                              goals=3, image_size=data_hparams["image_size"], camera=data_hparams.get("camera"))
    record_seconds = time.perf_counter() - tick
    data, meta, truth = read_demonstrations(cache)
    tick = time.perf_counter()
    width = latent_width_of_frames(model, validation_episodes(env, data_hparams).pixels.flatten(0, 1).numpy())
    metrics = run_primitives(model, env, data, truth, width, seed=args.seed)
    runs = metrics.pop("_runs")
    metrics = {"demos_path": shown(cache), **metrics}
    write_outputs(metrics, runs, model, env, out / kind)
    return {"kind": kind, "primitive": metrics["primitive"], "demonstrations": metrics["demonstrations"],
            "steps": meta["steps"], "demo_seed": args.demo_seed, "seed": args.seed, "kp": metrics["kp"],
            "kd": metrics["kd"], "amplitude": metrics["amplitude"], "tempo": metrics["tempo"],
            "tolerance": metrics["tolerance"], "summary": metrics["summary"],
            "within_nmse_target": sum(r["reproduction"]["joint"] <= NMSE_TARGET for r in metrics["per_demo"]),
            "files": shown(out / kind),
            "seconds": {"record": round(record_seconds, 1), "primitives": round(time.perf_counter() - tick, 1)}}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, required=True, help="run directory of train.py (.../nvae/version_N)")
    parser.add_argument("--demos", type=int, default=10, help="demonstrations per kind (default: 10)")
    parser.add_argument("--demo-seed", type=int, default=1, help="seed of the demonstrations (default: 1)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the changed goals (default: 0)")
    parser.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS), help="demonstration kinds")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    results_path = args.out / "results.json"
    results = json.loads(results_path.read_text()) if results_path.exists() else {"runs": {}}
    checkpoint = best_checkpoint(args.run)
    model, env, data_hparams = load_model_and_env(checkpoint)
    training = run_record(args.run)
    name = f"{data_hparams['env']}-seed{training['seed_everything']}"
    for kind in args.kinds:
        key = f"{name}/{kind}"
        if key in results["runs"]:
            print(f"{key}: done, skipped")
            continue
        entry = measure_kind(model, env, data_hparams, kind, args, args.out / name)
        results["runs"][key] = {"machine": machine(), "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                                "command": "python -m demos.measure_primitives " + " ".join(
                                    sys.argv[1:] if argv is None else argv),
                                "training": training, "checkpoint": checkpoint.name, **entry}
        write_results(args.out, "results", results, table(results))
    return results


def table(results: dict) -> list[str]:
    """The lines of ``results.md``, from ``results`` alone."""
    def nmse(part: dict | None, space: str) -> str:
        return f"{part[space]['median']:.3f} ({part[space]['max']:.3f})" if part and space in part else "-"

    lines = ["# Latent movement primitives from demonstrations, executed from pixels (issue 37, part 3)", "",
             f"Targets: discrete primitives reproduced with joint-space nMSE <= {NMSE_TARGET} and a changed goal "
             f"reached on >= {GOAL_TARGET:.0%}. Each cell: median (max) over the demonstrations; nMSE = squared error "
             "over the target's variance about its mean (`demos.dmp.normalised_mse`). Latent: the executed latents "
             "against the target path; joint: the true state against the demonstration (stretched for the tempo, "
             "scaled about the curve's centre for a rhythmic amplitude).", "",
             "| run | kind | demos | fit, latent | reproduced, latent | reproduced, joint | within target | "
             "changed goal reached | amplitude, latent | tempo, latent | tempo, joint | period error |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for key, run in results["runs"].items():
        s, n = run["summary"], run["demonstrations"]
        goal = f"{s['goal']['reached_rate']:.0%}" if "goal" in s else "-"
        period = f"{s['period']['relative_error_mean']:.1%}" if "period" in s else "-"
        within = f"{run['within_nmse_target']} of {n}" if run["kind"] not in CURVES else "-"
        lines.append(f"| {key.rsplit('/', 1)[0]} | {run['kind']} | {n} | {nmse(s['fit'], 'latent')} | "
                     f"{nmse(s['reproduction'], 'latent')} | {nmse(s['reproduction'], 'joint')} | {within} | {goal} | "
                     f"{nmse(s.get('amplitude'), 'latent')} | {nmse(s.get('tempo'), 'latent')} | "
                     f"{nmse(s.get('tempo'), 'joint')} | {period} |")
    lines += ["", "Runs (training: precision, steps, wall time from the run's file times; here: seconds to record "
              "and to fit and execute):", ""]
    for key, run in results["runs"].items():
        t = run["training"]
        lines.append(f"- {key}: `{run['command']}`, {run['machine']}, {run['date']}; trained in {t['precision']}, "
                     f"{t['max_steps']} steps, seed {t['seed_everything']}, {t['wall_minutes']} min; record "
                     f"{run['seconds']['record']} s, primitives {run['seconds']['primitives']} s; Kp {run['kp']:g}, "
                     f"Kd {run['kd']:g} per latent width, amplitude x{run['amplitude']:g}, tempo x{run['tempo']:.3g}; "
                     f"figures `{run['files']}`.")
    return lines


if __name__ == "__main__":
    main()
