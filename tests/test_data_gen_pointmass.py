"""data_gen.pointmass: the point mass's own numbers (Δt, image, limits, 4 cm per full push)."""

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from data_gen import make_env  # sets MUJOCO_GL before torchrl.envs
from torchrl.envs.utils import check_env_specs  # noqa: I001  (imports mujoco)


LIMIT_SLACK = 0.01  # metres: joint limits are soft constraints, the ball may press a few mm in


def test_specs_and_rollout(pointmass_env):
    check_env_specs(pointmass_env)
    rollout = pointmass_env.rollout(3)
    assert rollout["next", "pixels"].shape == (3, 64, 64, 3)
    assert rollout["next", "state"].shape == (3, 2)
    assert pointmass_env.dt == pytest.approx(0.5)


def test_render_is_a_real_image(pointmass_env):
    image = pointmass_env.render_state(np.zeros(2))
    assert image.shape == (64, 64, 3) and image.dtype == np.uint8
    assert image.std() > 10  # floor, border and ball, not a blank frame
    ball_pixels = (image[..., 0].astype(int) - image[..., 1]) > 100  # red ball on grey
    assert 10 < ball_pixels.sum() < 200


def test_state_stays_within_limits(pointmass_env):
    pointmass_env.set_seed(1)
    rollout = pointmass_env.rollout(40)  # uniform random actions push into the walls often
    state = rollout["next", "state"].numpy()
    assert (state >= pointmass_env.state_low - LIMIT_SLACK).all()
    assert (state <= pointmass_env.state_high + LIMIT_SLACK).all()


def test_same_seed_same_episode():
    a, b = make_env("pointmass", seed=5), make_env("pointmass", seed=5)
    actions = torch.rand(4, 2) * 2 - 1
    frames = []
    for e in (a, b):
        td = e.reset()
        states, pixels = [td["state"]], [td["pixels"]]
        for u in actions:
            td = e.step(TensorDict(action=u))["next"]
            states.append(td["state"])
            pixels.append(td["pixels"])
        frames.append((torch.stack(states), torch.stack(pixels)))
    assert torch.equal(frames[0][0], frames[1][0]) and torch.equal(frames[0][1], frames[1][1])


@pytest.mark.parametrize("axis", [0, 1])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_action_moves_state_along_its_axis(pointmass_env, axis, sign):
    td = pointmass_env.reset(TensorDict(init_state=torch.zeros(2)))
    action = torch.zeros(2)
    action[axis] = sign
    moved = pointmass_env.step(td.set("action", action))["next", "state"] - td["state"]
    assert sign * moved[axis] > 0.02  # about 4 cm per full-force step
    assert abs(moved[1 - axis]) < 1e-6
