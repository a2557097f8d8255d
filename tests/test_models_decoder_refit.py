"""The decoder refit on frozen latents (models/decoder_refit.py), on the tiny run's checkpoint."""

import shutil
from pathlib import Path

import pytest
import torch

from data_gen.datamodule import SequenceDataModule
from models import load_checkpoint
from models.decoder_refit import (
    FOURIER_BANDS,
    RECORD_KEY,
    SELECTION,
    WIDTHS,
    decoded_gain,
    even_spacing,
    fit_ridge,
    refit_checkpoint,
    solve_decoder,
)
from nvae.encoding import encode_frames
from nvae.images import pixels_to_tensor
from nvae.networks import RandomFeatureDecoder


def _frames(checkpoint) -> torch.Tensor:
    _, data_hparams = load_checkpoint(checkpoint)
    datamodule = SequenceDataModule(**{k: v for k, v in data_hparams.items() if not k.startswith("_")})
    datamodule.prepare_data()
    datamodule.setup()
    return datamodule.train_episodes()["pixels"].flatten(0, 1)


@pytest.mark.parametrize("precision", ["32-true", "bf16-mixed"])
def test_refit_draws_better_leaves_the_rest_alone_and_is_done_once(tiny_checkpoint, tmp_path, precision):
    """In either precision the refit decoder draws better than the trained one and is kept, the
    rest of the model is untouched, and a second call finds the record and rewrites nothing."""
    path = tmp_path / "model.ckpt"
    shutil.copy(tiny_checkpoint, path)
    frames = _frames(tiny_checkpoint)
    trained, _ = load_checkpoint(path)
    record = refit_checkpoint(path, frames, frames, steps=60, precision=precision)
    assert record["precision"] == precision and record["kept"] == "refit"
    assert record["val_reconstruction_gain_refit"] > record["val_reconstruction_gain_before"] + 0.1
    assert record["val_reconstruction_gain_after"] == record["val_reconstruction_gain_refit"]
    assert record["seconds"] > 0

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


def test_a_solved_refit_draws_better_is_rebuilt_from_the_checkpoint_and_leaves_the_rest_alone(tiny_checkpoint,
                                                                                              tmp_path):
    """The closed-form refit's random-feature decoder draws better than the trained one and is
    kept; loading rebuilds it from the recorded features and width with the same output, and
    every other weight is the trained one."""
    path = tmp_path / "model.ckpt"
    shutil.copy(tiny_checkpoint, path)
    frames = _frames(tiny_checkpoint)
    trained, _ = load_checkpoint(path)
    record = refit_checkpoint(path, frames, frames, method="solve", features=64)
    assert record["method"] == "solve" and record["features"] == 64 and record["kept"] == "refit"
    assert record["val_reconstruction_gain_refit"] > record["val_reconstruction_gain_before"] + 0.1
    assert record["frames"] == len(frames) and record["seconds"] >= 0 and "steps" not in record
    solved, _ = load_checkpoint(path)
    assert isinstance(solved.decoder, RandomFeatureDecoder) and solved.decoder.weight.shape[0] == 64
    assert solved.hparams.decoder_bandwidth == record["bandwidth"]
    assert decoded_gain(solved, frames) == record["val_reconstruction_gain_after"]
    for name, value in solved.state_dict().items():
        if not name.startswith("decoder."):
            torch.testing.assert_close(value, trained.state_dict()[name], rtol=0, atol=0)
    with pytest.raises(ValueError, match="unknown decoder refit method 'guess'"):
        refit_checkpoint(path, frames, frames, method="guess")


def test_the_ridge_fit_satisfies_its_normal_equations(tiny_checkpoint):
    """Accumulated over chunks of 7 frames, the fitted W and b zero the gradient of
    Σ ‖b + φ(z) W − I‖² + λ ‖W‖²: the residuals sum to 0 and Φᵀ R + λ W = 0, with
    λ = ridge · tr(Φ̃ᵀ Φ̃) / M."""
    model, _ = load_checkpoint(tiny_checkpoint)
    frames = _frames(tiny_checkpoint)[:60]
    x = encode_frames(model, frames)
    decoder = RandomFeatureDecoder(model.latent_dim, model.image_size, features=16, bandwidth=0.5)
    decoder.loc.copy_(x.mean(0))
    decoder.scale.copy_(x.std(0))
    fit_ridge(decoder, x, frames, ridge=1e-2, batch_size=7)
    with torch.no_grad():
        phi, decoded = decoder.features(x).double(), decoder(x).flatten(1).double()
    residual = decoded - pixels_to_tensor(frames).flatten(1).double()
    centred = phi - phi.mean(0)
    shrinkage = 1e-2 * (centred.T @ centred).diagonal().sum() / 16 * decoder.weight.double()
    assert residual.abs().max() > 1e-3 and shrinkage.abs().max() > 1e-3  # neither term is 0 by itself
    float_error = 1e-6 * len(frames)  # the decoder computes in float32
    assert (residual.sum(0).abs() <= 1e-4 * residual.abs().sum(0) + float_error).all()
    assert (phi.T @ residual + shrinkage).abs().max() < 1e-3 * shrinkage.abs().max()


