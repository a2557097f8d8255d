"""The study's reports, rebuilt from results.json alone: RESULTS.md (the claims table, every run, each comparison's
table with its side-by-side latent maps, the final-error distributions, the base-angle bins, the variants and the
verdict rules), HEADLINE.md (one short row per claim) and the README's copy of the headline table."""

import inspect
import json
import statistics
from collections.abc import Callable
from pathlib import Path

import numpy as np
from PIL import Image

from eval.common import error_text, save_figure
from eval.tables import markdown_table
from experiments.seeds import ROOT, machine_marks, protocol_text, ran_on
from experiments.study.plan import (
    MATCHED,
    OBSERVABILITY_FIGURE,
    OBSERVED_SEED,
    PI_FIGURES,
    VARIANTS,
    named_variants,
    shared_variant,
)
from experiments.study.verdicts import (
    CHOSEN_REMEDIES,
    CLAIMS,
    COMPARISONS,
    NUMBERS,
    REMEDIES,
    REMEDY_TARGET_TEXT,
    THRESHOLDS,
    Claim,
    Comparison,
    Number,
    Verdict,
    claim_runs,
    overall_verdict,
    protocol_differences,
    target_text,
)
from nvae.errors import UserError
from nvae.figures import error_cdf_figure, side_by_side_figure

RESULTS_JSON, RESULTS_MD, HEADLINE_MD = "results.json", "RESULTS.md", "HEADLINE.md"
README = ROOT / "README.md"
README_RESULTS = ROOT / "results" / "study"  # the development split's results, beside the report's in the README
README_REPORT_RESULTS = ROOT / "results" / "study_report"  # the report split's, which the README headlines
HEADLINE_BEGIN, HEADLINE_END = "<!-- headline:begin -->", "<!-- headline:end -->"  # its markers there
# How the control numbers' unit, the latent width, is set: said beside every table of control numbers.
WIDTH_DISCLOSURE = (
    "P and PI act on the latent error in latent workspace widths, w = 2√3 σ of the latent means of 256 states that "
    "the simulator samples uniformly in the state box and renders (`controllers.latent.latent_width`): a use of "
    "the simulator that a robot without one would replace by its own frames (`latent_width_of_frames`).")
# A decoder Jacobian says which latent directions the image shows only where the decoder draws the robot: an
# observability number stands for the model only where its decoder's held-out reconstruction gain reaches this.
OBSERVING_DECODER_GAIN = 0.5


def escaped(cells: list[str]) -> list[str]:
    """The cells of a table row with each ``|`` inside them (as in \\|r\\|) escaped, to stay in their cell."""
    return [c.replace("|", "\\|") for c in cells]


def formatted(value: float | None, kind: str, unit: str) -> str:
    """A number as the tables show it: ``0.997``, ``98%``, ``8.4 mm`` / ``0.125 rad``; n/a for None."""
    if value is None:
        return "n/a"
    return error_text(value, unit) if kind == "error" else f"{value:.0%}" if kind == "percent" else f"{value:.3f}"


def seed_cell(values: list[float | None], kind: str, unit: str, spread: bool = True) -> str:
    """``v0, v1, v2 (mean ± sd)``: each seed's value, and over seeds their mean and sample
    standard deviation (left out for fewer than two measured seeds, or without ``spread``); n/a
    where no seed has the value."""
    measured = [v for v in values if v is not None]
    text = ", ".join(formatted(v, kind, unit) for v in values) if measured else "n/a"
    if spread and len(measured) >= 2:
        mean, sd = statistics.mean(measured), statistics.stdev(measured)
        text += f" ({formatted(mean, kind, unit)} ± {formatted(sd, kind, unit)})"
    return text


def seed_values(label: str, values: list[float | None], kind: str, unit: str, spread: bool = True) -> str:
    """``LABEL: v0, v1, v2 (mean ± sd)``, see :func:`seed_cell`."""
    return f"{label}: {seed_cell(values, kind, unit, spread)}"


def number_lines(number: Number, runs: list[dict], spread: bool = True) -> list[str]:
    """The lines of one number of a claim's row over its runs (one line per true axis for a
    per-axis number); without ``spread``, each seed's value alone."""
    unit = runs[0]["state_unit"]
    values = [number.value(r) for r in runs]
    if not number.per_axis:
        return [seed_values(number.label, values, number.kind, unit, spread)]
    return [seed_values(f"{number.label} {name}", [v[i] for v in values], number.kind, unit, spread)
            for i, name in enumerate(runs[0]["state_names"])]


