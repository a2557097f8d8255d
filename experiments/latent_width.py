"""Does the control's unit need the simulator? P control from pixels of trained runs with the
latent width w set two ways: from states the simulator samples uniformly in the state box and
renders (what every control number of the study uses), and from the frames of the run's
validation episodes alone (the training data's distribution; no state sampled).

    python -m experiments.latent_width --runs RUN_DIR [RUN_DIR ...] [--out results/latent_width]

RUN_DIR is a run directory of ``python train.py fit`` (``.../version_N``); its best checkpoint is
used, with the P evaluation of its own config: ``eval_episodes`` start/goal pairs of
``eval_seed``, ``eval_horizon`` steps, the paper's Kp = 8 per latent width and a tolerance of 5%
of the state box's largest side. Each run is measured once (``OUT/results.json`` keeps one entry
per run directory, a measured one is skipped); ``OUT/results.md`` is the table over all of them with the
machine and the time taken.
"""

import argparse
import json
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import yaml

from benchmarks.machine import machine, write_results
from demos.measure import run_record
from eval.common import error_text, load_model_and_env, validation_episodes
from eval.control import WIDTH_SOURCES, run_control
from eval.tables import markdown_table
from models import best_checkpoint
from nvae.errors import exit_on_user_error

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = ROOT / "results" / "latent_width"


def measure_run(run_dir: Path) -> dict:
    """P control of the run's best checkpoint with each width source on the same pairs: the
    widths, success, median final error, the ratio of the widths and the seconds taken."""
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    checkpoint = best_checkpoint(run_dir)
    model, env, data_hparams = load_model_and_env(checkpoint)
    validation = validation_episodes(env, data_hparams)
    entry = {"checkpoint": checkpoint.name, "training": run_record(run_dir), "episodes": config["eval_episodes"],
             "horizon": config["eval_horizon"], "seed": config["eval_seed"], "width_from": {}}
    try:
        for source in WIDTH_SOURCES:
            tick = time.perf_counter()
            with tempfile.TemporaryDirectory() as out:
                metrics = run_control(model, env, Path(out), controller="p", episodes=config["eval_episodes"],
                                      horizon=config["eval_horizon"], seed=config["eval_seed"], gif=False,
                                      oracle=False, validation=validation, width_from=source)
            entry["width_from"][source] = {
                "latent_width": [round(w, 6) for w in metrics["latent_width"]],
                "success_rate": metrics["success_rate"], "final_error_median": metrics["final_error_median"],
                "seconds": round(time.perf_counter() - tick, 1)}
    finally:
        env.close()
    widths = {s: np.asarray(entry["width_from"][s]["latent_width"]) for s in WIDTH_SOURCES}
    entry["width_ratio"] = [round(float(r), 4) for r in widths["frames"] / widths["states"]]
    entry["state_unit"] = env.state_unit
    return entry


def table(results: dict) -> list[str]:
    """The lines of ``results.md``, from ``results`` alone."""
    lines = ["# The latent width from the simulator's states or from the robot's own frames", "",
             "P control from pixels (Kp = 8 per latent width, the run's own evaluation pairs, horizon and a 5% "
             "tolerance) with the latent width w = 2√3 σ of the latent means set from 256 states the simulator "
             "samples uniformly in the state box and renders (`states`, what the study's control numbers use), or "
             "from the frames of the run's validation episodes alone (`frames`: the training data's distribution, "
             "no state sampled). Written by `python -m experiments.latent_width` from `results.json`.", ""]

    def row(name: str, entry: dict) -> list[str]:
        states, frames = entry["width_from"]["states"], entry["width_from"]["frames"]
        errors = (error_text(source["final_error_median"], entry["state_unit"]) for source in (states, frames))
        return [name, entry["training"]["split"], ", ".join(f"{r:.2f}" for r in entry["width_ratio"]),
                f"{states['success_rate']:.0%} / {frames['success_rate']:.0%}", " / ".join(errors)]

    lines += markdown_table(["run (directory)", "split", "w(frames) / w(states), per axis",
                             "P success: states / frames", "median final error: states / frames"],
                            (row(name, entry) for name, entry in results["runs"].items()))
    lines += ["", "Runs:", ""]
    for name, entry in results["runs"].items():
        t = entry["training"]
        seconds = ", ".join(f"{s} {entry['width_from'][s]['seconds']} s" for s in WIDTH_SOURCES)
        lines.append(f"- {name}: `{entry['command']}`, {entry['machine']}, {entry['date']}; checkpoint "
                     f"`{entry['checkpoint']}` ({t['env']}, {t['precision']}, {t['max_steps']} steps, seed "
                     f"{t['seed_everything']}); {entry['episodes']} pairs of seed {entry['seed']}, {entry['horizon']} "
                     f"steps; {seconds}.")
    return lines


@exit_on_user_error
def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m experiments.latent_width", description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, nargs="+", required=True, help="run directories of train.py fit")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    path = args.out / "results.json"
    results = json.loads(path.read_text()) if path.exists() else {"runs": {}}
    command = "python -m experiments.latent_width " + " ".join(sys.argv[1:] if argv is None else argv)
    for run_dir in args.runs:
        name = run_record(run_dir)["run"]
        if name in results["runs"]:
            print(f"{name}: done, skipped")
            continue
        entry = measure_run(run_dir)
        results["runs"][name] = {"machine": machine(), "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                                 "command": command, **entry}
        print(f"{name}: P {entry['width_from']['states']['success_rate']:.0%} (states) vs "
              f"{entry['width_from']['frames']['success_rate']:.0%} (frames), width ratio {entry['width_ratio']}",
              flush=True)
        write_results(args.out, "results", results, table(results))
    return results


if __name__ == "__main__":
    main()
