"""One environment's training recipe over several seeds, end to end and timed, resumably.

    python -m experiments.seeds --env reacher2 [--split development|report] [--seeds 0 1 2]
        [--variant NAME] [--out DIR] [TRAIN_ARGS ...]   # e.g. --model.transition fixed
    python -m experiments.seeds --env reacher2 --report   # rebuild results.md from results.json

For each seed S this runs, in a fresh process and with an empty dataset cache,

    python train.py fit --data.env ENV --seed_everything S --data.seed S --eval_seed C \
        --data.root DIR/cache-S TRAIN_ARGS

(so the environment's settings of ``configs/envs/ENV.yaml`` apply, and TRAIN_ARGS override
them). A variant named in the ``seeds`` block of ``configs/study/variants.yaml`` (the study's
variants file: :func:`seeds_variants`) puts its arguments before TRAIN_ARGS; any other name labels
TRAIN_ARGS alone, for a trial not yet worth naming. The runner measures the wall time from start
to the final printed summary (dataset generation, training and evaluation included), and collects
the latent-map and control metrics that ``train.py`` wrote and the validation curves of its
TensorBoard logs. Each run is written to ``DIR/results.json`` (keyed by variant and seed) and
``DIR/results.md`` as soon as it ends, with the machine and date; a run already in
``results.json`` is not run again (unless the environment's Δt or the settings of its
``configs/envs`` file changed since), so an interrupted experiment continues where it stopped.
Each seed's latent map is copied to ``DIR/figures`` and linked from its row (its reconstructions
and control figures stay in its run directory, ``DIR/runs``). Runs are sequential, so each has
the whole machine. DIR defaults to ``results/ENV_seeds`` (``results/ENV_seeds_report`` for the
report split).

``--split`` picks the seeds and the control evaluation's seed C of the held-out protocol
(:mod:`eval.protocol`, ``configs/protocol/splits.yaml``): the development seeds (the default),
on which settings are chosen, or the report seeds, on which none is.
"""

import argparse
import json
import math
import resource
import shutil
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import yaml

from benchmarks.machine import machine
from data_gen.datamodule import data_dt
from data_gen.registry import env_settings, file_name
from eval.common import error_text
from eval.latent_map import control_frame_pearson
from eval.protocol import SPLITS, Split, checked_seeds, split
from eval.tables import markdown_table
from eval.variants import VARIANTS_FILE, variant_block
from models import best_checkpoint
from models.decoder_refit import DRAWING_RECORD_KEY, RECORD_KEY
from models.transition_refit import RECORD_KEY as TRANSITION_RECORD_KEY
from nvae.errors import UserError, exit_on_user_error

ROOT = Path(__file__).resolve().parents[1]
CONTROLLABLE = 0.9  # P-control success of the validation rollouts (models.callbacks.ControlLogger)
CURVES = ("val/control_success", "val/pearson_min", "val/reconstruction_gain", "val/drawing_reconstruction_gain",
          "val/prediction_gain", "val/action_agreement", "val/action_own_r_min", "val/action_axes_margin",
          "val/axes_realigned")
FIGURES = [  # (file under the run's eval/, name after the run's prefix in DIR/figures), as the study links them
    ("latent_map/latent_map.png", "latent_map.png"), ("latent_map/reconstructions.png", "reconstructions.png"),
    ("control/trajectories.png", "trajectories.png"),
]  # not the error curves (control/errors.png): no table links them
MAP_FIGURE = FIGURES[:1]  # what this runner's table links of each run (the rest stays in its run directory)


def seeds_variants(env: str, path: Path = VARIANTS_FILE) -> dict[str, list[str]]:
    """The named variants of this runner on ``env``: ``{name: train.py arguments}`` of its entry in
    the ``seeds`` block of ``path`` (none where it has no entry).

    Raises:
        ValueError: a variant whose arguments are not a list of strings.
    """
    return variant_block("seeds", env, path=path)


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


def controllable_label(result: dict) -> str:
    """``step K (N frames)`` from which validation P control stayed at :data:`CONTROLLABLE` or
    above, or ``not reached``."""
    step = result["controllable_from_step"]
    return "not reached" if step is None else f"step {step} ({step * result['frames_per_step']:,})"


def frames_per_step(run_dir: Path) -> int:
    """Frames encoded per optimiser step of a run, B × (L + 1), from its saved config."""
    data = yaml.safe_load((run_dir / "config.yaml").read_text())["data"]
    return int(data["batch_size"]) * (int(data["seq_len"]) + 1)


