"""Recording a dataset: random-action episodes rendered in one or more processes, written in
atomic chunks, resumable after a kill and splittable into shards.

    generate_dataset("pointmass", episodes=1000, steps=30, seed=0, out=Path("data/pm"), workers=2)

(``python -m data_gen`` is its command line.) The layout on disk, in ``DIR.partial/`` while
recording and in ``DIR/`` once complete, is documented in ``data_gen.dataset``, with the reader.
This process records chunks itself; W - 1 more workers are forked from a worker server that has
imported this module once, so that each starts in milliseconds (they are started from a thread,
so this process records while the server is still importing). Every process takes the next
unrecorded chunk from a shared counter and writes it to disk itself.
"""

import errno
import json
import math
import multiprocessing
import os
import queue
import re
import shutil
import threading
import time
import uuid
from datetime import datetime, timezone
from multiprocessing import forkserver, get_context, spawn
from multiprocessing.queues import Queue
from multiprocessing.sharedctypes import Synchronized
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from data_gen.dataset import (
    CHUNK_EPISODES,
    CHUNK_KEYS,
    FORMAT_VERSION,
    chunk_digests,
    chunk_name,
    chunk_range,
    digest,
    npy_header,
    partial_dir,
)
from data_gen import WORKER_MODULES
from data_gen.mujoco_env import MujocoEnv
from data_gen.policies import ACTION_SCHEMES, sample_actions, scheme_description
from data_gen.registry import ENVS, make_env
from nvae.errors import UserError

WORKER_NAME = "data_gen-render-worker"  # the name of every rendering worker process
_STDLIB_PREPARATION_DATA = spawn.get_preparation_data


def episode_rng(seed: int, episode: int) -> np.random.Generator:
    """The generator of episode ``episode`` in a dataset with seed ``seed``."""
    return np.random.default_rng(np.random.SeedSequence([seed, episode]))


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
    rng = episode_rng(seed, episode)
    init_state = env.sample_state(rng)
    action_sequence = sample_actions(actions, rng, steps, len(env.action_names))
    size = env.image_size
    pixels = np.empty((steps + 1, size, size, 3), dtype=np.uint8)
    states = np.empty((steps + 1, len(env.state_names)), dtype=np.float32)
    env.place(init_state)
    pixels[0], states[0] = env.observe()
    for t, action in enumerate(action_sequence, start=1):
        env.advance(action)
        pixels[t], states[t] = env.observe()
    return {"pixels": pixels, "state": states, "action": action_sequence}


def start_worker_server(wait: bool = False) -> None:
    """Start the process that forks rendering workers, importing ``WORKER_MODULES`` once.

    Workers are forked from this clean server (no OpenGL context, no threads), so each starts
    in milliseconds instead of re-importing torch and torchrl. Call it early (the CLI does,
    before its own heavy imports) to overlap the server's imports with other work; later
    calls do nothing.

    Arguments:
        wait: return only once the server has finished its imports (forks a no-op process).
    """
    forkserver.set_forkserver_preload(WORKER_MODULES)
    spawn.get_preparation_data = _preparation_data  # see _preparation_data
    forkserver.ensure_running()
    if wait:
        process = get_context("forkserver").Process(target=os.getpid, name=f"{WORKER_NAME}-0")
        process.start()
        process.join()