def links(runs: list[dict], source: str) -> str:
    """Links to one figure of each run, labelled by seed."""
    return " ".join(f"[{r['seed']}]({r['figures'][source]})" for r in runs if source in r["figures"])


def variant_name(variant: str, by_variant: dict[str, list[dict]]) -> str:
    """``VARIANT, `` before a variant's numbers where its claim has several variants, else ''."""
    return f"{variant}, " if len(by_variant) > 1 else ""


def protocol_cell(by_variant: dict[str, list[dict]]) -> str:
    """The protocol differences of a claim's variants, read off each variant's first run (``none``
    for a run of the study's protocol); n/a where no variant has run."""
    lines = []
    for variant, chosen in by_variant.items():
        if chosen:
            differences = protocol_differences(chosen[0])
            lines.append(f"{variant_name(variant, by_variant)}{'; '.join(differences) or 'none'}")
    return "<br>".join(lines) or "n/a"


def claim_numbers(by_variant: dict[str, list[dict]], keys: tuple[str, ...], spread: bool = True) -> str:
    """The numbers cell of a claim: for each variant that has run, its seeds, then one line per
    number of ``keys`` (:data:`NUMBERS`) over them (see :func:`number_lines`); n/a where none has run."""
    lines = []
    for variant, chosen in by_variant.items():
        if not chosen:
            continue
        seed_list = ", ".join(str(r["seed"]) for r in chosen)
        lines.append(f"*{variant_name(variant, by_variant)}{'seed' if len(chosen) == 1 else 'seeds'} {seed_list}:*")
        lines += [line for key in keys for line in number_lines(NUMBERS[key], chosen, spread)]
    return "<br>".join(lines) or "n/a"


def claim_row(claim: Claim, runs: dict[str, dict]) -> list[str]:
    """The claims table's row of one claim: its numbers per variant and seed, verdict, reason, figures."""
    by_variant = claim_runs(claim, runs)
    verdict = claim.verdict(by_variant)
    figures = [f"{variant_name(variant, by_variant)}latent map {links(chosen, 'latent_map/latent_map.png')}; "
               f"P {links(chosen, 'control/trajectories.png')}; PI {links(chosen, PI_FIGURES[0][0])}"
               for variant, chosen in by_variant.items() if chosen]
    return escaped([claim.env, claim.claim, claim_numbers(by_variant, claim.numbers), f"**{verdict.verdict}**",
                    verdict.reason, protocol_cell(by_variant), "<br>".join(figures) or "n/a"])


def run_order(run: dict) -> tuple:
    """Sort key of a run: the study's order of environments and variants (the claims', then the
    named ones), then the seed."""
    envs = list(VARIANTS)
    env_index = envs.index(run["env"]) if run["env"] in envs else len(envs)
    variants = [*VARIANTS.get(run["env"], {}), *named_variants().get(run["env"], {})]
    variant_index = variants.index(run["variant"]) if run["variant"] in variants else len(variants)
    return env_index, run["env"], variant_index, run["variant"], run["seed"]


def run_row(run: dict, machine_mark: str) -> list[str]:
    """The runs table's row of one run, its wall time followed by ``machine_mark``."""
    unit, pi, oracle = run["state_unit"], run["pi"], run["oracle"]
    minutes = (run["wall_seconds"] + run["evaluation_seconds"]) / 60
    figures = " ".join(f"[{label}]({run['figures'][source]})" for label, source in (
        ("map", "latent_map/latent_map.png"), ("reconstructions", "latent_map/reconstructions.png"),
        ("P", "control/trajectories.png"), ("PI", PI_FIGURES[0][0])) if source in run["figures"])
    cells = [
        run["env"], run["variant"], str(run["seed"]), f"{run['dt']:g} s" if "dt" in run else "n/a",
        f"{minutes:.1f} min ({run['wall_seconds'] / 60:.1f} in train.py){machine_mark}",
        run["finished"], str(run["optimizer_steps"]), ", ".join(f"{p:.3f}" for p in run["pearson"]),
        f"{run['r2']:.3f}", f"{run['local_smoothness']:.3f}", f"{run['reconstruction_gain']:.3f}",
        formatted(run.get("prediction_gain"), "ratio", ""),
        *(f"{c['success_rate']:.0%}, {error_text(c['final_error_median'], unit)}, "
          f"{error_text(c['steady_state_error'], unit)}" for c in (run, pi)),
        f"{oracle['kind']}: {oracle['success_rate']:.0%}, {error_text(oracle['final_error_median'], unit)}",
        figures,
    ]
    return escaped(cells)