def from_root(path: Path) -> Path:
    """``path`` relative to the repository root where it lies inside it (``train.py`` runs there),
    so that logs show no machine's directories."""
    return path.relative_to(ROOT) if path.is_relative_to(ROOT) else path


def figure_prefix(name: str, seed: int) -> str:
    """The name of a run's figures in DIR/figures: ``NAME-seedS_latent_map.png``, ..."""
    return f"{name}-seed{seed}"


def copy_figures(eval_dir: Path, figures: list[tuple[str, str]], out: Path, prefix: str) -> dict[str, str]:
    """Copy each ``(source, name)`` of ``figures`` from ``eval_dir/source`` to
    ``out/figures/PREFIX_name``; returns ``{source: path relative to out}``."""
    (out / "figures").mkdir(parents=True, exist_ok=True)
    copied = {}
    for source, name in figures:
        target = Path("figures") / f"{prefix}_{name}"
        shutil.copy(eval_dir / source, out / target)
        copied[source] = target.as_posix()
    return copied


def finished_run(runs: dict, key: str, train_args: list[str], path: Path,
                 remedy: str = "name these arguments with another --variant", dt: float | None = None,
                 settings: dict | None = None) -> dict | None:
    """The run ``key`` of ``runs`` (as read from ``path``) if it has finished, else None. A run
    recorded at another Δt than ``dt``, the environment's now (its step changed since), or with
    other environment settings than ``settings`` (:func:`env_settings` now; its
    ``configs/envs`` file changed since) counts as not finished: it is run again and replaces the
    record. A record made before either was recorded is taken as it is.

    Raises:
        SystemExit: it finished with other training arguments than ``train_args`` (the message
            ends with ``remedy``).
    """
    done = runs.get(key)
    if done is not None and done["train_args"] != train_args:
        raise SystemExit(f"error: {key} in {path} was run with {done['train_args']}, not {train_args}; {remedy}")
    if done is not None and dt is not None and not math.isclose(done.get("dt", dt), dt):
        print(f"{key} in {path} was recorded at Δt = {done['dt']:g} s, the environment now steps {dt:g} s: "
              "running it again", flush=True)
        return None
    if done is not None and "env_settings" in done and done["env_settings"] != settings:
        print(f"{key} in {path} was run with other settings of its environment than configs/envs has now: "
              "running it again", flush=True)
        return None
    return done


def training_precision(run_dir: Path) -> str:
    """The ``--trainer.precision`` the run in ``run_dir`` trained with, from its config.yaml."""
    return yaml.safe_load((run_dir / "config.yaml").read_text())["trainer"]["precision"]


