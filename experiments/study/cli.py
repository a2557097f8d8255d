"""The command ``python -m experiments.study``: plan the runs, run and evaluate each one not yet in results.json,
add the evaluations that a run lacks, write the results and the reports after each run, and draw the comparisons'
side-by-side latent maps."""

import json
import sys
from collections.abc import Callable
from pathlib import Path

from data_gen.datamodule import data_dt
from data_gen.registry import env_settings
from eval.protocol import SPLITS, checked_seeds, split
from experiments.seeds import ROOT, finished_run, protocol_record, training_precision
from experiments.study.plan import (
    BASE_AXIS,
    OBSERVED_SEED,
    VARIANTS,
    full_transition,
    planned_runs,
    run_key,
    shared_variant,
    variant_args,
)
from experiments.study.report import (
    HEADLINE_MD,
    RESULTS_JSON,
    RESULTS_MD,
    has_named_runs,
    latent_maps_figure,
    latent_maps_path,
    matches_axes,
    write,
    write_reports,
)
from experiments.study.runs import (
    add_base_angle_fold,
    evaluate_control_frame_pearson,
    evaluate_coupling,
    evaluate_observability,
    evaluate_p_on_action_axes,
    run_study_seed,
)
from experiments.study.verdicts import COMPARISONS, Comparison
from nvae.errors import OneLineArgumentParser, exit_on_user_error


def progress_line(key: str, run: dict) -> str:
    """One line on a finished run: time, worst |r|, smoothness, P, PI and oracle success."""
    return (f"{key}: {(run['wall_seconds'] + run['evaluation_seconds']) / 60:.1f} min, worst |r| "
            f"{min(run['pearson']):.3f}, smoothness {run['local_smoothness']:.3f}, P {run['success_rate']:.0%}, "
            f"PI {run['pi']['success_rate']:.0%}, oracle {run['oracle']['success_rate']:.0%}")


def requested_rows(comparisons: list[Comparison], variants: list[str] | None) -> set[tuple[str, str]]:
    """``(environment, variant)`` of each row of ``comparisons`` that ``variants`` (``--variants``)
    names, the variant being the claim variant whose runs a row shares (:func:`shared_variant`)."""
    return {(env, shared_variant(env, variant)) for comparison in comparisons
            for env, named in comparison.variants.items() for variant in named if variant in (variants or [])}


def add_precision(summary: dict, key: str, out: Path) -> None:
    """Add the training precision (:func:`experiments.seeds.training_precision`) to the run ``key``
    of ``summary`` where it lacks it (a run recorded before the field was) and its run directory
    is here, and write the results."""
    run = summary["runs"][key]
    if "precision" not in run and (out / run["run_dir"] / "config.yaml").is_file():
        run["precision"] = training_precision(out / run["run_dir"])
        write(summary, out)


def add_evaluation(summary: dict, key: str, out: Path, field: str, label: str,
                   evaluate: Callable[[dict, Path], dict], progress: str) -> None:
    """Add ``field`` to the run ``key`` of ``summary`` where it lacks it, by ``evaluate(run, out)``
    (which returns the run with it) on the run's checkpoints, and write the results; runs/ is not
    committed, so a run made on another machine is evaluated there, and is said to be."""
    run = summary["runs"][key]
    if field in run:
        return
    if (out / run["run_dir"] / "checkpoints").is_dir():
        print(f"{progress} {key}: {label} ...", flush=True)
        summary["runs"][key] = evaluate(run, out)
        write(summary, out)
    else:
        print(f"{progress} {key}: {label} not measured, its checkpoints are not in {out / 'runs'}", flush=True)