def bins_table(run: dict) -> list[str]:
    """Lines of the base-angle table of one run: each bin's range, states, smoothness and |r|."""
    bins, names = run["base_bins"], run["state_names"]

    def row(b: int, count: int) -> list[str]:
        low, high = (np.degrees(bins["edges"][b + i]) for i in (0, 1))
        return escaped([f"{low:.0f} to {high:.0f}", str(count), formatted(bins["smoothness"][b], "ratio", ""),
                        *(formatted(r, "ratio", "") for r in bins["pearson"][b])])

    lines = [f"{run['env']}/{run['variant']}, seed {run['seed']}:", "",
             *markdown_table([f"{bins['axis']} (°)", "states", "smoothness", *(f"\\|r\\| {n}" for n in names)],
                             (row(b, count) for b, count in enumerate(bins["counts"])))]
    fold = run.get("base_fold")
    if fold is not None:
        lines += ["", f"Best \\|r\\| of a latent axis with {fold['axis']}: {fold['abs_r']:.2f}; "
                      f"with \\|{fold['axis']}\\| (mirrored angles put together): {fold['abs_r_magnitude']:.2f}."]
    return lines + [""]


def comparison_rows(comparison: Comparison, env: str, runs: dict[str, dict]) -> dict[str, list[dict]]:
    """``{variant: its runs in seed order}`` of one environment of a comparison, every variant of
    it (an empty list where none has run); a row that shares a claim variant has that one's runs."""
    return {variant: sorted((r for r in runs.values()
                             if r["env"] == env and r["variant"] == shared_variant(env, variant)),
                            key=lambda r: r["seed"]) for variant in comparison.variants[env]}


def axes_text(run: dict) -> str:
    """The latent axis of each action in a run's P control: ``model's``, the matched one with its
    sign and |r|, ``fx ← −x1 (|r| 0.99)``, or the response mixing (:func:`response_text`) and the
    latent map's |r| per axis read in its frame (``pearson_control_frame``), then those matched to
    the actions where measured (``actions: fx ← −x1 (|r| 0.62)``)."""
    axes = run.get("control_axes") or {"mode": "model"}
    text = {"matched": matching_text, "response": response_text}.get(axes["mode"], lambda _: "model's")(axes)
    if run.get("pearson_control_frame") is not None:
        text += "; |r| in its frame " + ", ".join(f"{name} {r:.3f}" for name, r in
                                                  zip(run["state_names"], run["pearson_control_frame"]))
    return text if "p_actions" not in run else f"{text}; actions: {matching_text(run['p_actions']['axes'])}"


def response_text(axes: dict) -> str:
    """The mixing of a record of :func:`controllers.axes.control_axes` for ``"response"``, each
    action's row, ``fx ← +0.96 x0 −0.04 x1 (condition 2.1)``."""
    rows = ", ".join(f"{a['action']} ← " + " ".join(f"{'+' if w >= 0 else '−'}{abs(w):.2f} x{d}"
                                                   for d, w in enumerate(a["mixing"])) for a in axes["per_action"])
    return f"the inverse of the response to the actions: {rows} (condition {axes['condition']:.2g})"


def matching_text(axes: dict) -> str:
    """Each action's latent axis, sign and |r| in a record of :func:`eval.control.control_axes`."""
    return ", ".join(f"{a['action']} ← {'+' if a['sign'] > 0 else '−'}x{a['latent_axis']} (|r| {abs(a['r']):.2f})"
                     for a in axes["per_action"])


def observability_text(runs: list[dict]) -> str:
    """Full-rank share and median condition number of the decoder Jacobian of the run of seed
    :data:`OBSERVED_SEED`, with a link to its figure; n/a where not measured."""
    run = next((r for r in runs if r["seed"] == OBSERVED_SEED and "observability" in r), None)
    if run is None:
        return "n/a"
    numbers, condition = run["observability"], run["observability"]["condition_median"]
    figure = run["figures"].get(OBSERVABILITY_FIGURE[0])
    text = (f"full rank {numbers['full_rank_fraction']:.0%}, median condition "
            f"{'n/a' if condition is None else f'{condition:.3g}'}"
            + ("" if figure is None else f" ([figure]({figure}))"))
    gain = run.get("reconstruction_gain")
    if gain is None or gain < OBSERVING_DECODER_GAIN:
        text += (f"; the decoder's held-out reconstruction gain, {'n/a' if gain is None else f'{gain:.3f}'}, is under "
                 f"{OBSERVING_DECODER_GAIN}: it cannot support a conclusion on observability")
    return text


