"""data_gen.mujoco_env.MujocoEnv: one contract test per property, looped over every registered
environment; its check of the actuators' control range; resetting to and rendering given states."""

import pickle
from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from data_gen import ENVS, make_env  # sets MUJOCO_GL before torchrl.envs
from torchrl.envs.utils import check_env_specs  # noqa: I001  (imports mujoco)


LIMIT_SLACK = 0.02  # of each state range: joint limits are soft, pushed against they give a bit


@pytest.fixture(scope="module", params=sorted(ENVS))
def env(request):
    env = make_env(request.param, seed=0)
    yield env
    env.close()


def _middle(env) -> torch.Tensor:
    return torch.as_tensor((env.state_low + env.state_high) / 2, dtype=torch.float32)


def _state_after(env, init_state: np.ndarray, action: torch.Tensor, steps: int = 1):
    td = env.reset(TensorDict(init_state=torch.as_tensor(init_state, dtype=torch.float32)))
    for _ in range(steps):
        td = env.step(td.set("action", action))["next"]
    return td["state"].numpy()


def test_specs_and_image(env):
    """torchrl's spec check passes, the specs have the sizes of the state and action names, and the
    middle state renders as a 64 × 64 uint8 image that is not blank."""
    check_env_specs(env)
    assert env.observation_spec["state"].shape == (len(env.state_names),)
    assert env.action_spec.shape == (len(env.action_names),)
    image = env.render_state(_middle(env).numpy())
    assert image.shape == (64, 64, 3) and image.dtype == np.uint8
    assert image.std() > 10  # robot and background, not a blank frame


def test_state_stays_within_limits(env):
    """Random actions, and five full pushes outward from the lowest and from the highest corner,
    keep the state inside its box, within 2% of each side (joint limits are soft)."""
    slack = LIMIT_SLACK * (env.state_high - env.state_low)
    env.set_seed(1)
    states = [env.rollout(20)["next", "state"].numpy()]  # uniform random actions
    for corner, push in ((env.state_low, -1.0), (env.state_high, 1.0)):  # press on every limit
        states.append(_state_after(env, corner, torch.full((len(env.action_names),), push), 5))
    states = np.concatenate([np.atleast_2d(s) for s in states])
    assert (states >= env.state_low - slack).all() and (states <= env.state_high + slack).all()


def test_same_seed_same_episode(env):
    """Two environments of one seed, given the same actions, produce the same states and frames."""
    twin = type(env)(seed=5)
    env.set_seed(5)
    actions = torch.rand(3, len(env.action_names), generator=torch.Generator().manual_seed(0))
    runs = []
    for e in (env, twin):
        td = e.reset()
        states, pixels = [td["state"]], [td["pixels"]]
        for u in actions * 2 - 1:
            td = e.step(TensorDict(action=u))["next"]
            states.append(td["state"])
            pixels.append(td["pixels"])
        runs.append((torch.stack(states), torch.stack(pixels)))
    twin.close()
    assert torch.equal(runs[0][0], runs[1][0]) and torch.equal(runs[0][1], runs[1][1])


def test_action_moves_state_along_its_axis(env):
    """From the middle state, a full push of each action axis, either way, moves its own state axis
    that way (at least 0.5% of its range) more than twice as far as any other."""
    size = env.state_high - env.state_low
    for axis in range(len(env.action_names)):
        for sign in (1.0, -1.0):
            action = torch.zeros(len(env.action_names))
            action[axis] = sign
            moved = (_state_after(env, _middle(env).numpy(), action) - _middle(env).numpy())
            assert sign * moved[axis] > 0.005 * size[axis], (axis, sign, moved)
            others = np.delete(np.abs(moved), axis)
            assert (others < 0.5 * abs(moved[axis])).all(), (axis, sign, moved)


def test_actions_beyond_the_bounds_act_as_the_bounds(env):
    rng = np.random.default_rng(0)
    action = torch.as_tensor(rng.uniform(-1, 1, len(env.action_names)), dtype=torch.float32)
    action[0] = 1.0
    beyond = action.clone()
    beyond[0] = 7.0  # MuJoCo clamps it to the actuator's ctrlrange [-1, 1]
    start = _middle(env).numpy()
    np.testing.assert_array_equal(_state_after(env, start, beyond, 3), _state_after(env, start, action, 3))


def test_actuators_outside_minus_one_one_are_refused(tmp_path, monkeypatch):
    import data_gen.pointmass

    bad = tmp_path / "pointmass.xml"
    bad.write_text(Path(data_gen.pointmass.XML_PATH).read_text().replace(
        'gear="0.1" ctrlrange="-1 1"', 'gear="0.1" ctrlrange="-2 2"', 1))
    monkeypatch.setattr(data_gen.pointmass, "XML_PATH", bad)
    with pytest.raises(ValueError, match='ctrlrange="-1 1"'):
        make_env("pointmass")


@pytest.mark.parametrize("name", sorted(ENVS))
def test_frame_skip_defaults_to_the_class_and_can_be_given(name):
    default = make_env(name)
    assert default.dt == pytest.approx(default.default_frame_skip * default.timestep)
    given = make_env(name, frame_skip=default.default_frame_skip + 1)
    assert given.dt == pytest.approx((default.default_frame_skip + 1) * default.timestep)
    with pytest.raises(ValueError, match="frame_skip must be an integer >= 1"):
        make_env(name, frame_skip=0)


def test_reset_to_given_state(pointmass_env):
    td = pointmass_env.reset(TensorDict(init_state=torch.tensor([0.1, -0.2])))
    assert torch.allclose(td["state"], torch.tensor([0.1, -0.2]))


def test_render_state_leaves_episode_alone_and_env_pickles(pointmass_env):
    td = pointmass_env.reset(TensorDict(init_state=torch.tensor([0.2, 0.1])))
    pointmass_env.render_state(np.array([-0.2, -0.2]))
    after = pointmass_env.step(td.set("action", torch.zeros(2)))["next"]
    assert torch.equal(after["pixels"], td["pixels"])  # at rest, nothing moved
    clone = pickle.loads(pickle.dumps(pointmass_env))  # the renderer is rebuilt lazily
    assert np.array_equal(clone.render_state(np.zeros(2)), pointmass_env.render_state(np.zeros(2)))
