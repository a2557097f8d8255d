"""The transition refit on frozen latents (models/transition_refit.py), on the tiny run's checkpoint."""

import shutil

import pytest
import torch

from data_gen.datamodule import SequenceDataModule
from models import load_checkpoint
from models.decoder_refit import refit_checkpoint as refit_decoder_checkpoint
from models.transition_refit import (RECORD_KEY, latent_transitions, prediction_gain, refit_checkpoint,
                                     relative_step_error)


def _episodes(checkpoint):
    _, data_hparams = load_checkpoint(checkpoint)
    datamodule = SequenceDataModule(**{k: v for k, v in data_hparams.items() if not k.startswith("_")})
    datamodule.prepare_data()
    datamodule.setup()
    return datamodule.train_episodes()


@pytest.fixture
def drawing_checkpoint(tiny_checkpoint, tmp_path):
    """A copy of the tiny checkpoint whose decoder is refit to draw, so that a better prediction
    of the latent shows in the decoded frames."""
    path = tmp_path / "model.ckpt"
    shutil.copy(tiny_checkpoint, path)
    episodes = _episodes(path)
    refit_decoder_checkpoint(path, episodes["pixels"].flatten(0, 1), episodes["pixels"].flatten(0, 1), steps=150)
    return path


def test_the_refit_transition_predicts_the_latent_step_and_the_rest_is_untouched(drawing_checkpoint):
    """The refit transition predicts the latent's step better than the tiny run's (the relative
    step error falls well below it), is kept where it also predicts the frames better, and every
    other weight is bit for bit the trained one; a second call finds the record and rewrites
    nothing."""
    path, episodes = drawing_checkpoint, _episodes(drawing_checkpoint)
    trained, _ = load_checkpoint(path)
    record = refit_checkpoint(path, episodes, episodes, steps=300, lr=1e-2)
    assert record["val_relative_step_error_refit"] < 0.5 * record["val_relative_step_error_before"]
    assert record["transitions"] == len(episodes) * (episodes["pixels"].shape[1] - 2)
    assert record["seconds"] > 0
    assert record["kept"] == ("refit" if record["val_prediction_gain_refit"] > record["val_prediction_gain_before"]
                              else "trained")
    refit, _ = load_checkpoint(path)
    assert prediction_gain(refit, episodes) == record["val_prediction_gain_after"]
    assert relative_step_error(refit, latent_transitions(refit, episodes)) == pytest.approx(
        record["val_relative_step_error_after"])
    for name, value in refit.state_dict().items():
        if not name.startswith("transition.") or record["kept"] == "trained":
            torch.testing.assert_close(value, trained.state_dict()[name], rtol=0, atol=0)

    written = path.stat().st_mtime_ns
    assert refit_checkpoint(path, episodes, episodes, steps=300) == record
    assert path.stat().st_mtime_ns == written
    assert torch.load(path, weights_only=True)[RECORD_KEY] == record


def test_a_refit_that_predicts_worse_leaves_the_trained_transition(drawing_checkpoint):
    """One Adam step at a learning rate of 1000 throws the transition far off: the checkpoint keeps
    the trained transition bit for bit and holds the record."""
    path, episodes = drawing_checkpoint, _episodes(drawing_checkpoint)
    original = torch.load(path, weights_only=True)
    record = refit_checkpoint(path, episodes, episodes, steps=1, lr=1e3)
    assert record["kept"] == "trained"
    assert not record["val_prediction_gain_refit"] > record["val_prediction_gain_before"]
    assert record["val_prediction_gain_after"] == record["val_prediction_gain_before"]
    written = torch.load(path, weights_only=True)
    assert written[RECORD_KEY] == record
    for name, value in original["state_dict"].items():
        torch.testing.assert_close(written["state_dict"][name], value, rtol=0, atol=0)


def test_a_model_without_a_transition_to_refit_is_left_alone(tiny_checkpoint, tmp_path):
    """The fixed double integrator (A = 0, B = 0, C = 1) has nothing to fit: no record, the file
    unchanged."""
    path = tmp_path / "model.ckpt"
    checkpoint = torch.load(tiny_checkpoint, weights_only=True)
    checkpoint["hyper_parameters"]["transition"] = "fixed"
    checkpoint["state_dict"] = {k: v for k, v in checkpoint["state_dict"].items() if not k.startswith("transition.")}
    torch.save(checkpoint, path)
    written = path.stat().st_mtime_ns
    assert refit_checkpoint(path, _episodes(tiny_checkpoint), _episodes(tiny_checkpoint), steps=5) is None
    assert path.stat().st_mtime_ns == written


def test_only_a_newtonian_transition_is_refittable():
    """The NVAE's transition is refit; the fixed double integrator has nothing to fit, and the E2C's
    locally linear transition and the VAE have no Newtonian one."""
    from models import E2C, NVAE, VAE
    from models.transition_refit import refittable

    sizes = dict(latent_dim=2, action_dim=2, image_size=16, dt=0.5)
    assert refittable(NVAE(**sizes)) and not refittable(NVAE(**sizes, transition="fixed"))
    assert not refittable(E2C(**sizes)) and not refittable(VAE(**sizes))
