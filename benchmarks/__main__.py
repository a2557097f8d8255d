"""Every benchmark in one command: render settings, dataset generation, training, closed-loop control.

    python -m benchmarks [--generation-episodes 400]

Runs :mod:`benchmarks.tessellation`, :mod:`benchmarks.generation`, :mod:`benchmarks.training` and
:mod:`benchmarks.control` one after the other with their defaults (each measures its own figures
side by side, so that the ratios hold on a noisy machine), each writing its JSON and Markdown
table under ``results/benchmarks/``, then joins the four tables into
``results/benchmarks/README.md`` (the performance section of the top-level README quotes them).
Keep the machine otherwise idle.
"""

import argparse
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "results" / "benchmarks"
PARTS = (("tessellation", "Render settings: tessellation, frames/s"), ("generation", "Dataset generation, frames/s"),
         ("training", "Training, images/s"),
         ("control", "Closed-loop control from pixels, steps/s"))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    parser.add_argument("--generation-episodes", type=int, default=400,
                        help="episodes per generation measurement (default: 400)")
    args = parser.parse_args(argv)
    from benchmarks import control, generation, tessellation, training  # heavy imports after --help

    start = time.perf_counter()
    tessellation.main([])
    generation.main(["--episodes", str(args.generation_episodes)])
    training.main([])
    control.main([])
    sections = [f"## {title}\n\n{(OUT / f'{name}.md').read_text().strip()}\n" for name, title in PARTS]
    header = (f"# Benchmarks\n\n`python -m benchmarks --generation-episodes {args.generation_episodes}`, "
              f"{(time.perf_counter() - start) / 60:.0f} min in all.\n")
    (OUT / "README.md").write_text("\n".join([header, *sections]))
    print(f"wrote {OUT / 'README.md'}")


if __name__ == "__main__":
    main()
