"""One contract test per property, looped over every registered environment."""

from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch
from tensordict import TensorDict

from data_gen import ENVS, make_env  # sets MUJOCO_GL before torchrl.envs
from data_gen.dataset import load_dataset
from data_gen.recording import generate_dataset
from data_gen.registry import env_class
from torchrl.envs.utils import check_env_specs  # noqa: I001  (imports mujoco)

# The rows of the study's Table 1 (SCIENCE.md), under their stable names.
STUDY_ENVS = {"pointmass", "pointmass_gravity", "reacher2", "reacher3", "double_reacher",
              "fetch", "panda", "panda_planar2", "panda_base3", "panda_base45",
              "panda_base_elbow"}
ARTICULATED = sorted(n for n in ENVS if getattr(env_class(n), "end_effectors", ()))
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


def test_every_study_env_is_registered():
    assert STUDY_ENVS <= set(ENVS)
    assert set(ARTICULATED) == STUDY_ENVS - {"pointmass", "pointmass_gravity", "fetch"}


def test_specs_and_image(env):
    check_env_specs(env)
    assert env.observation_spec["state"].shape == (len(env.state_names),)
    assert env.action_spec.shape == (len(env.action_names),)
    image = env.render_state(_middle(env).numpy())
    assert image.shape == (64, 64, 3) and image.dtype == np.uint8
    assert image.std() > 10  # robot and background, not a blank frame


def test_state_stays_within_limits(env):
    slack = LIMIT_SLACK * (env.state_high - env.state_low)
    env.set_seed(1)
    states = [env.rollout(20)["next", "state"].numpy()]  # uniform random actions
    for corner, push in ((env.state_low, -1.0), (env.state_high, 1.0)):  # press on every limit
        states.append(_state_after(env, corner, torch.full((len(env.action_names),), push), 5))
    states = np.concatenate([np.atleast_2d(s) for s in states])
    assert (states >= env.state_low - slack).all() and (states <= env.state_high + slack).all()


def test_same_seed_same_episode(env):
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


@pytest.mark.parametrize("name", ARTICULATED)
def test_kinematics_agree_with_mujoco(name):
    from data_gen.kinematics import forward_kinematics, jacobian

    env = make_env(name, seed=2)
    q = np.stack([env.sample_state() for _ in range(6)]).astype(np.float64)
    ee_pos = forward_kinematics(env, torch.from_numpy(q)).numpy()
    jac = jacobian(env, torch.from_numpy(q)).numpy()
    model, data = env._model, mujoco.MjData(env._model)
    dofs = [model.jnt_dofadr[model.joint(n).id] for n in env.state_names]
    for q_b, ee_b, jac_b in zip(q, ee_pos, jac):
        env.write_state(data, q_b)
        mujoco.mj_forward(model, data)
        sites = [model.site(s).id for s in env.end_effectors]
        np.testing.assert_allclose(ee_b, np.concatenate([data.site_xpos[s] for s in sites]),
                                   atol=1e-5)
        jac_ref = np.zeros((3 * len(sites), model.nv))
        for e, s in enumerate(sites):
            mujoco.mj_jacSite(model, data, jac_ref[3 * e:3 * e + 3], None, s)
        np.testing.assert_allclose(jac_b, jac_ref[:, dofs], atol=1e-5)
    env.close()


def test_dataset_records_ee_pos(tmp_path):
    from data_gen.kinematics import forward_kinematics

    out = generate_dataset("double_reacher", episodes=2, steps=3, seed=0, out=tmp_path / "dr",
                           workers=1, progress=False)
    data, meta = load_dataset(out)
    assert meta["end_effectors"] == ["a_fingertip", "b_fingertip"]
    assert data["ee_pos"].shape == (2, 4, 6) and data["ee_pos"].dtype == torch.float32
    env = make_env("double_reacher")
    expected = forward_kinematics(env, data["state"].reshape(-1, 4).clone())
    assert torch.allclose(data["ee_pos"].reshape(-1, 6), expected, atol=1e-6)
