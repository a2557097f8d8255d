"""Controllers, latent-space metrics, figures, and the two evaluation entry points end to end."""

import json

import numpy as np
import pytest
import torch

from nvae.control import PIDController, resolved_motion_rate
from nvae.figures import (
    errors_figure,
    heatmap_figure,
    latent_map_figure,
    rollout_frame,
    state_colors,
    trajectories_figure,
)
from nvae.metrics import (
    affine_r2,
    affine_r2_per_axis,
    correlation_matrix,
    jacobian_spectrum,
    latent_axis_order,
    local_smoothness,
    match_axes,
    pearson_per_axis,
    reconstruction_gain,
)

# ----- controllers ------------------------------------------------------------------------


def simulate_double_integrator(pid: PIDController, goal: torch.Tensor, steps: int,
                               dt: float = 0.1) -> torch.Tensor:
    """Exact discretisation of x'' = u under zero-order hold; returns the final position (A,)."""
    x, v = torch.zeros_like(goal), torch.zeros_like(goal)
    for _ in range(steps):
        u = pid(goal - x)
        x, v = x + v * dt + 0.5 * u * dt**2, v + u * dt
    return x


def simulate_damped_double_integrator(pid: PIDController, goal: torch.Tensor, steps: int, dt: float = 0.05,
                                      damping: float = 2.0, disturbance: float = 0.0) -> torch.Tensor:
    """x'' = u + d - b x' (the NVAE transition with A = 0, B = -b, C = 1, Jaques et al. eq. 4), by
    v_{t+1} = v_t + dt (u_t + d - b v_t), x_{t+1} = x_t + dt v_{t+1}; returns the final position."""
    x, v = torch.zeros_like(goal), torch.zeros_like(goal)
    for _ in range(steps):
        v = v + dt * (pid(goal - x) + disturbance - damping * v)
        x = x + dt * v
    return x


@pytest.mark.parametrize("gains", [(4.0, 0.0, 0.0), (4.0, 1.0, 0.0), (4.0, 1.0, 1.0)], ids=["p", "pi", "pid"])
def test_p_pi_pid_reach_goal_on_damped_double_integrator(gains):
    goal = torch.tensor([0.5, -0.3])
    pid = PIDController(*gains, dt=0.05, u_max=10.0)
    assert torch.allclose(simulate_damped_double_integrator(pid, goal, steps=1500), goal, atol=1e-3)


def test_pi_removes_offset_on_double_integrator():
    goal, disturbance, kp = torch.tensor([0.2]), -0.4, 4.0
    p_final = simulate_damped_double_integrator(PIDController(kp, dt=0.05, u_max=10.0), goal, 1500,
                                                disturbance=disturbance)
    pi_final = simulate_damped_double_integrator(PIDController(kp, 1.0, dt=0.05, u_max=10.0), goal, 1500,
                                                 disturbance=disturbance)
    assert torch.allclose(goal - p_final, torch.tensor([-disturbance / kp]), atol=1e-3)  # P: Kp e = -d
    assert torch.allclose(pi_final, goal, atol=1e-3)


