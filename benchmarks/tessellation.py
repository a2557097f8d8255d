"""Render speed and image difference of coarser capsule/sphere tessellation, per environment.

    python -m benchmarks.tessellation [--envs panda reacher2 pointmass] [--frames 2000] [--repeats 3]

Software rendering of 64×64 frames is bound by vertices, so the number of slices and stacks
MuJoCo tessellates capsules, cylinders and spheres into sets most of a frame's cost. For each
environment and each setting this renders the same random-action trajectory with the
generation benchmark's bare loop (``frame_skip`` × ``mj_step``, ``update_scene``, ``render``;
``--repeats`` times in turn, the best rate kept) and reports frames/s, the speed-up over
MuJoCo's default 28 × 16, and how far the frames are from the default's: mean absolute
difference per pixel value (of 255) and the share of pixels off by more than 16 levels in
some channel. ``data_gen.mujoco_env.COARSE_TESSELLATION`` is the setting the arms use (each
environment's ``tessellation``; the point masses keep MuJoCo's default).
Writes ``tessellation.json`` and ``tessellation.md`` to ``--out``.
"""

import argparse
import time
from datetime import datetime, timezone
from pathlib import Path

from data_gen import make_env  # first: sets MUJOCO_GL before mujoco is imported
from data_gen.mujoco_env import COARSE_TESSELLATION

import numpy as np  # noqa: E402

from benchmarks.generation import bare_loop  # noqa: E402
from benchmarks.machine import StealMeter, machine, steal_text, write_results  # noqa: E402
from eval.tables import markdown_table  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SETTINGS = ((28, 16), (16, 8), COARSE_TESSELLATION, (8, 4))


def render_trajectory(env_name: str, slices: int, stacks: int, frames: int) -> tuple[float, np.ndarray]:
    """Frames/s and the frames (N, H, W, 3) of the bare loop's random-action trajectory
    (:func:`benchmarks.generation.bare_loop`) at a tessellation."""
    size = make_env(env_name).image_size
    images = np.empty((frames, size, size, 3), dtype=np.uint8)
    return bare_loop(env_name, frames, tessellation=(slices, stacks), out=images).rate, images


def compare(env_name: str, frames: int, repeats: int) -> list[dict]:
    """One row per setting: frames/s (best of ``repeats``, the settings taking turns), speed-up
    and difference from the first (MuJoCo's default) setting."""
    rates = {setting: [] for setting in SETTINGS}
    images = {}
    for _ in range(repeats):
        for setting in SETTINGS:
            fps, images[setting] = render_trajectory(env_name, *setting, frames)
            rates[setting].append(fps)
    reference, reference_fps = images[SETTINGS[0]], max(rates[SETTINGS[0]])
    rows = []
    for slices, stacks in SETTINGS:
        fps = max(rates[(slices, stacks)])
        difference = np.abs(images[(slices, stacks)].astype(np.int16) - reference.astype(np.int16))
        rows.append({
            "env": env_name, "slices": slices, "stacks": stacks, "fps": fps, "speedup": fps / reference_fps,
            "mean_abs_difference": float(difference.mean()),
            "pixels_off_by_more_than_16": float((difference.max(axis=-1) > 16).mean()),
        })
    return rows


def main(argv: list[str] | None = None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=["panda", "reacher2", "pointmass"])
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    with StealMeter() as steal:
        rows = [row for name in args.envs for row in compare(name, args.frames, args.repeats)]
    summary = {"machine": machine(), "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
               "seconds": round(time.perf_counter() - started, 1), "steal_share": steal.share,
               "frames": args.frames, "repeats": args.repeats, "arms_use": list(COARSE_TESSELLATION), "rows": rows}
    write_results(args.out, "tessellation", summary, table(summary, args.envs))
    return rows


def table(summary: dict, envs: list[str]) -> list[str]:
    """The lines of ``tessellation.md``, from ``summary`` and the ``--envs`` it measured."""
    frames, repeats = summary["frames"], summary["repeats"]
    return [
        f"Measured {summary['date']} on {summary['machine']}, in {summary['seconds'] / 60:.1f} min: "
        f"`python -m benchmarks.tessellation --envs {' '.join(envs)} --frames {frames} --repeats {repeats}` "
        f"({frames} frames of one random-action trajectory per setting, best of {repeats}; "
        f"{steal_text(summary['steal_share'])}). The arms render at {COARSE_TESSELLATION[0]} × "
        f"{COARSE_TESSELLATION[1]}, the point masses at MuJoCo's 28 × 16.",
        "",
        *markdown_table(["env", "slices × stacks", "frames/s", "speed-up", "mean \\|difference\\| (of 255)",
                         "pixels off by > 16"],
                        ([r["env"], f"{r['slices']} × {r['stacks']}", f"{r['fps']:.0f}", f"{r['speedup']:.2f}×",
                          f"{r['mean_abs_difference']:.3f}", f"{r['pixels_off_by_more_than_16']:.2%}"]
                         for r in summary["rows"])),
    ]


if __name__ == "__main__":
    main()
