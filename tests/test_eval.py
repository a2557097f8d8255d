"""Controllers, latent-space metrics, figures, and the two evaluation entry points end to end."""

import json

import numpy as np
import pytest
import torch

from nvae.control import PIDController
from nvae.figures import errors_figure, latent_map_figure, rollout_frame, state_colors, trajectories_figure
from nvae.metrics import affine_r2, affine_r2_per_axis, correlation_matrix, match_axes, pearson_per_axis

# ----- controllers ------------------------------------------------------------------------


def simulate_double_integrator(pid: PIDController, goal: torch.Tensor, steps: int,
                               dt: float = 0.1) -> torch.Tensor:
    """Exact discretisation of x'' = u under zero-order hold; returns the final position (A,)."""
    x, v = torch.zeros_like(goal), torch.zeros_like(goal)
    for _ in range(steps):
        u = pid(goal - x)
        x, v = x + v * dt + 0.5 * u * dt**2, v + u * dt
    return x


def simulate_first_order(pid: PIDController, goal: torch.Tensor, disturbance: float, steps: int,
                         dt: float = 0.1) -> torch.Tensor:
    """x' = u + d (a damped plant pushed by a constant disturbance d); returns the final position."""
    x = torch.zeros_like(goal)
    for _ in range(steps):
        x = x + dt * (pid(goal - x) + disturbance)
    return x


@pytest.mark.parametrize("gains", [(4.0, 0.0, 3.0), (4.0, 2.0, 4.0)], ids=["pd", "pid"])
def test_pid_reaches_goal_on_double_integrator(gains):
    goal = torch.tensor([0.5, -0.3])
    pid = PIDController(*gains, dt=0.1)
    assert torch.allclose(simulate_double_integrator(pid, goal, steps=300), goal, atol=1e-3)


def test_pid_output_is_clipped_and_reset_forgets_state():
    pid = PIDController(kp=10.0, ki=1.0, kd=1.0, dt=0.1, u_max=1.0)
    assert torch.equal(pid(torch.tensor([5.0, -5.0])), torch.tensor([1.0, -1.0]))
    pid.reset()
    u = pid(torch.tensor([0.01, 0.0]))  # no integral history, no derivative on the first step
    assert torch.allclose(u, torch.tensor([10.0 * 0.01 + 1.0 * 0.01 * 0.1, 0.0]))


def test_pi_removes_constant_offset_that_p_leaves():
    goal, disturbance, kp = torch.tensor([0.2]), -0.1, 2.0
    p_final = simulate_first_order(PIDController(kp=kp, dt=0.1), goal, disturbance, steps=400)
    pi_final = simulate_first_order(PIDController(kp=kp, ki=1.0, dt=0.1), goal, disturbance, steps=400)
    # P settles where kp e = -d, i.e. at the steady-state error e = -d / kp
    assert torch.allclose(goal - p_final, torch.tensor([-disturbance / kp]), atol=1e-4)
    assert torch.allclose(pi_final, goal, atol=1e-4)


def test_pid_rejects_negative_gains():
    with pytest.raises(ValueError):
        PIDController(kp=1.0, ki=-1.0)


# ----- metrics ----------------------------------------------------------------------------


@pytest.fixture
def states() -> torch.Tensor:
    return torch.rand(500, 2, generator=torch.Generator().manual_seed(0)) * 0.6 - 0.3


def test_match_axes_recovers_permutation_and_signs(states):
    noise = 0.01 * torch.randn(500, 2, generator=torch.Generator().manual_seed(1))
    latents = states[:, [1, 0]] * torch.tensor([-1.0, 2.0]) + noise
    match = match_axes(correlation_matrix(latents, states))
    assert match.perm.tolist() == [1, 0]  # true x is latent 1, true y is latent 0
    assert match.signs.tolist() == [1.0, -1.0]
    assert (match.abs_r > 0.99).all()
    assert torch.equal(pearson_per_axis(latents, states), match.abs_r)


def test_match_axes_with_more_or_fewer_latent_axes(states):
    extra = torch.cat([torch.randn(500, 1, generator=torch.Generator().manual_seed(2)), -states], dim=1)
    match = match_axes(correlation_matrix(extra, states))
    assert match.perm.tolist() == [1, 2] and match.signs.tolist() == [-1.0, -1.0]
    fewer = match_axes(correlation_matrix(states[:, 1:], states))
    assert fewer.perm.tolist() == [-1, 0] and fewer.abs_r[0] == 0


def test_affine_r2_exact_and_independent(states):
    mix = torch.tensor([[2.0, -1.0, 0.5], [0.3, 1.0, 4.0]])
    exact = states @ mix + torch.tensor([1.0, -2.0, 3.0])
    assert affine_r2(exact, states) == pytest.approx(1.0, abs=1e-9)
    assert torch.allclose(affine_r2_per_axis(exact, states), torch.ones(2))
    noise = torch.randn(500, 2, generator=torch.Generator().manual_seed(3))
    assert abs(affine_r2(noise, states)) < 0.03


