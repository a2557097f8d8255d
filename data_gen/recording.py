"""Recording a dataset: random-action episodes rendered in one or more processes, written in
atomic chunks, resumable after a kill and splittable into shards.

    generate_dataset("pointmass", episodes=1000, steps=30, seed=0, out=Path("data/pm"), workers=2)

(``python -m data_gen`` is its command line.) The layout on disk, in ``DIR.partial/`` while
recording and in ``DIR/`` once complete, is documented in ``data_gen.dataset``, with the reader;
``data_gen.chunks`` writes, checks and concatenates the chunks. This process records chunks
itself; W - 1 more are recorded by rendering workers (``data_gen.workers``: a
``ProcessPoolExecutor`` forked from a worker server that has imported this module once, so
that each starts in milliseconds). Every process takes the next unrecorded chunk from a
shared counter and writes it to disk itself.
"""

import json
import math
import multiprocessing
import os
import queue
import shutil
import threading
import time
import uuid
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from datetime import datetime, timezone
from multiprocessing.sharedctypes import Synchronized
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from data_gen.chunks import concatenate_chunks, open_partial, verified_chunks, write_chunk
from data_gen.dataset import (
    CHUNK_EPISODES,
    CHUNK_KEYS,
    FORMAT_VERSION,
    chunk_digests,
    chunk_name,
    chunk_range,
    partial_dir,
)
from data_gen.mujoco_env import MujocoEnv
from data_gen.policies import ACTION_SCHEMES, sample_actions, scheme_description
from data_gen.registry import env_class, make_env
from data_gen.workers import worker_pool
from nvae.errors import UserError


def episode_rng(seed: int, episode: int) -> np.random.Generator:
    """The generator of episode ``episode`` in a dataset with seed ``seed``."""
    return np.random.default_rng(np.random.SeedSequence([seed, episode]))


def episode_start(env: MujocoEnv, seed: int, episode: int, steps: int,
                  actions: str = "random_walk") -> tuple[np.ndarray, np.ndarray]:
    """The initial state ``(S,)`` and the ``steps`` actions ``(T, A)`` of episode ``episode`` of a
    dataset with seed ``seed``, drawn in that order from :func:`episode_rng`: what
    :func:`record_episode` runs, for a caller that simulates the same episode without rendering."""
    rng = episode_rng(seed, episode)
    init_state = env.sample_state(rng)
    return init_state, sample_actions(actions, rng, steps, len(env.action_names))


def record_episode(
    env: MujocoEnv, seed: int, episode: int, steps: int, actions: str = "random_walk"
) -> dict[str, np.ndarray]:
    """Record one episode of random actions from a uniformly drawn state at rest.

    Runs the environment's simulator core (``place``, ``advance``, ``observe``: what its
    torchrl ``reset`` and ``step`` run) without torchrl's per-step TensorDicts.

    Arguments:
        env: the environment to run.
        seed: dataset seed.
        episode: episode index i (with ``seed``, fixes the initial state and the actions).
        steps: number of actions T.
        actions: the action scheme, one of ``data_gen.policies.ACTION_SCHEMES``.

    Returns:
        dict with ``pixels`` uint8 (T+1, H, W, 3), ``state`` float32 (T+1, S) and ``action``
        float32 (T, A).
    """
    init_state, action_sequence = episode_start(env, seed, episode, steps, actions)
    size = env.image_size
    pixels = np.empty((steps + 1, size, size, 3), dtype=np.uint8)
    states = np.empty((steps + 1, len(env.state_names)), dtype=np.float32)
    env.place(init_state)
    pixels[0], states[0] = env.observe()
    for t, action in enumerate(action_sequence, start=1):
        env.advance(action)
        pixels[t], states[t] = env.observe()
    return {"pixels": pixels, "state": states, "action": action_sequence}


