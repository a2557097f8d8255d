"""Store every committed figure small: each PNG under a folder rewritten by
:func:`eval.common.compact_png`, as :func:`eval.common.save_figure` now saves new ones.

    python -m experiments.compact_figures [DIR ...]      # default: results/

A PNG that is already at most ``MAX_FIGURE_SIDE`` pixels on its longest side and in a palette of
at most ``PALETTE_COLOURS`` colours is left as it is, so the command can be run again at no cost.
Prints the total size before and after.
"""

import argparse
from pathlib import Path

from PIL import Image
from tqdm import tqdm

from eval.common import MAX_FIGURE_SIDE, PALETTE_COLOURS, compact_png

ROOT = Path(__file__).resolve().parents[1]


def is_compact(path: Path) -> bool:
    """Whether a PNG is within the size and the palette that :func:`eval.common.compact_png` writes."""
    with Image.open(path) as image:
        colours = image.getcolors(PALETTE_COLOURS) if image.mode == "P" else None
        return max(image.size) <= MAX_FIGURE_SIDE and colours is not None


def main(argv: list[str] | None = None) -> tuple[int, int]:
    parser = argparse.ArgumentParser(prog="python -m experiments.compact_figures", description=__doc__.splitlines()[0])
    parser.add_argument("dirs", nargs="*", type=Path, default=[ROOT / "results"], help="folders (default: results/)")
    args = parser.parse_args(argv)
    paths = sorted(p for d in args.dirs for p in d.rglob("*.png"))
    before = sum(p.stat().st_size for p in paths)
    for path in tqdm(paths, desc="figures", unit="png", disable=None):
        if not is_compact(path):
            compact_png(path)
    after = sum(p.stat().st_size for p in paths)
    print(f"{len(paths)} figures: {before / 2**20:.1f} MB -> {after / 2**20:.1f} MB")
    return before, after


if __name__ == "__main__":
    main()
