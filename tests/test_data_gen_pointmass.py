"""data_gen.pointmass: what the point mass has beyond the contract that
tests/test_data_gen_mujoco_env.py checks for every environment: a red ball drawn on the image,
and a full push that moves the ball about 4 cm along its own axis and not at all along the other."""

import numpy as np
import torch
from tensordict import TensorDict


def test_render_shows_the_red_ball(pointmass_env):
    """A 64 px frame of the ball at the centre has between 10 and 200 red pixels."""
    image = pointmass_env.render_state(np.zeros(2))
    ball_pixels = (image[..., 0].astype(int) - image[..., 1]) > 100  # red ball on grey
    assert 10 < ball_pixels.sum() < 200


def test_a_full_push_moves_the_ball_about_4_cm_along_its_own_axis_only(pointmass_env):
    """From rest at the centre, one step of action ±1 on an axis moves the ball 2 to 6 cm that
    way and less than a micrometre along the other axis (two independent slide joints)."""
    for axis in (0, 1):
        for sign in (1.0, -1.0):
            td = pointmass_env.reset(TensorDict(init_state=torch.zeros(2)))
            action = torch.zeros(2)
            action[axis] = sign
            moved = pointmass_env.step(td.set("action", action))["next", "state"] - td["state"]
            assert 0.02 < sign * moved[axis] < 0.06, (axis, sign, moved)
            assert abs(moved[1 - axis]) < 1e-6, (axis, sign, moved)
