"""Dataset generation speed of every environment: 1 and 2 worker processes, against the floor.

    python -m benchmarks.generation [--episodes 400] [--steps 30] [--repeats 2] [--envs NAME ...] [--out DIR]
    python -m benchmarks.generation --smoke     # tiny sizes, two envs, to check that it runs

For each environment, measured side by side in one run:

* ``bare``: frames/s of a plain loop in this process over the environment's own compiled
  model at the same render settings: ``frame_skip`` × ``mj_step``, ``Renderer.update_scene``,
  ``Renderer.render`` — what one process can reach at best;
* ``2 bare loops``: the summed frames/s of two such loops in two processes at the same time,
  the ceiling for two workers on this machine;
* ``1 worker`` / ``2 workers``: frames/s of ``generate_dataset`` (the ``python -m data_gen``
  pipeline: the environment's simulator core, random actions, atomic chunk files with
  checksums, assembly into the memory-mapped arrays), from the call to the finished dataset.
  With 2 workers this process records chunks too and one more worker is forked from the
  worker server (``data_gen.recording.start_worker_server``); the fork, the worker's
  environment and renderer are timed, the server's one-off imports are not: they happen
  once, before any timing, as the CLI overlaps them with its own start-up (the one-off cost
  is reported as ``worker_server_seconds``).

Each environment's four measurements run ``--repeats`` times in turn, and each figure is the
best of its repeats (the least disturbed by other work; every repeat is kept in the JSON).
The host's steal share (``benchmarks.machine``) is measured over each two-process run: on a
virtual machine, a second busy process can find its CPU taken by other guests, which can cap
both ``2 bare loops`` and ``2 workers`` below 2× whatever the pipeline does.
Ratios: ``1 worker / bare`` and ``2 workers / 2 bare`` (target >= 80%: the pipeline keeps
the frame rate of the bare loop per worker), ``2 workers / 1`` (target >= 1.7x) and
``2 bare / 1 bare`` (what this machine allows two processes).

Writes ``results/benchmarks/generation.json`` and ``.md`` (``--smoke``: under a temporary
directory unless ``--out`` is given).
"""

import argparse
import json
import os
import tempfile
import time
from datetime import datetime, timezone
from multiprocessing import get_context
from pathlib import Path

from data_gen import ENVS, make_env  # first: sets MUJOCO_GL before mujoco is imported
from data_gen.recording import generate_dataset, start_worker_server
import data_gen.kinematics  # noqa: F401  (one-off import of pytorch-kinematics, before timing)

import mujoco  # noqa: E402  (after data_gen)
import numpy as np
from benchmarks.machine import StealMeter, machine, steal_text, write_results

ROOT = Path(__file__).resolve().parents[1]


def bare_loop_fps(env_name: str, frames: int, seed: int = 0, barrier=None,
                  tessellation: tuple[int, int] | None = None, out: np.ndarray | None = None) -> float:
    """Frames/s of physics + rendering alone, on the environment's compiled model.

    Arguments:
        barrier: the timed loop starts when every process sharing it is ready.
        tessellation: (slices, stacks) in place of the environment's own.
        out: uint8 (frames, H, W, 3) to keep the rendered frames in.
    """
    env = make_env(env_name)
    model, data = env._model, mujoco.MjData(env._model)
    if tessellation is not None:
        model.vis.quality.numslices, model.vis.quality.numstacks = tessellation
    env.write_state(data, env.sample_state(np.random.default_rng(seed)))
    mujoco.mj_forward(model, data)
    renderer = mujoco.Renderer(model, env.image_size, env.image_size)
    rng = np.random.default_rng(seed)
    renderer.update_scene(data, camera=env._camera)
    renderer.render()
    if barrier is not None:
        barrier.wait()
    start = time.perf_counter()
    for i in range(frames):
        data.ctrl[:] = rng.uniform(-1, 1, model.nu)
        for _ in range(env._frame_skip):
            mujoco.mj_step(model, data)
        renderer.update_scene(data, camera=env._camera)
        renderer.render(out=None if out is None else out[i])
    seconds = time.perf_counter() - start
    renderer.close()
    return frames / seconds


def _bare_loop_worker(env_name: str, frames: int, seed: int, barrier, results) -> None:
    results.put(bare_loop_fps(env_name, frames, seed, barrier))


def parallel_bare_loop_fps(env_name: str, frames: int, processes: int = 2) -> float:
    """Summed frames/s of ``processes`` bare loops running at the same time (spawned, started
    together): the ceiling for as many generation workers on this machine."""
    context = get_context("spawn")
    barrier, results = context.Barrier(processes), context.Queue()
    workers = [context.Process(target=_bare_loop_worker, args=(env_name, frames, seed, barrier, results))
               for seed in range(processes)]
    for worker in workers:
        worker.start()
    total = sum(results.get() for _ in workers)
    for worker in workers:
        worker.join()
    return total


