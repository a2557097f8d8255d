"""nvae.transition: the Newtonian transition x_{t+1} = x_t + Δt v_{t+1}, v_{t+1} = v_t + Δt (A x_t + B v_t + C u_t)
in its diagonal, fixed and full modes, its initial coefficients and its acceleration bias."""

import pytest
import torch

from nvae.transition import NewtonianTransition


def _randomised(transition: NewtonianTransition) -> NewtonianTransition:
    """Give the zero-initialised output layer random weights, so the constraints are tested
    away from the initial A = 0, B = −1, C = 1."""
    torch.nn.init.normal_(transition.f[-1].weight, std=2.0)
    torch.nn.init.normal_(transition.f[-1].bias, std=2.0)
    return transition


def test_transition_shapes_and_sign_constraints():
    torch.manual_seed(0)
    transition = _randomised(NewtonianTransition(latent_dim=3, action_dim=3, dt=0.1))
    x, v, u = torch.randn(5, 7, 3), torch.randn(5, 7, 3), torch.rand(5, 7, 3) * 2 - 1
    A, B, C = transition.coefficients(x, v, u)
    assert A.shape == B.shape == C.shape == (5, 7, 3)
    assert (B < 0).all() and (C > 0).all()
    assert (A < 0).any() and (A > 0).any()  # A itself is unconstrained
    p_next, v_next = transition(x, v, u)
    assert p_next.batch_shape == (5, 7) and p_next.event_shape == (3,)
    assert v_next.shape == (5, 7, 3)
    torch.testing.assert_close(p_next.stddev, torch.full((5, 7, 3), 1e-3))


def test_transition_implements_the_newtonian_update():
    torch.manual_seed(1)
    dt = 0.5
    transition = _randomised(NewtonianTransition(2, 2, dt))
    x, v, u = torch.randn(4, 2), torch.randn(4, 2), torch.randn(4, 2)
    A, B, C = transition.coefficients(x, v, u)
    p_next, v_next = transition(x, v, u)
    expected_v = v + dt * (A * x + B * v + C * u)
    torch.testing.assert_close(v_next, expected_v)
    torch.testing.assert_close(p_next.mean, x + dt * expected_v)


def test_transition_starts_as_a_damped_double_integrator():
    A, B, C = NewtonianTransition(2, 2, 0.5).coefficients(torch.randn(3, 2), torch.randn(3, 2), torch.randn(3, 2))
    assert (A == 0).all() and (B == -1).all() and (C == 1).all()


@pytest.mark.parametrize("dt", [0.1, 0.25, 0.5])
def test_default_damping_halves_the_velocity_per_step(dt):
    """d = 0.5/Δt by default: without an action, v_{t+1} = (1 − Δt d) v_t = v_t / 2 at any Δt."""
    transition = NewtonianTransition(2, 2, dt)
    v = torch.randn(6, 2)
    _, v_next = transition(torch.randn(6, 2), v, torch.zeros(6, 2))
    torch.testing.assert_close(v_next, v / 2)


@pytest.mark.parametrize("mode", ["diagonal", "full"])
def test_damping_of_one_over_dt_starts_from_a_first_order_prior(mode):
    """With B = −1/Δt at initialisation the velocity forgets v_t: v_{t+1} = Δt C u_t and
    x_{t+1} = x_t + Δt² u_t, the motion of a robot whose speed follows its action."""
    dt = 0.1
    transition = NewtonianTransition(2, 2, dt, mode=mode, initial_damping=1 / dt)
    x, v, u = torch.randn(6, 2), torch.randn(6, 2), torch.randn(6, 2)
    p_next, v_next = transition(x, v, u)
    torch.testing.assert_close(v_next, dt * u)
    torch.testing.assert_close(p_next.mean, x + dt**2 * u)
    with pytest.raises(ValueError, match="initial_damping"):
        NewtonianTransition(2, 2, dt, initial_damping=0.0)


def test_fixed_transition_is_an_exact_double_integrator():
    dt = 0.1
    transition = NewtonianTransition(2, 2, dt, mode="fixed")
    x, v, u = torch.randn(6, 2), torch.randn(6, 2), torch.randn(6, 2)
    p_next, v_next = transition(x, v, u)
    torch.testing.assert_close(v_next, v + dt * u)
    torch.testing.assert_close(p_next.mean, x + dt * v + dt**2 * u)
    assert not list(transition.parameters())


def test_transition_rejects_bad_configuration():
    with pytest.raises(ValueError, match="latent_dim == action_dim"):
        NewtonianTransition(3, 2, 0.1)
    with pytest.raises(ValueError, match="unknown transition mode"):
        NewtonianTransition(2, 2, 0.1, mode="banana")


