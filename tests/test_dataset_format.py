"""Tests of the dataset format's guarantees: a killed generation resumes to the same bytes,
shards read as one dataset, a worker's error fails the run, and loading rejects truncated,
corrupted, outdated or empty data."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from tqdm import tqdm

from data_gen import make_env  # sets MUJOCO_GL before mujoco is imported
from data_gen.dataset import load_dataset
from data_gen.recording import generate_dataset
from data_gen.workers import start_worker_server
from nvae.errors import UserError

REPO = Path(__file__).resolve().parents[1]
SMALL = dict(env="pointmass", episodes=12, steps=3, seed=7, image_size=16, chunk_episodes=2,
             progress=False)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """An uninterrupted, unsharded dataset recorded in this process."""
    return generate_dataset(**SMALL, out=tmp_path_factory.mktemp("ref") / "ref", workers=1)


def assert_same_data(a: Path, b: Path) -> None:
    (data_a, meta_a), (data_b, meta_b) = load_dataset(a), load_dataset(b)
    assert meta_a["arrays"] == meta_b["arrays"]  # shapes, dtypes and sha256 of every file
    assert set(data_a.keys()) == set(data_b.keys())
    for key in data_a.keys():
        assert torch.equal(data_a[key], data_b[key]), key


def _python(*args: str, **kwargs) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    return subprocess.Popen([sys.executable, *args], cwd=REPO, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kwargs)


def test_killed_generation_resumes_to_the_same_data(tmp_path):
    args = dict(env="pointmass", episodes=200, steps=10, seed=1, image_size=16, chunk_episodes=2)
    out = tmp_path / "killed"
    cli = [f"--{k.replace('_', '-')}={v}" for k, v in args.items()]
    run = _python("-m", "data_gen", *cli, f"--out={out}", "--workers=2")
    chunks, deadline = out.with_name("killed.partial") / "chunks", time.monotonic() + 90
    while not (chunks.is_dir() and len(list(chunks.glob("[0-9]" * 6))) >= 3):
        assert run.poll() is None and time.monotonic() < deadline, run.stderr.read()
        time.sleep(0.005)
    run.send_signal(signal.SIGKILL)
    run.wait()
    assert not out.exists()  # nothing that looks like a finished dataset
    with pytest.raises(UserError, match=r"unfinished: \d+ of 100 chunks.*python -m data_gen"):
        load_dataset(out)
    finished = sorted(chunks.glob("[0-9]" * 6))
    assert 3 <= len(finished) < 100
    with open(finished[0] / "pixels.npy", "r+b") as f:  # a damaged chunk is recorded again
        f.seek(-1, os.SEEK_END)
        f.write(b"\x01")

    assert generate_dataset(**args, out=out, progress=False, workers=1) == out
    assert not out.with_name("killed.partial").exists()
    reference = generate_dataset(**args, out=tmp_path / "uninterrupted", progress=False, workers=1)
    assert_same_data(out, reference)


def test_forked_workers_record_the_same_bytes(tmp_path):
    args = dict(env="pointmass", episodes=400, steps=5, seed=2, image_size=16, chunk_episodes=4,
                progress=False)
    start_worker_server(wait=True)  # so that the worker starts at once and takes its share
    out = tmp_path / "parallel"
    partial = generate_dataset(**args, out=out, workers=2, shard=(0, 2))
    recorders = {json.loads(info.read_text())["pid"] for info in partial.glob("chunks/*/chunk.json")}
    assert os.getpid() in recorders and len(recorders) == 2  # this process and one worker
    assert generate_dataset(**args, out=out, workers=2, shard=(1, 2)) == out
    assert_same_data(out, generate_dataset(**args, out=tmp_path / "serial", workers=1))


def test_a_failing_worker_fails_the_run_with_its_error(tmp_path):
    """This process records with a working environment; the worker's cannot be made."""
    from data_gen.recording import _record_chunks

    start_worker_server(wait=True)
    plan = {"env": "nowhere", "episodes": 400, "steps": 3, "seed": 7, "image_size": 16,
            "actions": "random_walk", "chunk_episodes": 2}
    with pytest.raises(RuntimeError, match="a rendering worker failed: .*unknown env 'nowhere'"):
        _record_chunks(list(range(200)), plan, tmp_path, make_env("pointmass", image_size=16),
                       workers=2, bar=tqdm(disable=True))


WORKER_SCRIPT = """
import json, os, sys
from pathlib import Path
with open(sys.argv[1], "a") as marker:  # one line each time this script is executed
    marker.write(__name__ + "\\n")
if __name__ == "__main__":
    from data_gen.recording import generate_dataset
    from data_gen.workers import start_worker_server
    start_worker_server(wait=True)
    partial = generate_dataset("pointmass", episodes=400, steps=5, seed=2, out=Path(sys.argv[2]),
                               workers=2, image_size=16, chunk_episodes=4, progress=False, shard=(0, 2))
    print(len({json.loads(info.read_text())["pid"] for info in partial.glob("chunks/*/chunk.json")}))
"""


