"""data_gen.rollout: one closed-loop episode under any policy, the summary on known answers, the
seeded task and the training-time check, on the real point mass, with an untrained model and with
an encoder that reads the ball's position off the image (P control from it reaches every goal);
the state axis each action drives, in every environment."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
import torch
from torch import Tensor
from torch.distributions import Distribution, Independent, Normal

from data_gen.mujoco_env import MujocoEnv
from data_gen.registry import DMC_DOMAINS, DMC_PREFIX, ENVS, make_env
from data_gen.rollout import LatentPID, control_task, driven_state_axes, quick_control, run_episode, summarise
from nvae.control import PIDController
from nvae.errors import UserError


class StandStill:
    """A :class:`data_gen.rollout.Policy` that never acts."""

    def __init__(self, actions: int):
        self.actions, self.goal = actions, None

    def reset(self, goal: np.ndarray, x_goal: Tensor) -> None:
        self.goal = goal

    def __call__(self, state: Tensor, x_t: Tensor) -> Tensor:
        return torch.zeros(self.actions)


class BallFinder(torch.nn.Module):
    """A perfect encoder of the point mass: x = the centroid of the red ball's pixels, mapped
    affinely to the state by least squares over 64 rendered states (within 1.5 cm at 16 px)."""

    latent_dim = 2
    device = torch.device("cpu")

    def __init__(self, env: MujocoEnv):
        super().__init__()
        rng = np.random.default_rng(0)
        states = torch.as_tensor(np.stack([env.sample_state(rng) for _ in range(64)]), dtype=torch.float64)
        centroids = self.centroids(torch.as_tensor(np.stack([env.render_state(s) for s in states.numpy()])))
        self.to_state = torch.linalg.lstsq(centroids.double(), states).solution.float()  # (3, 2)

    @staticmethod
    def centroids(pixels: Tensor) -> Tensor:
        """``(..., 3)``: row and column of the centroid of the red pixels of ``(..., H, W, 3)``, and 1."""
        red = ((pixels[..., 0].int() - pixels[..., 1].int()) > 100).float()
        rows, cols = torch.arange(red.shape[-2]).float(), torch.arange(red.shape[-1]).float()
        mass = red.sum((-2, -1))
        row = (red.sum(-1) * rows).sum(-1) / mass
        col = (red.sum(-2) * cols).sum(-1) / mass
        return torch.stack([row, col, torch.ones_like(row)], -1)

    def encode(self, pixels: Tensor) -> Distribution:
        return Independent(Normal(self.centroids(pixels) @ self.to_state, 1e-3), 1)


@pytest.fixture(scope="module")
def ball_finder(small_pointmass_env) -> BallFinder:
    return BallFinder(small_pointmass_env)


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


def test_latent_pid_acts_on_the_given_axes_with_their_signs():
    """Action 0 on latent axis 2 with sign −1, action 1 on latent axis 0: e = (−0.5 / 2, 1 / 1)."""
    policy = LatentPID(model=None, pid=PIDController(kp=1.0, dt=0.5), width=torch.tensor([1.0, 4.0, 2.0]),
                       axes=torch.tensor([2, 0]), signs=torch.tensor([-1.0, 1.0]))
    policy.reset(np.zeros(2), torch.tensor([1.0, 0.0, 0.5]))
    torch.testing.assert_close(policy(torch.zeros(2), torch.zeros(3)), torch.tensor([-0.25, 1.0]))


@pytest.mark.parametrize("name", [*ENVS, *(DMC_PREFIX + domain for domain in DMC_DOMAINS)])
def test_every_action_drives_its_own_state_axis_forward(name):
    """The claim that matched-axis control rests on: in every environment, action i drives state
    axis i in the positive direction, and moves it at least DRIVEN_DOMINANCE times as far as any
    other axis (else driven_state_axes refuses)."""
    env = make_env(name, image_size=16)
    try:
        axes, directions = driven_state_axes(env)
    finally:
        env.close()
    assert axes.tolist() == list(range(len(env.action_names))) and directions.tolist() == [1.0] * len(axes)


class SharedAxis:
    """A two-action robot whose actions both push state axis 0 (an environment matched-axis
    control must refuse), or, ``swapped``, push axes 1 and 0 (one each, backwards for action 0)."""

    state_names, action_names = ("a", "b"), ("u", "v")
    state_low, state_high = np.zeros(2), np.ones(2)

    def __init__(self, swapped: bool = False):
        self.swapped, self.state = swapped, np.zeros(2)

    def sample_state(self, rng):
        return rng.uniform(0.4, 0.6, 2).astype(np.float32)

    def place(self, state):
        self.state = np.array(state)

    def advance(self, action):
        self.state = self.state + 0.1 * (np.array([action[1], -action[0]]) if self.swapped
                                         else np.array([action.sum(), 0.0]))

    def current_state(self):
        return self.state.astype(np.float32)


def test_driven_state_axes_finds_a_permutation_and_refuses_a_shared_axis():
    axes, directions = driven_state_axes(SharedAxis(swapped=True))
    assert axes.tolist() == [1, 0] and directions.tolist() == [-1.0, 1.0]
    with pytest.raises(UserError, match=r"drive the state axes \['a', 'a'\], not one each"):
        driven_state_axes(SharedAxis())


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


def test_control_task_draws_widths_and_pairs_from_independent_streams(ball_finder, small_pointmass_env):
    """The latent width of a latent that is the state is the width of the state box (0.6 m, here
    from 256 uniform states); the pairs do not depend on how many states set the width."""
    env = small_pointmass_env
    width, pairs, tolerance_m = control_task(ball_finder, env, episodes=3, tolerance=0.05, seed=4)
    _, same_pairs, _ = control_task(ball_finder, env, episodes=3, tolerance=0.05, seed=4, width_states=16)
    torch.testing.assert_close(width, torch.as_tensor(env.state_high - env.state_low, dtype=torch.float32),
                               rtol=0.1, atol=0)
    assert all(np.array_equal(a, b) for pair, other in zip(pairs, same_pairs) for a, b in zip(pair, other))
    assert tolerance_m == pytest.approx(0.05 * float(np.max(env.state_high - env.state_low)))


def test_quick_control_from_a_perfect_encoder_reaches_every_goal_and_is_reproducible(untrained, ball_finder):
    """P control (Kp = 8 per latent width, 30 steps) from the ball's position read off the image
    ends within the 3 cm tolerance on every episode; with an untrained model, the same seed gives
    the same episodes."""
    _, env = untrained
    reached = quick_control(ball_finder, env, episodes=4, horizon=30, seed=1)
    assert reached["success_rate"] == 1.0 and reached["final_error_median"] < 0.015
    assert len(reached["per_episode"]) == 4
    first = quick_control(*untrained, episodes=2, horizon=3, seed=1)
    second = quick_control(*untrained, episodes=2, horizon=3, seed=1)
    assert first["final_error_median"] == second["final_error_median"]
    assert first["steady_state_error"] == second["steady_state_error"]