def arguments_text(env: str, variant: str, comparison: Comparison) -> str:
    """A row's ``train.py fit`` arguments, or the claim variant whose runs it shares."""
    named = comparison.variants[env][variant]
    if isinstance(named, str):
        given = VARIANTS[env][named]
        return f"the claim's `{named}` runs" + (f" (`{' '.join(given)}`)" if given else "")
    return f"`{' '.join(named)}`"


def matches_axes(comparison: Comparison) -> bool:
    """Whether a variant of the comparison controls on other axes than the model's own
    (``--eval_axes``: matched axes or the response's inverse; then its table shows each run's
    axes, and the study measures P on the axes matched to the actions beside)."""
    return any(MATCHED[0] in named for variants in comparison.variants.values() for named in variants.values()
               if not isinstance(named, str))


def comparison_row(comparison: Comparison, env: str, variant: str, chosen: list[dict]) -> list[str]:
    """The row of one variant of one environment in a comparison's table."""
    unit = chosen[0]["state_unit"] if chosen else ""
    numbers = [seed_cell([NUMBERS[key].value(r) for r in chosen], NUMBERS[key].kind, unit)
               for key in comparison.numbers]
    axes = (["<br>".join(f"seed {r['seed']}: {axes_text(r)}" for r in chosen) or "n/a"]
            if matches_axes(comparison) else [])
    observed = [observability_text(chosen)] if comparison.observability else []
    figures = (f"latent map {links(chosen, 'latent_map/latent_map.png')}; P {links(chosen, 'control/trajectories.png')}"
               if chosen else "n/a")
    return escaped([env, f"`{variant}`", comparison.labels[variant], arguments_text(env, variant, comparison),
                    ", ".join(str(r["seed"]) for r in chosen) or "not yet run", *numbers, *axes, *observed, figures])


def latent_maps_path(comparison: Comparison, env: str) -> str:
    """Where the side-by-side latent maps of one environment of a comparison are, under OUT (named
    by the first word of its title: ``figures/remedies-fetch_latent_maps.png``)."""
    return f"figures/{comparison.title.split()[0].lower()}-{env}_latent_maps.png"


def has_named_runs(comparison: Comparison, env: str, runs: dict[str, dict]) -> bool:
    """Whether a row of ``env`` that has runs of its own (not a claim variant's) has run: then the
    side-by-side latent maps are drawn and linked."""
    return any(chosen for variant, chosen in comparison_rows(comparison, env, runs).items()
               if not isinstance(comparison.variants[env][variant], str))


def latent_maps_figure(comparison: Comparison, env: str, runs: dict[str, dict], out: Path) -> Path | None:
    """One latent map per row of a comparison, two to a row, each of its lowest seed (the saved
    ``latent_map.png`` of the run, from ``OUT/figures``), into :func:`latent_maps_path`; None
    (and no file) where no row has one."""
    images, source = {}, "latent_map/latent_map.png"
    for variant, chosen in comparison_rows(comparison, env, runs).items():
        run = next((r for r in chosen if (out / r["figures"].get(source, "missing")).is_file()), None)
        if run is not None:
            label = f"{comparison.labels[variant]}, seed {run['seed']}"
            images[label] = np.asarray(Image.open(out / run["figures"][source]))
    if not images:
        return None
    path = out / latent_maps_path(comparison, env)
    save_figure(side_by_side_figure(images, f"{env}: latent map of each model", width=4.5, columns=2), path)
    return path


def comparison_verdicts(comparison: Comparison, runs: dict[str, dict]) -> dict[str, Verdict]:
    """``{env: verdict}`` of a comparison that tests a claim, each environment's by its rule."""
    return {env: comparison.verdict(comparison_rows(comparison, env, runs)) for env in comparison.variants}


def comparison_section(comparison: Comparison, runs: dict[str, dict]) -> list[str]:
    """The lines of a comparison in RESULTS.md: what it compares, the command, the table (each
    seed's numbers, then mean ± sd), the side-by-side latent maps and, where it tests a claim, the
    verdict per environment and over all of them."""
    envs = list(comparison.variants)
    names = list(dict.fromkeys(v for variants in comparison.variants.values() for v in variants))
    extra = [*(["control axes (per seed)"] if matches_axes(comparison) else []),
             *([f"observability (seed {OBSERVED_SEED})"] if comparison.observability else [])]
    lines = [f"## {comparison.title}", "", comparison.about, "",
             f"`python -m experiments.study --envs {' '.join(envs)} --variants {' '.join(names)}`", "",
             *markdown_table(escaped(["environment", "variant", "model", "arguments", "seeds",
                                      *(NUMBERS[key].label for key in comparison.numbers), *extra,
                                      "figures (by seed)"]),
                             (comparison_row(comparison, env, variant, chosen) for env in envs
                              for variant, chosen in comparison_rows(comparison, env, runs).items()))]
    drawn = [env for env in envs if has_named_runs(comparison, env, runs)]
    if drawn:
        lines += ["", "Latent maps side by side (each row's lowest seed): "
                  + ", ".join(f"[{env}]({latent_maps_path(comparison, env)})" for env in drawn) + "."]
    if comparison.verdict is not None:
        verdicts = comparison_verdicts(comparison, runs)
        overall = overall_verdict(verdicts)
        lines += ["", f"Verdict on the claim that {comparison.claim}:", "",
                  *(f"- {env}: **{v.verdict}**: {v.reason}" for env, v in verdicts.items()),
                  f"- over {', '.join(envs)}: **{overall.verdict}**"]
    return lines + [""]


