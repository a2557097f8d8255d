"""Dataset generation speed of every environment: 1 and 2 worker processes, against the floor.

    python -m benchmarks.generation [--episodes 200] [--steps 30] [--repeats 3] [--envs NAME ...] [--out DIR]
    python -m benchmarks.generation --smoke     # tiny sizes, two envs, to check that it runs

For each environment, measured side by side in one run:

* ``bare``: frames/s of a plain loop in this process over the environment's own compiled
  model at the same render settings: ``frame_skip`` × ``mj_step``, ``Renderer.update_scene``,
  ``Renderer.render`` — what one process can reach at best;
* ``2 bare loops``: two such loops in two processes at the same time (all their frames over
  the slower one's time), the ceiling for two workers on this machine;
* ``1 worker`` / ``2 workers``: frames/s of ``generate_dataset`` (the ``python -m data_gen``
  pipeline: the environment's simulator core, random actions, atomic chunk files with
  checksums, assembly into the memory-mapped arrays), from the call to the finished dataset.
  With 2 workers this process records chunks too and one more worker is forked from the
  worker server (``data_gen.workers.start_worker_server``); the fork, the worker's
  environment and renderer are timed, the server's one-off imports are not: they happen
  once, before any timing, as the CLI overlaps them with its own start-up (the one-off cost
  is reported as ``worker_server_seconds``).

Each environment's four measurements run ``--repeats`` times in turn (bare, 1 worker, 2 bare,
2 workers). Every ratio is taken within one repeat, from measurements seconds apart, and the
table reports the median over repeats (every repeat is kept in the JSON): this machine's speed
drifts by up to 2× over minutes, so ratios of figures from different moments mislead.
Ratios: ``1 worker / bare`` and ``2 workers / 2 bare`` (target >= 80%: the pipeline keeps
the frame rate of the bare loop per worker), ``2 workers / 1`` (target >= 1.7x) and
``2 bare / 1 bare`` (what this machine allows two processes).

The host's steal (``benchmarks.machine``) is measured over every measurement. On this virtual
machine it is highest when both CPUs are busy: a two-process run can lose a third of its CPU
time to other guests while a one-process run loses almost none, which caps ``2 bare loops``
and ``2 workers`` below 2× whatever the pipeline does. The two speed-ups are therefore also
given with the stolen time taken out (``Timing.rate_without_steal``: each process's share of
the stolen CPU-seconds is removed from the wall time; idle time still counts).

Writes ``results/benchmarks/generation.json`` and ``.md`` (``--smoke``: under a temporary
directory unless ``--out`` is given).
"""

import argparse
import json
import os
import statistics
import tempfile
import time
from dataclasses import asdict
from datetime import datetime, timezone
from multiprocessing import get_context
from pathlib import Path

from data_gen import ENVS, make_env  # first: sets MUJOCO_GL before mujoco is imported
from data_gen.recording import generate_dataset
from data_gen.workers import start_worker_server
import data_gen.kinematics  # noqa: F401  (one-off import of pytorch-kinematics, before timing)

import mujoco  # noqa: E402  (after data_gen)
import numpy as np
from benchmarks.machine import StealMeter, Timing, machine, steal_text, write_results
from eval.tables import markdown_table

ROOT = Path(__file__).resolve().parents[1]


