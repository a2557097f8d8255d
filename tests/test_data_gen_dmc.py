"""dm_control suite domains (``--data.env dmc:DOMAIN``): real frames of each domain's own MJCF, its
state box and actuators, and one closed-loop control episode."""

import numpy as np
import pytest

from conftest import untrained_model
from controllers.episode import run_episode
from controllers.oracle import make_oracle
from data_gen import make_env
from data_gen.recording import record_episode
from nvae.encoding import torch_threads

DOMAINS = ("dmc:point_mass", "dmc:reacher")


@pytest.fixture(scope="module", params=DOMAINS)
def env(request):
    env = make_env(request.param, image_size=32, seed=0)
    yield env
    env.close()


def test_the_model_is_the_domains_own(env):
    from dm_control import suite

    physics = suite.load(env.domain, next(task for domain, task in suite.ALL_TASKS if domain == env.domain)).physics
    shipped = physics.model.ptr
    assert env._model.nbody == shipped.nbody and env._model.ngeom == shipped.ngeom
    assert np.array_equal(env._model.geom_size, shipped.geom_size)
    assert np.array_equal(env._model.actuator_gear, shipped.actuator_gear)
    assert np.array_equal(env._model.dof_damping, shipped.dof_damping)
    assert env._model.opt.timestep == shipped.opt.timestep == 0.02
    assert env.dt == {"point_mass": 0.5, "reacher": 0.1}[env.domain]


def test_recorded_frames_show_the_state(env):
    episode = record_episode(env, seed=0, episode=0, steps=4)
    pixels, states = episode["pixels"], episode["state"]
    assert pixels.shape == (5, 32, 32, 3) and states.shape == (5, 2)
    margin = 0.1 * (env.state_high - env.state_low)  # joint limits are soft
    assert ((states >= env.state_low - margin) & (states <= env.state_high + margin)).all()
    assert np.linalg.norm(states[-1] - states[0]) > 0.01 * np.linalg.norm(env.state_high - env.state_low)
    assert np.array_equal(pixels[0], env.render_state(states[0]))  # the first frame is at rest
    moved = np.abs(pixels[-1].astype(int) - pixels[0]).sum()
    assert moved > 0 and np.abs(pixels[-1].astype(int) - env.render_state(states[-1])).sum() < moved
    low, high = env.render_state(0.8 * env.state_low), env.render_state(0.8 * env.state_high)
    assert np.abs(low.astype(int) - high).sum() > 0


def test_each_action_pushes_its_own_joint_forward(env):
    for axis in range(len(env.action_names)):
        env.place(np.zeros(2))
        action = np.zeros(2, dtype=np.float32)
        action[axis] = 1.0
        env.advance(action)
        assert env.observe()[1][axis] > 1e-3


def test_the_task_target_is_hidden_and_unlimited_joints_get_the_box(env):
    target = env._model.geom("target").id
    state = 0.6 * env.state_high  # robot away from the centre, where the target sits
    hidden = env.render_state(state)
    env._model.geom_rgba[target, 3] = 1.0
    shown = env.render_state(state)
    env._model.geom_rgba[target, 3] = 0.0
    assert (hidden[16, 16] != shown[16, 16]).any()
    assert env._model.jnt_limited.all()
    env.place(np.zeros(2))
    for _ in range(60):  # full torque, or force, far longer than the box is wide
        env.advance(np.ones(2, dtype=np.float32))
    overshoot = env.observe()[1] - env.state_high
    assert (overshoot < 0.05 * (env.state_high - env.state_low)).all(), overshoot


def test_one_closed_loop_episode_reaches_its_goal(env):
    """The true-state P oracle through the same loop as control from pixels (every frame is
    encoded by the model): actions, state readout and limits agree."""
    env = make_env(f"dmc:{env.domain}", image_size=16)  # the size of the small model
    rng = np.random.default_rng(1)
    start, goal = 0.8 * env.sample_state(rng), 0.8 * env.sample_state(rng)
    policy, _ = make_oracle(env, "auto", "p", kp=8.0, ki=0.0, kd=0.0)
    with torch_threads(1):  # as eval.control: one frame at a time is fastest on one thread
        run = run_episode(untrained_model(env), env, policy, start, goal, horizon=30)
    assert run["latents"].shape == (31, 2) and np.abs(run["actions"]).max() <= 1.0
    tolerance = 0.05 * np.max(env.state_high - env.state_low)
    assert np.linalg.norm(run["states"][0] - goal) > tolerance
    assert np.linalg.norm(run["states"][-1] - goal) < tolerance
