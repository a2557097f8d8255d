"""controllers.episode: one closed-loop episode under any policy, the summary on known answers, the
seeded task and the training-time check, on the real point mass, with an untrained model and with
an encoder that reads the ball's position off the image (P control from it reaches every goal);
control from pixels on a torchrl environment that is not a MuJoCo robot."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torch import Tensor
from torch.distributions import Distribution, Independent, Normal
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import EnvBase

from controllers.episode import control_from_pixels, control_task, quick_control, run_episode, summarise
from data_gen.mujoco_env import MujocoEnv


class StandStill:
    """A :class:`controllers.episode.Policy` that never acts."""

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


def test_summarise_on_known_trajectories():
    goals = np.zeros((2, 2))
    states = np.zeros((2, 11, 2))
    states[0, 0, 0] = 1.0  # reaches the goal after one step
    states[1, :, 0] = 1.0  # never moves
    box = SimpleNamespace(state_low=np.array([-1.0, 0.0]), state_high=np.array([1.0, 0.5]))  # sides 2 and 0.5
    summary, errors = summarise(box, np.zeros((2, 2)), goals, states, tolerance_m=0.1)
    assert errors.shape == (2, 11)
    assert summary["success_rate"] == 0.5 and summary["final_error_mean"] == 0.5
    assert summary["steady_state_steps"] == math.ceil(0.1 * 10) and summary["steady_state_error"] == 0.5
    assert summary["within_tolerance_pct"] == 50.0 and np.array_equal(summary["final_bias"], [0.5, 0.0])
    assert [e["success"] for e in summary["per_episode"]] == [True, False]
    assert "ee_final_error_mean" not in summary  # no kinematic chain
    assert summary["success_by_tolerance"] == {"0.025": 0.5, "0.05": 0.5, "0.1": 0.5}


def test_success_per_axis_holds_each_axis_to_its_own_side():
    """A final offset of 0.04 on the short axis (side 0.5) is inside 5% of the largest side (side
    1: 0.05) but outside 5% of its own side (0.025), and inside 10% of it (0.05)."""
    box = SimpleNamespace(state_low=np.array([-0.5, 0.0]), state_high=np.array([0.5, 0.5]))
    states = np.zeros((1, 3, 2))
    states[0, -1, 1] = 0.04
    summary, _ = summarise(box, np.zeros((1, 2)), np.zeros((1, 2)), states, tolerance_m=0.1)
    assert summary["success_by_tolerance"] == {"0.025": 0.0, "0.05": 1.0, "0.1": 1.0}
    assert summary["success_per_axis_by_tolerance"] == {"0.025": 0.0, "0.05": 0.0, "0.1": 1.0}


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


class Dot(EnvBase):
    """Not a MuJoCo robot: a torchrl environment whose only observation is a 16 × 16 image of a
    red dot at the position s ∈ [0, 1]², moved by s ← clip(s + 0.1 u); ``done`` after
    ``length`` steps."""

    def __init__(self, length: int = 50):
        super().__init__(batch_size=torch.Size([]))
        self.length, self.position, self.t = length, torch.full((2,), 0.2), 0
        self.observation_spec = Composite(pixels=Unbounded((16, 16, 3), dtype=torch.uint8))
        self.action_spec = Bounded(-1.0, 1.0, (2,))
        self.reward_spec = Unbounded((1,))

    def image(self) -> Tensor:
        pixels = torch.zeros(16, 16, 3, dtype=torch.uint8)
        col, row = (self.position * 12).round().long() + 1
        pixels[row:row + 3, col:col + 3, 0] = 255
        return pixels

    def _reset(self, td):
        self.position, self.t = torch.full((2,), 0.2), 0
        return TensorDict({"pixels": self.image(), "done": torch.zeros(1, dtype=torch.bool)}, batch_size=[])

    def _step(self, td):
        self.position, self.t = (self.position + 0.1 * td["action"]).clamp(0, 1), self.t + 1
        return TensorDict({"pixels": self.image(), "reward": torch.zeros(1),
                           "done": torch.tensor([self.t >= self.length])}, batch_size=[])

    def _set_seed(self, seed):
        return seed


class DotFinder(torch.nn.Module):
    """x = (column, row) of the red pixels' centroid: the Dot's position up to scale."""

    latent_dim, device = 2, torch.device("cpu")

    def encode(self, pixels: Tensor) -> Distribution:
        return Independent(Normal(BallFinder.centroids(pixels)[..., [1, 0]], 1e-3), 1)


def test_control_from_pixels_drives_any_torchrl_env_with_an_image_and_stops_where_it_is_done():
    """P control from pixels alone moves the dot from (0.2, 0.2) to the goal image's (0.8, 0.5),
    with the latent width measured on frames of the robot, not on simulator states; an
    environment that reports done ends the run early."""
    from controllers.latent import LatentPID, latent_width_of_frames
    from controllers.laws import PIDController

    env, model = Dot(), DotFinder()
    env.position = torch.tensor([0.8, 0.5])
    goal = env.image()
    frames = torch.stack([Dot().image(), goal])  # the start and the goal: frames of the robot
    policy = LatentPID(model, PIDController(kp=2.0, dt=1.0), latent_width_of_frames(model, frames))
    run = control_from_pixels(model, env, policy, goal, steps=30)
    assert run["latents"].shape == (31, 2) and run["actions"].shape == (30, 2) and "states" not in run
    assert torch.allclose(env.position, torch.tensor([0.8, 0.5]), atol=0.05)
    short = control_from_pixels(model, Dot(length=3), StandStill(2), goal, steps=30)
    assert short["actions"].shape == (3, 2) and short["latents"].shape == (4, 2)
