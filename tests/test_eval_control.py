"""eval.control on the tiny trained checkpoint: the run writes its figures, GIF and metrics and is
reproducible from its seed; control on matched axes records its matching, on the validation
episodes read back or recorded again, and on axes matched to the actions pairs each action with
the latent step it is taken in; the response mixing inverts the latent's measured response to the
actions; the command line sets the paper's gains, clips actions and
rejects bad options on one line."""

import json

import numpy as np
import pytest
import torch
from conftest import TINY_NETWORKS, exit_stderr, run_python

from eval import control
from eval.common import validation_episodes
from eval.control import run_control
from models import NVAE, VAE
from nvae.encoding import encode_frames
from nvae.errors import UserError


def test_run_control_writes_figures_gif_and_metrics(trained, tmp_path):
    """A PID run writes its figures, GIF and trajectories, every metric with the gains' units, and
    the state-PID oracle on the same two pairs."""
    model, env, _ = trained
    run_control(model, env, tmp_path, controller="pid", episodes=2, horizon=3, kp=1.0, ki=0.1, kd=0.1, seed=0)
    saved = json.loads((tmp_path / "metrics.json").read_text())
    for name in ["trajectories.png", "errors.png", "rollout.gif", "trajectories.npz"]:
        assert (tmp_path / name).stat().st_size > 0
    for key in ["success_rate", "final_error_mean", "final_error_median", "final_error_p90", "steady_state_error",
                "within_tolerance_pct", "episodes", "controller", "gains", "latent_width", "horizon", "tolerance_m",
                "seed", "per_episode", "oracle"]:
        assert key in saved
    assert saved["gains"]["units"].startswith("action per latent width") and len(saved["per_episode"]) == 2
    assert saved["oracle"]["oracle_kind"] == "state_pid" and len(saved["oracle"]["per_episode"]) == 2
    assert np.load(tmp_path / "trajectories.npz")["states"].shape == (2, 4, len(env.state_names))


def test_control_is_reproducible_from_seed(trained, tmp_path):
    model, env, _ = trained
    first = run_control(model, env, tmp_path / "a", episodes=1, horizon=2, seed=3, gif=False)
    second = run_control(model, env, tmp_path / "b", episodes=1, horizon=2, seed=3, gif=False)
    assert first["per_episode"] == second["per_episode"]


def test_matched_axes_control_records_its_matching(trained, tiny_checkpoint, tmp_path, capsys):
    """The validation episodes (the last 2 of 8) read from the dataset equal those recorded again
    without it; matched control gives each action its own latent axis with the sign of the
    matched r, says that it read the true state, and runs for a latent larger than the actions
    (where the model's own axes are refused); the CLI prints the matching."""
    model, env, data_hparams = trained
    validation = validation_episodes(env, data_hparams)
    again = validation_episodes(env, {**data_hparams, "root": str(tmp_path / "no-dataset")})
    assert validation.source.startswith("validation episodes 6..7 of ") and again.source.endswith(", recorded again")
    assert torch.equal(validation.state, again.state) and torch.equal(validation.pixels, again.pixels)
    assert torch.equal(validation.action, again.action)
    metrics = run_control(model, env, tmp_path / "run", axes="matched", validation=validation, episodes=1, horizon=2,
                          gif=False, oracle=False)
    axes = json.loads((tmp_path / "run" / "metrics.json").read_text())["axes"]
    assert axes == metrics["axes"] and axes["mode"] == "matched" and axes["uses_true_state"] is True
    assert axes["frames"] == 2 * 7 and axes["source"] == validation.source
    per_action = axes["per_action"]
    assert [a["action"] for a in per_action] == list(env.action_names)
    assert [a["state_axis"] for a in per_action] == list(env.state_names)
    assert sorted(a["latent_axis"] for a in per_action) == [0, 1]
    assert all(a["sign"] == (1.0 if a["r"] >= 0 else -1.0) and a["direction"] == 1.0 for a in per_action)
    assert run_control(model, env, tmp_path / "own", episodes=1, horizon=1, gif=False, oracle=False)["axes"] == {
        "mode": "model", "uses_true_state": False,
        "per_action": [{"action": name, "latent_axis": a, "sign": 1.0} for a, name in enumerate(env.action_names)]}
    wide = VAE(image_size=env.image_size, latent_dim=3, action_dim=2, **TINY_NETWORKS).eval()
    with pytest.raises(UserError, match="need latent_dim 3 == 2 actions"):
        run_control(wide, env, tmp_path / "wide", episodes=1, horizon=1)
    wide_axes = run_control(wide, env, tmp_path / "wide", axes="matched", validation=validation, episodes=1, horizon=1,
                            gif=False, oracle=False)["axes"]
    assert len({a["latent_axis"] for a in wide_axes["per_action"]}) == 2
    narrow = NVAE(image_size=env.image_size, latent_dim=1, action_dim=2, transition="full", **TINY_NETWORKS).eval()
    with pytest.raises(UserError, match="need latent_dim 1 >= 2"):
        run_control(narrow, env, tmp_path / "narrow", axes="matched", validation=validation)
    capsys.readouterr()
    control.main([str(tiny_checkpoint), "--out", str(tmp_path / "cli"), "--axes", "matched", "--episodes", "1",
                  "--horizon", "1", "--no-gif", "--no-oracle"])
    assert "matched axes (true state of 14 frames of the validation episodes 6..7 of " in capsys.readouterr().out