def first_paragraph(function: Callable) -> str:
    """The first paragraph of a function's docstring, on one line."""
    return " ".join(inspect.getdoc(function).split("\n\n")[0].split())


def final_error_groups(runs: dict[str, dict]) -> dict[tuple[str, str], list[dict]]:
    """The runs that record each episode's final error (P, PI and the oracle on the same pairs),
    by environment and variant, in the order of the runs table."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for run in sorted(runs.values(), key=run_order):
        if run.get("final_errors") and (run.get("oracle") or {}).get("final_errors"):
            groups.setdefault((run["env"], run["variant"]), []).append(run)
    return groups


def final_errors_path(env: str, variant: str) -> str:
    """Where, under the results directory, the final-error distribution of a row is drawn."""
    return f"figures/{env}-{variant}_final_errors_cdf.png"


def final_errors_figure(env: str, variant: str, chosen: list[dict], out: Path) -> Path:
    """The distribution of final errors of P, PI (where recorded) and the oracle over the runs
    ``chosen``, their episodes pooled (:func:`nvae.figures.error_cdf_figure`), into
    :func:`final_errors_path`."""
    curves = {"P from pixels": [e for r in chosen for e in r["final_errors"]]}
    if all((r.get("pi") or {}).get("final_errors") for r in chosen):
        curves["PI from pixels"] = [e for r in chosen for e in r["pi"]["final_errors"]]
    curves["oracle (true state)"] = [e for r in chosen for e in r["oracle"]["final_errors"]]
    seeds = ", ".join(str(r["seed"]) for r in chosen)
    path = out / final_errors_path(env, variant)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(error_cdf_figure(curves, chosen[0]["tolerance"], chosen[0]["state_unit"],
                                 f"{env} {variant}, seeds {seeds}: final errors"), path)
    return path


def final_errors_lines(runs: dict[str, dict]) -> list[str]:
    """The section that links each row's distribution of final errors."""
    groups = final_error_groups(runs)
    if not groups:
        return []
    lines = ["## Final errors", "",
             "Each row's final distance to the goal over its episodes, all seeds pooled: the share of episodes that "
             "end within e of the goal, against e, for P and PI from pixels and for the oracle on the same start/goal "
             "pairs (recorded by runs from the held-out protocol on).", ""]
    for (env, variant), chosen in groups.items():
        episodes = sum(len(r["final_errors"]) for r in chosen)
        lines.append(f"- {env} `{variant}`, seeds {', '.join(str(r['seed']) for r in chosen)} ({episodes} episodes of "
                     f"P): [distribution]({final_errors_path(env, variant)})")
    return lines + [""]


