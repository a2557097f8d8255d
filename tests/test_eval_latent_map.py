"""eval.latent_map on the tiny trained checkpoint: the run writes its figures and the metrics of
the states it encodes, and the command line passes its options through."""

import json

import numpy as np
import pytest
import torch

from data_gen.recording import episode_rng, record_episode
from data_gen.rendering import render_states
from eval import latent_map
from eval.common import heldout_episodes
from eval.latent_map import (
    control_frame_pearson,
    decoded_frames,
    grid_states,
    heldout_loss_terms,
    heldout_predictions,
    heldout_states,
    pixel_gain,
    posterior_correlation,
    run_latent_map,
)
from conftest import SIZE, tiny_model
from nvae.encoding import encode_frames
from nvae.metrics import correlation_matrix, local_smoothness


def encoded_grid(model, env, grid: int) -> tuple[np.ndarray, np.ndarray, torch.Tensor]:
    """The states of a ``grid``-point grid, their images and their latent means."""
    states = grid_states(env.state_low, env.state_high, grid)
    pixels = render_states(env, states)
    return states, pixels, encode_frames(model, pixels)


def test_run_latent_map_writes_figure_and_metrics(trained, tmp_path):
    """The correlations and the reconstruction gain are those of the 4 × 4 grid's latent means
    (saved beside the states in latents.npz); the prediction gain that of the one-step
    predictions of 16 fresh sequences of 10 steps."""
    model, env, _ = trained
    metrics = run_latent_map(model, env, tmp_path, grid=4)
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert (tmp_path / "latent_map.png").stat().st_size > 0
    assert (tmp_path / saved["files"]["reconstructions"]).stat().st_size > 0
    for key in ["pearson", "r2", "correlation_matrix", "axis_matching", "grid", "env"]:
        assert key in saved
    assert len(saved["pearson"]) == len(env.state_names) and saved["grid"] == 4 and metrics["num_states"] == 16
    assert saved["posterior_correlation"] == 0.0 and saved["posterior_correlation_samples"] is None  # diagonal
    states, pixels, latents = encoded_grid(model, env, 4)
    np.testing.assert_allclose(saved["correlation_matrix"], correlation_matrix(latents, torch.as_tensor(states)),
                               rtol=1e-5, atol=1e-6)
    encoded = np.load(tmp_path / saved["files"]["latents"])
    np.testing.assert_array_equal(encoded["states"], states)
    np.testing.assert_allclose(encoded["latents"], latents, rtol=1e-5, atol=1e-6)
    assert saved["reconstruction_gain"] == pytest.approx(pixel_gain(decoded_frames(model, latents), pixels))
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(0)
        predictions = heldout_predictions(model, heldout_episodes(env, 16, 10))
    assert saved["prediction_gain"] == pytest.approx(pixel_gain(predictions["prediction"], predictions["target"]))
    assert saved["sequence_actions"] == "random_walk"


def test_the_held_out_sequences_are_of_the_action_scheme_the_model_was_trained_on(trained, tmp_path):
    """With ``actions="uniform"`` the prediction gain is that of fresh uniform-action sequences,
    which differ from the random walk's, and the metrics say which scheme they were."""
    model, env, _ = trained
    metrics = run_latent_map(model, env, tmp_path, grid=2, actions="uniform")
    uniform, walk = heldout_episodes(env, 16, 10, "uniform"), heldout_episodes(env, 16, 10)
    assert not torch.equal(uniform["action"], walk["action"])
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(0)
        predictions = heldout_predictions(model, uniform)
    assert metrics["prediction_gain"] == pytest.approx(pixel_gain(predictions["prediction"], predictions["target"]))
    assert metrics["sequence_actions"] == "uniform"


def test_posterior_correlation_exact_for_gaussians_and_sampled_for_a_flow():
    """The diagonal posterior couples nothing by construction; a full covariance (untrained, so
    its Cholesky factor's lower triangle is not zero) is measured exactly on the evenly spaced
    frames, a flow from its samples, reproducibly from the seed."""
    pixels = torch.randint(0, 256, (6, SIZE, SIZE, 3), generator=torch.Generator().manual_seed(0),
                           dtype=torch.uint8).numpy()
    assert posterior_correlation(tiny_model("NVAE", "diagonal").eval(), pixels) == {
        "posterior_correlation": 0.0, "posterior_correlation_frames": 6, "posterior_correlation_samples": None}
    full = posterior_correlation(tiny_model("NVAE", "full").eval(), pixels, max_frames=4, batch_size=3)
    assert 0 < full["posterior_correlation"] < 1 and full["posterior_correlation_frames"] == 4
    assert full["posterior_correlation_samples"] is None
    flow_model = tiny_model("NVAE", "flow").eval()
    flow = posterior_correlation(flow_model, pixels, num_samples=256, seed=1)
    assert 0 < flow["posterior_correlation"] < 1 and flow["posterior_correlation_samples"] == 256
    assert posterior_correlation(flow_model, pixels, num_samples=256, seed=1) == flow