def test_axes_matched_to_the_actions_pair_each_action_with_the_latent_step_it_is_taken_in(
        trained, tiny_checkpoint, tmp_path, capsys):
    """Matching on the actions alone: where action 0 is minus the step of latent axis 1 and action
    1 the step of axis 0 (mu(I_t+1) - mu(I_t), the step action t is taken in), action 0 drives axis
    1 with sign -1 and action 1 axis 0 with sign +1, at |r| = 1, without reading the true state;
    the CLI prints the matching."""
    model, env, data_hparams = trained
    validation = validation_episodes(env, data_hparams)
    latents = encode_frames(model, validation.pixels.flatten(0, 1).numpy()).reshape(*validation.pixels.shape[:2], -1)
    steps = latents[:, 1:] - latents[:, :-1]
    made = validation._replace(action=torch.stack([-steps[..., 1], steps[..., 0]], -1), state=validation.state * 0)
    metrics = run_control(model, env, tmp_path / "run", axes="actions", validation=made, episodes=1, horizon=1,
                          gif=False, oracle=False)
    axes = metrics["axes"]
    assert axes["mode"] == "actions" and axes["uses_true_state"] is False and axes["frames"] == 2 * 7
    assert [(a["latent_axis"], a["sign"]) for a in axes["per_action"]] == [(1, -1.0), (0, 1.0)]
    assert [a["r"] for a in axes["per_action"]] == pytest.approx([-1.0, 1.0])
    capsys.readouterr()
    control.main([str(tiny_checkpoint), "--out", str(tmp_path / "cli"), "--axes", "actions", "--episodes", "1",
                  "--horizon", "1", "--no-gif", "--no-oracle"])
    assert "axes matched to the actions (14 frames of the validation episodes 6..7 of " in capsys.readouterr().out


def test_the_response_mixing_inverts_the_latents_measured_response_to_the_actions(trained, tiny_checkpoint, tmp_path,
                                                                                 capsys):
    """Where the actions are a fixed mixture Q of the latent steps, a_t = Q Δμ_t, the measured
    response is G = Q⁻¹ (in widths: G / w), and the mixing M = g G⁺ makes M G = g 1: the step the
    actions are predicted to take points along the latent error on every axis at once. An action
    that never moves leaves the response of rank < A, which is refused; the CLI prints the mixing."""
    model, env, data_hparams = trained
    validation = validation_episodes(env, data_hparams)
    latents = encode_frames(model, validation.pixels.flatten(0, 1).numpy()).reshape(*validation.pixels.shape[:2], -1)
    steps = (latents[:, 1:] - latents[:, :-1]).double()
    mixture = torch.tensor([[1.0, 1.0], [-1.0, 2.0]], dtype=torch.float64)
    made = validation._replace(action=(steps @ mixture.T).float(), state=validation.state * 0)
    metrics = run_control(model, env, tmp_path / "run", axes="response", validation=made, episodes=1, horizon=1,
                          gif=False, oracle=False)
    axes = metrics["axes"]
    assert axes["mode"] == "response" and axes["uses_true_state"] is False and axes["frames"] == 2 * 7
    width = torch.tensor(metrics["latent_width"], dtype=torch.float64)
    response = torch.tensor(axes["response"], dtype=torch.float64).T  # (D, A), widths per step
    torch.testing.assert_close(response, torch.linalg.inv(mixture) / width[:, None], rtol=1e-4, atol=1e-6)
    mixing = torch.tensor([a["mixing"] for a in axes["per_action"]], dtype=torch.float64)
    gain = torch.linalg.svdvals(response).log().mean().exp()
    torch.testing.assert_close(mixing @ response, gain * torch.eye(2, dtype=torch.float64), rtol=1e-4, atol=1e-5)
    assert axes["condition"] == pytest.approx(float(torch.linalg.cond(response)), rel=1e-4)
    still = made._replace(action=made.action * torch.tensor([1.0, 0.0]))
    with pytest.raises(UserError, match="response to the actions .* has rank < 2"):
        run_control(model, env, tmp_path / "still", axes="response", validation=still, episodes=1, horizon=1,
                    gif=False, oracle=False)
    assert not (tmp_path / "still").exists()
    capsys.readouterr()
    control.main([str(tiny_checkpoint), "--out", str(tmp_path / "cli"), "--axes", "response", "--episodes", "1",
                  "--horizon", "1", "--no-gif", "--no-oracle"])
    assert "the inverse of the latent's response to the actions (14 frames of the validation episodes 6..7 of " \
        in capsys.readouterr().out