def markdown(summary: dict) -> str:
    """RESULTS.md from the runs of results.json alone (the same JSON gives the same bytes): where
    and when, the claims table, every run, the base-angle bins, the variants and the verdict rules."""
    runs = summary["runs"]
    ordered = sorted(runs.values(), key=run_order)
    if ordered:
        minutes = sum(r["wall_seconds"] + r["evaluation_seconds"] for r in ordered) / 60
        where, marks = machine_marks(ordered)
        when = (f"Measured on {where}. {len(ordered)} runs finished between {min(r['finished'] for r in ordered)} "
                f"and {max(r['finished'] for r in ordered)} ({minutes:.0f} min in all).")
    else:
        when, marks = "No run has finished yet.", {}
    lines = [
        "# The study, reproduced with numbers",
        "",
        "Every claim of *On the Limitations of Proportional Control from Pixels via Physical Latent Spaces*, tested "
        "on its robot over seeds by `python -m experiments.study`; this file is rebuilt from `results.json` alone by "
        "`python -m experiments.study --report` and never edited by hand.",
        "",
        when + " A run's wall time is `python train.py fit` from an empty dataset cache to its printed summary "
        "(dataset, training, decoder refit, latent map, P control) plus the PI and oracle evaluation.",
        "",
        *([protocol_text(summary).strip(), ""] if summary.get("protocol") else []),
        "## Claims",
        "",
        WIDTH_DISCLOSURE,
        "",
        *markdown_table(["environment", "the study's claim", "numbers (each seed, then mean ± sd)", "verdict", "why",
                         "protocol, where it differs from the study's", "figures (by seed)"],
                        (claim_row(claim, runs) for claim in CLAIMS)),
        "",
        "## Runs",
        "",
        "P, PI and oracle: success, median final error and steady-state error (mean error over the last 10% of the "
        "horizon) on the same start/goal pairs; the oracle drives the true state (resolved motion rate control on "
        f"the arms, PI on the state elsewhere). Reconstruction and prediction gain: the latent map's held-out "
        "frames decoded from their latent means, and frames decoded from the transition's one-step prediction, "
        "each against the mean frame (eval.latent_map; n/a for a model without a transition). "
        f"{WIDTH_DISCLOSURE}",
        "",
        *markdown_table(["environment", "variant", "seed", "Δt", "wall time", "finished", "steps", "\\|r\\| per axis",
                         "affine R²", "smoothness", "reconstruction gain", "prediction gain", "P", "PI", "oracle", "figures"],
                        (run_row(r, marks[ran_on(r)]) for r in ordered)),
        "",
    ]
    lines += [line for comparison in COMPARISONS for line in comparison_section(comparison, runs)]
    lines += final_errors_lines(runs)
    binned = [r for r in ordered if "base_bins" in r]
    if binned:
        lines += ["## Smoothness and |r| by base angle", "",
                  "Held-out states of the latent map in bins of the base angle; a bin's smoothness is the mean "
                  "neighbour overlap of its states (neighbours among all states), its |r| that of its states alone.",
                  "", *(line for r in binned for line in bins_table(r))]
    lines += ["## Variants", "", "`train.py fit` arguments after `configs/envs/ENV.yaml` (then those given to the "
              "command, listed per run in results.json):", ""]
    plain = [env for env, variants in VARIANTS.items() if variants == {"default": []}]
    lines += [f"- {env} `{variant}`: " + (f"`{' '.join(args)}`" if args else "none")
              for env, variants in VARIANTS.items() if env not in plain for variant, args in variants.items()]
    lines += [f"- {', '.join(plain)}: `default`, none", "",
              "Named variants, run only when `--variants` names them:", ""]
    for comparison in COMPARISONS:
        for variant in dict.fromkeys(v for variants in comparison.variants.values() for v in variants):
            given = {env: variants[variant] for env, variants in comparison.variants.items() if variant in variants}
            shared = [f"{env} `{named}`" for env, named in given.items() if isinstance(named, str)]
            text = (f"the runs of {', '.join(shared)}" if shared else
                    ", ".join(dict.fromkeys(f"`{' '.join(named)}`" for named in given.values())))
            lines.append(f"- {', '.join(given)} `{variant}` ({comparison.title}): {text}")
    lines += ["", "## Verdict rules", "",
              "A verdict is *reproduced* where the claim's test holds on every seed, *not reproduced* where it holds "
              "on none, *mixed* in between, and *not yet run* without results. Thresholds:", ""]
    lines += [f"- `{t.name}` = {t.value:g}: {t.reason}." for t in THRESHOLDS]
    lines += ["", "Rules:", ""] + [f"- {c.env}: {first_paragraph(c.verdict)}" for c in CLAIMS]
    lines += [f"- {c.title}, per environment: {first_paragraph(c.verdict)} Over environments: "
              f"{first_paragraph(overall_verdict)}" for c in COMPARISONS if c.verdict is not None]
    return "\n".join(lines) + "\n"


def headline_numbers(claim: Claim) -> tuple[str, ...]:
    """The keys of :data:`NUMBERS` that the headline table shows for a claim: the claim's own,
    per-axis |r| given as the worst axis's, then P success where the claim has none."""
    return tuple(dict.fromkeys(["worst |r|" if key == "|r|" else key for key in claim.numbers] + ["P"]))


HEADLINE_COLUMNS = ("environment", "the study's claim", "verdict", "why", "key numbers (each seed)",
                    "protocol, where it differs from the study's")  # of HEADLINE.md and the README's table


