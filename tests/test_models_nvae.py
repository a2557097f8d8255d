"""models.nvae.NVAE's own options: the present-frame reconstruction, the transition warm-up and
the prior's damping per axis."""

import lightning as L
import pytest
import torch
from conftest import TINY_MODEL, seeded_loss, tiny_batch, tiny_model

from models import NVAE, load_checkpoint


def test_present_reconstruction_decodes_the_posterior_sample():
    batch = tiny_batch()
    future, present = tiny_model("NVAE", "diagonal"), tiny_model("NVAE", "diagonal")
    present.hparams.reconstruction = "present"
    terms_future, _ = seeded_loss(future, batch)
    terms_present, _ = seeded_loss(present, batch)
    torch.testing.assert_close(terms_future["kl"], terms_present["kl"])
    assert not torch.equal(terms_future["reconstruction"], terms_present["reconstruction"])
    with pytest.raises(ValueError, match="unknown reconstruction"):
        NVAE(reconstruction="past", **TINY_MODEL)


def test_nvae_transition_warmup_holds_the_initial_coefficients():
    model = NVAE(transition_warmup_steps=5, **TINY_MODEL)
    trainer = L.Trainer(max_steps=3, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, accelerator="cpu")
    batches = [tiny_batch(seed) for seed in range(3)]
    before_transition = [p.detach().clone() for p in model.transition.parameters()]
    before_encoder = [p.detach().clone() for p in model.encoder.parameters()]
    trainer.fit(model, train_dataloaders=torch.utils.data.DataLoader(batches, batch_size=None))
    assert all(torch.equal(a, b) for a, b in zip(before_transition, model.transition.parameters()))
    assert not all(torch.equal(a, b) for a, b in zip(before_encoder, model.encoder.parameters()))
    A, B_, C = model.transition.coefficients(torch.randn(4, 2), torch.randn(4, 2), torch.randn(4, 2))
    assert (A == 0).all() and (B_ == -1).all() and (C == 1).all()

    model.hparams.transition_warmup_steps = 0  # after the warm-up the transition learns
    trainer = L.Trainer(max_steps=2, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, accelerator="cpu")
    trainer.fit(model, train_dataloaders=torch.utils.data.DataLoader(batches, batch_size=None))
    assert not all(torch.equal(a, b) for a, b in zip(before_transition, model.transition.parameters()))


def test_a_damping_per_axis_survives_the_checkpoint(tmp_path):
    """``initial_damping`` of one value per latent axis reaches the transition's B and is rebuilt
    from the hyper-parameters when the checkpoint is loaded (the weights-only loader)."""
    model = NVAE(initial_damping=[3.0, 7.0], **TINY_MODEL)
    trainer = L.Trainer(max_steps=1, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, accelerator="cpu")
    trainer.fit(model, train_dataloaders=torch.utils.data.DataLoader([tiny_batch()], batch_size=None))
    trainer.save_checkpoint(tmp_path / "model.ckpt")
    loaded, _ = load_checkpoint(tmp_path / "model.ckpt")
    _, B, _ = loaded.transition.coefficients(torch.randn(4, 2), torch.randn(4, 2), torch.randn(4, 2))
    torch.testing.assert_close(B, torch.tensor([-3.0, -7.0]).expand(4, 2))
