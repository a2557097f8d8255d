"""experiments.decoder_from_state: the blur, a gain curve per decoder, and decoding a trained
model's latents instead of the true state."""

import pytest
import torch

from experiments import decoder_from_state
from experiments.decoder_from_state import gaussian_blur


def test_gaussian_blur_keeps_the_mean_and_spreads_a_point():
    image = torch.zeros(1, 3, 15, 15)
    image[:, :, 7, 7] = 1.0
    blurred = gaussian_blur(image, 1.5)
    assert blurred.sum().item() == pytest.approx(3.0, rel=1e-5)
    assert blurred[0, 0, 7, 7] < 0.1 and blurred[0, 0, 7, 9] > 0.01
    assert torch.equal(gaussian_blur(image, 0.0), image)


def test_decoder_from_state_records_a_gain_curve_per_decoder(tmp_path):
    summary = decoder_from_state.main(["--episodes", "8", "--image-size", "16", "--steps", "2", "--every", "1",
                                       "--lrs", "1e-3", "--batches", "4", "--blurs", "0", "2", "--data-root", str(tmp_path / "data"),
                                       "--out", str(tmp_path / "out")])
    assert [(r["decoder"], r["blur"]) for r in summary["runs"]] == [(d, b) for d in ("conv", "broadcast", "mlp")
                                                                     for b in (0.0, 2.0)]
    assert all([step for step, _ in r["gain"]] == [1, 2] for r in summary["runs"])
    assert "| true state | conv | 0.001 | 4 | 2 |" in (tmp_path / "out" / "results.md").read_text()


def test_decoder_from_state_can_decode_a_trained_models_latents(tiny_checkpoint, tmp_path):
    summary = decoder_from_state.main(["--episodes", "8", "--image-size", "16", "--steps", "2", "--every", "2",
                                       "--decoders", "conv", "--lrs", "1e-3", "--batches", "4",
                                       "--latents", str(tiny_checkpoint), "--data-root", str(tmp_path / "data"),
                                       "--out", str(tmp_path / "out")])
    assert len(summary["runs"]) == 1 and summary["runs"][0]["gain"][0][0] == 2
    assert summary["runs"][0]["input"] == str(tiny_checkpoint)
    assert "--latents" in (tmp_path / "out" / "results.md").read_text()
