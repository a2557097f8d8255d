"""Tests of data_gen.rollout: one closed-loop episode under any policy, the summary on known
answers, the seeded task and the training-time check, on real MuJoCo with an untrained model."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
import torch
from torch import Tensor

from data_gen.rollout import LatentPID, control_task, quick_control, run_episode, summarise
from nvae.control import PIDController


class StandStill:
    """A :class:`data_gen.rollout.Policy` that never acts."""

    def __init__(self, actions: int):
        self.actions, self.goal = actions, None

    def reset(self, goal: np.ndarray, x_goal: Tensor) -> None:
        self.goal = goal

    def __call__(self, state: Tensor, x_t: Tensor) -> Tensor:
        return torch.zeros(self.actions)


def test_run_episode_drives_any_policy_and_records_every_frame(untrained):
    model, env = untrained
    rng = np.random.default_rng(0)
    start, goal = env.sample_state(rng), env.sample_state(rng)
    policy = StandStill(len(env.action_names))
    out = run_episode(model, env, policy, start, goal, horizon=3, record_frames=True)
    assert np.array_equal(policy.goal, goal)
    assert out["states"].shape == (4, len(env.state_names)) and out["latents"].shape == (4, model.latent_dim)
    assert out["actions"].shape == (3, len(env.action_names)) and out["latent_goal"].shape == (model.latent_dim,)
    assert len(out["frames"]) == 4 and out["frames"][0].dtype == np.uint8
    np.testing.assert_allclose(out["states"], np.broadcast_to(start, out["states"].shape), atol=1e-6)  # at rest


def test_latent_pid_is_zero_at_the_goal_and_measured_in_widths():
    width = torch.tensor([2.0, 0.5])
    policy = LatentPID(model=None, pid=PIDController(kp=1.0, dt=0.5), width=width)
    x_goal = torch.tensor([1.0, 1.0])
    policy.reset(np.zeros(2), x_goal)
    assert torch.equal(policy(torch.zeros(2), x_goal), torch.zeros(2))
    torch.testing.assert_close(policy(torch.zeros(2), torch.tensor([0.0, 0.9])), torch.tensor([0.5, 0.2]))


def test_summarise_on_known_trajectories():
    goals = np.zeros((2, 2))
    states = np.zeros((2, 11, 2))
    states[0, 0, 0] = 1.0  # reaches the goal after one step
    states[1, :, 0] = 1.0  # never moves
    summary, errors = summarise(SimpleNamespace(), np.zeros((2, 2)), goals, states, tolerance_m=0.1)
    assert errors.shape == (2, 11)
    assert summary["success_rate"] == 0.5 and summary["final_error_mean"] == 0.5
    assert summary["steady_state_steps"] == math.ceil(0.1 * 10) and summary["steady_state_error"] == 0.5
    assert summary["within_tolerance_pct"] == 50.0 and np.array_equal(summary["final_bias"], [0.5, 0.0])
    assert [e["success"] for e in summary["per_episode"]] == [True, False]
    assert "ee_final_error_mean" not in summary  # no kinematic chain


def test_control_task_draws_widths_and_pairs_from_independent_streams(untrained):
    model, env = untrained
    width, pairs, tolerance_m = control_task(model, env, episodes=3, tolerance=0.05, seed=4, width_states=8)
    _, same_pairs, _ = control_task(model, env, episodes=3, tolerance=0.05, seed=4, width_states=16)
    assert width.shape == (model.latent_dim,) and (width > 0).all()
    assert all(np.array_equal(a, b) for pair, other in zip(pairs, same_pairs) for a, b in zip(pair, other))
    assert tolerance_m == pytest.approx(0.05 * float(np.max(env.state_high - env.state_low)))


def test_quick_control_is_reproducible_from_its_seed(untrained):
    model, env = untrained
    first = quick_control(model, env, episodes=2, horizon=3, seed=1)
    second = quick_control(model, env, episodes=2, horizon=3, seed=1)
    assert 0 <= first["success_rate"] <= 1 and len(first["per_episode"]) == 2
    assert first["final_error_median"] == second["final_error_median"]
    assert first["steady_state_error"] == second["steady_state_error"]
