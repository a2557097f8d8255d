"""experiments.encoder_from_state: the scores of a reading, and the CLI on a tiny real point-mass
dataset."""

import json

import pytest
import torch

from experiments import encoder_from_state


def test_axis_scores_are_abs_r_and_r2_per_axis():
    true = torch.linspace(-1, 1, 50)[:, None].repeat(1, 2)
    read = torch.stack([true[:, 0], -true[:, 1]], dim=1)  # the first exact, the second mirrored
    r, r2 = encoder_from_state.axis_scores(read, true)
    assert r == [1.0, 1.0]
    assert r2[0] == 1.0 and r2[1] < -2  # a mirrored reading follows the axis but does not read it


def test_the_cli_trains_a_reader_and_writes_each_axis_curve(tmp_path):
    summary = encoder_from_state.main(["--envs", "pointmass", "--episodes", "8", "--image-size", "16", "--steps", "6",
                                       "--every", "3", "--batch", "8", "--data-root", str(tmp_path / "data"),
                                       "--out", str(tmp_path / "out")])
    run = summary["runs"][0]
    assert run["state_names"] == ["x", "y"] and [point["step"] for point in run["curve"]] == [3, 6]
    assert all(0 <= r <= 1 for point in run["curve"] for r in point["abs_r"])
    assert all(len(point["train_r2"]) == 2 and all(r2 <= 1 for r2 in point["train_r2"]) for point in run["curve"])
    assert json.loads((tmp_path / "out" / "results.json").read_text())["runs"][0]["curve"] == run["curve"]
    assert "| step | \\|r\\| x (R² / training R²) | \\|r\\| y (R² / training R²) |" in (tmp_path / "out" / "results.md").read_text()


def test_the_encoder_takes_one_width_per_stage_of_the_image_size(tmp_path):
    """A 32 px reader with three widths trains; 32 px with two is a one-line error."""
    summary = encoder_from_state.main(["--envs", "pointmass", "--episodes", "8", "--image-size", "32", "--steps", "2",
                                       "--every", "2", "--batch", "8", "--encoder-channels", "8", "16", "32",
                                       "--data-root", str(tmp_path / "data"), "--out", str(tmp_path / "out")])
    assert summary["runs"][0]["encoder_channels"] == [8, 16, 32] and summary["runs"][0]["image_size"] == 32
    assert "of 32 px, encoder widths [8, 16, 32]" in (tmp_path / "out" / "results.md").read_text()
    with pytest.raises(SystemExit):
        encoder_from_state.main(["--envs", "pointmass", "--image-size", "32", "--encoder-channels", "8", "16",
                                 "--out", str(tmp_path)])


def test_a_batch_of_one_is_refused(tmp_path):
    with pytest.raises(SystemExit):
        encoder_from_state.main(["--envs", "pointmass", "--batch", "1", "--out", str(tmp_path)])