def test_workers_do_not_run_the_main_script_again(tmp_path):
    """multiprocessing would re-import the parent's main script in every worker (under
    ``python train.py``: Lightning and the models, seconds per worker)."""
    script, marker = tmp_path / "main_script.py", tmp_path / "imports.txt"
    script.write_text(WORKER_SCRIPT)
    result = subprocess.run([sys.executable, str(script), str(marker), str(tmp_path / "data")],
                            cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO), "MUJOCO_GL": "egl"},
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split()[-1] == "2"  # a worker recorded chunks too
    assert marker.read_text().split() == ["__main__"]  # ... without running this script


def test_shards_read_as_one_dataset(reference, tmp_path):
    out = tmp_path / "sharded"
    partial = generate_dataset(**SMALL, out=out, workers=1, shard=(0, 3))
    assert partial == tmp_path / "sharded.partial" and not out.exists()
    with pytest.raises(UserError, match="unfinished: 2 of 6 chunks"):
        load_dataset(out)
    generate_dataset(**SMALL, out=out, workers=1, shard=(2, 3))
    assert generate_dataset(**SMALL, out=out, workers=2, shard=(1, 3)) == out
    assert_same_data(out, reference)

    # shards of separate machines: merge their chunk directories, then run once more
    a, b = tmp_path / "a" / "data", tmp_path / "b" / "data"
    generate_dataset(**SMALL, out=a, workers=1, shard=(0, 2))
    generate_dataset(**SMALL, out=b, workers=1, shard=(1, 2))
    for chunk in (tmp_path / "b" / "data.partial" / "chunks").iterdir():
        shutil.copytree(chunk, tmp_path / "a" / "data.partial" / "chunks" / chunk.name)
    assert generate_dataset(**SMALL, out=a, workers=1) == a
    assert_same_data(a, reference)


def test_unfinished_dataset_with_other_arguments_is_refused(tmp_path):
    out = tmp_path / "d"
    generate_dataset(**SMALL, out=out, workers=1, shard=(0, 6))
    with pytest.raises(UserError, match="other arguments.*steps 3 here, 4 now"):
        generate_dataset(**{**SMALL, "steps": 4}, out=out, workers=1)


@pytest.fixture
def copy(reference, tmp_path) -> Path:
    target = tmp_path / "copy"
    shutil.copytree(reference, target)
    return target


def _edit_meta(path: Path, **changes) -> None:
    meta = json.loads((path / "meta.json").read_text())
    (path / "meta.json").write_text(json.dumps({**meta, **changes}))


def test_load_rejects_truncated(copy):
    pixels = copy / "data" / "pixels.npy"
    os.truncate(pixels, pixels.stat().st_size - 100)
    with pytest.raises(UserError, match=r"pixels.npy is truncated.*rm -rf .*python -m data_gen "
                                        r"--env pointmass --episodes 12 --steps 3 --seed 7"):
        load_dataset(copy, verify=False)  # caught by the cheap size check alone


def test_load_rejects_corrupted(copy):
    with open(copy / "data" / "state.npy", "r+b") as f:
        f.seek(-3, os.SEEK_END)
        f.write(b"\xff")
    load_dataset(copy, verify=False)  # same size, shape and dtype: only the checksum sees it
    with pytest.raises(UserError, match="state.npy is corrupted.*python -m data_gen"):
        load_dataset(copy)


def test_load_rejects_other_format_version_and_inconsistent_meta(copy):
    _edit_meta(copy, format_version=1)
    with pytest.raises(UserError, match="format_version 1, expected 2; regenerate with"):
        load_dataset(copy)
    _edit_meta(copy, format_version=2, steps=4)
    with pytest.raises(UserError, match=r"pixels.npy is uint8 \(12, 4, 16, 16, 3\), meta.json "
                                        r"says uint8 \(12, 5, 16, 16, 3\)"):
        load_dataset(copy)


def test_empty_and_missing_datasets_fail_clearly(copy, tmp_path):
    _edit_meta(copy, episodes=0)
    with pytest.raises(UserError, match="empty"):
        load_dataset(copy)
    with pytest.raises(UserError, match="episodes must be positive"):
        generate_dataset(**{**SMALL, "episodes": 0}, out=tmp_path / "none")
    with pytest.raises(UserError, match="does not exist; generate it with: python -m data_gen"):
        load_dataset(tmp_path / "nowhere")


def test_cli_errors_are_one_line(tmp_path):
    for bad, message in ((["--shard", "2/2"], "--shard: must be i/n"),
                         (["--episodes", "-1"], "--episodes must be positive")):
        args = ["--env", "pointmass", "--episodes", "2", "--steps", "3", "--out", str(tmp_path / "x")]
        run = _python("-m", "data_gen", *args, *bad)
        _, stderr = run.communicate(timeout=60)
        assert run.returncode == 2 and message in stderr and len(stderr.strip().splitlines()) == 1
