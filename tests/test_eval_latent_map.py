"""eval.latent_map on the tiny trained checkpoint: the run writes its figures and metrics, and the
command line passes its options through."""

import json

import numpy as np

from eval import latent_map
from eval.latent_map import run_latent_map


def test_run_latent_map_writes_figure_and_metrics(trained, tmp_path):
    model, env, _ = trained
    metrics = run_latent_map(model, env, tmp_path, grid=4)
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert (tmp_path / "latent_map.png").stat().st_size > 0
    for key in ["pearson", "r2", "correlation_matrix", "axis_matching", "grid", "env"]:
        assert key in saved
    assert len(saved["pearson"]) == len(env.state_names) and saved["grid"] == 4
    assert np.array(saved["correlation_matrix"]).shape == (model.latent_dim, len(env.state_names))
    assert metrics["num_states"] == 16
    assert np.isfinite([saved["reconstruction_gain"], saved["prediction_gain"]]).all()  # values: the known-answer test
    assert (tmp_path / saved["files"]["reconstructions"]).stat().st_size > 0


def test_latent_map_cli_end_to_end(tiny_checkpoint, tmp_path):
    metrics = latent_map.main([str(tiny_checkpoint), "--out", str(tmp_path / "lm"), "--grid", "4",
                               "--kl-sequences", "2", "--kl-steps", "3", "--tensorboard", str(tmp_path / "tb")])
    saved = json.loads((tmp_path / "lm" / "metrics.json").read_text())
    for key in ["correlation_matrix", "axis_matching", "pearson", "r2", "local_smoothness", "transition_prior_kl",
                "heldout_terms"]:
        assert key in saved
    assert np.isfinite(saved["transition_prior_kl"]) and saved["transition_prior_kl_key"] == "kl"
    assert 0 <= metrics["local_smoothness"] <= 1 and metrics["sampling"] == "grid"
    assert list((tmp_path / "tb").glob("events.out.tfevents.*"))