def children_cpu_seconds() -> float:
    """User and system CPU seconds of this process's finished children so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def stage_records(run_dir: Path) -> dict[str, dict | None]:
    """The records of the stages after fit in a run's best checkpoint (:mod:`models.decoder_refit`,
    :mod:`models.transition_refit`: what was kept and the validation gains of both), by stage:
    ``decoder_refit``, ``drawing_decoder`` and ``transition_refit``, each None where the stage
    did not run."""
    import torch

    checkpoint = torch.load(best_checkpoint(run_dir), map_location="cpu", weights_only=True)
    return {key: checkpoint.get(key) for key in (RECORD_KEY, DRAWING_RECORD_KEY, TRANSITION_RECORD_KEY)}


def final_errors(metrics: dict) -> list[float]:
    """Each episode's final error ‖s_T − s_goal‖₂ of an ``eval.control`` summary, to 6 digits,
    for the distribution of final errors."""
    return [round(e["final_error"], 6) for e in metrics["per_episode"]]


def run_seed(env: str, seed: int, out: Path, name: str, train_args: list[str], control_seed: int = 0,
             figures: list[tuple[str, str]] = FIGURES) -> dict:
    """Run ``train.py`` for one seed from an empty dataset cache, its control evaluated on the
    start/goal pairs of ``control_seed``, and copy its ``figures`` to ``out/figures``; return its
    timing and metrics."""
    out.mkdir(parents=True, exist_ok=True)
    cache = out / f"cache-{name}-{seed}"
    shutil.rmtree(cache, ignore_errors=True)
    logs = out / "runs" / name
    run_dir = logs / f"seed{seed}" / "version_0"
    shutil.rmtree(run_dir.parent, ignore_errors=True)
    command = [
        sys.executable, "train.py", "fit",
        "--data.env", env,
        "--seed_everything", str(seed),
        "--data.seed", str(seed),
        "--eval_seed", str(control_seed),
        "--data.root", str(from_root(cache)),
        "--trainer.logger.init_args.save_dir", str(from_root(logs)),
        "--trainer.logger.init_args.name", f"seed{seed}",
        "--trainer.enable_progress_bar", "false",
        *train_args,
    ]
    log = out / f"{name}-seed{seed}.log"
    settings = env_settings(env)  # as the run reads them, before it starts
    start, cpu_start = time.perf_counter(), children_cpu_seconds()
    with log.open("w") as stream:
        subprocess.run(command, cwd=ROOT, stdout=stream, stderr=subprocess.STDOUT, check=True)
    seconds, cpu_seconds = time.perf_counter() - start, children_cpu_seconds() - cpu_start
    shutil.rmtree(cache, ignore_errors=True)  # hundreds of MB; the seed regenerates it
    figures = copy_figures(run_dir / "eval", figures, out, figure_prefix(name, seed))
    latent_map = json.loads((run_dir / "eval" / "latent_map" / "metrics.json").read_text())
    control = json.loads((run_dir / "eval" / "control" / "metrics.json").read_text())
    curves = {tag: scalar_curve(run_dir, tag) for tag in CURVES}
    steps = max((step for curve in curves.values() for step, _ in curve), default=-1) + 1
    coefficients = {k: (scalar_curve(run_dir, f"diag/{k}") or [(None, None)])[-1][1] for k in "ABC"}
    return {
        "variant": name,
        "seed": seed,
        "train_args": train_args,
        "env_settings": settings,
        "wall_seconds": round(seconds, 1),
        "cpu_seconds": round(cpu_seconds, 1),  # of train.py and its workers: ≈ cores × wall on an idle machine
        "machine": machine(),
        "precision": training_precision(run_dir),
        "optimizer_steps": steps,
        "frames_per_step": frames_per_step(run_dir),
        "state_names": latent_map["state_names"],
        "pearson": latent_map["pearson"],
        "pearson_control_frame": control_frame_pearson(run_dir / "eval" / "latent_map", control),
        "r2": latent_map["r2"],
        "local_smoothness": latent_map["local_smoothness"],
        "reconstruction_gain": latent_map["reconstruction_gain"],
        "prediction_gain": latent_map["prediction_gain"],
        "posterior_correlation": latent_map.get("posterior_correlation"),
        "success_rate": control["success_rate"],
        "control_seed": control["seed"],
        "success_by_tolerance": control["success_by_tolerance"],
        "success_per_axis_by_tolerance": control["success_per_axis_by_tolerance"],
        "final_errors": final_errors(control),
        **stage_records(run_dir),
        "final_error_median": control["final_error_median"],
        "steady_state_error": control["steady_state_error"],
        "final_bias": control["final_bias"],
        "ee_final_error_median_m": control.get("ee_final_error_median"),
        "control_axes": control.get("axes"),
        "action_agreement": control.get("action_agreement"),  # on the model's own axes (controllers.axes)
        "episodes": control["episodes"],
        "tolerance": control["tolerance_m"],
        "dt": control["dt"],
        "final_coefficients": coefficients,
        "curves": curves,
        "controllable_from_step": controllable_from(curves["val/control_success"], CONTROLLABLE),
        "first_controllable_step": first_step_at_least(curves["val/control_success"], CONTROLLABLE),
        "run_dir": str(run_dir.relative_to(out)),
        "figures": figures,
        "finished": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }


def ran_on(run: dict) -> str:
    """The machine a run trained on, in words, with its ``--trainer.precision`` (runs recorded
    before it was kept say so)."""
    precision = f"{run['precision']} precision" if run.get("precision") else "precision not recorded"
    return f"{run['machine']}, {precision}"


def machine_marks(runs: list[dict]) -> tuple[str, dict[str, str]]:
    """The machines (:func:`ran_on`) the runs ran on, in words, and the mark each run's wall time
    carries: none where there is one, else ``" [i]"``, the machine's number in order of first
    finish."""
    used = list(dict.fromkeys(ran_on(r) for r in sorted(runs, key=lambda r: r["finished"])))
    if len(used) == 1:
        return used[0], {used[0]: ""}
    words = "; ".join(f"[{i}] {name}" for i, name in enumerate(used, 1))
    return f"{words} (each wall time marked with its machine)", {name: f" [{i}]" for i, name in enumerate(used, 1)}


def refit_stages(run: dict) -> str:
    """Each stage after fit of a run (:func:`stage_records`), in order, with the validation gains
    it chose between (reconstruction for the decoders, one-step prediction for the transition)
    and what it kept, and its wall time where recorded: "refit 0.849 vs trained −0.023: refit kept
    (41 s)"."""
    stages = []
    for key, name, own, other in ((DRAWING_RECORD_KEY, "drawing", "val_reconstruction_gain_drawing",
                                   "val_reconstruction_gain_trained"),
                                  (RECORD_KEY, "refit", "val_reconstruction_gain_refit", "val_reconstruction_gain_before"),
                                  (TRANSITION_RECORD_KEY, "transition refit", "val_prediction_gain_refit",
                                   "val_prediction_gain_before")):
        record = run.get(key)
        if record and record.get("method") == "solve":
            name = "solved refit"
        if record:  # a refit recorded before "kept" existed always kept the refit decoder, its gain as "after"
            gain = record.get(own, record.get("val_reconstruction_gain_after"))
            took = f" ({record['seconds']:.0f} s)" if "seconds" in record else ""  # none in a record from before stages were timed
            stages.append(f"{name} {gain:.3f} vs trained {record[other]:.3f}: {record.get('kept', name)} kept{took}")
    return "; ".join(stages) or "none recorded"


