"""models.guards: a non-finite loss or gradient stops `train.py` and keeps the last good
checkpoint, no checkpoint of non-finite weights is written, and posterior collapse is measured
(for every model) and warned."""

import pytest
import torch
from conftest import (
    MODELS,
    POSTERIORS,
    assert_last_good_checkpoint,
    error_line,
    fast_train_args,
    tiny_batch,
    tiny_model,
)

from models import NVAE
from models.guards import CollapseMonitor, NumericalGuard, latent_information
from nvae.errors import UserError
from train import main


def poison_from_step_3(monkeypatch, poison) -> None:
    original = NVAE.loss_terms

    def loss_terms(self, batch):
        terms = original(self, batch)
        return poison(self, terms) if self.training and self.global_step >= 3 else terms

    monkeypatch.setattr(NVAE, "loss_terms", loss_terms)


def test_nan_loss_stops_training_and_keeps_the_last_good_checkpoint(tmp_path, capsys, monkeypatch):
    poison_from_step_3(monkeypatch, lambda model, terms: {**terms, "kl": terms["kl"] * float("nan")})
    message = error_line(main, fast_train_args(tmp_path), capsys)
    assert "non-finite train loss at step 3" in message and "loss term 'kl'" in message, message
    assert_last_good_checkpoint(tmp_path, 2)


def test_nan_gradient_stops_training_before_the_update(tmp_path, capsys, monkeypatch):
    def poison(model, terms):  # finite loss, NaN gradient: d sqrt(0 · w) / dw = 0 · ∞
        weight = next(model.encoder.parameters())
        return {**terms, "reconstruction": terms["reconstruction"] + (weight * 0).sqrt().sum()}

    poison_from_step_3(monkeypatch, poison)
    message = error_line(main, fast_train_args(tmp_path), capsys)
    assert "non-finite gradient at step 3" in message and "encoder." in message, message
    assert_last_good_checkpoint(tmp_path, 2)


def test_no_checkpoint_of_non_finite_parameters():
    model = NVAE(image_size=16, encoder_channels=(8, 8), decoder_channels=(8, 8), feature_dim=8)
    with torch.no_grad():
        next(model.decoder.parameters()).fill_(float("inf"))
    with pytest.raises(UserError, match="refusing to write a checkpoint"):
        NumericalGuard().on_save_checkpoint(type("T", (), {"global_step": 7})(), model, {})


def test_latent_information_is_zero_for_a_collapsed_dimension():
    generator = torch.Generator().manual_seed(0)
    means = torch.stack([torch.randn(256, generator=generator), torch.zeros(256)], dim=-1)  # dim 1 ignores the image
    samples = means + 0.1 * torch.randn(16, 256, 2, generator=generator)
    information = latent_information(samples)
    assert information[0] > 2.0 and information[1] < 0.01


@pytest.mark.parametrize("posterior", POSTERIORS)
@pytest.mark.parametrize("name", list(MODELS))
def test_collapse_information_of_every_model(name, posterior):
    """The monitor's information is :func:`latent_information` of 8 posterior samples of every
    frame of the batch; an untrained model's posterior (σ 0.01 at the start, means spread by
    random images) is far from collapsed: over 0.1 nats on every axis, ten times the default
    threshold (the full covariance's second axis carries the least, about 0.5)."""
    model = tiny_model(name, posterior)
    pixels = tiny_batch()["pixels"]
    torch.manual_seed(0)
    information = CollapseMonitor(samples=8).information(model, pixels)
    torch.manual_seed(0)
    samples = model.encode(pixels).sample((8,))  # (8, B, T + 1, D)
    torch.testing.assert_close(information, latent_information(samples.reshape(8, -1, model.latent_dim)))
    assert (information > 10 * CollapseMonitor().threshold).all(), information


def test_posterior_collapse_is_warned_in_console_and_tensorboard(tmp_path, no_evaluation):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    args = fast_train_args(tmp_path, "--trainer.max_steps", "3", "--collapse.every_n_steps", "1",
                     "--collapse.patience_steps", "1", "--collapse.threshold", "1e9")
    with pytest.warns(UserWarning, match="posterior collapse"):
        cli = main(args)
    assert any(isinstance(c, CollapseMonitor) and c.warned for c in cli.trainer.callbacks)
    events = EventAccumulator(cli.trainer.log_dir, size_guidance={"tensors": 0, "scalars": 0})
    events.Reload()
    assert "collapse/min_information" in events.Tags()["scalars"]
    assert any("posterior_collapse" in tag for tag in events.Tags()["tensors"]), events.Tags()
