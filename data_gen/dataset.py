"""Recorded episodes on disk: the format, the writer and the reader.

Format (``format_version`` 1). A dataset is a directory ``DIR/`` holding

* ``DIR/meta.json``: a JSON object with
    ``format_version`` (int, 1), ``env`` (registry name), ``dt`` (seconds per action),
    ``image_size`` (H = W), ``state_names``, ``state_low``, ``state_high`` (lists, length S),
    ``action_names``, ``action_low``, ``action_high`` (lists, length A), ``episodes`` (N),
    ``steps`` (T, actions per episode), ``seed``, ``actions`` (the action scheme's name) and
    ``action_scheme`` (its description, ``"random_walk(std=0.5)"`` or ``"uniform"``, see
    ``data_gen.policies``), ``created`` (ISO 8601 UTC) and
    ``generation_seconds``; articulated (joint-space) environments add ``end_effectors``
    (the E MJCF site names, usually one);
* ``DIR/data/``: a tensordict memory map (``TensorDict.load_memmap``), batch size [N], with
    ``pixels`` uint8   (N, T+1, H, W, 3)  camera image of frame t
    ``state``  float32 (N, T+1, S)        true state at frame t
    ``action`` float32 (N, T, A)          ``action[:, t]`` is applied between frames t and t+1
    and, only where ``meta.json`` has ``end_effectors``,
    ``ee_pos`` float32 (N, T+1, 3 E)      world x, y, z (metres) of each end effector in turn
                                          at frame t, by forward kinematics of ``state``
                                          (``data_gen.kinematics``), for colouring latent
                                          maps in task space.

Every episode starts at rest at a state drawn uniformly from [state_low, state_high], then
follows random actions of the dataset's scheme (``data_gen.policies``). Episode i of a dataset with seed s draws its initial state
and then its actions from ``np.random.default_rng(np.random.SeedSequence([s, i]))``, so the
data does not depend on how episodes are split over worker processes.

A dataset is written to ``DIR.partial/`` and renamed to ``DIR/`` when complete, so a
directory named ``DIR`` is always a finished dataset.
"""

import json
import math
import os
import shutil
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from datetime import datetime, timezone
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict
from tqdm import tqdm

from data_gen.mujoco_env import MujocoEnv
from data_gen.policies import ACTION_SCHEMES, sample_actions, scheme_description
from data_gen.registry import make_env

FORMAT_VERSION = 1


def dataset_name(env: str, episodes: int, steps: int, seed: int, image_size: int, actions: str = "random_walk") -> str:
    """Stable cache directory name, e.g. ``pointmass-e1000-t30-s0-64px-random_walk``."""
    return f"{env}-e{episodes}-t{steps}-s{seed}-{image_size}px-{actions}"


def episode_rng(seed: int, episode: int) -> np.random.Generator:
    """The generator of episode ``episode`` in a dataset with seed ``seed``."""
    return np.random.default_rng(np.random.SeedSequence([seed, episode]))


