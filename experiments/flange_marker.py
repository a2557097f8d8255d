"""Can a marker on the Panda's flange show joint 7 to a 64 px camera? Its visibility, measured
before any training, for markers of several sizes and at two image sizes.

    python -m experiments.flange_marker [--markers 0.04,0.12 0.06,0.2 0.08,0.25 0.1,0.3]
        [--image-sizes 64 128] [--states 20] [--seed 0] [--out results/flange_marker]

Each marker is a red ball of radius r on an arm of length l beside the flange
(:class:`data_gen.panda.PandaMarkerEnv`, ``--markers r,l`` in metres). For the Panda without a
marker and with each one, at each image size, the visibility V of every joint and its share of
the most visible joint's (:func:`experiments.pixel_visibility.axis_visibility`, ``--states``
uniform states from the study's "side" camera). The camera search leaves out an axis below
``experiments.pixel_visibility.UNSEEABLE`` of its view's most visible axis: the table says whether
joint 7 clears it. Writes ``OUT/results.json`` and ``OUT/results.md`` with the machine and the
time taken.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks.machine import machine, write_results
from data_gen.panda import PandaEnv, PandaMarkerEnv
from eval.tables import markdown_table
from experiments.pixel_visibility import UNSEEABLE, axis_visibility

ROOT = Path(__file__).resolve().parents[1]
MARKERS = ("0.04,0.12", "0.06,0.2", "0.08,0.25", "0.1,0.3")


def marker_env(size: float | None, offset: float | None, image_size: int) -> PandaEnv:
    """The Panda without a marker (``size`` None), or with a ball of radius ``size`` on an arm of
    length ``offset``, at ``image_size``."""
    if size is None:
        return PandaEnv(image_size=image_size)
    cls = type("PandaWithMarker", (PandaMarkerEnv,), {"marker": {**PandaMarkerEnv.marker, "size": size,
                                                                 "offset": offset}})
    return cls(image_size=image_size)


def measure(size: float | None, offset: float | None, image_size: int, states: int, seed: int) -> dict:
    """Every joint's V and relative V for one marker and image size."""
    env = marker_env(size, offset, image_size)
    try:
        rng = np.random.default_rng(seed)
        sampled = np.stack([env.sample_state(rng) for _ in range(states)])
        axes = axis_visibility(env, sampled)
    finally:
        env.close()
    joint7 = next(axis for axis in axes if axis["axis"] == "joint7")
    return {"marker_size": size, "marker_offset": offset, "image_size": image_size,
            "axes": [{"axis": a["axis"], "v": a["squared_error"], "relative_v": a["relative"]} for a in axes],
            "joint7_relative_v": joint7["relative"], "joint7_seen": joint7["relative"] >= UNSEEABLE}


def table_row(row: dict) -> list[str]:
    """The cells of one marker and image size in the table: the marker, the image, each joint's
    relative V, whether joint 7 is seen."""
    marker = "none" if row["marker_size"] is None else f"{row['marker_size']:g} m, {row['marker_offset']:g} m"
    return [marker, f"{row['image_size']} px", *(f"{axis['relative_v']:.3f}" for axis in row["axes"]),
            "yes" if row["joint7_seen"] else "no"]


def markdown(summary: dict) -> str:
    rows = summary["rows"]
    names = [axis["axis"] for axis in rows[0]["axes"]]
    lines = [f"Measured on {summary['machine']} in {summary['minutes']:.1f} min: `{summary['command']}`.", "",
             "Relative V of each joint of the 7-joint Panda from its \"side\" camera (V over the most visible "
             f"joint's; {summary['states']} uniform states, `experiments.pixel_visibility`), without and with a red "
             "ball of radius r on an arm of length l beside the flange (`data_gen.panda.PandaMarkerEnv`). "
             f"Seen: joint 7 at {UNSEEABLE:g} or more, the camera search's bar.", "",
             *markdown_table(["marker (r, l)", "image", *names, "joint 7 seen"], map(table_row, rows))]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markers", nargs="+", default=list(MARKERS), metavar="R,L",
                        help="ball radius and arm length in metres")
    parser.add_argument("--image-sizes", type=int, nargs="+", default=[64, 128])
    parser.add_argument("--states", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "flange_marker")
    args = parser.parse_args(argv)
    try:
        markers = [tuple(float(v) for v in text.split(",")) for text in args.markers]
    except ValueError:
        parser.error(f"--markers: each is R,L in metres, got {args.markers}")
    if any(len(m) != 2 or min(m) <= 0 for m in markers):
        parser.error(f"--markers: each is two positive numbers R,L, got {args.markers}")
    started = time.perf_counter()
    rows = [measure(size, offset, image_size, args.states, args.seed)
            for image_size in args.image_sizes for size, offset in [(None, None), *markers]]
    command = "python -m experiments.flange_marker " + " ".join(sys.argv[1:] if argv is None else argv)
    summary = {"machine": machine(), "command": command.strip(), "states": args.states, "seed": args.seed,
               "minutes": round((time.perf_counter() - started) / 60, 1), "rows": rows}
    write_results(args.out, "results", summary, markdown(summary).splitlines())
    return summary


if __name__ == "__main__":
    main()