def _preparation_data(name: str) -> dict:
    """``multiprocessing.spawn.get_preparation_data``, except that a process named
    ``WORKER_NAME...`` is not told to import the parent's main module before it starts.

    multiprocessing makes every forkserver child re-import the parent's ``__main__`` (its
    ``init_main_from_*`` entries), in case the target lives there. The workers' target and
    arguments live in this module, which the server has imported; under ``python train.py``
    the re-import of train.py (Lightning, the models) delayed each worker by 2.5-6 s. Other
    processes are left as multiprocessing makes them.
    """
    data = _STDLIB_PREPARATION_DATA(name)
    if name.startswith(WORKER_NAME):
        data.pop("init_main_from_name", None)
        data.pop("init_main_from_path", None)
    return data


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
) -> Path:
    """Record ``episodes`` episodes of ``steps`` random actions into ``out``, resuming the
    chunks already in ``out.partial`` (see the module docstring).

    Arguments:
        env: registry name of the environment (see ``data_gen.ENVS``).
        episodes: number of episodes N.
        steps: actions per episode T (each episode has T+1 frames).
        seed: dataset seed; episode i uses ``SeedSequence([seed, i])``.
        out: dataset directory to create; must not exist yet.
        workers: rendering processes, this one included: this process records chunks too,
            W - 1 more are forked from the worker server (see :func:`start_worker_server`).
        image_size: side of the square images in pixels.
        progress: show a progress bar over episodes.
        actions: the action scheme, one of ``data_gen.policies.ACTION_SCHEMES``.
        shard: ``(i, n)``: record only shard i of n (None: all chunks).
        chunk_episodes: episodes per chunk C (part of the plan: every run and shard of one
            dataset must use the same).

    Returns:
        ``out`` once the dataset is complete; ``out.partial`` when this shard is done but
        other shards' chunks are still missing.

    Raises:
        UserError: unknown ``env`` or scheme, non-positive counts, a bad shard, ``out``
        exists already, or ``out.partial`` holds a dataset with other arguments.
    """
    out = Path(out)
    _check_arguments(env, actions, shard, out, episodes=episodes, steps=steps, workers=workers,
                     image_size=image_size, chunk_episodes=chunk_episodes)
    start = time.perf_counter()
    plan = {"format_version": FORMAT_VERSION, "env": env, "episodes": episodes, "steps": steps,
            "seed": seed, "image_size": image_size, "actions": actions,
            "chunk_episodes": chunk_episodes}
    partial = partial_dir(out)
    chunks_dir = _open_partial(partial, plan, out)
    n_chunks = math.ceil(episodes / chunk_episodes)
    mine = range(n_chunks) if shard is None else range(shard[0] * n_chunks // shard[1],
                                                       (shard[0] + 1) * n_chunks // shard[1])
    done = _verified_chunks(chunks_dir, plan)
    todo = [k for k in mine if k not in done]
    probe = make_env(env, image_size=image_size)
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
        return _assemble(out, partial, plan, probe, time.perf_counter() - start)
    except OSError:
        if (out / "meta.json").exists():  # a concurrent shard assembled it (and took the chunks)
            return out
        raise


def _check_arguments(env: str, actions: str, shard: tuple[int, int] | None, out: Path,
                     **counts: int) -> None:
    """Raise a UserError naming the first bad argument of :func:`generate_dataset`."""
    if env not in ENVS:
        raise UserError(f"unknown env {env!r}; valid names: {', '.join(sorted(ENVS))}")
    if actions not in ACTION_SCHEMES:
        raise UserError(f"unknown action scheme {actions!r}; valid schemes: {', '.join(ACTION_SCHEMES)}")
    for name, value in counts.items():
        if value < 1:
            raise UserError(f"{name} must be positive, got {value}")
    if shard is not None and not 0 <= shard[0] < shard[1]:
        raise UserError(f"shard must be (i, n) with 0 <= i < n, got {shard}")
    if out.exists():
        raise UserError(f"{out} already exists (a finished dataset); remove it or choose another --out")


def _worker(plan: dict, chunks_dir: Path, todo: list[int], taken: Synchronized,
            results: Queue) -> None:
    """A rendering worker: takes the next chunk of ``todo`` (shared counter ``taken``) until
    none is left or the parent died; puts each chunk's episode count, or an error line, on
    ``results``."""
    torch.set_num_threads(1)  # processes are the parallelism
    parent = multiprocessing.parent_process()
    env = None
    try:
        env = make_env(plan["env"], image_size=plan["image_size"])
        while parent is None or parent.is_alive():
            chunk = _take(todo, taken)
            if chunk is None:
                break
            results.put(_write_chunk(env, plan, chunk, chunks_dir))
    except BaseException as err:  # noqa: BLE001 - reported to the parent, which raises
        results.put(f"{type(err).__name__}: {err}")
    finally:
        if env is not None:
            env.close()


def _take(todo: list[int], taken: Synchronized) -> int | None:
    """The next chunk of ``todo`` no process has taken yet (None: all taken)."""
    with taken.get_lock():
        index = taken.value
        taken.value += 1
    return todo[index] if index < len(todo) else None


def _write_chunk(env: MujocoEnv, plan: dict, chunk: int, chunks_dir: Path) -> int:
    """Record chunk ``chunk`` and write it atomically to ``chunks_dir``; returns its episode count."""
    first, count = chunk_range(plan, chunk)
    episodes = [record_episode(env, plan["seed"], i, plan["steps"], plan["actions"])
                for i in range(first, first + count)]
    tmp = chunks_dir / f".{chunk_name(chunk)}.{os.getpid()}.{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    sums = {}
    for key in CHUNK_KEYS:
        array = np.stack([episode[key] for episode in episodes])
        sums[key] = digest(array)
        np.save(tmp / f"{key}.npy", array)
    (tmp / "chunk.json").write_text(json.dumps({"chunk": chunk, "first": first, "count": count,
                                                "sha256": sums, "pid": os.getpid()}) + "\n")
    try:
        os.rename(tmp, chunks_dir / chunk_name(chunk))
    except OSError:  # written meanwhile by another run or shard: same bytes, keep theirs
        shutil.rmtree(tmp, ignore_errors=True)
    return count


def _record_chunks(todo: list[int], plan: dict, chunks_dir: Path, probe: MujocoEnv,
                   workers: int, bar: tqdm) -> None:
    """Record the chunks ``todo`` in this process and W - 1 workers forked from the worker
    server, each taking the next chunk when it is free. The workers are started from a thread:
    the first start waits for the server's imports (seconds), and this process records
    meanwhile."""
    if workers == 1 or len(todo) < 2:
        for chunk in todo:
            bar.update(_write_chunk(probe, plan, chunk, chunks_dir))
        return
    start_worker_server()
    context = get_context("forkserver")
    taken, results = context.Value("q", 0), context.Queue()
    processes = [context.Process(target=_worker, args=(plan, chunks_dir, todo, taken, results),
                                 name=f"{WORKER_NAME}-{i + 1}", daemon=True)
                 for i in range(min(workers, len(todo)) - 1)]
    start_errors: list[BaseException] = []
    starter = threading.Thread(target=_start_processes, args=(processes, start_errors), daemon=True)
    starter.start()
    remaining = len(todo)
    try:
        while (chunk := _take(todo, taken)) is not None:
            bar.update(_write_chunk(probe, plan, chunk, chunks_dir))
            remaining -= 1
            remaining -= _drain(results, bar, block=False)
        starter.join()
        if start_errors:
            raise RuntimeError(f"cannot start a rendering worker: {start_errors[0]}") from start_errors[0]
        while remaining > 0:
            if not any(process.is_alive() for process in processes) and results.empty():
                raise RuntimeError(f"rendering workers exited with {remaining} chunks unfinished "
                                   f"(exit codes {[p.exitcode for p in processes]})")
            remaining -= _drain(results, bar, block=True)
        for process in processes:
            process.join()
    finally:  # on an error or Ctrl-C, stop the workers this call started
        starter.join()
        for process in processes:
            if process.is_alive():
                process.terminate()


def _start_processes(processes: list, errors: list[BaseException]) -> None:
    """Start ``processes`` in turn; the first failure is appended to ``errors`` and ends it."""
    try:
        for process in processes:
            process.start()
    except BaseException as err:  # noqa: BLE001 - re-raised by the recording thread
        errors.append(err)


def _drain(results: Queue, bar: tqdm, block: bool) -> int:
    """Count the chunks the workers reported (waiting up to a second for one if ``block``)."""
    count = 0
    while True:
        try:
            message = results.get(timeout=1.0) if block and count == 0 else results.get_nowait()
        except queue.Empty:
            return count
        if isinstance(message, str):
            raise RuntimeError(f"a rendering worker failed: {message}")
        bar.update(message)
        count += 1


def _open_partial(partial: Path, plan: dict, out: Path) -> Path:
    """Create ``partial`` for ``plan``, or check that the one there has the same plan;
    returns its chunk directory."""
    try:
        (partial / "chunks").mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(f"cannot write {partial} ({err.strerror}); choose another --out") from None
    plan_file = partial / "plan.json"
    if plan_file.exists():
        try:
            old = json.loads(plan_file.read_text())
        except (OSError, json.JSONDecodeError):
            old = None
        if old != plan:
            differ = ", ".join(f"{k} {old.get(k)!r} here, {v!r} now" for k, v in plan.items()
                               if old and old.get(k) != v) or "unreadable plan.json"
            raise UserError(f"{partial} holds an unfinished dataset with other arguments "
                            f"({differ}); rerun with those, or remove it (rm -rf {partial}) "
                            f"and run again to start {out} anew")
    else:
        tmp = partial / f".plan.{os.getpid()}.json"
        tmp.write_text(json.dumps(plan, indent=2) + "\n")
        os.replace(tmp, plan_file)
    return partial / "chunks"


def _verified_chunks(chunks_dir: Path, plan: dict) -> set[int]:
    """Indices of the complete chunks whose files match their recorded checksums; a chunk that
    fails is removed (it will be recorded again)."""
    good = set()
    n_chunks = math.ceil(plan["episodes"] / plan["chunk_episodes"])
    for directory in sorted(chunks_dir.iterdir()):
        if not re.fullmatch(r"\d{6}", directory.name):
            continue  # a temporary directory of a killed run
        chunk = int(directory.name)
        if chunk < n_chunks and _chunk_problem(directory, plan, chunk) is None:
            good.add(chunk)
        else:
            shutil.rmtree(directory, ignore_errors=True)
    return good


def _chunk_problem(directory: Path, plan: dict, chunk: int) -> str | None:
    """What is wrong with a chunk directory, or None."""
    try:
        info = json.loads((directory / "chunk.json").read_text())
        if (info["first"], info["count"]) != chunk_range(plan, chunk):
            return "wrong episode range"
        for key in CHUNK_KEYS:
            array = np.load(directory / f"{key}.npy", mmap_mode="r")
            if len(array) != info["count"] or digest(array) != info["sha256"][key]:
                return f"{key}.npy checksum mismatch"
    except (OSError, ValueError, KeyError, json.JSONDecodeError) as err:
        return f"unreadable ({err})"
    return None


def _assemble(out: Path, partial: Path, plan: dict, probe: MujocoEnv, seconds: float) -> Path:
    """Concatenate the chunks into ``out`` (atomically) and remove ``partial``. The chunks are
    trusted: those found at the start of the run were verified, the others written by it."""
    meta, chunk_episodes = _metadata(plan, probe), plan["chunk_episodes"]
    build = partial / f".assemble.{os.getpid()}.{uuid.uuid4().hex[:8]}"
    (build / "data").mkdir(parents=True)
    chunk_dirs = [partial / "chunks" / chunk_name(k)
                  for k in range(math.ceil(plan["episodes"] / chunk_episodes))]
    infos = [json.loads((directory / "chunk.json").read_text()) for directory in chunk_dirs]
    meta["arrays"] = {}
    for key in CHUNK_KEYS:
        shape, dtype = _concatenate([directory / f"{key}.npy" for directory in chunk_dirs],
                                    build / "data" / f"{key}.npy")
        meta["arrays"][key] = {"shape": list(shape), "dtype": str(dtype),
                               "sha256": [info["sha256"][key] for info in infos]}
    if meta.get("end_effectors"):
        from data_gen.kinematics import end_effector_positions  # pytorch-kinematics: only here

        ee_pos = end_effector_positions(probe, np.load(build / "data" / "state.npy")).astype(np.float32)
        np.save(build / "data" / "ee_pos.npy", ee_pos)
        meta["arrays"]["ee_pos"] = {"shape": list(ee_pos.shape), "dtype": str(ee_pos.dtype),
                                    "sha256": chunk_digests(ee_pos, chunk_episodes)}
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


def _concatenate(parts: list[Path], target: Path) -> tuple[tuple[int, ...], np.dtype]:
    """Write the ``.npy`` file of the ``parts`` concatenated along axis 0, copying their raw
    bytes in the kernel (``copy_file_range``); returns its shape and dtype."""
    headers = [npy_header(part) for part in parts]
    (_, shape, dtype), offsets = headers[0][:3], [header[3] for header in headers]
    shape = (sum(header[1][0] for header in headers), *shape[1:])
    with open(target, "wb") as out:
        np.lib.format.write_array_header_1_0(
            out, {"descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": False,
                  "shape": shape})
        out.flush()
        for part, offset in zip(parts, offsets):
            with open(part, "rb") as src:
                _copy_tail(src, out, offset)
    return shape, dtype


def _copy_tail(src, out, offset: int) -> None:
    """Append the bytes of file ``src`` from ``offset`` on to file ``out``: in the kernel
    where the file system allows, else through a buffer."""
    length = os.fstat(src.fileno()).st_size - offset
    try:
        while length > 0:
            copied = os.copy_file_range(src.fileno(), out.fileno(), length, offset)
            if copied == 0:
                raise OSError(errno.EIO, f"{src.name} ended early")
            offset, length = offset + copied, length - copied
    except OSError as err:
        if err.errno not in (errno.EXDEV, errno.ENOSYS, errno.EOPNOTSUPP, errno.EINVAL):
            raise
        src.seek(offset)
        shutil.copyfileobj(src, out)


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
    }
    if _end_effectors(probe):
        meta["end_effectors"] = list(_end_effectors(probe))
    return meta