def pipeline_fps(env_name: str, episodes: int, steps: int, workers: int) -> float:
    """Frames/s of ``generate_dataset`` with ``workers`` processes, start-up included."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        generate_dataset(env_name, episodes, steps, 0, Path(tmp) / "data", workers=workers, progress=False)
        seconds = time.perf_counter() - start
    return episodes * (steps + 1) / seconds


def main(argv: list[str] | None = None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=400)
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=2, help="measurements of each figure; the best is kept")
    parser.add_argument("--envs", nargs="+", default=None, choices=list(ENVS),
                        help="default: all (--smoke: pointmass and reacher2)")
    parser.add_argument("--out", type=Path, default=None,
                        help="output directory (default results/benchmarks)")
    parser.add_argument("--smoke", action="store_true",
                        help="tiny sizes (16 episodes x 5 steps, pointmass and reacher2)")
    args = parser.parse_args(argv)
    if args.smoke:
        args.episodes, args.steps = 16, 5
        args.envs = args.envs or ["pointmass", "reacher2"]
        args.out = args.out or Path(tempfile.mkdtemp(prefix="generation-benchmark-"))
    args.envs = args.envs or list(ENVS)
    args.out = args.out or ROOT / "results" / "benchmarks"
    started, load_before = time.perf_counter(), os.getloadavg()[0]
    start_worker_server(wait=True)
    server_seconds = time.perf_counter() - started
    rows = []
    with StealMeter() as steal:
        for name in args.envs:
            rows.append(measure_env(name, args))
            print(json.dumps({k: round(v, 3) if isinstance(v, float) else v for k, v in rows[-1].items()
                              if k != "repeats"}), flush=True)
    summary = {
        "machine": machine(),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "seconds": round(time.perf_counter() - started, 1),
        "worker_server_seconds": round(server_seconds, 2),
        # 1-minute load averages: well above 0 means other work shared the cores (ratios unsafe)
        "load_average_before_after": [round(load_before, 2), round(os.getloadavg()[0], 2)],
        "steal_share": steal.share,
        "episodes": args.episodes,
        "steps": args.steps,
        "repeats": args.repeats,
        "rows": rows,
    }
    write_table(summary, args)
    return rows


def measure_env(name: str, args: argparse.Namespace) -> dict:
    """One table row: the four frame rates of ``name`` (best of ``args.repeats``, each repeat
    measuring all four in turn), every repeat's figures, and the ratios."""
    frames = args.episodes * (args.steps + 1)
    repeats = {"bare_fps": [], "two_bare_fps": [], "one_worker_fps": [], "two_workers_fps": []}
    steal = []  # the host's steal share during each two-process measurement
    for _ in range(args.repeats):
        repeats["bare_fps"].append(bare_loop_fps(name, frames // 2))
        with StealMeter() as meter:
            repeats["two_bare_fps"].append(parallel_bare_loop_fps(name, frames // 2))
        steal.append(meter.share)
        repeats["one_worker_fps"].append(pipeline_fps(name, args.episodes, args.steps, 1))
        with StealMeter() as meter:
            repeats["two_workers_fps"].append(pipeline_fps(name, args.episodes, args.steps, 2))
        steal.append(meter.share)
    row = {"env": name, "frames": frames, **{key: max(values) for key, values in repeats.items()}}
    known = [share for share in steal if share is not None]
    row["two_process_steal"] = sum(known) / len(known) if known else None
    row["pipeline_vs_bare"] = row["one_worker_fps"] / row["bare_fps"]
    row["two_workers_vs_two_bare"] = row["two_workers_fps"] / row["two_bare_fps"]
    row["two_vs_one"] = row["two_workers_fps"] / row["one_worker_fps"]
    row["two_bare_vs_bare"] = row["two_bare_fps"] / row["bare_fps"]
    row["repeats"] = repeats
    return row


def _percent(share: float | None) -> str:
    return "n/a" if share is None else f"{share:.0%}"


def write_table(summary: dict, args: argparse.Namespace) -> None:
    """``generation.json`` and the ``generation.md`` table under ``args.out``."""
    rows = summary["rows"]
    lines = [
        f"Measured {summary['date']} on {summary['machine']}, in {summary['seconds'] / 60:.1f} min: "
        f"`python -m benchmarks.generation --episodes {args.episodes} --steps {args.steps}"
        f"{'' if args.envs == list(ENVS) else ' --envs ' + ' '.join(args.envs)}` "
        f"({args.episodes} × {args.steps + 1} frames of 64×64 per run; best of {args.repeats} repeats). "
        f"Frames/s; the worker "
        f"server's one-off imports ({summary['worker_server_seconds']:.1f} s) are not in the "
        f"pipeline figures (see the module docstring). Load average before / after: "
        f"{summary['load_average_before_after'][0]} / {summary['load_average_before_after'][1]} "
        f"(other work on the machine makes the ratios unreliable); {steal_text(summary['steal_share'])}.",
        "",
        "| env | bare loop | 2 bare loops | 1 worker | 2 workers | 1 worker / bare | "
        "2 workers / 2 bare | 2 workers / 1 | 2 bare / 1 bare | steal, 2 processes |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['env']} | {r['bare_fps']:.0f} | {r['two_bare_fps']:.0f} | {r['one_worker_fps']:.0f} | "
            f"{r['two_workers_fps']:.0f} | {r['pipeline_vs_bare']:.0%} | "
            f"{r['two_workers_vs_two_bare']:.0%} | {r['two_vs_one']:.2f}× | "
            f"{r['two_bare_vs_bare']:.2f}× | {_percent(r['two_process_steal'])} |"
        )
    write_results(args.out, "generation", summary, lines)


if __name__ == "__main__":
    main()
