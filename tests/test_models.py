"""models.load_checkpoint: a checkpoint of `train.py` rebuilds its model and its data settings;
models.best_checkpoint: the checkpoint of a run directory that evaluation reads."""

import pytest
import torch

from models import NVAE, CheckpointError, best_checkpoint, load_checkpoint


def test_checkpoint_is_self_describing(tiny_checkpoint):
    model, data_hparams = load_checkpoint(tiny_checkpoint)
    assert type(model) is NVAE
    assert data_hparams["env"] == "pointmass" and data_hparams["image_size"] == 16
    assert model.hparams.dt == 0.5 and model.hparams.action_dim == 2
    checkpoint = torch.load(tiny_checkpoint, weights_only=True)
    assert checkpoint["global_step"] == 4


def test_best_checkpoint_takes_the_latest_best_then_last(tmp_path):
    folder = tmp_path / "checkpoints"
    folder.mkdir()
    with pytest.raises(CheckpointError, match="train the run first"):
        best_checkpoint(tmp_path)
    (folder / "last.ckpt").touch()
    assert best_checkpoint(tmp_path) == folder / "last.ckpt"
    for step in (900, 1000):  # by step, not by name: "best-step=900" sorts after "best-step=1000"
        (folder / f"best-step={step}.ckpt").touch()
    assert best_checkpoint(tmp_path) == folder / "best-step=1000.ckpt"
