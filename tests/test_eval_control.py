"""eval.control on the tiny trained checkpoint: the run writes its figures, GIF and metrics and is
reproducible from its seed; the command line sets the paper's gains, clips actions and rejects
bad options on one line."""

import json

import numpy as np
import pytest
from conftest import exit_stderr, run_python

from eval import control
from eval.control import run_control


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