def record_episode(
    env: MujocoEnv, seed: int, episode: int, steps: int, actions: str = "random_walk"
) -> dict[str, np.ndarray]:
    """Record one episode of random actions from a uniformly drawn state at rest.

    Arguments:
        env: the environment to run.
        seed: dataset seed.
        episode: episode index i (with ``seed``, fixes the initial state and the actions).
        steps: number of actions T.
        actions: the action scheme, one of ``data_gen.policies.ACTION_SCHEMES``.

    Returns:
        dict with ``pixels uint8 (T+1, H, W, 3), ``state`` float32 (T+1, S),
        ``action`` float32 (T, A) and, for articulated environments, ``ee_pos`` float32
        (T+1, 3 E).
    """
    rng = episode_rng(seed, episode)
    init_state = env.sample_state(rng)
    action_sequence = sample_actions(actions, rng, steps, len(env.action_names))
    td = env.reset(TensorDict(init_state=torch.from_numpy(init_state)))
    pixels, states = [td["pixels"]], [td["state"]]
    for action in action_sequence:
        td = env.step(TensorDict(action=torch.from_numpy(action)))["next"]
        pixels.append(td["pixels"])
        states.append(td["state"])
    episode = {
        "pixels": torch.stack(pixels).numpy(),
        "state": torch.stack(states).numpy(),
        "action": action_sequence,
    }
    if _end_effectors(env):
        from data_gen.kinematics import forward_kinematics  # pytorch-kinematics: only here

        episode["ee_pos"] = forward_kinematics(env, torch.stack(states)).numpy()
    return episode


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
) -> Path:
    """Record ``episodes`` episodes of ``steps`` random actions into ``out``.

    Arguments:
        env: registry name of the environment (see ``data_gen.ENVS``).
        episodes: number of episodes N.
        steps: actions per episode T (each episode has T+1 frames).
        seed: dataset seed; episode i uses ``SeedSequence([seed, i])``.
        out: dataset directory to create; must not exist yet.
        workers: rendering processes (spawned); 1 records in this process.
        image_size: side of the square images in pixels.
        progress: show a progress bar over episodes.
        actions: the action scheme, one of ``data_gen.policies.ACTION_SCHEMES``.

    Returns:
        ``out``, holding the dataset described in this module's docstring.

    Raises:
        ValueError: unknown ``env`` or non-positive counts.
        FileExistsError: ``out`` already exists.
    """
    out = Path(out)
    if min(episodes, steps, workers, image_size) < 1:
        raise ValueError("episodes, steps, workers and image_size must be positive")
    if actions not in ACTION_SCHEMES:
        raise ValueError(f"unknown action scheme {actions!r}; valid schemes: {', '.join(ACTION_SCHEMES)}")
    if out.exists():
        raise FileExistsError(f"{out} already exists; remove it or choose another --out")
    probe = make_env(env, image_size=image_size)  # validates the name; gives the metadata
    partial = out.parent / (out.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)  # leftovers of an interrupted run
    partial.mkdir(parents=True)
    data = _allocate(partial / "data", probe, episodes, steps)

    start = time.perf_counter()
    bar = tqdm(total=episodes, unit="ep", desc=f"{env} episodes", disable=not progress)
    for first, chunk in _record_all(env, episodes, steps, seed, actions, workers, image_size, probe):
        n = len(chunk["action"])
        for key, value in chunk.items():
            data[key][first:first + n] = torch.from_numpy(value)
        bar.update(n)
    bar.close()
    meta = _metadata(env, probe, episodes, steps, seed, actions, time.perf_counter() - start)
    probe.close()
    (partial / "meta.json").write_text(json.dumps(meta, indent=2) + "\n")
    os.replace(partial, out)
    return out


def load_dataset(path: str | Path) -> tuple[TensorDict, dict]:
    """Open a dataset written by :func:`generate_dataset` and check it against its metadata.

    Arguments:
        path: the dataset directory.

    Returns:
        ``(data, meta)``: the memory-mapped TensorDict (batch [N], keys as in the module
        docstring) and the ``meta.json`` dict.

    Raises:
        ValueError: missing, outdated or inconsistent dataset (one line, with the command
        that regenerates it).
    """
    path = Path(path)
    try:
        meta = json.loads((path / "meta.json").read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ValueError(f"cannot read {path / 'meta.json'} ({err}); regenerate with: "
                         f"python -m data_gen --env ENV --episodes N --steps T --seed S "
                         f"--out {path}") from None
    redo = _regenerate_command(meta, path)
    if meta.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path} has format_version {meta.get('format_version')}, "
                         f"expected {FORMAT_VERSION}; regenerate with: {redo}")
    try:
        data = TensorDict.load_memmap(path / "data")
    except Exception as err:  # noqa: BLE001 - any failure means the same: regenerate
        raise ValueError(f"cannot load {path / 'data'} ({type(err).__name__}); "
                         f"regenerate with: {redo}") from None
    try:
        layout = _expected_layout(meta)
    except KeyError as err:
        raise ValueError(f"{path / 'meta.json'} lacks {err}; regenerate with: {redo}") from None
    for key, (shape, dtype) in layout.items():
        got = (tuple(data[key].shape), data[key].dtype) if key in data.keys() else None
        if got != (shape, dtype):
            raise ValueError(f"{path}: {key} is {got}, meta.json says {(shape, dtype)}; "
                             f"regenerate with: {redo}")
    return data, meta


# ----- internals ----------------------------------------------------------------------------

_WORKER_ENV: MujocoEnv | None = None  # one environment per worker process


def _init_worker(env: str, image_size: int) -> None:
    """Pool initializer: build this process's environment once."""
    global _WORKER_ENV
    _WORKER_ENV = make_env(env, image_size=image_size)