def headline(summary: dict) -> str:
    """HEADLINE.md from the runs of results.json alone (the same JSON gives the same bytes): the
    machines and dates, one row per claim (its verdict, the rule's reason and each seed's
    :func:`headline_numbers`, formatted as in RESULTS.md) and the verdict of each comparison that
    tests a claim, linking to the RESULTS.md beside it. (The README's table is
    :func:`readme_headline`, of both splits.)"""
    runs = summary["runs"]
    ordered = sorted(runs.values(), key=run_order)
    results = RESULTS_MD
    when = "No run has finished yet."
    if ordered:
        machines = list(machine_marks(ordered)[1])
        when = (f"{len(ordered)} runs, finished between {min(r['finished'] for r in ordered)} and "
                f"{max(r['finished'] for r in ordered)}, on {'; '.join(machines)}.")
    lines = [
        f"Written by `python -m experiments.study --report` from `results.json` alone, never by hand; each seed's "
        f"numbers with their mean ± sd, every run with its wall time and figures, and the verdict rules are in "
        f"[{RESULTS_MD}]({results}). {when}",
        "",
        *([protocol_text(summary).strip(), ""] if summary.get("protocol") else []),
    ]

    def row(claim: Claim) -> list[str]:
        by_variant = claim_runs(claim, runs)
        verdict = claim.verdict(by_variant)
        return escaped([claim.env, claim.claim, f"**{verdict.verdict}**", verdict.reason,
                        claim_numbers(by_variant, headline_numbers(claim), spread=False), protocol_cell(by_variant)])

    lines += markdown_table(HEADLINE_COLUMNS, map(row, CLAIMS))
    for comparison in (c for c in COMPARISONS if c.verdict is not None):
        overall = overall_verdict(comparison_verdicts(comparison, runs))
        lines += ["", f"{comparison.title} ([table]({results}#{comparison.title.lower().replace(' ', '-')})), "
                      f"on the claim that {comparison.claim}: **{overall.verdict}** ({overall.reason})."]
    return "\n".join(lines) + "\n"


def split_runs_text(summary: dict | None, name: str) -> str:
    """``N NAME runs, finished between ... and ..., on MACHINES`` (or that none has run)."""
    ordered = sorted((summary or {}).get("runs", {}).values(), key=run_order)
    if not ordered:
        return f"no {name} run has finished yet"
    machines = "; ".join(machine_marks(ordered)[1])
    return (f"{len(ordered)} {name} runs, finished between {min(r['finished'] for r in ordered)} and "
            f"{max(r['finished'] for r in ordered)}, on {machines}")


def readme_headline(development: dict, report: dict | None) -> str:
    """The README's headline table, from the two splits' results.json alone: for each claim, its
    verdict, the rule's reason and each seed's :func:`headline_numbers` on the report seeds of the
    held-out protocol (on which no setting was chosen) above those on the development seeds (on
    which the settings were chosen), so that the difference shows what the tuning was worth; then
    the verdict of each comparison that tests a claim, on both. Links point from the README."""
    report = report or {"runs": {}}
    dev_md = f"{README_RESULTS.relative_to(README.parent).as_posix()}/{RESULTS_MD}"
    report_md = f"{README_REPORT_RESULTS.relative_to(README.parent).as_posix()}/{RESULTS_MD}"
    splits = (("report", report["runs"]), ("development", development["runs"]))
    lines = [
        f"Written by `python -m experiments.study --report` (either split) from the two splits' `results.json` "
        f"alone, never by hand: {split_runs_text(report, 'report')}; {split_runs_text(development, 'development')}. "
        f"Each seed's numbers with their mean ± sd, every run with its wall time and figures, and the verdict rules: "
        f"[report seeds]({report_md}), [development seeds]({dev_md}). {WIDTH_DISCLOSURE}",
        "",
        *([protocol_text(report).strip(), ""] if report.get("protocol") else []),
    ]

    def row(claim: Claim) -> list[str]:
        by_split = {name: claim_runs(claim, runs) for name, runs in splits}
        verdicts = {name: claim.verdict(by_variant) for name, by_variant in by_split.items()}
        numbers = [f"**{name}** {claim_numbers(by_variant, headline_numbers(claim), spread=False)}"
                   for name, by_variant in by_split.items()]
        return escaped([claim.env, claim.claim, "<br>".join(f"{name}: **{v.verdict}**" for name, v in verdicts.items()),
                        "<br>".join(f"{name}: {v.reason}" for name, v in verdicts.items()), "<br>".join(numbers),
                        protocol_cell(by_split["development"])])

    lines += markdown_table(HEADLINE_COLUMNS, map(row, CLAIMS))
    for comparison in (c for c in COMPARISONS if c.verdict is not None):
        overall = {name: overall_verdict(comparison_verdicts(comparison, runs)) for name, runs in splits}
        anchor = comparison.title.lower().replace(" ", "-")
        lines += ["", f"{comparison.title} ([report]({report_md}#{anchor}), [development]({dev_md}#{anchor})), on the "
                      f"claim that {comparison.claim}: "
                      + "; ".join(f"{name} seeds **{v.verdict}** ({v.reason})" for name, v in overall.items()) + "."]
    return "\n".join(lines + ["", *remedies_headline(splits, report_md, dev_md)]) + "\n"


