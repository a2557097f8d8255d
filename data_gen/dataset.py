"""Recorded episodes on disk: the format and its reader (the writer is ``data_gen.recording``,
with ``data_gen.chunks``).

Format (``format_version`` 2). A finished dataset is a directory ``DIR/`` holding

* ``DIR/meta.json``: a JSON object with
    ``format_version`` (int, 2), ``env`` (the environment's name, see ``data_gen.registry``,
    or null for recordings without a simulator), ``dt`` (seconds per action),
    ``image_size`` (H = W), ``state_names``, ``state_low``, ``state_high`` (lists, length S),
    ``action_names``, ``action_low``, ``action_high`` (lists, length A), ``episodes`` (N),
    ``steps`` (T, actions per episode), ``frames`` (N (T+1)), ``seed``, ``actions`` (the
    action scheme's name) and ``action_scheme`` (its description, ``"random_walk(std=0.5)"``
    or ``"uniform"``, see ``data_gen.policies``), ``chunk_episodes`` (episodes per chunk
    while recording, C), ``arrays`` (for each array below: ``shape``, ``dtype`` and
    ``sha256``, a list with one hex digest per chunk: of the raw C-order bytes of episodes
    kC .. min((k+1)C, N) - 1), ``created`` (ISO 8601 UTC) and ``generation_seconds``
    (of the run that assembled it), ``camera`` (the name of the camera that rendered the
    frames; absent from datasets recorded before it was recorded: the environment's own) and,
    for a free camera of ``configs/cameras`` (``data_gen.cameras``), ``camera_pose`` (its
    azimuth, elevation, distance, lookat); articulated (joint-space) environments add
    ``end_effectors`` (the E MJCF site names, usually one);
* ``DIR/data/KEY.npy``: one NumPy ``.npy`` file per array, read memory-mapped:
    ``pixels`` uint8   (N, T+1, H, W, 3)  camera image of frame t
    ``state``  float32 (N, T+1, S)        true state at frame t
    ``action`` float32 (N, T, A)          ``action[:, t]`` is applied between frames t and t+1
    and, only where ``meta.json`` has ``end_effectors``,
    ``ee_pos`` float32 (N, T+1, 3 E)      world x, y, z (metres) of each end effector in turn
                                          at frame t, by forward kinematics of ``state``
                                          (``data_gen.kinematics``), for colouring latent
                                          maps in task space.

Your own recordings (another simulator, a real camera with joint encoders) in this format train
with ``python train.py fit --data.path DIR``: write the three arrays with ``np.save`` and a
``meta.json`` with at least the keys of ``REQUIRED_META`` (the other keys above are optional;
``env``, if given, names a simulator that reproduces the recordings), with one sha256 per C
episodes of each array. ``docs/examples/write_dataset.py`` writes one with plain numpy;
``docs/own_robot.md`` says how it is trained on and evaluated. :func:`load_dataset` checks such
a dataset as it checks a generated one.

Every episode of a generated dataset starts at rest at a state drawn uniformly from
[state_low, state_high], then follows random actions of the dataset's scheme
(``data_gen.policies``). Episode i of a dataset with seed s draws its initial state and then
its actions from
``np.random.default_rng(np.random.SeedSequence([s, i]))``, so the data depend neither on how
episodes are split over worker processes nor on how the work is split into runs or shards.

Writing (``data_gen.recording``, ``data_gen.chunks``). Episodes are recorded in chunks of C
episodes (chunk k holds episodes kC .. min((k+1)C, N) - 1) into ``DIR.partial/``:

* ``DIR.partial/plan.json``: the arguments that fix the data (env, episodes, steps, seed,
  image size, action scheme, C, and a camera where one is given, with a free camera's pose); a
  later run with other arguments is refused;
* ``DIR.partial/chunks/KKKKKK/``: ``pixels.npy``, ``state.npy``, ``action.npy`` of one chunk
  and ``chunk.json`` (its episode range, the sha256 of each array's raw bytes, the same
  digests ``meta.json`` lists for that chunk, and the id of the process that recorded it). A chunk is written to
  a temporary directory and renamed into place, so a chunk directory is always complete.

When every chunk is present the arrays are assembled into a temporary directory holding
``data/`` and ``meta.json``, which is renamed to ``DIR/`` (then ``DIR.partial/`` is
removed). So a directory named ``DIR`` is always a finished dataset, and a killed run
(SIGKILL included) loses at most the chunks it was recording: running the same command
again keeps the chunks whose checksums hold and records only the rest, giving the same
bytes as an uninterrupted run. Shard i of n (``--shard i/n``) records the contiguous
chunks ``floor(i K / n) .. floor((i+1) K / n) - 1`` of the K chunks; shards may run at once
into the same ``DIR.partial/`` (a shared disk), and whichever finds all chunks present
assembles ``DIR``. Shards recorded on machines without a shared disk are merged by copying
their ``DIR.partial/chunks/*`` into one ``DIR.partial/chunks/`` (with one ``plan.json``) and
running the command once more (any shard, or none), which only checks and assembles.
"""

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict
from tqdm import tqdm