@exit_on_user_error
def main(argv: list[str] | None = None) -> dict:
    """Make the planned runs not yet in results.json as :mod:`experiments.study` says, or, with
    ``--report``, only rebuild the reports; returns the results, as results.json holds them."""
    description = sys.modules[__package__].__doc__.splitlines()[0]  # the package's docstring, the study's
    parser = OneLineArgumentParser(prog="python -m experiments.study", description=description)
    parser.add_argument("--envs", nargs="+", default=list(VARIANTS), metavar="NAME",
                        help=f"environments (default: all, {' '.join(VARIANTS)})")
    parser.add_argument("--split", choices=SPLITS, default="development",
                        help="seeds and control pairs of the held-out protocol, configs/protocol/splits.yaml "
                             "(default: development)")
    parser.add_argument("--seeds", type=int, nargs="+", default=None, help="seeds (default: the split's)")
    parser.add_argument("--variants", nargs="+", default=None, metavar="NAME",
                        help="variants to run, the claims' or the comparisons' named ones (default: every claim "
                             "variant of each environment, no named one)")
    parser.add_argument("--out", type=Path, default=None,
                        help="results directory (default: results/study, results/study_report for the report split)")
    parser.add_argument("--report", action="store_true",
                        help=f"only rebuild {RESULTS_MD} and {HEADLINE_MD} (and, for results/study, the README's "
                             f"copy of it) from {RESULTS_JSON}")
    args, train_args = parser.parse_known_args(argv)
    chosen = split(args.split)
    plan = planned_runs(args.envs, args.variants, list(checked_seeds(chosen, args.seeds)))
    observed = requested_rows([c for c in COMPARISONS if c.observability], args.variants)
    action_axes = requested_rows([c for c in COMPARISONS if matches_axes(c)], args.variants)
    out = (args.out or ROOT / "results" / ("study" if chosen.name == "development" else "study_report")).resolve()
    out.mkdir(parents=True, exist_ok=True)
    path = out / RESULTS_JSON
    summary = json.loads(path.read_text()) if path.exists() else {"runs": {}}
    if chosen.name == "report":
        summary["protocol"] = protocol_record(chosen)
    if args.report:
        write_reports(summary, out)
        return summary
    for count, (env, variant, seed) in enumerate(plan, 1):
        key, arguments = run_key(env, variant, seed), [*variant_args(env, variant), *train_args]
        done = finished_run(summary["runs"], key, arguments, path, remedy=f"write to another --out than {out}",
                            dt=data_dt(env), settings=env_settings(env))
        if done is not None:
            print(f"[{count}/{len(plan)}] {key}: done, skipped", flush=True)
        else:
            print(f"[{count}/{len(plan)}] {key} ...", flush=True)
            summary["runs"][key] = run_study_seed(env, variant, seed, out, arguments, chosen.control_seed)
            write(summary, out)
            print(f"[{count}/{len(plan)}] {progress_line(key, summary['runs'][key])}", flush=True)
        add_precision(summary, key, out)
        if (env, variant) in action_axes:
            add_evaluation(summary, key, out, "p_actions", "P on the axes matched to the actions",
                           evaluate_p_on_action_axes, f"[{count}/{len(plan)}]")
        if (summary["runs"][key].get("control_axes") or {}).get("mode") == "response":
            add_evaluation(summary, key, out, "pearson_control_frame", "|r| in P control's frame",
                           evaluate_control_frame_pearson, f"[{count}/{len(plan)}]")
        if (env, variant) in action_axes and full_transition(arguments):
            add_evaluation(summary, key, out, "coupling", "the learned A, B, C's coupling", evaluate_coupling,
                           f"[{count}/{len(plan)}]")
        if env in BASE_AXIS:
            add_evaluation(summary, key, out, "base_fold", "the base angle's fold", add_base_angle_fold,
                           f"[{count}/{len(plan)}]")
        if (env, variant) in observed and seed == OBSERVED_SEED:
            add_evaluation(summary, key, out, "observability", "observability", evaluate_observability,
                           f"[{count}/{len(plan)}]")
        for comparison in COMPARISONS:
            if env in comparison.variants and has_named_runs(comparison, env, summary["runs"]) and (
                    done is None or not (out / latent_maps_path(comparison, env)).is_file()):
                latent_maps_figure(comparison, env, summary["runs"], out)
    return summary