def generate_dataset(
    env: str,
    episodes: int,
    steps: int,
    seed: int,
    out: Path,
    workers: int = 2,
    image_size: int = 64,
    progress: bool = True,
    actions: str = "random_walk",
    shard: tuple[int, int] | None = None,
    chunk_episodes: int = CHUNK_EPISODES,
    camera: str | None = None,
) -> Path:
    """Record ``episodes`` episodes of ``steps`` random actions into ``out``, resuming the
    chunks already in ``out.partial`` (see the module docstring).

    Arguments:
        env: the environment's name (a built-in name, ``dmc:DOMAIN`` or
            ``package.module:Class``, see ``data_gen.registry``), recorded in ``meta.json``.
        episodes: number of episodes N.
        steps: actions per episode T (each episode has T+1 frames).
        seed: dataset seed; episode i uses ``SeedSequence([seed, i])``.
        out: dataset directory to create; must not exist yet.
        workers: rendering processes, this one included: this process records chunks too,
            W - 1 more are forked from the worker server (see ``data_gen.workers``).
        image_size: side of the square images in pixels.
        progress: show a progress bar over episodes.
        actions: the action scheme, one of ``data_gen.policies.ACTION_SCHEMES``.
        shard: ``(i, n)``: record only shard i of n (None: all chunks).
        chunk_episodes: episodes per chunk C (part of the plan: every run and shard of one
            dataset must use the same).
        camera: the camera that renders the frames, an MJCF camera or a pose of the
            environment's camera file (``data_gen.cameras``); None: the environment's own.
            ``meta.json`` records the camera's name (and a free camera's pose).

    Returns:
        ``out`` once the dataset is complete; ``out.partial`` when this shard is done but
        other shards' chunks are still missing.

    Raises:
        UserError: unknown ``env``, scheme or camera, non-positive counts, a bad shard, ``out``
        exists already, or ``out.partial`` holds a dataset with other arguments.
    """
    out = Path(out)
    _check_arguments(env, actions, shard, out, episodes=episodes, steps=steps, workers=workers,
                     image_size=image_size, chunk_episodes=chunk_episodes)
    view = {} if camera is None else {"camera": camera, **_camera_pose(env, camera)}
    start = time.perf_counter()
    plan = {"format_version": FORMAT_VERSION, "env": env, "episodes": episodes, "steps": steps,
            "seed": seed, "image_size": image_size, "actions": actions,
            "chunk_episodes": chunk_episodes, **view}
    partial = partial_dir(out)
    chunks_dir = open_partial(partial, plan, out)
    n_chunks = math.ceil(episodes / chunk_episodes)
    mine = range(n_chunks) if shard is None else range(shard[0] * n_chunks // shard[1],
                                                       (shard[0] + 1) * n_chunks // shard[1])
    done = verified_chunks(chunks_dir, plan)
    todo = [k for k in mine if k not in done]
    probe = make_env(env, image_size=image_size, camera=camera)
    bar = tqdm(total=sum(chunk_range(plan, k)[1] for k in mine), unit="ep", disable=not progress,
               desc=f"{env} episodes" + (f" (shard {shard[0]}/{shard[1]})" if shard else ""))
    bar.update(sum(chunk_range(plan, k)[1] for k in mine if k in done))
    try:
        _record_chunks(todo, plan, chunks_dir, probe, workers, bar)
    finally:
        bar.close()
    missing = [k for k in range(n_chunks) if not (chunks_dir / chunk_name(k)).is_dir()]
    if missing and (out / "meta.json").exists():  # a concurrent shard assembled it meanwhile
        probe.close()
        return out
    if missing:
        probe.close()
        if progress:
            print(f"{partial}: {n_chunks - len(missing)} of {n_chunks} chunks present; the "
                  f"dataset is assembled by the run that finds all of them (rerun any shard "
                  f"when the others are done)")
        return partial
    try:
        return assemble_dataset(out, partial, plan, probe, time.perf_counter() - start)
    except OSError:
        if (out / "meta.json").exists():  # a concurrent shard assembled it (and took the chunks)
            return out
        raise


def _camera_pose(env: str, camera: str) -> dict:
    """``{"camera_pose": ...}`` for a free camera of the environment's camera file,
    ``{"camera_views": ...}`` for a pair of views, part of the plan (a resumed run whose file
    holds another pose is refused); {} for an MJCF camera.

    Raises:
        UserError: ``camera`` is no camera of ``env`` (the message lists them), checked before
        anything is written.
    """
    probe = make_env(env, camera=camera)
    record = probe.camera_record
    probe.close()
    return record


def _check_arguments(env: str, actions: str, shard: tuple[int, int] | None, out: Path,
                     **counts: int) -> None:
    """Raise a UserError naming the first bad argument of :func:`generate_dataset`."""
    env_class(env)  # an UnknownEnvError (a UserError) names what is wrong with the name
    if actions not in ACTION_SCHEMES:
        raise UserError(f"unknown action scheme {actions!r}; valid schemes: {', '.join(ACTION_SCHEMES)}")
    for name, value in counts.items():
        if value < 1:
            raise UserError(f"{name} must be positive, got {value}")
    if shard is not None and not 0 <= shard[0] < shard[1]:
        raise UserError(f"shard must be (i, n) with 0 <= i < n, got {shard}")
    if out.exists():
        raise UserError(f"{out} already exists (a finished dataset); remove it or choose another --out")


def _record_chunk(env: MujocoEnv, plan: dict, chunk: int, chunks_dir: Path) -> int:
    """Record chunk ``chunk`` of ``plan`` and write it to ``chunks_dir``; returns its episode count."""
    first, count = chunk_range(plan, chunk)
    episodes = [record_episode(env, plan["seed"], i, plan["steps"], plan["actions"])
                for i in range(first, first + count)]
    write_chunk(chunks_dir, chunk, first,
                {key: np.stack([episode[key] for episode in episodes]) for key in CHUNK_KEYS})
    return count


def _take(todo: list[int], taken: Synchronized) -> int | None:
    """The next chunk of ``todo`` no process has taken yet (None: all taken)."""
    with taken.get_lock():
        index = taken.value
        taken.value += 1
    return todo[index] if index < len(todo) else None


def _record_chunks(todo: list[int], plan: dict, chunks_dir: Path, probe: MujocoEnv,
                   workers: int, bar: tqdm) -> None:
    """Record the chunks ``todo`` in this process and W - 1 rendering workers, each process
    taking the next chunk from the shared counter when it is free.

    One worker task (:func:`_record_next_chunk`) is submitted per chunk, from a thread: the
    first submission waits for the worker server's imports (seconds), and this process records
    meanwhile. A task takes its chunk when it runs, not when it is submitted, so no chunk waits
    in a busy worker's queue while another process is free; once every chunk is taken, the
    tasks not started are cancelled.

    Raises:
        RuntimeError: a worker failed (``a rendering worker failed: ...``), could not be
        started, or died.
    """
    if workers == 1 or len(todo) < 2:
        for chunk in todo:
            bar.update(_record_chunk(probe, plan, chunk, chunks_dir))
        return
    taken = multiprocessing.get_context("forkserver").Value("q", 0)
    pool = worker_pool(min(workers, len(todo)) - 1, _start_recorder, (plan, chunks_dir, todo, taken))
    finished: queue.SimpleQueue[Future] = queue.SimpleQueue()  # worker tasks, as they end
    start_errors: list[BaseException] = []
    submitter = threading.Thread(target=_submit, args=(pool, len(todo), finished, start_errors),
                                 daemon=True)
    submitter.start()
    broken: list[BrokenProcessPool] = []
    try:
        while (chunk := _take(todo, taken)) is not None:
            bar.update(_record_chunk(probe, plan, chunk, chunks_dir))
            _report_finished(finished, bar, broken)
        submitter.join()
        if start_errors:
            raise RuntimeError(f"cannot start a rendering worker: {start_errors[0]}") from start_errors[0]
        pool.shutdown(cancel_futures=True)  # waits for the chunks being recorded
        _report_finished(finished, bar, broken)
        if broken:
            missing = sum(not (chunks_dir / chunk_name(k)).is_dir() for k in todo)
            raise RuntimeError(f"rendering workers exited with {missing} chunks unfinished "
                               f"({broken[0]})") from broken[0]
    finally:  # on an error or Ctrl-C, workers take no more chunks
        with taken.get_lock():
            taken.value = len(todo)
        submitter.join()
        pool.shutdown(wait=False, cancel_futures=True)


def _submit(pool: ProcessPoolExecutor, count: int, finished: queue.SimpleQueue,
            errors: list[BaseException]) -> None:
    """Submit ``count`` :func:`_record_next_chunk` tasks to ``pool``, each put on ``finished``
    when it ends; the first failure is appended to ``errors`` and ends it."""
    try:
        for _ in range(count):
            pool.submit(_record_next_chunk).add_done_callback(finished.put)
    except BaseException as err:  # noqa: BLE001 - re-raised by the recording thread
        errors.append(err)


def _report_finished(finished: queue.SimpleQueue, bar: tqdm, broken: list[BrokenProcessPool]) -> None:
    """Empty ``finished``: add the episodes its worker tasks recorded to ``bar`` (a cancelled
    task recorded none) and, for a task whose worker died, its error to ``broken`` (the chunks
    it did not take are left to this process).

    Raises:
        RuntimeError: a task failed.
    """
    while not finished.empty():
        task = finished.get()
        if task.cancelled():
            continue
        if isinstance(task.exception(), BrokenProcessPool):
            broken.append(task.exception())
        else:
            bar.update(task.result())  # raises the task's error


_worker_state: dict = {}  # in a rendering worker: what _start_recorder received, and its env


def _start_recorder(plan: dict, chunks_dir: Path, todo: list[int], taken: Synchronized) -> None:
    """Initializer of a rendering worker: keep the recording's arguments; one torch thread
    (processes are the parallelism)."""
    torch.set_num_threads(1)
    _worker_state.update(plan=plan, chunks_dir=chunks_dir, todo=todo, taken=taken)


def _record_next_chunk() -> int:
    """A rendering worker's task: record the next chunk no process has taken; returns its
    episode count (0: every chunk was taken). The environment is made by the first task.

    Raises:
        RuntimeError: ``a rendering worker failed: TYPE: MESSAGE`` for whatever failed (picklable,
        unlike some exceptions; the worker's traceback travels with it).
    """
    state = _worker_state
    try:
        if "env" not in state:
            plan = state["plan"]
            state["env"] = make_env(plan["env"], image_size=plan["image_size"], camera=plan.get("camera"))
        chunk = _take(state["todo"], state["taken"])
        return 0 if chunk is None else _record_chunk(state["env"], state["plan"], chunk,
                                                     state["chunks_dir"])
    except Exception as err:
        raise RuntimeError(f"a rendering worker failed: {type(err).__name__}: {err}") from err


def assemble_dataset(out: Path, partial: Path, plan: dict, probe: MujocoEnv, seconds: float) -> Path:
    """Concatenate the chunks under ``partial/chunks`` into the dataset ``out`` (its arrays, the
    end effectors' positions where the robot has them, and ``meta.json`` from ``plan``), written
    beside it and renamed into place, then remove ``partial``; returns ``out``."""
    meta = _metadata(plan, probe)
    build = partial / f".assemble.{os.getpid()}.{uuid.uuid4().hex[:8]}"
    (build / "data").mkdir(parents=True)
    meta["arrays"] = concatenate_chunks(partial / "chunks",
                                        math.ceil(plan["episodes"] / plan["chunk_episodes"]),
                                        build / "data")
    if meta.get("end_effectors"):
        from data_gen.kinematics import end_effector_positions  # pytorch-kinematics: only here

        ee_pos = end_effector_positions(probe, np.load(build / "data" / "state.npy")).astype(np.float32)
        np.save(build / "data" / "ee_pos.npy", ee_pos)
        meta["arrays"]["ee_pos"] = {"shape": list(ee_pos.shape), "dtype": str(ee_pos.dtype),
                                    "sha256": chunk_digests(ee_pos, plan["chunk_episodes"])}
    probe.close()
    meta["created"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
    meta["generation_seconds"] = round(seconds, 3)
    (build / "meta.json").write_text(json.dumps(meta, indent=2) + "\n")
    try:
        os.rename(build, out)
    except OSError:
        if not (out / "meta.json").exists():
            raise
        shutil.rmtree(build, ignore_errors=True)  # a concurrent shard assembled it first
    shutil.rmtree(partial, ignore_errors=True)
    return out


def _end_effectors(env: MujocoEnv) -> tuple[str, ...]:
    """Site names of an articulated environment's end effectors; () for the others."""
    return tuple(getattr(env, "end_effectors", ()))


def _metadata(plan: dict, probe: MujocoEnv) -> dict:
    """The ``meta.json`` dict without ``arrays``, ``created``, ``generation_seconds``."""
    meta = {
        "format_version": FORMAT_VERSION,
        "env": plan["env"],
        "dt": probe.dt,
        "image_size": probe.image_size,
        "state_names": list(probe.state_names),
        "state_low": [float(v) for v in probe.state_low],
        "state_high": [float(v) for v in probe.state_high],
        "action_names": list(probe.action_names),
        "action_low": [float(v) for v in probe.action_low],
        "action_high": [float(v) for v in probe.action_high],
        "episodes": plan["episodes"],
        "steps": plan["steps"],
        "frames": plan["episodes"] * (plan["steps"] + 1),
        "seed": plan["seed"],
        "actions": plan["actions"],
        "action_scheme": scheme_description(plan["actions"]),
        "chunk_episodes": plan["chunk_episodes"],
        "camera": probe.camera,
    }
    meta.update(probe.camera_record)
    if _end_effectors(probe):
        meta["end_effectors"] = list(_end_effectors(probe))
    return meta