def test_the_action_agreement_says_whether_each_action_moves_its_own_latent_axis_forward(trained, tmp_path):
    """On the model's own axes, with validation episodes, the control record says whether each
    action moves its own latent axis forward: yes where action a is the step of latent a, no
    where the actions are the steps of the other axis, the second one reversed, which the
    summary line names."""
    from eval.control import agreement_text

    model, env, data_hparams = trained
    validation = validation_episodes(env, data_hparams)
    latents = encode_frames(model, validation.pixels.flatten(0, 1).numpy()).reshape(*validation.pixels.shape[:2], -1)
    steps = latents[:, 1:] - latents[:, :-1]

    def agreement(action: torch.Tensor) -> dict:
        return run_control(model, env, tmp_path, validation=validation._replace(action=action), episodes=1, horizon=1,
                           gif=False, oracle=False)["action_agreement"]

    own = agreement(steps)
    assert own["agrees"] is True and own["uses_true_state"] is False
    assert [e["own_r"] for e in own["per_action"]] == pytest.approx([1.0, 1.0])
    assert agreement_text(own).startswith("each action moves its own latent axis forward")
    swapped = agreement(torch.stack([steps[..., 1], -steps[..., 0]], -1))
    assert swapped["agrees"] is False
    assert [(e["latent_axis"], e["sign"]) for e in swapped["per_action"]] == [(1, 1.0), (0, -1.0)]
    text = agreement_text(swapped)
    assert text.startswith("NOT the model's") and "moves latent 0 most (r -1.00)" in text
    assert "action_agreement" not in run_control(model, env, tmp_path, episodes=1, horizon=1, gif=False, oracle=False)


def test_control_cli_end_to_end(tiny_checkpoint, tmp_path):
    """The PID command uses the paper's gains (8, 2, 0.5 per latent width), clips every action to
    --u-max, writes its figures with the oracle's, and logs to TensorBoard."""
    metrics = control.main([str(tiny_checkpoint), "--out", str(tmp_path), "--controller", "pid", "--episodes", "2",
                            "--horizon", "3", "--u-max", "0.5", "--tensorboard", str(tmp_path / "tb")])
    assert metrics["gains"]["kp"] == 8.0 and metrics["gains"]["ki"] == 2.0 and metrics["gains"]["kd"] == 0.5
    assert np.abs(np.load(tmp_path / "trajectories.npz")["actions"]).max() <= 0.5
    for name in ["rollout.gif", "errors.png", "trajectories.png", "oracle_errors.png"]:
        assert (tmp_path / name).stat().st_size > 0
    assert list((tmp_path / "tb").glob("events.out.tfevents.*"))


@pytest.mark.parametrize("bad, message", [
    (["--episodes", "0"], "must be a positive integer"),
    (["--horizon", "1.5"], "invalid positive_int value"),
    (["--kp", "-1"], "must be a non-negative number"),
    (["--kd", "abc", "--controller", "pid"], "invalid non_negative_float value"),
    (["--controller", "p", "--ki", "0.5"], "has no I term"),
    (["--device", "tpu"], "unknown device"),
])
def test_control_rejects_bad_options(bad, message, tmp_path, capsys):
    err = exit_stderr(control.main, ["x.ckpt", "--out", str(tmp_path), *bad], capsys)
    assert message in err and len(err.strip().splitlines()) == 1


def test_subprocess_error_is_one_line_without_traceback(tmp_path):
    result = run_python("-m", "eval.control", str(tmp_path / "none.ckpt"), "--out", str(tmp_path), NVAE_TRACEBACK="0")
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [f"error: checkpoint not found: {tmp_path / 'none.ckpt'}"]


def test_the_latent_width_can_come_from_the_validation_frames_alone(trained, tiny_checkpoint, tmp_path):
    """``width_from="frames"`` sets w from the validation episodes' frames (no state sampled), and
    says so in the metrics; without episodes it is refused; the CLI takes it as --width-from."""
    from controllers.latent import latent_width_of_frames
    from eval.control import main

    model, env, data_hparams = trained
    validation = validation_episodes(env, data_hparams)
    metrics = run_control(model, env, tmp_path / "frames", width_from="frames", validation=validation, episodes=1,
                          horizon=2, gif=False, oracle=False)
    expected = latent_width_of_frames(model, validation.pixels.flatten(0, 1))
    assert metrics["latent_width_from"] == "frames"
    assert np.allclose(metrics["latent_width"], expected.numpy())
    states = run_control(model, env, tmp_path / "states", episodes=1, horizon=2, gif=False, oracle=False)
    assert states["latent_width_from"] == "states" and not np.allclose(states["latent_width"], expected.numpy())
    with pytest.raises(UserError, match="'frames' with validation episodes"):
        run_control(model, env, tmp_path / "none", width_from="frames", episodes=1, horizon=2, oracle=False)
    cli = main([str(tiny_checkpoint), "--out", str(tmp_path / "cli"), "--width-from", "frames", "--episodes", "1",
                "--horizon", "2", "--no-oracle", "--no-gif"])
    assert cli["latent_width_from"] == "frames"
