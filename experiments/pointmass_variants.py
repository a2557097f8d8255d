"""Do cheaper training steps still learn? The variants of ``benchmarks.step_variants`` trained on seeds.

    python -m experiments.pointmass_variants [--seeds 0 1 2] [--out results/pointmass_variants]

Each variant that ``train.py`` can run (a change of precision or network widths from the fp32
default, whose own seeds are ``results/pointmass_seeds``)
is trained as the end-to-end target is, by :func:`experiments.seeds.run_seed`:
``python train.py`` with the variant's arguments, an empty dataset cache and a fresh process
per seed, timed from start to the final summary.
Seeds run in the order given, and a variant stops at its first seed under 90% P-control success
(one such seed rules it out as the default; ``--all-seeds`` runs every seed). Writes ``OUT/results.json`` and ``OUT/results.md``.
"""

import argparse
import json
import re
from datetime import datetime, timezone
from pathlib import Path

from benchmarks.machine import machine
from benchmarks.step_variants import TRAINABLE_VARIANTS
from eval.tables import markdown_table
from experiments.seeds import CONTROLLABLE, ROOT, controllable_label, run_seed


def slug(name: str) -> str:
    """A directory name for a variant."""
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")


def main(argv: list[str] | None = None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "pointmass_variants")
    parser.add_argument("--variants", nargs="+", default=None,
                        help="variant names (default: every one train.py can run but the default)")
    parser.add_argument("--all-seeds", action="store_true", help="do not stop at a variant's first failed seed")
    args = parser.parse_args(argv)
    chosen = [v for v in TRAINABLE_VARIANTS if args.variants is None or v.name in args.variants]
    unknown = set(args.variants or []) - {v.name for v in TRAINABLE_VARIANTS}
    if unknown:
        parser.error(f"unknown variants {sorted(unknown)}; choose from {[v.name for v in TRAINABLE_VARIANTS]}")
    out = args.out.resolve()
    results = []
    for variant in chosen:
        for seed in args.seeds:
            print(f"{variant.name}, seed {seed} ...", flush=True)
            variant_dir, train_args = out / slug(variant.name), variant.train_args()
            result = run_seed("pointmass", seed, variant_dir, "default", train_args)
            results.append({**result, "variant": variant.name})
            print(json.dumps(results[-1]), flush=True)
            if result["success_rate"] < CONTROLLABLE and not args.all_seeds:
                break
    summary = {"machine": machine(), "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
               "seeds": args.seeds, "results": results}
    (out / "results.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "results.md").write_text(markdown(summary) + "\n")
    print(markdown(summary))
    return results


def markdown(summary: dict) -> str:
    """The results table, with the machine and the command."""
    minutes = sum(r["wall_seconds"] for r in summary["results"]) / 60
    lines = [
        f"Measured {summary['date']} on {summary['machine']} ({minutes:.0f} min in all): "
        f"`python -m experiments.pointmass_variants --seeds {' '.join(map(str, summary['seeds']))}` "
        f"(each variant stops at its first seed under {CONTROLLABLE:.0%} P-control success).",
        "",
        *markdown_table(["variant", "seed", "wall time", "P-controllable from (frames)", "worst \\|r\\|", "affine R²",
                         "P-control success"],
                        ([r["variant"], r["seed"], f"{r['wall_seconds'] / 60:.1f} min", controllable_label(r),
                          f"{min(r['pearson']):.3f}", f"{r['r2']:.3f}", f"{r['success_rate']:.0%} of {r['episodes']}"]
                         for r in summary["results"])),
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
