"""`train.py` end to end on the shrunk default configuration."""

import json

import torch

from models import NVAE, load_checkpoint


def test_tiny_run_writes_checkpoints_logs_and_eval(tiny_run):
    checkpoints = sorted(p.name for p in (tiny_run / "checkpoints").iterdir())
    assert "last.ckpt" in checkpoints
    assert any(name.startswith("best-") for name in checkpoints)
    assert list(tiny_run.glob("events.out.tfevents.*")), "no TensorBoard event file"
    control = json.loads((tiny_run / "eval" / "control" / "metrics.json").read_text())
    assert control["episodes"] == 2 and 0.0 <= control["success_rate"] <= 1.0
    latent_map = json.loads((tiny_run / "eval" / "latent_map" / "metrics.json").read_text())
    assert len(latent_map["pearson"]) == 2


def test_checkpoint_is_self_describing(tiny_checkpoint):
    model, data_hparams = load_checkpoint(tiny_checkpoint)
    assert isinstance(model, NVAE)
    assert data_hparams["env"] == "pointmass" and data_hparams["image_size"] == 16
    assert model.hparams.dt == 0.5 and model.hparams.action_dim == 2
    checkpoint = torch.load(tiny_checkpoint, weights_only=False)
    assert checkpoint["global_step"] == 4


def test_tensorboard_has_every_loss_term_and_figures(tiny_run):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(tiny_run), size_guidance={"images": 0, "scalars": 0})
    events.Reload()
    scalars = set(events.Tags()["scalars"])
    for name in ("train/reconstruction", "train/kl", "train/loss", "val/neg_elbo", "weight/kl", "val/pearson_min"):
        assert name in scalars, f"{name} not logged; have {sorted(scalars)}"
    images = set(events.Tags()["images"])
    assert {"latent_map", "one_step_predictions"} <= images, images
