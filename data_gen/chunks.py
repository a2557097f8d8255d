"""The chunk store of a dataset being recorded, ``DIR.partial/``: its plan, chunk directories
written atomically, checked when a run resumes, and concatenated into the dataset's arrays.

The layout is documented in ``data_gen.dataset``; ``data_gen.recording`` records the episodes.
"""

import json
import math
import os
import re
import shutil
import uuid
from pathlib import Path

import numpy as np

from data_gen.dataset import CHUNK_KEYS, chunk_name, chunk_range, digest
from nvae.errors import UserError


def open_partial(partial: Path, plan: dict, out: Path) -> Path:
    """Create ``partial`` for ``plan``, or check that the one there has the same plan;
    returns its chunk directory.

    Raises:
        UserError: ``partial`` cannot be written, or holds a dataset with another plan.
    """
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


def write_chunk(chunks_dir: Path, chunk: int, first: int, arrays: dict[str, np.ndarray]) -> None:
    """Write chunk ``chunk`` (episodes ``first`` on) atomically: its ``CHUNK_KEYS`` arrays, each
    (C, ...), and ``chunk.json`` go to a temporary directory that is renamed into place. A chunk
    written meanwhile by another run or shard holds the same bytes; that one is kept."""
    tmp = chunks_dir / f".{chunk_name(chunk)}.{os.getpid()}.{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    sums = {}
    for key in CHUNK_KEYS:
        sums[key] = digest(arrays[key])
        np.save(tmp / f"{key}.npy", arrays[key])
    (tmp / "chunk.json").write_text(json.dumps({"chunk": chunk, "first": first,
                                                "count": len(arrays[CHUNK_KEYS[0]]),
                                                "sha256": sums, "pid": os.getpid()}) + "\n")
    try:
        os.rename(tmp, chunks_dir / chunk_name(chunk))
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)


def verified_chunks(chunks_dir: Path, plan: dict) -> set[int]:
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


def concatenate_chunks(chunks_dir: Path, n_chunks: int, data_dir: Path) -> dict[str, dict]:
    """Write ``data_dir/KEY.npy`` for every key of ``CHUNK_KEYS``: chunks 0 .. K-1 concatenated
    along the episode axis. The chunks are trusted (verified when the run started, or written
    by it).

    Returns:
        ``meta.json``'s ``arrays`` entry of each key: ``shape``, ``dtype`` and ``sha256`` (the
        chunks' recorded digests, in order).
    """
    directories = [chunks_dir / chunk_name(k) for k in range(n_chunks)]
    infos = [json.loads((directory / "chunk.json").read_text()) for directory in directories]
    arrays = {}
    for key in CHUNK_KEYS:
        joined = _concatenate([directory / f"{key}.npy" for directory in directories],
                              data_dir / f"{key}.npy")
        arrays[key] = {"shape": list(joined.shape), "dtype": str(joined.dtype),
                       "sha256": [info["sha256"][key] for info in infos]}
    return arrays


def _concatenate(parts: list[Path], target: Path) -> np.memmap:
    """Write the ``.npy`` file ``target`` of the ``parts`` concatenated along axis 0, from their
    memory maps into its own (``np.lib.format.open_memmap``); returns it, memory-mapped."""
    sources = [np.load(part, mmap_mode="r") for part in parts]
    joined = np.lib.format.open_memmap(target, mode="w+", dtype=sources[0].dtype,
                                       shape=(sum(len(s) for s in sources), *sources[0].shape[1:]))
    np.concatenate(sources, out=joined)
    joined.flush()
    return joined
