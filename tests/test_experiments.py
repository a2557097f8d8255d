"""The seed experiment runner on the shrunk default configuration: it trains, writes results as
each run ends, skips finished runs and rebuilds its table from the JSON alone."""

import json

import pytest
import torch
from conftest import TINY_TRAIN_ARGS

from experiments import seeds


def test_controllable_from_is_the_step_after_which_success_stays_high():
    curve = [(99, 0.2), (199, 0.95), (299, 0.5), (399, 0.9), (499, 1.0)]
    assert seeds.first_step_at_least(curve, 0.9) == 199
    assert seeds.controllable_from(curve, 0.9) == 399
    assert seeds.controllable_from(curve[:3], 0.9) is None


def test_seed_runner_writes_skips_and_rebuilds(tmp_path, monkeypatch):
    summary = seeds.main(["--env", "pointmass", "--seeds", "0", "--out", str(tmp_path), *TINY_TRAIN_ARGS])
    run = summary["runs"]["default/seed0"]
    assert run["optimizer_steps"] == 4 and run["frames_per_step"] == 4 * 5 and run["episodes"] == 2
    assert len(run["pearson"]) == 2 and run["curves"]["val/control_success"]
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == sorted(
        f"default-seed0_{name}" for _, name in seeds.FIGURES)
    assert not (tmp_path / "cache-default-0").exists()
    table = (tmp_path / "results.md").read_text()
    assert "| default | 0 |" in table

    def no_training(*args):
        raise AssertionError("a finished run was run again")

    monkeypatch.setattr(seeds, "run_seed", no_training)
    seeds.main(["--env", "pointmass", "--seeds", "0", "--out", str(tmp_path), *TINY_TRAIN_ARGS])
    with pytest.raises(SystemExit, match="another --variant"):
        seeds.main(["--env", "pointmass", "--seeds", "0", "--out", str(tmp_path), "--trainer.max_steps", "2"])
    (tmp_path / "results.md").unlink()
    seeds.main(["--env", "pointmass", "--out", str(tmp_path), "--report"])
    assert (tmp_path / "results.md").read_text() == table
    assert json.loads((tmp_path / "results.json").read_text())["runs"].keys() == {"default/seed0"}


def test_gaussian_blur_keeps_the_mean_and_spreads_a_point():
    from experiments.decoder_from_state import gaussian_blur

    image = torch.zeros(1, 3, 15, 15)
    image[:, :, 7, 7] = 1.0
    blurred = gaussian_blur(image, 1.5)
    assert blurred.sum().item() == pytest.approx(3.0, rel=1e-5)
    assert blurred[0, 0, 7, 7] < 0.1 and blurred[0, 0, 7, 9] > 0.01
    assert torch.equal(gaussian_blur(image, 0.0), image)


def test_decoder_from_state_records_a_gain_curve_per_decoder(tmp_path):
    from experiments import decoder_from_state

    summary = decoder_from_state.main(["--episodes", "8", "--image-size", "16", "--steps", "2", "--every", "1",
                                       "--lrs", "1e-3", "--batches", "4", "--blurs", "0", "2", "--data-root", str(tmp_path / "data"),
                                       "--out", str(tmp_path / "out")])
    assert [(r["decoder"], r["blur"]) for r in summary["runs"]] == [(d, b) for d in ("conv", "broadcast", "mlp")
                                                                     for b in (0.0, 2.0)]
    assert all([step for step, _ in r["gain"]] == [1, 2] for r in summary["runs"])
    assert "| true state | conv | 0.001 | 4 | 2 |" in (tmp_path / "out" / "results.md").read_text()


def test_decoder_from_state_can_decode_a_trained_models_latents(tiny_checkpoint, tmp_path):
    from experiments import decoder_from_state

    summary = decoder_from_state.main(["--episodes", "8", "--image-size", "16", "--steps", "2", "--every", "2",
                                       "--decoders", "conv", "--lrs", "1e-3", "--batches", "4",
                                       "--latents", str(tiny_checkpoint), "--data-root", str(tmp_path / "data"),
                                       "--out", str(tmp_path / "out")])
    assert len(summary["runs"]) == 1 and summary["runs"][0]["gain"][0][0] == 2
    assert summary["runs"][0]["input"] == str(tiny_checkpoint)
    assert "--latents" in (tmp_path / "out" / "results.md").read_text()