def table(runs: list[dict], unit: str, marks: dict[str, str]) -> str:
    """The Markdown table of runs: one row per (variant, seed), each wall time followed by its
    machine's mark in ``marks`` (:func:`machine_marks`)."""
    def row(r: dict) -> list[object]:
        error = error_text(r["final_error_median"], unit)
        if r.get("ee_final_error_median_m") is not None:
            error += f" (end effector {r['ee_final_error_median_m'] * 1000:.1f} mm)"
        prediction = "n/a" if r["prediction_gain"] is None else f"{r['prediction_gain']:.3f}"
        return [r["variant"], r["seed"], f"{r['wall_seconds'] / 60:.1f} min{marks[ran_on(r)]}", r["optimizer_steps"],
                controllable_label(r), *(f"{p:.3f}" for p in r["pearson"]), f"{r['r2']:.3f}",
                f"{r['local_smoothness']:.3f}", f"{r['reconstruction_gain']:.3f}", refit_stages(r), prediction,
                f"{r['success_rate']:.0%} of {r['episodes']}", error, map_link(r)]

    header = ["variant", "seed", "wall time", "steps", "P-controllable from (frames)",
              *(f"\\|r\\| {n}" for n in runs[0]["state_names"]), "affine R²", "smoothness", "reconstruction gain",
              "stages after fit (validation gains)", "prediction gain", "P-control success", "median final error", "latent map"]
    return "\n".join(markdown_table(header, map(row, runs)))


def map_link(run: dict) -> str:
    """The Markdown link to a run's latent map under DIR/figures ('n/a' where none was kept)."""
    path = run.get("figures", {}).get(MAP_FIGURE[0][0])
    return "n/a" if path is None else f"[map]({path})"


def markdown(summary: dict) -> str:
    """``results.md``: where, when and how, then the table and the variants' arguments."""
    runs = sorted(summary["runs"].values(), key=lambda r: (r["variant"], r["seed"]))
    minutes = sum(r["wall_seconds"] for r in runs) / 60
    variants, named = {r["variant"]: r["train_args"] for r in runs}, seeds_variants(summary["env"])

    def command(name: str, args: list[str]) -> str:
        block = named.get(name)
        if block is None or args[:len(block)] != block:
            return f"`{' '.join(['python -m experiments.seeds --env', summary['env'], '--variant', name, *args])}`"
        line = ' '.join(['python -m experiments.seeds --env', summary['env'], '--variant', name, *args[len(block):]])
        return f"`{line}` (its arguments in `configs/study/variants.yaml`: `{' '.join(block)}`)"

    arguments = "\n".join(f"- `{name}`: {command(name, args)}" for name, args in variants.items())
    where, marks = machine_marks(runs)
    return (
        f"# {summary['env']}: the recipe of `configs/envs/{file_name(summary['env'])}.yaml` over seeds\n\n"
        f"Measured on {where}, runs finished between {min(r['finished'] for r in runs)} and "
        f"{max(r['finished'] for r in runs)} ({minutes:.0f} min in all). Each wall time is `python train.py fit` "
        f"from an empty dataset cache to the printed summary: dataset, training and evaluation.\n\n"
        f"{protocol_text(summary)}"
        f"{table(runs, summary['state_unit'], marks)}\n\n"
        f"Variants (append `--seeds ...`):\n{arguments}\n\n"
        f"P-controllable from: the first validation step from which the P-control success of the validation rollouts "
        f"(`val/control_success` of `models.callbacks.ControlLogger`) stayed at {CONTROLLABLE:.0%} or above at every "
        f"later validation, and the frames encoded until then (steps × B × (L + 1)). P-control success: 50 random "
        f"start/goal pairs from pixels, Kp = 8 per latent width, tolerance 5% of the largest side of the state box. "
        f"Smoothness: k-nearest-neighbour overlap (k = 10) of held-out latents and states. Reconstruction and "
        f"prediction gain: `nvae.metrics.reconstruction_gain` of held-out frames (1: drawn exactly, 0: no better "
        f"than the mean frame).\n"
    )


