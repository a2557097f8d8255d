"""The end-to-end target over several seeds: `python train.py` from an empty cache, timed.

    python -m experiments.pointmass_seeds --seeds 0 1 2 --out results/pointmass_seeds

For each seed S this runs, in a fresh process and with an empty dataset cache,

    python train.py fit --seed_everything S --data.seed S --data.root OUT/cache-S ...

(the defaults of ``python train.py`` otherwise), measures the wall time from start to the final
printed summary, and collects the latent-map and control metrics that ``train.py`` wrote. It
writes ``OUT/results.json`` and ``OUT/results.md`` (the table in the README), with the machine
they ran on, and copies each seed's latent map and control figures into ``OUT/figures``. Runs are sequential, so each has the whole machine.
"""

import argparse
import json
import shutil
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import torch

from benchmarks.machine import machine

ROOT = Path(__file__).resolve().parents[1]


def run_seed(seed: int, out: Path, extra: list[str]) -> dict:
    """Run ``train.py`` for one seed and return its timing and metrics."""
    out.mkdir(parents=True, exist_ok=True)
    cache = out / f"cache-{seed}"
    shutil.rmtree(cache, ignore_errors=True)
    run_dir = out / "runs" / f"seed{seed}" / "version_0"
    shutil.rmtree(run_dir.parent, ignore_errors=True)
    command = [
        sys.executable, "train.py", "fit",
        "--seed_everything", str(seed),
        "--data.seed", str(seed),
        "--data.root", str(cache),
        "--trainer.logger.init_args.save_dir", str(out / "runs"),
        "--trainer.logger.init_args.name", f"seed{seed}",
        "--trainer.enable_progress_bar", "false",
        *extra,
    ]
    log = out / f"seed{seed}.log"
    start = time.perf_counter()
    with log.open("w") as stream:
        subprocess.run(command, cwd=ROOT, stdout=stream, stderr=subprocess.STDOUT, check=True)
    seconds = time.perf_counter() - start
    figures = out / "figures"
    figures.mkdir(exist_ok=True)
    for part, name in [("latent_map", "latent_map.png"), ("control", "trajectories.png"), ("control", "errors.png")]:
        shutil.copy(run_dir / "eval" / part / name, figures / f"seed{seed}_{name}")
    latent_map = json.loads((run_dir / "eval" / "latent_map" / "metrics.json").read_text())
    control = json.loads((run_dir / "eval" / "control" / "metrics.json").read_text())
    steps = torch.load(sorted((run_dir / "checkpoints").glob("last.ckpt"))[0], weights_only=False)["global_step"]
    curve = scalar_curve(run_dir, "val/control_success")
    return {
        "seed": seed,
        "wall_seconds": round(seconds, 1),
        "optimizer_steps": steps,
        "pearson": latent_map["pearson"],
        "r2": latent_map["r2"],
        "success_rate": control["success_rate"],
        "final_error_median_m": control["final_error_median"],
        "final_error_mean_m": control["final_error_mean"],
        "episodes": control["episodes"],
        "tolerance_m": control["tolerance_m"],
        "gains": control["gains"],
        "control_success_curve": curve,
        "first_controllable_step": first_step_at_least(curve, CONTROLLABLE),
        "controllable_from_step": controllable_from(curve, CONTROLLABLE),
        "run_dir": str(run_dir.relative_to(out)),
    }


FRAMES_PER_STEP = 32 * 11  # frames encoded per step of the default run, B × (L + 1)
CONTROLLABLE = 0.9  # P-control success of the validation rollouts (models.callbacks.ControlLogger)


def scalar_curve(run_dir: Path, tag: str) -> list[tuple[int, float]]:
    """``(step, value)`` of one scalar from a run's TensorBoard event files, in step order."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(run_dir), size_guidance={"scalars": 0}).Reload()
    if tag not in events.Tags()["scalars"]:
        return []
    return [(e.step, round(e.value, 4)) for e in sorted(events.Scalars(tag), key=lambda e: e.step)]


def first_step_at_least(curve: list[tuple[int, float]], threshold: float) -> int | None:
    """The first step of ``curve`` whose value reaches ``threshold`` (None if none does)."""
    return next((step for step, value in curve if value >= threshold), None)


def controllable_from(curve: list[tuple[int, float]], threshold: float) -> int | None:
    """The first step of ``curve`` from which every value reaches ``threshold`` (None if the
    last one does not): where the latent became P-controllable and stayed so."""
    steps = [step for k, (step, _) in enumerate(curve) if all(v >= threshold for _, v in curve[k:])]
    return steps[0] if steps else None


def table(results: list[dict], frames_per_step: int) -> str:
    """The Markdown table of the README."""
    lines = [
        "| seed | wall time | steps | frames encoded | P-controllable from (frames) | \\|r\\| x | \\|r\\| y | affine R² "
        "| P-control success | median final error |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        lines.append(
            f"| {r['seed']} | {r['wall_seconds'] / 60:.1f} min | {r['optimizer_steps']} | "
            f"{r['optimizer_steps'] * frames_per_step:,} | {controllable(r, frames_per_step)} | "
            f"{r['pearson'][0]:.3f} | {r['pearson'][1]:.3f} | "
            f"{r['r2']:.3f} | {r['success_rate']:.0%} of {r['episodes']} | {r['final_error_median_m'] * 1000:.1f} mm |"
        )
    return "\n".join(lines)


def controllable(result: dict, frames_per_step: int) -> str:
    """``step K (N frames)`` from which validation P control stayed at :data:`CONTROLLABLE` or above."""
    step = result.get("controllable_from_step")
    return "not reached" if step is None else f"step {step} ({step * frames_per_step:,})"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "pointmass_seeds")
    parser.add_argument("--batch-frames", type=int, default=FRAMES_PER_STEP, help="frames encoded per step (B × (L+1))")
    parser.add_argument("--render-only", action="store_true", help="rewrite results.md from results.json")
    args, extra = parser.parse_known_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.render_only:
        write_markdown(json.loads((args.out / "results.json").read_text()), args.out, args.batch_frames)
        return
    results = []
    for seed in args.seeds:
        print(f"seed {seed} ...", flush=True)
        results.append(run_seed(seed, args.out.resolve(), extra))
        print(json.dumps(results[-1]), flush=True)
    summary = {
        "machine": machine(),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": "python -m experiments.pointmass_seeds " + " ".join(sys.argv[1:] if argv is None else argv),
        "extra_train_args": extra,
        "results": results,
    }
    (args.out / "results.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_markdown(summary, args.out, args.batch_frames)


def write_markdown(summary: dict, out: Path, frames_per_step: int) -> None:
    """``results.md``: where, when and how, then the table."""
    minutes = sum(r["wall_seconds"] for r in summary["results"]) / 60
    text = (
        f"Measured {summary['date']} on {summary['machine']} ({minutes:.0f} min in all).\n"
        f"Command: `{summary['command']}`\n\n{table(summary['results'], frames_per_step)}\n\n"
        f"P-controllable from: the first validation step from which the P-control success of the "
        f"validation rollouts (`val/control_success` of `models.callbacks.ControlLogger`) stayed at "
        f"{CONTROLLABLE:.0%} or above at every later validation; frames = steps x {frames_per_step}.\n"
    )
    (out / "results.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
