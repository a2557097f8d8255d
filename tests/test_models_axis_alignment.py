"""models.axis_alignment: renaming the latent axes changes no frame's encoding or drawing, only
which axis is which, and the check renames a latent laid out against its actions."""

import lightning as L
import pytest
import torch

from conftest import tiny_batch, tiny_model
from controllers.axes import Episodes, action_step_correlation, model_axes_agree
from data_gen import SequenceDataModule
from models import load_checkpoint
from models.axis_alignment import ActionAxesAlignment, realign_latent_axes
from nvae.distributions import latent_mean
from nvae.errors import UserError
from nvae.metrics import match_axes


def test_renamed_axes_encode_to_signed_reordered_means_and_adam_moments_follow():
    """x'_a = s_a x_π(a): the means move with their signs, the scales without, and so do Adam's
    first moments (with the signs) and second moments (without); the signed swap of two axes
    applied four times is the identity."""
    model = tiny_model("NVAE", "diagonal")
    optimiser = torch.optim.Adam(model.parameters())
    model.loss_terms(tiny_batch())["reconstruction"].backward()
    optimiser.step()
    model.eval()
    pixels = tiny_batch()["pixels"][0]
    q = model.encode(pixels)
    head, first = model.posterior.linear.weight, model.decoder.stem[0].weight
    moments = {k: v.clone() for k, v in optimiser.state[head].items()}
    decoder_moment = optimiser.state[first]["exp_avg"].clone()
    original = {name: p.clone() for name, p in model.named_parameters()}
    perm, signs = torch.tensor([1, 0]), torch.tensor([-1.0, 1.0])
    realign_latent_axes(model, perm, signs, optimiser)
    renamed = model.encode(pixels)
    torch.testing.assert_close(latent_mean(renamed), latent_mean(q)[:, perm] * signs)
    torch.testing.assert_close(renamed.stddev, q.stddev[:, perm])
    state = optimiser.state[head]
    torch.testing.assert_close(state["exp_avg"][:2], moments["exp_avg"][:2][perm] * signs[:, None])
    torch.testing.assert_close(state["exp_avg"][2:], moments["exp_avg"][2:][perm])
    torch.testing.assert_close(state["exp_avg_sq"][:2], moments["exp_avg_sq"][:2][perm])
    torch.testing.assert_close(optimiser.state[first]["exp_avg"], decoder_moment[:, perm] * signs)
    for _ in range(3):
        realign_latent_axes(model, perm, signs)
    for name, parameter in model.named_parameters():
        torch.testing.assert_close(parameter, original[name])


def test_the_decoder_draws_a_renamed_latent_as_it_drew_the_old_one():
    model = tiny_model("NVAE", "diagonal").eval()
    x = torch.randn(5, 2)
    before = model.decode(x)
    perm, signs = torch.tensor([1, 0]), torch.tensor([1.0, -1.0])
    realign_latent_axes(model, perm, signs)
    torch.testing.assert_close(model.decode(x[:, perm] * signs), before)


def test_only_the_diagonal_posterior_and_a_plain_decoder_can_be_renamed():
    with pytest.raises(UserError, match="diagonal posterior"):
        realign_latent_axes(tiny_model("NVAE", "full"), torch.tensor([1, 0]), torch.ones(2))


def test_the_check_renames_a_latent_laid_out_against_its_actions(tiny_checkpoint):
    """At the first validation the callback checks the validation episodes; afterwards each action
    moves its own latent axis forward, and a second validation checks nothing again."""
    model, data_hparams = load_checkpoint(tiny_checkpoint)
    callback = ActionAxesAlignment(step=0)
    trainer = L.Trainer(callbacks=[callback], limit_val_batches=1, enable_progress_bar=False,
                        enable_model_summary=False, accelerator="cpu", logger=False)
    datamodule = SequenceDataModule(**{k: v for k, v in data_hparams.items() if not k.startswith("_")})
    realign_latent_axes(model, torch.tensor([1, 0]), torch.tensor([-1.0, 1.0]))  # a swap, then the check
    trainer.validate(model, datamodule=datamodule, verbose=False)
    episodes = datamodule.val_episodes()
    validation = Episodes(episodes["pixels"], episodes["state"], episodes["action"], "validation")
    assert callback.checked and model_axes_agree(match_axes(action_step_correlation(model.eval(), validation)[0]))
    assert float(trainer.callback_metrics["val/axes_realigned"]) in (0.0, 1.0)
    weights = model.posterior.linear.weight.clone()
    trainer.validate(model, datamodule=datamodule, verbose=False)
    torch.testing.assert_close(model.posterior.linear.weight, weights)
    assert ActionAxesAlignment(step=5).state_dict() == {"checked": False}


def test_a_check_after_the_transition_is_released_is_refused(tiny_checkpoint):
    model, _ = load_checkpoint(tiny_checkpoint)
    with pytest.raises(UserError, match="transition held beyond that step"):
        ActionAxesAlignment(step=model.hparams.transition_warmup_steps).setup(None, model, "fit")
