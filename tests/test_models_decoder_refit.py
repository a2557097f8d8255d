"""The decoder refit on frozen latents (models/decoder_refit.py), on the tiny run's checkpoint."""

import shutil

import pytest
import torch

from data_gen.datamodule import SequenceDataModule
from models import load_checkpoint
from models.decoder_refit import FOURIER_BANDS, RECORD_KEY, decoded_gain, refit_checkpoint


def _frames(checkpoint) -> torch.Tensor:
    _, data_hparams = load_checkpoint(checkpoint)
    datamodule = SequenceDataModule(**{k: v for k, v in data_hparams.items() if not k.startswith("_")})
    datamodule.prepare_data()
    datamodule.setup()
    return datamodule.train_episodes()["pixels"].flatten(0, 1)


@pytest.mark.parametrize("precision", ["32-true", "bf16-mixed"])
def test_refit_draws_better_leaves_the_rest_alone_and_is_done_once(tiny_checkpoint, tmp_path, precision):
    """In either precision the refit decoder draws better than the trained one, the rest of the
    model is untouched, and a second call finds the record and rewrites nothing."""
    path = tmp_path / "model.ckpt"
    shutil.copy(tiny_checkpoint, path)
    frames = _frames(tiny_checkpoint)
    trained, _ = load_checkpoint(path)
    record = refit_checkpoint(path, frames, frames, steps=60, precision=precision)
    assert record["precision"] == precision
    assert record["val_reconstruction_gain_after"] > record["val_reconstruction_gain_before"] + 0.1

    refit, _ = load_checkpoint(path)  # rebuilt from the rewritten hyper-parameters
    assert refit.hparams.decoder_fourier_bands == FOURIER_BANDS
    latents = refit.encode(frames).mean.detach()
    torch.testing.assert_close(refit.decoder.encoding.loc, latents.mean(0))
    assert decoded_gain(refit, frames) == record["val_reconstruction_gain_after"]
    for name, value in refit.state_dict().items():
        if not name.startswith("decoder."):
            torch.testing.assert_close(value, trained.state_dict()[name], rtol=0, atol=0)

    written = path.stat().st_mtime_ns
    assert refit_checkpoint(path, frames, frames, steps=60, precision=precision) == record
    assert path.stat().st_mtime_ns == written
    assert torch.load(path, weights_only=True)[RECORD_KEY] == record


def test_a_refit_decoder_with_an_mlp_stem_is_rebuilt_from_the_checkpoint(tiny_checkpoint, tmp_path):
    """With ``stem_hidden`` the refit decoder's stem has two hidden layers of that width, the
    checkpoint records it, and loading rebuilds the same decoder with the same output."""
    path = tmp_path / "model.ckpt"
    shutil.copy(tiny_checkpoint, path)
    frames = _frames(tiny_checkpoint)
    record = refit_checkpoint(path, frames, frames, steps=40, lr=3e-3, stem_hidden=24)
    assert record["stem_hidden"] == 24 and record["lr"] == 3e-3
    refit, _ = load_checkpoint(path)
    assert refit.hparams.decoder_stem_hidden == 24
    hidden = [layer.out_features for layer in refit.decoder.stem if isinstance(layer, torch.nn.Linear)]
    assert hidden[:2] == [24, 24] and len(hidden) == 3
    assert decoded_gain(refit, frames) == record["val_reconstruction_gain_after"]
