"""The library pieces of the Newtonian VAE: transition, ELBO terms, schedule, networks."""

import math

import pytest
import torch
from torch.distributions import Distribution, Independent, Normal

from nvae.annealing import LinearSchedule
from nvae.distributions import DiagonalGaussianHead, diagonal_gaussian, kl_term
from nvae.elbo import gaussian_image_log_likelihood
from nvae.networks import ConvDecoder, ConvEncoder, FourierFeatures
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


def test_image_log_likelihood_by_hand():
    target = torch.zeros(1, 3, 2, 2)
    mean = torch.zeros(1, 3, 2, 2)
    mean[0, 0, 0, 0] = 0.2  # one pixel off by 0.2
    std = 0.1
    # −0.2² / (2·0.1²) − 12 · log(0.1 √(2π))
    expected = -0.04 / 0.02 - 12 * math.log(0.1 * math.sqrt(2 * math.pi))
    value = gaussian_image_log_likelihood(target, mean, std)
    assert value.shape == (1,)
    assert value.item() == pytest.approx(expected, rel=1e-6)
    reference = Normal(mean, std).log_prob(target).sum()
    assert value.item() == pytest.approx(reference.item(), rel=1e-6)


def test_kl_closed_form_by_hand_and_monte_carlo_fallback():
    q = diagonal_gaussian(torch.tensor([1.0, 0.0]), torch.tensor([1.0, 2.0]))
    p = diagonal_gaussian(torch.zeros(2), torch.ones(2))
    # Σ_i log(σ_p/σ_q) + (σ_q² + (μ_q − μ_p)²) / (2σ_p²) − 1/2
    expected = (0 + (1 + 1) / 2 - 0.5) + (-math.log(2) + 4 / 2 - 0.5)
    assert kl_term(q, p)[1].item() == pytest.approx(expected, rel=1e-6)

    class NoClosedForm(Distribution):
        """The same distribution, unknown to torch's KL registry."""

        def __init__(self, inner: Independent):
            self.inner = inner
            super().__init__(inner.batch_shape, inner.event_shape, validate_args=False)

        def rsample(self, sample_shape=torch.Size()):
            return self.inner.rsample(sample_shape)

        def log_prob(self, value):
            return self.inner.log_prob(value)

    q_mc, p_mc = NoClosedForm(q), NoClosedForm(p)
    with pytest.raises(NotImplementedError):
        torch.distributions.kl_divergence(q_mc, p_mc)
    torch.manual_seed(0)
    samples = q_mc.rsample((20000,))
    assert kl_term(q_mc, p_mc, samples)[0] == "kl_mc"
    assert kl_term(q_mc, p_mc, samples)[1].mean().item() == pytest.approx(expected, abs=0.05)


def test_posterior_head_starts_at_its_initial_std():
    head = DiagonalGaussianHead(8, 2, init_std=0.05)
    torch.nn.init.zeros_(head.linear.weight)
    torch.nn.init.zeros_(head.linear.bias)
    q = head(torch.randn(4, 8))
    torch.testing.assert_close(q.stddev, torch.full((4, 2), 0.05))


def test_linear_schedule():
    schedule = LinearSchedule(start=0.001, end=1.0, begin_step=10, end_step=20)
    assert schedule(0) == 0.001 and schedule(10) == 0.001
    assert schedule(15) == pytest.approx(0.5005)
    assert schedule(20) == 1.0 and schedule(10_000) == 1.0
    with pytest.raises(ValueError):
        LinearSchedule(begin_step=5, end_step=1)


@pytest.mark.parametrize("image_size, fourier_bands", [(16, 0), (64, 0), (16, 4)])
def test_encoder_decoder_shapes(image_size, fourier_bands):
    encoder = ConvEncoder(image_size, feature_dim=32)
    decoder = ConvDecoder(latent_dim=3, image_size=image_size, fourier_bands=fourier_bands)
    features = encoder(torch.rand(2, 5, 3, image_size, image_size))
    assert features.shape == (2, 5, 32)
    assert decoder(torch.randn(2, 5, 3)).shape == (2, 5, 3, image_size, image_size)


def test_fourier_features_are_the_positional_encoding():
    encoding = FourierFeatures(in_features=2, bands=3)
    x = torch.tensor([[0.25, -0.5]])
    angles = torch.pi * torch.tensor([0.25, 0.5, 1.0, -0.5, -1.0, -2.0])  # axis-major, octaves 1, 2, 4
    expected = torch.cat([x[0], angles.sin(), angles.cos()])
    assert encoding.out_features == 14
    torch.testing.assert_close(encoding(x)[0], expected)
    encoding.loc.copy_(torch.tensor([1.0, 2.0]))
    encoding.scale.copy_(torch.tensor([3.0, 5.0]))
    torch.testing.assert_close(encoding(torch.tensor([[1.75, -0.5]]))[0], expected)  # z = (x − m) / s
    with pytest.raises(ValueError, match="fourier_bands"):
        ConvDecoder(latent_dim=2, fourier_bands=-1)


def test_networks_reject_bad_image_size():
    with pytest.raises(ValueError, match="power of two"):
        ConvEncoder(48)
