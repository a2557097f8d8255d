"""Resuming `train.py` after a SIGKILL, and the RNG state a checkpoint holds."""

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch
from conftest import ROOT, tiny_train_args

from models.resume import _last_checkpoint, newest_last_checkpoint, rng_states, set_rng_states, version_of
from models.resume import LAST_FILE


def train_command(tmp: Path, *extra: str) -> list[str]:
    """The tiny `train.py fit` as a subprocess command: no evaluation, last.ckpt every 2 steps."""
    return [sys.executable, "train.py", *tiny_train_args(tmp), "--eval_episodes", "0",
            "--checkpoint.every_n_train_steps", "2", "--trainer.val_check_interval", "1000", *extra]


def wait_for(path: Path, process: subprocess.Popen, timeout: float = 90) -> None:
    deadline = time.monotonic() + timeout
    while not path.exists():
        assert process.poll() is None, f"training exited ({process.returncode}) before writing {path}"
        assert time.monotonic() < deadline, f"no {path} after {timeout} s"
        time.sleep(0.05)


def train_scalar_steps(event_file: Path) -> list[int]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(event_file), size_guidance={"scalars": 0})
    events.Reload()
    return [event.step for event in events.Scalars("train/loss")]


def test_sigkilled_run_resumes_where_its_last_checkpoint_was(tmp_path):
    env = {**os.environ, "MUJOCO_GL": "egl"}
    run_dir = tmp_path / "runs" / "nvae" / "version_0"
    last = run_dir / "checkpoints" / LAST_FILE
    killed = subprocess.Popen(train_command(tmp_path, "--trainer.max_steps", "100000"), cwd=ROOT, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for(last, killed)
        time.sleep(0.5)  # kill it mid-training, possibly mid-write
    finally:
        killed.send_signal(signal.SIGKILL)
        killed.wait()
    saved = torch.load(last, weights_only=True)
    step = saved["global_step"]
    assert step >= 2 and step % 2 == 0

    resumed = subprocess.run(train_command(tmp_path, "--trainer.max_steps", str(step + 4), "--ckpt_path", "last"),
                             cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert f"Resuming from {last}" in resumed.stdout
    assert sorted(p.name for p in run_dir.parent.iterdir()) == ["version_0"], "the resumed run opened a new version"
    final = torch.load(last, weights_only=True)
    assert final["global_step"] == step + 4
    adam_steps = {int(s["step"]) for s in final["optimizer_states"][0]["state"].values()}
    assert adam_steps == {step + 4}, "the optimiser state restarted"
    assert final["loops"]["fit_loop"]["epoch_progress"]["current"]["completed"] >= saved["loops"]["fit_loop"][
        "epoch_progress"]["current"]["completed"]
    event_files = sorted(run_dir.glob("events.out.tfevents.*"), key=lambda p: p.stat().st_mtime)
    assert len(event_files) == 2, event_files
    assert min(train_scalar_steps(event_files[1])) > step - 1, "the resumed curve does not continue the old one"


def test_rng_states_round_trip():
    states = rng_states()
    first = (torch.rand(3), np.random.rand(3), random.random())
    set_rng_states(states)
    again = (torch.rand(3), np.random.rand(3), random.random())
    assert torch.equal(first[0], again[0]) and np.array_equal(first[1], again[1]) and first[2] == again[2]


def test_checkpoint_holds_the_rng_state_and_loads_weights_only(tiny_checkpoint):
    checkpoint = torch.load(tiny_checkpoint, weights_only=True)
    (ranks,) = [state["ranks"] for key, state in checkpoint["callbacks"].items() if key == "RNGState"]
    assert len(ranks) == 1 and set(ranks[0]) == {"torch", "cuda", "numpy", "python"}


def test_last_checkpoint_lookup(tmp_path):
    root = tmp_path / "runs" / "nvae"
    for version in ("version_0", "version_1"):
        (root / version / "checkpoints").mkdir(parents=True)
        (root / version / "checkpoints" / LAST_FILE).write_bytes(b"")
        time.sleep(0.01)
    newest = newest_last_checkpoint(root)
    assert newest == root / "version_1" / "checkpoints" / LAST_FILE
    assert version_of(newest, root) == "version_1"
    assert version_of(tmp_path / "elsewhere.ckpt", root) is None
    assert newest_last_checkpoint(tmp_path / "nothing") is None
    pinned = SimpleNamespace(version=0)  # --trainer.logger.init_args.version 0
    assert _last_checkpoint(root, pinned) == root / "version_0" / "checkpoints" / LAST_FILE
    assert _last_checkpoint(root, SimpleNamespace(version=None)) == newest


def test_checkpoint_frequency_in_steps_or_minutes():
    from datetime import timedelta

    import pytest

    from models.resume import LastCheckpoint
    from nvae.errors import UserError

    by_steps, by_time = LastCheckpoint(every_n_train_steps=25), LastCheckpoint(every_n_minutes=10)
    assert by_steps._every_n_train_steps == 25 and by_steps._train_time_interval is None
    assert by_time._train_time_interval == timedelta(minutes=10) and not by_time._every_n_train_steps
    with pytest.raises(UserError, match="must be positive"):
        LastCheckpoint(every_n_minutes=0)