def test_the_solved_decoder_has_the_width_that_draws_the_held_out_frames_best(tiny_checkpoint):
    """solve_decoder fits one decoder per candidate width and keeps the one whose held-out gain
    is highest; its width is that candidate times the even spacing of the fitted frames."""
    model, _ = load_checkpoint(tiny_checkpoint)
    frames = _frames(tiny_checkpoint)
    record = solve_decoder(model, frames, features=32)
    held = round(SELECTION * len(frames))
    assert record["selection_frames"] == held
    assert record["even_spacing"] == pytest.approx(even_spacing(len(frames) - held, model.latent_dim))
    gains = record["selection_gains"]
    assert list(gains) == [f"{w:.3g}" for w in WIDTHS]
    best = max(range(len(WIDTHS)), key=lambda k: list(gains.values())[k])
    assert record["bandwidth"] == pytest.approx(WIDTHS[best] * record["even_spacing"])
    assert model.decoder.bandwidth == record["bandwidth"] == model.hparams.decoder_bandwidth


def test_a_refit_that_draws_worse_leaves_the_trained_decoder(tiny_checkpoint, tmp_path):
    """One Adam step at a learning rate of 1000 throws the refit decoder far off: the checkpoint
    keeps the trained decoder bit for bit, its hyper-parameters too, and holds the record, so a
    second call rewrites nothing."""
    path = tmp_path / "model.ckpt"
    shutil.copy(tiny_checkpoint, path)
    frames = _frames(tiny_checkpoint)
    original = torch.load(path, weights_only=True)
    record = refit_checkpoint(path, frames, frames, steps=1, lr=1e3)
    assert record["kept"] == "trained"
    assert not record["val_reconstruction_gain_refit"] > record["val_reconstruction_gain_before"]
    assert record["val_reconstruction_gain_after"] == record["val_reconstruction_gain_before"]

    written = torch.load(path, weights_only=True)
    assert written[RECORD_KEY] == record
    assert written["hyper_parameters"] == original["hyper_parameters"]
    assert written["state_dict"].keys() == original["state_dict"].keys()
    for name, value in original["state_dict"].items():
        assert torch.equal(written["state_dict"][name], value), name
    assert decoded_gain(load_checkpoint(path)[0], frames) == record["val_reconstruction_gain_before"]

    mtime = path.stat().st_mtime_ns
    assert refit_checkpoint(path, frames, frames, steps=60) == record
    assert path.stat().st_mtime_ns == mtime


def _spoiled(checkpoint: dict, prefix: str) -> dict:
    """``checkpoint`` with the last layer's weights of the decoder under ``prefix`` scaled by 1000."""
    state = dict(checkpoint["state_dict"])
    name = max(n for n in state if n.startswith(prefix) and n.endswith(".weight") and ".deconvs." in n)
    state[name] = state[name] * 1000
    return {**checkpoint, "state_dict": state}


def test_the_better_of_the_trained_and_the_drawing_decoder_is_kept_and_the_other_dropped(tmp_path, no_evaluation):
    """After fit the evaluated checkpoint holds one decoder, the better-scoring of the two on the
    validation frames, with both gains recorded; the resumable checkpoint keeps training both. A
    drawing decoder that draws worse is dropped, a trained one that draws worse is replaced, and
    either checkpoint loads and decodes with the gain recorded."""
    from conftest import tiny_train_args

    from models.base import DRAWING_OPTIMISER_KEY
    from models.decoder_refit import DRAWING_RECORD_KEY, keep_drawing_decoder
    from models.resume import LAST_FILE
    from train import main

    cli = main([*tiny_train_args(tmp_path), "--model.drawing_frames", "8", "--model.drawing_updates", "2",
                "--decoder_refit_steps", "0"])
    folder = Path(cli.trainer.log_dir) / "checkpoints"
    best = torch.load(next(folder.glob("best-*.ckpt")), weights_only=True)
    record = best[DRAWING_RECORD_KEY]
    assert record["val_reconstruction_gain_after"] == max(record["val_reconstruction_gain_trained"],
                                                          record["val_reconstruction_gain_drawing"])
    assert best["hyper_parameters"]["drawing_frames"] == 0
    assert not any(name.startswith("drawing_decoder.") for name in best["state_dict"])
    last = torch.load(folder / LAST_FILE, weights_only=True)
    assert last["hyper_parameters"]["drawing_frames"] == 8 and DRAWING_RECORD_KEY not in last
    steps = {int(state["step"]) for state in last[DRAWING_OPTIMISER_KEY]["state"].values()}
    assert steps == {2 * last["global_step"]}  # drawing_updates Adam steps per training step
    assert DRAWING_OPTIMISER_KEY not in best

    frames = _frames(folder / LAST_FILE)[:64]
    for spoiled, kept in (("drawing_decoder.", "trained"), ("decoder.", "drawing")):
        path = tmp_path / f"{kept}.ckpt"
        torch.save(_spoiled(last, spoiled), path)
        original, _ = load_checkpoint(path)
        record = keep_drawing_decoder(path, frames)
        assert record["kept"] == kept
        model, _ = load_checkpoint(path)
        assert model.drawing_decoder is None
        assert decoded_gain(model, frames) == record["val_reconstruction_gain_after"]
        source = original.decoder if kept == "trained" else original.drawing_decoder
        for name, value in source.state_dict().items():
            torch.testing.assert_close(model.decoder.state_dict()[name], value, rtol=0, atol=0)
        assert keep_drawing_decoder(path, frames) == record  # done once
    assert keep_drawing_decoder(folder / next(folder.glob("best-*.ckpt")).name, frames) == best[DRAWING_RECORD_KEY]