from data_gen.registry import file_name
from nvae.errors import UserError

FORMAT_VERSION = 2
CHUNK_EPISODES = 8
#: the keys of ``meta.json`` that every dataset has (a dataset of your own recordings too)
REQUIRED_META = ("format_version", "dt", "image_size", "state_names", "state_low", "state_high",
                 "action_names", "episodes", "steps", "chunk_episodes", "arrays")
CHUNK_KEYS = ("pixels", "state", "action")  # recorded per chunk; ee_pos is derived from state


def dataset_name(env: str, episodes: int, steps: int, seed: int, image_size: int, actions: str = "random_walk",
                 camera: str | None = None) -> str:
    """Stable cache directory name, e.g. ``pointmass-e1000-t30-s0-64px-random_walk`` (a ``:`` in
    the environment's name becomes ``_``: ``dmc_point_mass-e1000-...``), with ``-camera_NAME``
    appended for a ``camera`` other than the environment's own (None)."""
    name = f"{file_name(env)}-e{episodes}-t{steps}-s{seed}-{image_size}px-{actions}"
    return name if camera is None else f"{name}-camera_{camera}"


def load_dataset(path: str | Path, verify: bool = True) -> tuple[TensorDict, dict]:
    """Open a dataset written by :func:`generate_dataset` and check it against its metadata.

    Checks the format version, the episode count (N > 0), every array's file size, shape and
    dtype and, with ``verify``, the sha256 of every chunk of every array (reads the whole
    dataset once: about a second per GB).

    Arguments:
        path: the dataset directory.
        verify: also compare the checksums (else only the cheap checks: a truncated file is
            still caught by its size, a corrupted byte is not).

    Returns:
        ``(data, meta)``: TensorDict (batch [N], keys as in the module docstring) of
        memory-mapped, copy-on-write tensors, and the ``meta.json`` dict.

    Raises:
        UserError: missing, unfinished, outdated, truncated, corrupted or empty dataset (one
        line, with the command that regenerates it).
    """
    path = Path(path)
    meta = read_meta(path)
    remedy = _remedy(meta, path)
    if meta.get("format_version") != FORMAT_VERSION:
        raise UserError(f"{path} has format_version {meta.get('format_version')}, expected "
                        f"{FORMAT_VERSION}; {remedy}")
    problem = _meta_problem(meta)
    if problem:
        raise UserError(f"{path / 'meta.json'} {problem}; {remedy}")
    if meta["episodes"] < 1:
        raise UserError(f"{path} is empty (0 episodes); {remedy}")
    arrays = {}
    for key, (shape, dtype) in _expected_layout(meta).items():
        file = path / "data" / f"{key}.npy"
        problem = _array_problem(file, shape, dtype, meta["arrays"].get(key, {}),
                                 meta["chunk_episodes"], verify)
        if problem:
            raise UserError(f"{path}: {problem}; {remedy}")
        arrays[key] = torch.from_numpy(np.load(file, mmap_mode="c"))
    return TensorDict(arrays, batch_size=[meta["episodes"]]), meta


def _meta_problem(meta: dict) -> str | None:
    """What ``meta.json`` lacks or gets wrong before its arrays are looked at, or None."""
    missing = [key for key in REQUIRED_META if key not in meta]
    if missing:
        return f"lacks {', '.join(repr(key) for key in missing)}"
    names = len(meta["state_names"])
    if not len(meta["state_low"]) == len(meta["state_high"]) == names:
        return (f"has {names} state_names but {len(meta['state_low'])} state_low and "
                f"{len(meta['state_high'])} state_high")
    if not (isinstance(meta["dt"], (int, float)) and meta["dt"] > 0):
        return f"has dt {meta['dt']!r}, expected seconds per action > 0"
    return None


def read_meta(path: str | Path) -> dict:
    """``path/meta.json`` as a dict (not checked; :func:`load_dataset` checks it), or a
    UserError saying why there is none and what to run."""
    path = Path(path)
    try:
        return json.loads((path / "meta.json").read_text())
    except (OSError, json.JSONDecodeError) as err:
        partial = partial_dir(path)
        if not path.exists() and (partial / "plan.json").exists():
            plan = json.loads((partial / "plan.json").read_text())
            n_chunks = math.ceil(plan["episodes"] / plan["chunk_episodes"])
            present = sum(1 for d in (partial / "chunks").glob("[0-9]" * 6))
            raise UserError(f"{path} is unfinished: {present} of {n_chunks} chunks in {partial}; "
                            f"finish it with: {generate_command(plan, path)}") from None
        what = "does not exist" if not path.exists() else f"has no readable meta.json ({err})"
        raise UserError(f"{path} {what}; generate it with: python -m data_gen --env ENV "
                        f"--episodes N --steps T --seed S --out {path} (or write your own "
                        "recordings in the format of data_gen/dataset.py)") from None


