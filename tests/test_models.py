"""models.load_checkpoint: a checkpoint of `train.py` rebuilds its model and its data settings."""

import torch

from models import NVAE, load_checkpoint


def test_checkpoint_is_self_describing(tiny_checkpoint):
    model, data_hparams = load_checkpoint(tiny_checkpoint)
    assert type(model) is NVAE
    assert data_hparams["env"] == "pointmass" and data_hparams["image_size"] == 16
    assert model.hparams.dt == 0.5 and model.hparams.action_dim == 2
    checkpoint = torch.load(tiny_checkpoint, weights_only=True)
    assert checkpoint["global_step"] == 4
