"""experiments.transition_fit: the per-axis measures against their definitions on a tiny batch,
and the command on the tiny run's directory with real fresh MuJoCo episodes."""

import json

import pytest
import torch
from conftest import TINY_MODEL, error_line, tiny_batch

from experiments import transition_fit
from models import NVAE
from nvae.distributions import latent_mean


def test_each_measure_is_its_definition():
    """With A, B, C at their initial values (A = 0, B = −d, C = 1) the push is Δt²|u|, the residual
    the posterior mean's miss of x_t + Δt (v_t + Δt (−d v_t + u_t)), and the KL the per-axis
    Gaussian KL; the spread and step are those of the latent means."""
    torch.manual_seed(0)
    model = NVAE(**TINY_MODEL).eval()
    batch = tiny_batch()
    found = transition_fit.transition_fit(model, batch["pixels"], batch["action"])
    with torch.no_grad():
        q = model.encode(batch["pixels"])
    x, dt, d = latent_mean(q), model.dt, model.transition.damping
    v_t = (x[:, 1:-1] - x[:, :-2]) / dt
    predicted = x[:, 1:-1] + dt * (v_t + dt * (-d * v_t + batch["action"][:, 1:]))
    residual = (x[:, 2:] - predicted).pow(2).mean((0, 1)).sqrt()
    std = model.transition.std
    scale = q.base_dist.scale[:, 2:]
    kl = (torch.log(std / scale) + (scale**2 + (x[:, 2:] - predicted) ** 2) / (2 * std**2) - 0.5).mean((0, 1))
    torch.testing.assert_close(torch.tensor(found["push"]), dt**2 * batch["action"][:, 1:].abs().mean((0, 1)))
    torch.testing.assert_close(torch.tensor(found["residual"]), residual)
    torch.testing.assert_close(torch.tensor(found["kl"]), kl, rtol=1e-4, atol=1e-3)
    torch.testing.assert_close(torch.tensor(found["spread"]), x.flatten(0, 1).std(0))
    torch.testing.assert_close(torch.tensor(found["step"]), (x[:, 1:] - x[:, :-1]).abs().mean((0, 1)))


def test_the_command_measures_a_trained_run_on_fresh_episodes(tiny_run, tmp_path):
    out = tmp_path / "fit"
    summary = transition_fit.main([str(tiny_run), "--episodes", "2", "--out", str(out)])
    (run,) = summary["runs"]
    assert run["axes"] == ["x1", "x2"] and run["env"] == "pointmass"
    assert all(len(run[measure]) == 2 for measure in transition_fit.MEASURES)
    assert all(value > 0 for value in run["push"])
    assert json.loads((out / "results.json").read_text())["runs"][0]["residual"] == run["residual"]
    assert "| x2 |" in (out / "results.md").read_text() and (out / "transition_fit.png").is_file()


@pytest.mark.parametrize("argv, message", [(["--episodes", "0"], "--episodes must be positive"),
                                           ([], "no config.yaml")])
def test_bad_input_is_one_line(tmp_path, capsys, argv, message):
    assert message in error_line(transition_fit.main, [str(tmp_path), *argv], capsys)
