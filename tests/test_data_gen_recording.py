"""data_gen.recording: a dataset round trip, independent of the number of processes; a killed
generation resumes to the same bytes; shards read as one dataset; the end-effector positions."""

import os
import shutil
import signal
import time

import pytest
import torch
from conftest import SMALL, assert_same_data, start_python

from data_gen import make_env  # sets MUJOCO_GL before mujoco is imported
from data_gen.dataset import load_dataset
from data_gen.recording import generate_dataset
from nvae.errors import UserError


def test_dataset_round_trip_and_worker_independence(tiny_dataset, tmp_path):
    data, meta = load_dataset(tiny_dataset)
    assert meta["format_version"] == 2 and meta["env"] == "pointmass"
    assert (meta["episodes"], meta["steps"], meta["dt"]) == (4, 5, 0.5)
    assert data["pixels"].shape == (4, 6, 64, 64, 3) and data["pixels"].dtype == torch.uint8
    assert data["state"].shape == (4, 6, 2) and data["state"].dtype == torch.float32
    assert data["action"].shape == (4, 5, 2) and data["action"].dtype == torch.float32
    assert data["action"].abs().max() <= 1.0
    assert not (tiny_dataset.parent / "tiny.partial").exists()

    serial = generate_dataset("pointmass", episodes=4, steps=5, seed=3, out=tmp_path / "serial",
                              workers=1, progress=False)
    serial_data, _ = load_dataset(serial)
    for key in ("pixels", "state", "action"):
        assert torch.equal(serial_data[key], data[key]), key


def test_killed_generation_resumes_to_the_same_data(tmp_path):
    args = dict(env="pointmass", episodes=200, steps=10, seed=1, image_size=16, chunk_episodes=2)
    out = tmp_path / "killed"
    cli = [f"--{k.replace('_', '-')}={v}" for k, v in args.items()]
    run = start_python("-m", "data_gen", *cli, f"--out={out}", "--workers=2")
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


def test_shards_read_as_one_dataset(small_dataset, tmp_path):
    out = tmp_path / "sharded"
    partial = generate_dataset(**SMALL, out=out, workers=1, shard=(0, 3))
    assert partial == tmp_path / "sharded.partial" and not out.exists()
    with pytest.raises(UserError, match="unfinished: 2 of 6 chunks"):
        load_dataset(out)
    generate_dataset(**SMALL, out=out, workers=1, shard=(2, 3))
    assert generate_dataset(**SMALL, out=out, workers=2, shard=(1, 3)) == out
    assert_same_data(out, small_dataset)

    # shards of separate machines: merge their chunk directories, then run once more
    a, b = tmp_path / "a" / "data", tmp_path / "b" / "data"
    generate_dataset(**SMALL, out=a, workers=1, shard=(0, 2))
    generate_dataset(**SMALL, out=b, workers=1, shard=(1, 2))
    for chunk in (tmp_path / "b" / "data.partial" / "chunks").iterdir():
        shutil.copytree(chunk, tmp_path / "a" / "data.partial" / "chunks" / chunk.name)
    assert generate_dataset(**SMALL, out=a, workers=1) == a
    assert_same_data(a, small_dataset)


def test_unfinished_dataset_with_other_arguments_is_refused(tmp_path):
    out = tmp_path / "d"
    generate_dataset(**SMALL, out=out, workers=1, shard=(0, 6))
    with pytest.raises(UserError, match="other arguments.*steps 3 here, 4 now"):
        generate_dataset(**{**SMALL, "steps": 4}, out=out, workers=1)


def test_dataset_records_ee_pos(tmp_path):
    """A dataset of an arm records its end effectors' names and positions, (episodes, T + 1, 3 per
    effector), equal to the forward kinematics of the recorded states."""
    from data_gen.kinematics import forward_kinematics

    out = generate_dataset("double_reacher", episodes=2, steps=3, seed=0, out=tmp_path / "dr",
                           workers=1, progress=False)
    data, meta = load_dataset(out)
    assert meta["end_effectors"] == ["a_fingertip", "b_fingertip"]
    assert data["ee_pos"].shape == (2, 4, 6) and data["ee_pos"].dtype == torch.float32
    env = make_env("double_reacher")
    expected = forward_kinematics(env, data["state"].reshape(-1, 4).clone())
    assert torch.allclose(data["ee_pos"].reshape(-1, 6), expected, atol=1e-6)