def results_folder(env: str, chosen: Split) -> str:
    """The default results folder under results/ of an environment's runs in a split."""
    return f"{file_name(env)}_seeds" + ("_report" if chosen.name == "report" else "")


def protocol_record(chosen: Split) -> dict:
    """What a results file of the report split records of the protocol it was run under."""
    return {"split": chosen.name, "seeds": list(chosen.seeds), "control_seed": chosen.control_seed}


def protocol_text(summary: dict) -> str:
    """The sentence on the held-out protocol of a results file of the report split ('' for the
    development split's, which predate the field)."""
    protocol = summary.get("protocol")
    if protocol is None:
        return ""
    return (f"Report split of the held-out protocol (`configs/protocol/splits.yaml`): seeds {protocol['seeds']}, "
            f"on which no setting was chosen, and control start/goal pairs drawn from seed {protocol['control_seed']}, which "
            "neither the development runs nor the training-time control check use.\n\n")


def write(summary: dict, out: Path) -> None:
    (out / "results.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "results.md").write_text(markdown(summary))


@exit_on_user_error
def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="pointmass", help="environment name (default: pointmass)")
    parser.add_argument("--split", choices=SPLITS, default="development",
                        help="seeds and control pairs of the held-out protocol, configs/protocol/splits.yaml "
                             "(default: development)")
    parser.add_argument("--seeds", type=int, nargs="+", default=None, help="seeds (default: the split's)")
    parser.add_argument("--variant", default="default",
                        help="a named variant of the environment (configs/study/variants.yaml, block seeds), or the "
                             "name of these TRAIN_ARGS in the table (default: default)")
    parser.add_argument("--out", type=Path, default=None,
                        help="results directory (default: results/ENV_seeds, a : in ENV as _; results/ENV_seeds_report "
                             "for the report split)")
    parser.add_argument("--report", action="store_true", help="only rebuild results.md from results.json")
    args, train_args = parser.parse_known_args(argv)
    train_args = [*seeds_variants(args.env).get(args.variant, []), *train_args]
    chosen = split(args.split)
    seeds = checked_seeds(chosen, args.seeds)
    out = (args.out or ROOT / "results" / results_folder(args.env, chosen)).resolve()
    out.mkdir(parents=True, exist_ok=True)
    path = out / "results.json"
    if path.exists():
        summary = json.loads(path.read_text())
    else:
        from data_gen.registry import env_class

        summary = {"env": args.env, "state_unit": env_class(args.env).state_unit, "runs": {}}
    others = sorted({run["control_seed"] for run in summary["runs"].values() if "control_seed" in run}
                    - {chosen.control_seed})
    if others and not args.report:
        raise UserError(f"{path} holds runs evaluated on the control pairs of seed {others}, not those of the "
                        f"{chosen.name} split ({chosen.control_seed}); give this split its own --out")
    if chosen.name == "report":
        summary["protocol"] = protocol_record(chosen)
    for run in summary["runs"].values():  # runs recorded before each run named its machine ran on the file's
        run.setdefault("machine", summary.get("machine"))
    if args.report:
        write(summary, out)
        return summary
    for seed in seeds:
        key = f"{args.variant}/seed{seed}"
        done = finished_run(summary["runs"], key, train_args, path, dt=data_dt(args.env), settings=env_settings(args.env))
        if done is not None:
            print(f"{key}: done ({done['success_rate']:.0%} P success), skipped", flush=True)
            continue
        print(f"{key} ...", flush=True)
        summary["runs"][key] = run_seed(args.env, seed, out, args.variant, train_args, chosen.control_seed, MAP_FIGURE)
        write(summary, out)
        result = summary["runs"][key]
        print(f"{key}: {result['wall_seconds'] / 60:.1f} min, |r| {result['pearson']}, "
              f"reconstruction gain {result['reconstruction_gain']:.3f}, P success {result['success_rate']:.0%}", flush=True)
    return summary


if __name__ == "__main__":
    main()