def test_resolved_motion_rate_tracks_task_and_moves_in_null_space():
    jac = torch.randn(2, 3, 5, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    xdot = torch.randn(2, 3, generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    grad = torch.randn(2, 5, generator=torch.Generator().manual_seed(2), dtype=torch.float64)
    qdot = resolved_motion_rate(jac, xdot, grad, alpha=0.7, damping=1e-6)
    assert torch.allclose((jac @ qdot[..., None])[..., 0], xdot, atol=1e-6)  # the null-space term is invisible
    task_only = resolved_motion_rate(jac, xdot, torch.zeros_like(grad), damping=1e-6)
    assert ((qdot - task_only) * grad).sum(-1).lt(0).all()  # and it descends g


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


def test_latent_axis_order_follows_the_true_axes_then_the_rest():
    match = match_axes(torch.tensor([[0.1, 0.9], [0.0, 0.1], [0.8, 0.2]]))  # D = 3 latents, S = 2 states
    assert latent_axis_order(match, 3) == [2, 0, 1]


def test_match_axes_recovers_three_axis_permutation_with_signs():
    states = torch.rand(400, 3, generator=torch.Generator().manual_seed(4))
    latents = states[:, [2, 0, 1]] * torch.tensor([1.0, -3.0, 0.5])
    match = match_axes(correlation_matrix(latents, states))
    assert match.perm.tolist() == [1, 2, 0] and match.signs.tolist() == [-1.0, 1.0, 1.0]


def test_local_smoothness_of_warped_and_scrambled_maps(states):
    warped = torch.stack([torch.sinh(3 * states[:, 0]), -states[:, 1]], dim=1)  # monotone per axis
    assert local_smoothness(warped, states, k=5) > 0.85
    assert local_smoothness(states, states, k=5) == pytest.approx(1.0)
    scrambled = states[torch.randperm(len(states), generator=torch.Generator().manual_seed(5))]
    assert local_smoothness(scrambled, states, k=5) < 0.05


def test_reconstruction_gain_on_known_answers():
    """1 for the targets themselves, 0 for the mean frame, 0.75 halfway between them (a quarter
    of the squared error), negative for a decoder worse than the mean frame; static pixels,
    equal to the mean frame in every target, are left out."""
    generator = torch.Generator().manual_seed(0)
    targets = torch.full((20, 3, 8, 8), 0.5)
    targets[:, :, 2:5, 2:5] = torch.rand(20, 3, 3, 3, generator=generator)  # the moving part
    mean = targets.mean(0)
    assert reconstruction_gain(targets, targets) == pytest.approx(1.0)
    assert reconstruction_gain(mean.expand_as(targets), targets) == pytest.approx(0.0)
    assert reconstruction_gain((targets + mean) / 2, targets) == pytest.approx(0.75)
    assert reconstruction_gain(2 * mean - targets, targets) == pytest.approx(-3.0)
    wrong_background = targets.clone()
    wrong_background[:, :, 6:, 6:] = 0.0  # pixels that never differ from the mean are not scored
    assert reconstruction_gain(wrong_background, targets) == pytest.approx(1.0)


def test_jacobian_spectrum_rank_and_condition():
    jac = torch.randn(4, 50, 3, generator=torch.Generator().manual_seed(6))
    jac[2:, :, 1] = 0  # two states where latent axis 1 changes no pixel
    spectrum = jacobian_spectrum(jac)
    assert spectrum.rank.tolist() == [3, 3, 2, 2]
    assert torch.isfinite(spectrum.condition[:2]).all() and torch.isinf(spectrum.condition[2:]).all()


def test_observability_rank_drops_by_one_for_a_decoder_that_ignores_an_axis():
    from eval.observability import decoder_jacobians

    torch.manual_seed(0)
    latents = torch.randn(6, 3)

    def decoder_for(mask):
        linear = torch.nn.Linear(3, 3 * 4 * 4)
        return lambda x: torch.tanh(linear(x * mask)).reshape(*x.shape[:-1], 3, 4, 4)

    full = decoder_for(torch.ones(3))
    blind = decoder_for(torch.tensor([1.0, 0.0, 1.0]))
    rank_full = jacobian_spectrum(decoder_jacobians(full, latents)).rank
    rank_blind = jacobian_spectrum(decoder_jacobians(blind, latents)).rank
    assert rank_full.tolist() == [3] * 6 and rank_blind.tolist() == [2] * 6
    expected = torch.autograd.functional.jacobian(lambda x: full(x[None]).flatten(), latents[0])
    assert torch.allclose(decoder_jacobians(full, latents[:1])[0], expected, atol=1e-6)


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


def test_pairwise_latent_map_and_heatmap_for_more_dimensions():
    states = np.random.default_rng(0).uniform(0, 1, (50, 4))
    planar = np.concatenate([states[:, :2], np.full((len(states), 1), 0.02)], axis=1)  # constant height
    titles = [ax.get_title() for ax in latent_map_figure(states, states[:, :2], [0] * 4, [1] * 4, list("abcd"),
                                                          ee_pos=planar).axes]
    assert [t for t in titles if t.startswith("end effector")] == ["end effector (ee x, ee y)"]
    fig = latent_map_figure(states, states[:, :3], [0] * 4, [1] * 4, list("abcd"), [2, 0, 1], ee_pos=states[:, :3])
    assert len([ax for ax in fig.axes if ax.axison]) == 6 + 3 + 3  # 6 state pairs, 3 ee pairs, 3 latent pairs
    assert state_colors(states, [0] * 4, [1] * 4).shape == (50, 3)
    assert len(heatmap_figure(states, {"v": states[:, 0], "w": states[:, 1]}, [0] * 4, [1] * 4, list("abcd")).axes) == 4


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
    assert np.isfinite([saved["reconstruction_gain"], saved["prediction_gain"]]).all()  # values: the known-answer test
    assert (tmp_path / saved["files"]["reconstructions"]).stat().st_size > 0


def test_run_control_writes_figures_gif_and_metrics(trained, tmp_path):
    from eval.control import run_control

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
    from eval.control import run_control

    model, env, _ = trained
    first = run_control(model, env, tmp_path / "a", episodes=1, horizon=2, seed=3, gif=False)
    second = run_control(model, env, tmp_path / "b", episodes=1, horizon=2, seed=3, gif=False)
    assert first["per_episode"] == second["per_episode"]