def remedies_headline(splits: tuple[tuple[str, dict], ...], report_md: str, dev_md: str) -> list[str]:
    """The README's table of the remedies: for each robot of :data:`CHOSEN_REMEDIES`, the row
    chosen on the development seeds, what it changes, on how many seeds of each split it meets the
    target (:func:`target_text`) with each seed's worst |r| and P, and its side-by-side latent maps."""
    anchor = REMEDIES.title.lower().replace(" ", "-")
    figures = README_RESULTS.relative_to(README.parent).as_posix()

    def row(env: str, variant: str) -> list[str]:
        by_split = {name: {variant: comparison_rows(REMEDIES, env, runs)[variant]} for name, runs in splits}
        cells = [f"**{target_text(chosen[variant])}**<br>{claim_numbers(chosen, ('worst |r|', 'P'), False)}"
                 for chosen in by_split.values()]
        return escaped([env, f"`{variant}`: {REMEDIES.labels[variant]}", *cells,
                        f"[latent maps]({figures}/{latent_maps_path(REMEDIES, env)})"])

    return [f"{REMEDIES.title} ([report]({report_md}#{anchor}), [development]({dev_md}#{anchor}), one factor per row "
            f"there): the row of each that was chosen on the development seeds, run unchanged on the report seeds. "
            f"Target: {REMEDY_TARGET_TEXT} on every seed.", "",
            *markdown_table(["robot", "remedy", *(f"{name} seeds" for name, _ in splits), "figures"],
                            (row(env, variant) for env, variant in CHOSEN_REMEDIES.items()))]


def readme_block() -> str:
    """:func:`readme_headline` of the results.json files of both splits, as they are on disk."""
    def read(out: Path) -> dict | None:
        path = out / RESULTS_JSON
        return json.loads(path.read_text()) if path.is_file() else None

    return readme_headline(read(README_RESULTS) or {"runs": {}}, read(README_REPORT_RESULTS))


def embedded(text: str, block: str) -> str:
    """``text`` (the README) with what lies between its headline markers replaced by ``block``."""
    if text.count(HEADLINE_BEGIN) != 1 or text.count(HEADLINE_END) != 1 or text.index(HEADLINE_BEGIN) > text.index(
            HEADLINE_END):
        raise UserError(f"{README} needs one line {HEADLINE_BEGIN} and, after it, one line {HEADLINE_END}, "
                        "between which the headline table is written")
    before, rest = text.split(HEADLINE_BEGIN)
    return f"{before}{HEADLINE_BEGIN}\n{block}{HEADLINE_END}{rest.split(HEADLINE_END)[1]}"


def embedded_block(text: str) -> str:
    """What lies between the headline markers of ``text`` (the README), as :func:`embedded` writes it."""
    return text.split(HEADLINE_BEGIN)[1].split(HEADLINE_END)[0].removeprefix("\n")


def write_reports(summary: dict, out: Path) -> None:
    """RESULTS.md and HEADLINE.md from ``summary``, the final-error distributions
    (:func:`final_errors_figure`), and, where ``out`` is either split's results
    (:data:`README_RESULTS`, :data:`README_REPORT_RESULTS`), the README's headline table
    (:func:`readme_block`: both splits, as written)."""
    (out / RESULTS_MD).write_text(markdown(summary))
    (out / HEADLINE_MD).write_text(headline(summary))
    for (env, variant), chosen in final_error_groups(summary["runs"]).items():
        final_errors_figure(env, variant, chosen, out)
    if out.resolve() in (README_RESULTS.resolve(), README_REPORT_RESULTS.resolve()) and README.is_file():
        README.write_text(embedded(README.read_text(), readme_block()))


def write(summary: dict, out: Path) -> None:
    """Write results.json, then the reports rebuilt from the written JSON (:func:`write_reports`)."""
    text = json.dumps(summary, indent=2) + "\n"
    (out / RESULTS_JSON).write_text(text)
    write_reports(json.loads(text), out)
