"""controllers.latent: the pixel controller's error in latent widths, mixed into the actions."""

import numpy as np
import torch

from controllers.axes import dominant_axes, selection_mixing
from controllers.latent import LatentPID
from controllers.laws import PIDController


def test_latent_pid_is_zero_at_the_goal_and_measured_in_widths():
    width = torch.tensor([2.0, 0.5])
    policy = LatentPID(model=None, pid=PIDController(kp=1.0, dt=0.5), width=width)
    x_goal = torch.tensor([1.0, 1.0])
    policy.reset(np.zeros(2), x_goal)
    assert torch.equal(policy(torch.zeros(2), x_goal), torch.zeros(2))
    torch.testing.assert_close(policy(torch.zeros(2), torch.tensor([0.0, 0.9])), torch.tensor([0.5, 0.2]))


def test_latent_pid_mixes_the_latent_error_into_the_actions():
    """Action 0 on latent axis 2 with sign −1, action 1 on latent axis 0: e = (−0.5 / 2, 1 / 1);
    a full mixing adds every axis's error in widths: e = M (x_goal − x) / w."""
    width, x_goal = torch.tensor([1.0, 4.0, 2.0]), torch.tensor([1.0, 0.0, 0.5])
    policy = LatentPID(model=None, pid=PIDController(kp=1.0, dt=0.5), width=width,
                       mixing=selection_mixing(torch.tensor([2, 0]), torch.tensor([-1.0, 1.0]), 3))
    policy.reset(np.zeros(2), x_goal)
    torch.testing.assert_close(policy(torch.zeros(2), torch.zeros(3)), torch.tensor([-0.25, 1.0]))
    mixing = torch.tensor([[0.5, 0.0, 1.0], [-1.0, 2.0, 0.0]])
    policy = LatentPID(model=None, pid=PIDController(kp=1.0, dt=0.5, u_max=10.0), width=width, mixing=mixing)
    policy.reset(np.zeros(2), x_goal)
    torch.testing.assert_close(policy(torch.zeros(2), torch.zeros(3)), torch.tensor([0.5 + 0.25, -1.0]))
    assert dominant_axes(mixing).tolist() == [2, 1]
