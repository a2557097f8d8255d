"""Multi-process training through Lightning's DDP: two CPU processes (gloo) in a subprocess."""

import os
import subprocess
import sys

import torch
from conftest import ROOT, tiny_train_args
from models.resume import LAST_FILE


def test_two_process_ddp_trains_and_checkpoints_every_rank_rng(tmp_path):
    command = [sys.executable, "train.py", *tiny_train_args(tmp_path), "--eval_episodes", "0",
               "--trainer.accelerator", "cpu", "--trainer.devices", "2", "--trainer.strategy", "ddp",
               "--collapse.every_n_steps", "2"]  # the collapse check all-reduces across ranks
    result = subprocess.run(command, cwd=ROOT, env={**os.environ, "MUJOCO_GL": "egl"},
                            capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stderr[-3000:]
    run_dir = tmp_path / "runs" / "nvae" / "version_0"
    assert sorted(p.name for p in run_dir.parent.iterdir()) == ["version_0"], "ranks disagreed on the run directory"
    checkpoint = torch.load(run_dir / "checkpoints" / LAST_FILE, weights_only=True)
    assert checkpoint["global_step"] == 4
    ranks = checkpoint["callbacks"]["RNGState"]["ranks"]
    assert len(ranks) == 2 and not torch.equal(ranks[0]["torch"], ranks[1]["torch"]), "ranks share one random stream"
    assert (run_dir / "eval" / "latent_map" / "metrics.json").is_file(), "rank 0 did not evaluate"