def test_full_transition_has_no_sign_constraints_and_full_matrices():
    torch.manual_seed(0)
    transition = NewtonianTransition(3, 2, dt=0.1, mode="full", initial_damping=1.0)
    A, B, C = transition.coefficients(torch.randn(4, 3), torch.randn(4, 3), torch.randn(4, 2))
    torch.testing.assert_close(A, torch.zeros(4, 3, 3))  # starts at A = 0, B = −I, C = I
    torch.testing.assert_close(B, -torch.eye(3).expand(4, 3, 3))
    torch.testing.assert_close(C, torch.eye(3, 2).expand(4, 3, 2))
    torch.nn.init.normal_(transition.f[-1].weight, std=2.0)
    torch.nn.init.normal_(transition.f[-1].bias, std=2.0)
    x, v, u = torch.randn(64, 3), torch.randn(64, 3), torch.randn(64, 2)
    A, B, C = transition.coefficients(x, v, u)
    assert A.shape == B.shape == (64, 3, 3) and C.shape == (64, 3, 2)
    diagonal_b, diagonal_c = B.diagonal(dim1=-2, dim2=-1), C.diagonal(dim1=-2, dim2=-1)
    assert (diagonal_b > 0).any() and (diagonal_c < 0).any()  # no damping or sign constraint
    assert (A.triu(1) != 0).any() and (B.tril(-1) != 0).any()
    p_next, v_next = transition(x, v, u)
    expected_v = v + 0.1 * (A @ x[..., None] + B @ v[..., None] + C @ u[..., None]).squeeze(-1)
    torch.testing.assert_close(v_next, expected_v)
    torch.testing.assert_close(p_next.mean, x + 0.1 * expected_v)


@pytest.mark.parametrize("mode", ["diagonal", "fixed", "full"])
def test_acceleration_bias_is_a_constant_latent_force(mode):
    torch.manual_seed(0)
    plain = NewtonianTransition(2, 2, dt=0.5, mode=mode)
    biased = NewtonianTransition(2, 2, dt=0.5, mode=mode, acceleration_bias=True)
    biased.load_state_dict({**plain.state_dict(), "acceleration_bias": torch.tensor([0.0, -0.1])})
    x, v, u = torch.randn(3, 2), torch.randn(3, 2), torch.randn(3, 2)
    _, v_plain = plain(x, v, u)
    _, v_biased = biased(x, v, u)
    torch.testing.assert_close(v_biased, v_plain + 0.5 * torch.tensor([0.0, -0.1]))
    assert plain.acceleration_bias is None


@pytest.mark.parametrize("mode", ["diagonal", "full"])
def test_a_damping_per_axis_decays_each_axis_at_its_own_rate(mode):
    """B = −diag(d): without an action, axis a keeps 1 − Δt d_a of its velocity per step; one
    value per axis of the wrong count, or one that is not positive, is refused."""
    dt = 0.1
    transition = NewtonianTransition(2, 2, dt, mode=mode, initial_damping=[4.0, 9.0])
    v = torch.randn(6, 2)
    _, v_next = transition(torch.randn(6, 2), v, torch.zeros(6, 2))
    torch.testing.assert_close(v_next, v * torch.tensor([0.6, 0.1]))
    assert "damping" not in transition.state_dict()  # rebuilt from the hyper-parameters, not stored
    with pytest.raises(ValueError, match="one value or 2"):
        NewtonianTransition(2, 2, dt, initial_damping=[4.0, 9.0, 1.0])
    with pytest.raises(ValueError, match="must be > 0"):
        NewtonianTransition(2, 2, dt, initial_damping=[4.0, -1.0])


@pytest.mark.parametrize("mode", ["diagonal", "full"])
def test_an_initial_gain_scales_the_priors_step_per_action(mode):
    """C = c₀ at initialisation: from rest, one unit of action moves the prior's mean by Δt² c₀,
    so c₀ = (0.5 / 0.1)² at Δt = 0.1 s gives the per-step prior of Δt = 0.5 s (d = 0.5/Δt on
    both); a gain that is not positive is refused."""
    x, u = torch.randn(6, 2), torch.randn(6, 2)
    fast = NewtonianTransition(2, 2, 0.1, mode=mode, initial_gain=25.0)
    slow = NewtonianTransition(2, 2, 0.5, mode=mode)
    step_fast, _ = fast(x, torch.zeros(6, 2), u)
    step_slow, _ = slow(x, torch.zeros(6, 2), u)
    torch.testing.assert_close(step_fast.mean, step_slow.mean)
    torch.testing.assert_close(step_fast.mean - x, 0.1**2 * 25.0 * u)
    with pytest.raises(ValueError, match="initial_gain"):
        NewtonianTransition(2, 2, 0.1, initial_gain=0.0)
