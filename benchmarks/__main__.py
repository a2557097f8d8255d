"""Every benchmark in one command: render settings, dataset generation, training, cheaper training
steps, closed-loop control.

    python -m benchmarks [--generation-episodes 200] [--parts tessellation generation training step_variants control]
        [--out results/benchmarks]

Runs :mod:`benchmarks.tessellation`, :mod:`benchmarks.generation`, :mod:`benchmarks.training`,
:mod:`benchmarks.step_variants` and :mod:`benchmarks.control` (or the ``--parts`` named) one after
the other with their defaults (each measures its own figures side by side, so that the ratios
hold on a noisy machine), each writing its JSON and Markdown table under ``--out`` (default
``results/benchmarks/`` of the repository; a relative path is taken from the working directory
and resolved once, so every part writes to the same absolute directory, which is printed), then
joins the five tables into ``OUT/README.md`` (the performance section of the top-level README
quotes them). Each table states its own command, date and duration, so a part
rerun alone is joined with the others' latest tables. Keep the machine otherwise idle.
"""

import argparse
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "results" / "benchmarks"
PARTS = (("tessellation", "Render settings: tessellation, frames/s"), ("generation", "Dataset generation, frames/s"),
         ("training", "Training, images/s"), ("step_variants", "Cheaper training steps, step time"),
         ("control", "Closed-loop control from pixels, steps/s"))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    parser.add_argument("--generation-episodes", type=int, default=200,
                        help="episodes per generation measurement (default: 200)")
    parser.add_argument("--parts", nargs="*", choices=[name for name, _ in PARTS],
                        default=[name for name, _ in PARTS],
                        help="benchmarks to run (default: all; none: only join the tables)")
    parser.add_argument("--out", type=Path, default=OUT, help="output directory (default: results/benchmarks)")
    args = parser.parse_args(argv)
    out = args.out.resolve()
    from benchmarks import control, generation, step_variants, tessellation, training  # heavy imports after --help

    to_out = [] if out == OUT else ["--out", str(out)]  # the parts' default is OUT (and their tables name no path)
    runs = {"tessellation": lambda: tessellation.main(to_out),
            "generation": lambda: generation.main(["--episodes", str(args.generation_episodes), *to_out]),
            "training": lambda: training.main(to_out),
            "step_variants": lambda: step_variants.main(to_out), "control": lambda: control.main(to_out)}
    for name in args.parts:
        runs[name]()
    sections = [f"## {title}\n\n{(out / f'{name}.md').read_text().strip()}\n" for name, title in PARTS
                if (out / f"{name}.md").exists()]
    header = ("# Benchmarks\n\n`python -m benchmarks` runs all five parts, each measured side by side "
              "in one run, then joins their tables (`--parts NAME ...` reruns some of them); each "
              "table gives its own command, date and duration.\n")
    out.mkdir(parents=True, exist_ok=True)
    (out / "README.md").write_text("\n".join([header, *sections]))
    print(f"wrote {out / 'README.md'}")


if __name__ == "__main__":
    main()
