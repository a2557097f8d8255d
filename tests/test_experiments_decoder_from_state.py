"""experiments.decoder_from_state: the blur, a gain curve per decoder, and decoding a trained
model's latents instead of the true state."""

import math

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
    assert "| true state | conv | 1× | 0.001 | constant | 4 | 2 |" in (tmp_path / "out" / "results.md").read_text()


def test_decoder_from_state_widens_only_the_conv_decoders(tmp_path):
    summary = decoder_from_state.main(["--episodes", "8", "--image-size", "16", "--steps", "1", "--every", "1",
                                       "--decoders", "fourier", "mlp", "--widths", "1", "2", "--lrs", "1e-3",
                                       "--batches", "4", "--data-root", str(tmp_path / "data"),
                                       "--out", str(tmp_path / "out")])
    assert [(r["decoder"], r["width"]) for r in summary["runs"]] == [("fourier", 1), ("fourier", 2), ("mlp", None)]
    narrow, wide = (r["parameters"] for r in summary["runs"][:2])
    assert wide > 2 * narrow
    assert "| true state | fourier | 2× |" in (tmp_path / "out" / "results.md").read_text()


def test_the_fourier_mlp_decoder_has_the_refits_mlp_stem(tmp_path):
    summary = decoder_from_state.main(["--episodes", "8", "--image-size", "16", "--steps", "1", "--every", "1",
                                       "--decoders", "fourier", "fourier-mlp", "--lrs", "1e-3", "--batches", "4",
                                       "--data-root", str(tmp_path / "data"), "--out", str(tmp_path / "out")])
    linear, stem = (r["parameters"] for r in summary["runs"])
    hidden = decoder_from_state.STEM_HIDDEN
    assert stem - linear > hidden * hidden  # the stem's second hidden layer alone


def test_decoder_from_state_can_anneal_the_learning_rate_as_the_refit_does(tmp_path, monkeypatch):
    rates = []
    step = torch.optim.Adam.step

    def recorded(self, *args, **kwargs):
        rates.append(self.param_groups[0]["lr"])
        return step(self, *args, **kwargs)

    monkeypatch.setattr(torch.optim.Adam, "step", recorded)
    summary = decoder_from_state.main(["--episodes", "8", "--image-size", "16", "--steps", "4", "--every", "4",
                                       "--decoders", "conv", "--lrs", "1e-2", "--batches", "4",
                                       "--schedules", "constant", "cosine", "--data-root", str(tmp_path / "data"),
                                       "--out", str(tmp_path / "out")])
    assert [r["schedule"] for r in summary["runs"]] == ["constant", "cosine"]
    assert rates[:4] == pytest.approx([1e-2] * 4)
    assert rates[4:] == pytest.approx([1e-2 * (1 + math.cos(math.pi * k / 4)) / 2 for k in range(4)])


def test_decoder_from_state_can_decode_a_trained_models_latents(tiny_checkpoint, tmp_path):
    summary = decoder_from_state.main(["--episodes", "8", "--image-size", "16", "--steps", "2", "--every", "2",
                                       "--decoders", "conv", "--lrs", "1e-3", "--batches", "4",
                                       "--latents", str(tiny_checkpoint), "--data-root", str(tmp_path / "data"),
                                       "--out", str(tmp_path / "out")])
    assert len(summary["runs"]) == 1 and summary["runs"][0]["gain"][0][0] == 2
    assert summary["runs"][0]["input"] == str(tiny_checkpoint)
    assert "--latents" in (tmp_path / "out" / "results.md").read_text()
