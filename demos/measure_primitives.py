"""The measured runs of latent movement primitives and motion harmonics: for a trained run,
demonstrations recorded of every kind, their DMPs fitted, changed and executed from pixels, new
motions synthesised from the harmonics of arc demonstrations, and one table over all runs.

    python -m demos.measure_primitives --run RUN_DIR [--demos 10] [--arc-demos 20] [--pairs 20]
        [--demo-seed 1] [--seed 0] [--kinds goals arc circle figure8] [--out results/demos/primitives]

RUN_DIR is a run directory of ``python train.py fit``; its best checkpoint is used (as
:mod:`demos.measure`). For each kind, ``--demos`` demonstrations are recorded with the default
expert into ``OUT/cache-demos-ENV-KIND-eN-sS/`` (reused when there and recorded by today's expert;
not committed), then
:func:`demos.primitives.run_primitives` writes ``metrics.json``, ``paths.png``, ``decoded.png``
and ``reproduction.gif`` to ``OUT/ENV-seedS/KIND/``. ``OUT/results.json`` keeps one entry per run
and kind (a finished one is not redone, unless its demonstrations' expert differs from today's),
with the machine, the training record and the time of
each step. Then ``--arc-demos`` arc demonstrations are recorded and
:func:`demos.synthesis.run_synthesis` runs ``--pairs`` new start/goal pairs, written to
``OUT/ENV-seedS/harmonics/``. ``OUT/results.md`` is the table over all of them, against the
issue's targets: discrete joint-space nMSE ≤ ``NMSE_TARGET`` and the changed goal reached on ≥
``GOAL_TARGET``; the harmonics' constraints met and their DTW distance beside P control's.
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
from demos.measure import ROOT, SPLIT_ORDER, measured, run_name, run_record, shown, split_of
from demos.primitives import SETTLE, run_primitives, write_outputs
from demos.synthesis import run_synthesis
from demos.synthesis import write_outputs as write_synthesis
from demos.record import KINDS, cached_demonstrations, default_steps, expert_settings, read_demonstrations
from eval.common import load_model_and_env, validation_episodes
from eval.tables import markdown_table
from models import best_checkpoint
from nvae.errors import exit_on_user_error

NMSE_TARGET = 0.05  # discrete primitives: joint-space nMSE of the reproduction
GOAL_TARGET = 0.9  # discrete primitives: changed goals reached
DISCRETE_KINDS = tuple(kind for kind in KINDS if kind not in CURVES)  # the kinds with a changed goal
DEFAULT_OUT = ROOT / "results" / "demos" / "primitives"


def recorded(data_hparams: dict, kind: str, demos: int, seed: int, out: Path) -> tuple[Path, dict, dict, dict, float]:
    """``(path, data, meta, truth, seconds)`` of ``demos`` demonstrations of ``kind`` with the
    default expert, recorded into ``out/cache-demos-ENV-KIND-eN-sS`` unless they are there (by
    that expert)."""
    cache, expert = out / f"cache-demos-{data_hparams['env']}-{kind}-e{demos}-s{seed}", expert_settings(kind)
    tick = time.perf_counter()
    cached_demonstrations(data_hparams["env"], kind, demos, default_steps(kind, expert), seed, cache, expert=expert,
                          image_size=data_hparams["image_size"], camera=data_hparams.get("camera"))
    return (cache, *read_demonstrations(cache), time.perf_counter() - tick)


def measure_kind(model, env, data_hparams: dict, width, kind: str, args: argparse.Namespace, out: Path) -> dict:
    """Record (or reuse) the demonstrations of ``kind``, run the primitives, write their outputs
    under ``out/KIND``; returns the entry of ``results.json``."""
    cache, data, meta, truth, record_seconds = recorded(data_hparams, kind, args.demos, args.demo_seed, args.out)
    tick = time.perf_counter()
    metrics = run_primitives(model, env, data, truth, width, seed=args.seed)
    runs = metrics.pop("_runs")
    metrics = {"demos_path": shown(cache), **metrics}
    write_outputs(metrics, runs, model, env, out / kind)
    return {"kind": kind, "primitive": metrics["primitive"], "demonstrations": metrics["demonstrations"],
            "expert": truth["expert"],
            "steps": meta["steps"], "demo_seed": args.demo_seed, "seed": args.seed, "kp": metrics["kp"],
            "kd": metrics["kd"], "amplitude": metrics["amplitude"], "tempo": metrics["tempo"],
            "tolerance": metrics["tolerance"], **({"settle": metrics["settle"]} if "settle" in metrics else {}),
            "summary": metrics["summary"],
            "within_nmse_target": sum(r["reproduction"]["joint"] <= NMSE_TARGET for r in metrics["per_demo"]),
            "files": shown(out / kind),
            "seconds": {"record": round(record_seconds, 1), "primitives": round(time.perf_counter() - tick, 1)}}


def measure_harmonics(model, env, data_hparams: dict, width, args: argparse.Namespace, out: Path) -> dict:
    """Record (or reuse) ``--arc-demos`` arc demonstrations, synthesise and execute ``--pairs`` new
    pairs, write the outputs under ``out/harmonics``; returns the entry of ``results.json``."""
    cache, data, meta, truth, record_seconds = recorded(data_hparams, "arc", args.arc_demos, args.demo_seed, args.out)
    tick = time.perf_counter()
    metrics = run_synthesis(model, env, data, truth, width, pairs=args.pairs, seed=args.seed)
    runs, harmonics, latents = metrics.pop("_runs"), metrics.pop("_harmonics"), metrics.pop("_latents")
    metrics = {"demos_path": shown(cache), **metrics}
    write_synthesis(metrics, runs, latents, harmonics, env, out / "harmonics")
    return {"kind": "harmonics", "demonstrations": metrics["demonstrations"], "expert": truth["expert"],
            "steps": meta["steps"],
            "harmonics": metrics["harmonics"], "pairs": metrics["pairs"], "demo_seed": args.demo_seed,
            "seed": args.seed, "kp": metrics["kp"], "kd": metrics["kd"], "tolerance": metrics["tolerance"],
            "summary": metrics["summary"], "files": shown(out / "harmonics"),
            "seconds": {"record": round(record_seconds, 1), "synthesis": round(time.perf_counter() - tick, 1)}}


@exit_on_user_error
def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, required=True, help="run directory of train.py (.../nvae/version_N)")
    parser.add_argument("--demos", type=int, default=10, help="demonstrations per primitive kind (default: 10)")
    parser.add_argument("--arc-demos", type=int, default=20, help="arc demonstrations of the harmonics (default: 20)")
    parser.add_argument("--pairs", type=int, default=20, help="new start/goal pairs of the harmonics (default: 20)")
    parser.add_argument("--demo-seed", type=int, default=1, help="seed of the demonstrations (default: 1)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the changed goals and new pairs (default: 0)")
    parser.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS), help="primitive kinds")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    results_path = args.out / "results.json"
    results = json.loads(results_path.read_text()) if results_path.exists() else {"runs": {}}
    checkpoint = best_checkpoint(args.run)
    model, env, data_hparams = load_model_and_env(checkpoint)
    training = run_record(args.run)
    name = run_name(training)
    width = latent_width_of_frames(model, validation_episodes(env, data_hparams).pixels.flatten(0, 1).numpy())
    command = "python -m demos.measure_primitives " + " ".join(sys.argv[1:] if argv is None else argv)
    for kind in [*args.kinds, "harmonics"]:
        key = f"{name}/{kind}"
        settings = {"expert": expert_settings("arc" if kind == "harmonics" else kind),
                    **({"settle": SETTLE} if kind in DISCRETE_KINDS else {})}
        if measured(results, key, training, settings):
            print(f"{key}: done, skipped")
            continue
        entry = (measure_harmonics(model, env, data_hparams, width, args, args.out / name) if kind == "harmonics"
                 else measure_kind(model, env, data_hparams, width, kind, args, args.out / name))
        results["runs"][key] = {"machine": machine(), "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                                "command": command, "training": training, "checkpoint": checkpoint.name, **entry}
        write_results(args.out, "results", results, table(results))
    return results


def discrete_summary(results: dict) -> list[str]:
    """One line per split: the discrete primitives' demonstrations within the nMSE target and the
    lowest rate of changed goals reached, over the runs of that split."""
    lines = []
    for name in SPLIT_ORDER:
        runs = [r for r in results["runs"].values() if split_of(r) == name and r["kind"] not in CURVES
                and r["kind"] != "harmonics"]
        if runs:
            within, count = sum(r["within_nmse_target"] for r in runs), sum(r["demonstrations"] for r in runs)
            lowest = min(r["summary"]["goal"]["reached_rate"] for r in runs if "goal" in r["summary"])
            trained = len({r["training"]["run"] for r in runs})
            lines.append(f"- {name} runs ({trained} trained, discrete kinds): {within} of {count} demonstrations "
                         f"within the nMSE target; changed goal reached on at least {lowest:.0%} per run and kind.")
    return lines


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
             *discrete_summary(results), ""]
    primitives = {k: r for k, r in results["runs"].items() if r["kind"] != "harmonics"}
    harmonics = {k: r for k, r in results["runs"].items() if r["kind"] == "harmonics"}

    def primitive_row(key: str, run: dict) -> list[object]:
        s, n = run["summary"], run["demonstrations"]
        goal = f"{s['goal']['reached_rate']:.0%}" if "goal" in s else "-"
        period = f"{s['period']['relative_error_mean']:.1%}" if "period" in s else "-"
        within = f"{run['within_nmse_target']} of {n}" if run["kind"] not in CURVES else "-"
        return [key.rsplit("/", 1)[0], split_of(run), run["kind"], n, nmse(s["fit"], "latent"),
                nmse(s["reproduction"], "latent"), nmse(s["reproduction"], "joint"), within, goal,
                nmse(s.get("amplitude"), "latent"), nmse(s.get("tempo"), "latent"), nmse(s.get("tempo"), "joint"),
                period]

    def harmonics_row(key: str, run: dict) -> list[object]:
        s = run["summary"]
        h, p = s["harmonics"], s["p_control"]
        return [key.rsplit("/", 1)[0], split_of(run), run["demonstrations"], run["harmonics"], run["pairs"],
                f"{s['constraint_error_widths_max']:.1e}", f"{h['reached_rate']:.0%} / {p['reached_rate']:.0%}",
                f"{h['dtw_expert_median']:.3f} / {p['dtw_expert_median']:.3f}",
                f"{h['dtw_nearest_demo_median']:.3f} / {p['dtw_nearest_demo_median']:.3f}",
                f"{s['closer_to_expert_rate']:.0%}"]

    lines += markdown_table(["run", "split", "kind", "demos", "fit, latent", "reproduced, latent", "reproduced, joint",
                             "within target", "changed goal reached", "amplitude, latent", "tempo, latent",
                             "tempo, joint", "period error"],
                            (primitive_row(key, run) for key, run in primitives.items()))
    lines += ["", "## Motion harmonics (issue 37, part 4)", "",
              "New start/goal pairs drawn as the arc demonstrations' were; the curve from the harmonics that meets "
              "the start and goal latents, tracked from pixels, beside P control to the goal image for as many "
              "steps. DTW: distance of the true-state path to the expert's own arc for the pair, and to the nearest "
              "demonstration (`demos.synthesis`). Cells: medians over the pairs.", ""]
    lines += markdown_table(["run", "split", "demos", "harmonics", "pairs", "constraint error, max (latent widths)",
                             "goal reached: harmonics / P", "DTW to the expert: harmonics / P",
                             "DTW to the nearest demo: harmonics / P", "harmonics closer"],
                            (harmonics_row(key, run) for key, run in harmonics.items()))
    lines += ["", "Runs (training: precision, steps, wall time from the run's file times; here: seconds to record "
              "and to fit and execute):", ""]
    for key, run in results["runs"].items():
        t = run["training"]
        seconds = ", ".join(f"{step} {value} s" for step, value in run["seconds"].items())
        changes = (f", amplitude x{run['amplitude']:g}, tempo x{run['tempo']:.3g}" if "amplitude" in run else "")
        lines.append(f"- {key}: `{run['command']}`, {run['machine']}, {run['date']}; trained in {t['precision']}, "
                     f"{t['max_steps']} steps, seed {t['seed_everything']} (evaluation pairs seed {t.get('eval_seed')}), "
                     f"{t['wall_minutes']} min; {seconds}; "
                     f"Kp {run['kp']:g}, Kd {run['kd']:g} per latent width{changes}; outputs `{run['files']}`.")
    return lines


if __name__ == "__main__":
    main()