def _record_chunk(first: int, count: int, steps: int, seed: int, actions: str) -> tuple[int, dict]:
    """Record episodes ``first .. first+count-1`` with the worker's environment.

    Returns:
        ``(first, arrays)`` with arrays stacked over the chunk: pixels (n, T+1, H, W, 3),
        state (n, T+1, S), action (n, T, A).
    """
    episodes = [record_episode(_WORKER_ENV, seed, i, steps, actions) for i in range(first, first + count)]
    return first, {key: np.stack([ep[key] for ep in episodes]) for key in episodes[0]}


def _record_all(env: str, episodes: int, steps: int, seed: int, actions: str, workers: int,
                image_size: int, probe: MujocoEnv):
    """Yield ``(first_episode, arrays)`` chunks (in any order), in process or from a spawn pool."""
    chunk = max(1, min(16, math.ceil(episodes / (4 * workers))))
    starts = range(0, episodes, chunk)
    if workers == 1:
        global _WORKER_ENV
        _WORKER_ENV = probe
        for first in starts:
            yield _record_chunk(first, min(chunk, episodes - first), steps, seed, actions)
        _WORKER_ENV = None
        return
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn"),
                             initializer=_init_worker, initargs=(env, image_size)) as pool:
        futures = [pool.submit(_record_chunk, first, min(chunk, episodes - first), steps, seed, actions)
                   for first in starts]
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:  # on an error or Ctrl-C, do not wait for the chunks not yet started
            pool.shutdown(wait=False, cancel_futures=True)


def _allocate(path: Path, env: MujocoEnv, episodes: int, steps: int) -> TensorDict:
    """Empty memory-mapped arrays for the whole dataset (nothing is held in RAM)."""
    size, n_state, n_action = env.image_size, len(env.state_names), len(env.action_names)
    layout = TensorDict(
        pixels=torch.empty(episodes, steps + 1, size, size, 3, dtype=torch.uint8, device="meta"),
        state=torch.empty(episodes, steps + 1, n_state, dtype=torch.float32, device="meta"),
        action=torch.empty(episodes, steps, n_action, dtype=torch.float32, device="meta"),
        batch_size=[episodes],
    )
    if _end_effectors(env):
        layout["ee_pos"] = torch.empty(episodes, steps + 1, 3 * len(_end_effectors(env)),
                                       dtype=torch.float32, device="meta")
    return layout.memmap_like(path)


def _end_effectors(env: MujocoEnv) -> tuple[str, ...]:
    """Site names of an articulated environment's end effectors; () for the others."""
    return tuple(getattr(env, "end_effectors", ()))


def _metadata(env: str, probe: MujocoEnv, episodes: int, steps: int, seed: int, actions: str,
              seconds: float) -> dict:
    """The ``meta.json`` dict (see the module docstring)."""
    meta = {
        "format_version": FORMAT_VERSION,
        "env": env,
        "dt": probe.dt,
        "image_size": probe.image_size,
        "state_names": list(probe.state_names),
        "state_low": [float(v) for v in probe.state_low],
        "state_high": [float(v) for v in probe.state_high],
        "action_names": list(probe.action_names),
        "action_low": [float(v) for v in probe.action_low],
        "action_high": [float(v) for v in probe.action_high],
        "episodes": episodes,
        "steps": steps,
        "seed": seed,
        "actions": actions,
        "action_scheme": scheme_description(actions),
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "generation_seconds": round(seconds, 3),
    }
    if _end_effectors(probe):
        meta["end_effectors"] = list(_end_effectors(probe))
    return meta


def _expected_layout(meta: dict) -> dict[str, tuple[tuple[int, ...], torch.dtype]]:
    """Shape and dtype of every array, as implied by ``meta``."""
    n, t, size = meta["episodes"], meta["steps"], meta["image_size"]
    layout = {
        "pixels": ((n, t + 1, size, size, 3), torch.uint8),
        "state": ((n, t + 1, len(meta["state_names"])), torch.float32),
        "action": ((n, t, len(meta["action_names"])), torch.float32),
    }
    if "end_effectors" in meta:
        layout["ee_pos"] = ((n, t + 1, 3 * len(meta["end_effectors"])), torch.float32)
    return layout


def _regenerate_command(meta: dict, path: Path) -> str:
    """The ``python -m data_gen`` command that rebuilds the dataset described by ``meta``."""
    return (f"rm -rf {path} && python -m data_gen --env {meta.get('env', 'ENV')} "
            f"--episodes {meta.get('episodes', 'N')} --steps {meta.get('steps', 'T')} "
            f"--seed {meta.get('seed', 'S')} --image-size {meta.get('image_size', 64)} "
            f"--actions {meta.get('actions', 'random_walk')} "
            f"--out {path}")