def test_correlation_of_constant_axis_is_zero(states):
    latents = torch.cat([states[:, :1], torch.ones(500, 1)], dim=1)
    corr = correlation_matrix(latents, states)
    assert corr.shape == (2, 2) and torch.all(corr[1] == 0)


# ----- figures ----------------------------------------------------------------------------


def test_state_colors_are_distinct_and_in_range():
    grid = np.stack(np.meshgrid(np.linspace(-0.3, 0.3, 15), np.linspace(-0.3, 0.3, 15)), -1).reshape(-1, 2)
    colors = state_colors(grid, [-0.3, -0.3], [0.3, 0.3])
    assert colors.shape == (225, 3) and colors.min() >= 0 and colors.max() <= 1
    assert len(np.unique(colors.round(6), axis=0)) == len(grid)


def test_figures_build(states):
    latents = states.numpy() * 3
    low, high = [-0.3, -0.3], [0.3, 0.3]
    assert len(latent_map_figure(states, latents, low, high, ["x", "y"]).axes) == 2
    trajs = [np.cumsum(np.ones((6, 2)), 0) * 0.01 * k for k in range(3)]
    goals = np.ones((3, 2)) * 0.1
    assert len(trajectories_figure(trajs, trajs, goals, goals, low, high, ["x", "y"]).axes) == 2
    assert len(errors_figure(np.random.rand(4, 6) + 0.01, dt=0.5, tolerance=0.03).axes) == 1
    image = np.zeros((8, 8, 3), np.uint8)
    assert rollout_frame(image, image, image, scale=4).shape == (32, 96, 3)


# ----- entry points on a tiny trained checkpoint (fixture from tests/conftest.py) -----------


@pytest.fixture(scope="module")
def trained(tiny_checkpoint):
    from eval.common import load_model_and_env

    return load_model_and_env(tiny_checkpoint)


def test_run_latent_map_writes_figure_and_metrics(trained, tmp_path):
    from eval.latent_map import run_latent_map

    model, env, _ = trained
    metrics = run_latent_map(model, env, tmp_path, grid=4)
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert (tmp_path / "latent_map.png").stat().st_size > 0
    for key in ["pearson", "r2", "correlation_matrix", "axis_matching", "grid", "env"]:
        assert key in saved
    assert len(saved["pearson"]) == len(env.state_names) and saved["grid"] == 4
    assert np.array(saved["correlation_matrix"]).shape == (model.latent_dim, len(env.state_names))
    assert metrics["num_states"] == 16


def test_run_control_writes_figures_gif_and_metrics(trained, tmp_path):
    from eval.control import run_control

    model, env, _ = trained
    run_control(model, env, tmp_path, controller="pid", episodes=2, horizon=3, kp=1.0, ki=0.1, kd=0.1, seed=0)
    saved = json.loads((tmp_path / "metrics.json").read_text())
    for name in ["trajectories.png", "errors.png", "rollout.gif", "trajectories.npz"]:
        assert (tmp_path / name).stat().st_size > 0
    for key in ["success_rate", "final_error_mean", "final_error_median", "final_error_p90", "episodes",
                "controller", "gains", "latent_scale", "horizon", "tolerance_m", "seed", "per_episode"]:
        assert key in saved
    assert saved["gains"]["units"] == "action per latent std" and len(saved["per_episode"]) == 2
    assert np.load(tmp_path / "trajectories.npz")["states"].shape == (2, 4, len(env.state_names))


def test_control_is_reproducible_from_seed(trained, tmp_path):
    from eval.control import run_control

    model, env, _ = trained
    first = run_control(model, env, tmp_path / "a", episodes=1, horizon=2, seed=3, gif=False)
    second = run_control(model, env, tmp_path / "b", episodes=1, horizon=2, seed=3, gif=False)
    assert first["per_episode"] == second["per_episode"]


def test_clis_reject_bad_arguments(tmp_path, capsys):
    from eval import control, latent_map

    base = ["x.ckpt", "--out", str(tmp_path)]
    bad_options = (["--episodes", "0"], ["--horizon", "1.5"], ["--kp", "-1"], ["--controller", "p", "--ki", "0.5"])
    for bad in bad_options:
        with pytest.raises(SystemExit) as exit_info:
            control.main(base + bad)
        assert exit_info.value.code == 2
    with pytest.raises(SystemExit) as exit_info:
        latent_map.main([str(tmp_path / "missing.ckpt"), "--out", str(tmp_path)])
    assert "checkpoint not found" in str(exit_info.value.code)