def bare_loop(env_name: str, frames: int, seed: int = 0, barrier=None,
              tessellation: tuple[int, int] | None = None, out: np.ndarray | None = None) -> Timing:
    """Physics + rendering alone, on the environment's compiled model: the timed loop's
    :class:`~benchmarks.machine.Timing` (frames, seconds, CPU-seconds stolen meanwhile).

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
    with StealMeter() as meter:
        for i in range(frames):
            data.ctrl[:] = rng.uniform(-1, 1, model.nu)
            for _ in range(env._frame_skip):
                mujoco.mj_step(model, data)
            renderer.update_scene(data, camera=env._camera)
            renderer.render(out=None if out is None else out[i])
    renderer.close()
    return meter.timing(frames)


def _bare_loop_worker(env_name: str, frames: int, seed: int, barrier, results) -> None:
    results.put(bare_loop(env_name, frames, seed, barrier))


def parallel_bare_loop(env_name: str, frames: int, processes: int = 2) -> Timing:
    """``processes`` bare loops of ``frames`` frames each at the same time (spawned, started
    together): all their frames over the slowest loop's time, the ceiling for as many
    generation workers on this machine."""
    context = get_context("spawn")
    barrier, results = context.Barrier(processes), context.Queue()
    workers = [context.Process(target=_bare_loop_worker, args=(env_name, frames, seed, barrier, results))
               for seed in range(processes)]
    for worker in workers:
        worker.start()
    timings = [results.get() for _ in workers]
    for worker in workers:
        worker.join()
    slowest = max(timings, key=lambda timing: timing.seconds)  # its steal window spans the others'
    return Timing(sum(timing.count for timing in timings), slowest.seconds, processes, slowest.stolen)


def pipeline(env_name: str, episodes: int, steps: int, workers: int) -> Timing:
    """``generate_dataset`` with ``workers`` processes, from the call to the finished dataset."""
    with tempfile.TemporaryDirectory() as tmp:
        with StealMeter() as meter:
            generate_dataset(env_name, episodes, steps, 0, Path(tmp) / "data", workers=workers, progress=False)
    return meter.timing(episodes * (steps + 1), workers)


def main(argv: list[str] | None = None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=3, help="measurements of each figure (the median is reported)")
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


RATIOS = {  # name: (numerator, denominator) of the measurements
    "pipeline_vs_bare": ("one_worker", "bare"),
    "two_workers_vs_two_bare": ("two_workers", "two_bare"),
    "two_vs_one": ("two_workers", "one_worker"),
    "two_bare_vs_bare": ("two_bare", "bare"),
}
STEAL_REMOVED = ("two_vs_one", "two_bare_vs_bare")  # ratios also given without the host's steal


def measure_env(name: str, args: argparse.Namespace) -> dict:
    """One table row: the four measurements of ``name``, ``args.repeats`` times in turn (bare
    loop, 1 worker, 2 bare loops, 2 workers), each ratio taken within a repeat and the median
    over repeats reported, with every repeat kept."""
    frames = args.episodes * (args.steps + 1)
    repeats = []
    for _ in range(args.repeats):
        timings = {"bare": bare_loop(name, frames)}
        timings["one_worker"] = pipeline(name, args.episodes, args.steps, 1)
        timings["two_bare"] = parallel_bare_loop(name, frames)
        timings["two_workers"] = pipeline(name, args.episodes, args.steps, 2)
        repeat = {f"{kind}_fps": timing.rate for kind, timing in timings.items()}
        repeat.update({key: timings[a].rate / timings[b].rate for key, (a, b) in RATIOS.items()})
        for key in STEAL_REMOVED:
            a, b = (timings[kind].rate_without_steal for kind in RATIOS[key])
            repeat[f"{key}_without_steal"] = None if a is None else a / b
        two_process = [timings[kind] for kind in ("two_bare", "two_workers") if timings[kind].stolen is not None]
        stolen = [timing.stolen / (timing.processes * timing.seconds) for timing in two_process]
        repeat["two_process_steal"] = sum(stolen) / len(stolen) if stolen else None
        repeat["timings"] = {kind: asdict(timing) for kind, timing in timings.items()}
        repeats.append(repeat)
    row = {"env": name, "frames": frames}
    for key in repeats[0]:
        if key != "timings":
            known = [repeat[key] for repeat in repeats if repeat[key] is not None]
            row[key] = statistics.median(known) if known else None
    row["repeats"] = repeats
    return row


def _percent(share: float | None) -> str:
    return "n/a" if share is None else f"{share:.0%}"


def _times(ratio: float | None) -> str:
    return "n/a" if ratio is None else f"{ratio:.2f}×"


def write_table(summary: dict, args: argparse.Namespace) -> None:
    """``generation.json`` and the ``generation.md`` table under ``args.out``."""
    rows = summary["rows"]
    lines = [
        f"Measured {summary['date']} on {summary['machine']}, in {summary['seconds'] / 60:.1f} min: "
        f"`python -m benchmarks.generation --episodes {args.episodes} --steps {args.steps} "
        f"--repeats {args.repeats}"
        f"{'' if args.envs == list(ENVS) else ' --envs ' + ' '.join(args.envs)}` "
        f"({args.episodes} × {args.steps + 1} frames of 64×64 per measurement). Frames/s and "
        f"ratios are medians over the {args.repeats} repeats, each ratio taken within a repeat; "
        f"the worker server's one-off imports ({summary['worker_server_seconds']:.1f} s) are not "
        f"in the pipeline figures (see the module docstring). Load average before / after: "
        f"{summary['load_average_before_after'][0]} / {summary['load_average_before_after'][1]} "
        f"(other work on the machine makes the ratios unreliable); {steal_text(summary['steal_share'])}.",
        "",
        *markdown_table(
            ["env", "bare loop", "1 worker", "2 bare loops", "2 workers", "1 worker / bare", "2 workers / 2 bare",
             "2 workers / 1", "2 bare / 1 bare", "steal, 2 processes", "2 workers / 1, steal removed",
             "2 bare / 1 bare, steal removed"],
            ([r["env"], *(f"{r[key]:.0f}" for key in ("bare_fps", "one_worker_fps", "two_bare_fps", "two_workers_fps")),
              f"{r['pipeline_vs_bare']:.0%}", f"{r['two_workers_vs_two_bare']:.0%}", f"{r['two_vs_one']:.2f}×",
              f"{r['two_bare_vs_bare']:.2f}×", _percent(r["two_process_steal"]), _times(r["two_vs_one_without_steal"]),
              _times(r["two_bare_vs_bare_without_steal"])] for r in rows)),
    ]
    write_results(args.out, "generation", summary, lines)


if __name__ == "__main__":
    main()