def test_latent_map_cli_end_to_end(trained, tiny_checkpoint, tmp_path, capsys):
    """--grid, --kl-sequences and --kl-steps reach the run: the local smoothness (k = 10) is that
    of the 4 × 4 grid's latent means, the transition-prior KL that of 2 fresh sequences of 3 steps;
    progress bars on stderr count the states rendered and the batches encoded."""
    metrics = latent_map.main([str(tiny_checkpoint), "--out", str(tmp_path / "lm"), "--grid", "4",
                               "--kl-sequences", "2", "--kl-steps", "3", "--tensorboard", str(tmp_path / "tb")])
    err = capsys.readouterr().err
    assert "rendering held-out states" in err and "encoding held-out states" in err
    saved = json.loads((tmp_path / "lm" / "metrics.json").read_text())
    for key in ["correlation_matrix", "axis_matching", "pearson", "r2", "local_smoothness", "transition_prior_kl",
                "heldout_terms"]:
        assert key in saved
    model, env, _ = trained
    states, _, latents = encoded_grid(model, env, 4)
    assert metrics["sampling"] == "grid"
    assert metrics["local_smoothness"] == pytest.approx(local_smoothness(latents, torch.as_tensor(states), k=10))
    expected = heldout_loss_terms(model, heldout_episodes(env, 2, 3), seed=0)
    assert saved["transition_prior_kl_key"] == "kl" == expected["transition_prior_kl_key"]
    assert saved["transition_prior_kl"] == pytest.approx(expected["transition_prior_kl"])
    assert saved["heldout_terms"] == pytest.approx(expected["heldout_terms"])
    assert list((tmp_path / "tb").glob("events.out.tfevents.*"))


def test_the_latent_read_in_the_response_mixings_frame_undoes_a_linear_mix_of_the_state_axes(tmp_path):
    """A latent x = Q s, a mix of the state axes, has per-axis |r| below 1; its response to
    actions that each drive one state axis is G = Q, and read in the frame of the mixing
    M = g (G / w)⁺ the coordinates are u = M (x / w) = g s, whose |r| is 1 on every axis. Every
    other control mode (a signed permutation of the latent) gives None."""
    states = np.random.default_rng(0).uniform(-1.0, 1.0, (500, 2))
    mix = np.array([[1.0, 0.8], [-0.6, 1.0]])
    latents = states @ mix.T
    np.savez(tmp_path / "latents.npz", states=states, latents=latents)
    raw = correlation_matrix(torch.as_tensor(latents), torch.as_tensor(states)).abs()
    assert raw.max(0).values.max() < 0.9
    width = np.array([0.5, 2.0])
    scaled = mix / width[:, None]
    singular = np.linalg.svd(scaled, compute_uv=False)
    mixing = np.exp(np.log(singular).mean()) * np.linalg.pinv(scaled)
    control = {"axes": {"mode": "response", "per_action": [{"mixing": row.tolist()} for row in mixing]},
               "latent_width": width.tolist()}
    assert control_frame_pearson(tmp_path, control) == pytest.approx([1.0, 1.0], abs=1e-9)
    assert control_frame_pearson(tmp_path, {"axes": {"mode": "actions", "per_action": []}}) is None


def test_uniform_heldout_states_share_no_draw_with_a_training_episode(small_pointmass_env):
    """Where the grid is too large, the held-out states are uniform draws from a stream that no
    dataset uses: none of them is among the first draws of the generators that start episodes
    0-7 of the datasets of seeds 0-2 (built as ``data_gen.recording.record_episode`` builds them)."""
    env = small_pointmass_env
    states, sampling = heldout_states(env, grid=20, max_states=64)
    assert sampling == "uniform" and states.shape == (64, len(env.state_names))
    assert len({state.tobytes() for state in states}) == len(states)
    start = env.sample_state(episode_rng(0, 1))
    np.testing.assert_array_equal(record_episode(env, 0, 1, 1)["state"][0], start)  # the recorder's first draw
    for seed in range(3):
        for episode in range(8):
            rng = episode_rng(seed, episode)
            drawn = {env.sample_state(rng).tobytes() for _ in range(len(states))}
            assert drawn.isdisjoint(state.tobytes() for state in states), (seed, episode)
