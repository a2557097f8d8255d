"""controllers.laws: the PID controller on exact double integrators, with and without damping and a
constant disturbance, its clipping and reset, and resolved motion rate control."""

import pytest
import torch

from controllers.laws import PIDController, resolved_motion_rate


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