def _array_problem(file: Path, shape: tuple[int, ...], dtype: np.dtype, recorded: dict,
                   chunk_episodes: int, verify: bool) -> str | None:
    """What is wrong with one array file, or None."""
    if not file.exists():
        return f"{file.name} is missing"
    try:
        got_shape, got_dtype, offset = npy_header(file)
    except (OSError, ValueError) as err:
        return f"{file.name} has no valid .npy header ({err})"
    if (tuple(got_shape), got_dtype) != (shape, dtype):
        return f"{file.name} is {got_dtype} {tuple(got_shape)}, meta.json says {dtype} {shape}"
    size, expected = file.stat().st_size, offset + math.prod(shape) * dtype.itemsize
    if size != expected:
        return f"{file.name} is truncated or padded ({size} bytes, expected {expected})"
    if verify:
        digests = chunk_digests(np.load(file, mmap_mode="r"), chunk_episodes,
                                 desc=f"checking {file.name}")
        bad = [k for k, (got, want) in enumerate(zip(digests, recorded.get("sha256", [])))
               if got != want]
        if bad or len(digests) != len(recorded.get("sha256", [])):
            where = (f" of episodes {bad[0] * chunk_episodes}..{(bad[0] + 1) * chunk_episodes - 1}"
                     if bad else "")
            return f"{file.name} is corrupted (sha256{where} differs from meta.json)"
    return None


def _expected_layout(meta: dict) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Shape and dtype of every array, as implied by ``meta``."""
    n, t, size = meta["episodes"], meta["steps"], meta["image_size"]
    layout = {
        "pixels": ((n, t + 1, size, size, 3), np.dtype(np.uint8)),
        "state": ((n, t + 1, len(meta["state_names"])), np.dtype(np.float32)),
        "action": ((n, t, len(meta["action_names"])), np.dtype(np.float32)),
    }
    if "end_effectors" in meta:
        layout["ee_pos"] = ((n, t + 1, 3 * len(meta["end_effectors"])), np.dtype(np.float32))
    return layout


def partial_dir(out: Path) -> Path:
    """``DIR.partial``, where the dataset ``DIR`` is recorded until it is complete."""
    return out.parent / (out.name + ".partial")


def chunk_name(chunk: int) -> str:
    """Directory name of chunk ``chunk`` under ``DIR.partial/chunks/``."""
    return f"{chunk:06d}"


def chunk_range(plan: dict, chunk: int) -> tuple[int, int]:
    """(first episode, episode count) of chunk ``chunk``."""
    first = chunk * plan["chunk_episodes"]
    return first, min(plan["chunk_episodes"], plan["episodes"] - first)


def npy_header(file: Path) -> tuple[tuple[int, ...], np.dtype, int]:
    """(shape, dtype, offset of the data) of a ``.npy`` file, read by numpy's header functions
    without mapping the data (so that a truncated file is still described).

    Raises:
        ValueError: not a ``.npy`` file, or a Fortran-ordered one.
    """
    with open(file, "rb") as handle:
        version = np.lib.format.read_magic(handle)
        read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                       else np.lib.format.read_array_header_2_0)
        shape, fortran_order, dtype = read_header(handle)
        if fortran_order:
            raise ValueError("Fortran-ordered array")
        return tuple(shape), dtype, handle.tell()


def digest(array: np.ndarray) -> str:
    """sha256 of an array's raw C-order bytes (read in place from a memory map)."""
    return hashlib.sha256(np.ascontiguousarray(array).reshape(-1).view(np.uint8)).hexdigest()


def chunk_digests(array: np.ndarray, chunk_episodes: int, desc: str | None = None) -> list[str]:
    """``digest`` of every chunk of episodes of ``array`` (N, ...); with ``desc``, a progress
    bar for arrays over a GiB."""
    firsts = range(0, len(array), chunk_episodes)
    quiet = desc is None or array.nbytes < 2 ** 30
    return [digest(array[first:first + chunk_episodes])
            for first in tqdm(firsts, desc=desc, unit="chunk", disable=quiet)]


def generate_command(plan: dict, path: Path) -> str:
    """The ``python -m data_gen`` command that (re)builds the dataset of ``plan`` at ``path``."""
    chunk = plan.get("chunk_episodes", CHUNK_EPISODES)
    return (f"python -m data_gen --env {plan.get('env', 'ENV')} "
            f"--episodes {plan.get('episodes', 'N')} --steps {plan.get('steps', 'T')} "
            f"--seed {plan.get('seed', 'S')} --image-size {plan.get('image_size', 64)} "
            f"--actions {plan.get('actions', 'random_walk')}"
            + (f" --chunk-episodes {chunk}" if chunk != CHUNK_EPISODES else "")
            + f" --out {path}")


def _remedy(meta: dict, path: Path) -> str:
    """What to do about a bad dataset: for one that ``python -m data_gen`` wrote (it records the
    env, seed and action scheme), the command that removes it and builds it again; for other
    recordings, to write them again in this format."""
    if all(meta.get(key) is not None for key in ("env", "seed", "actions")):
        return f"regenerate with: rm -rf {path} && {generate_command(meta, path)}"
    return "write it again in the format of data_gen/dataset.py (docs/own_robot.md)"
