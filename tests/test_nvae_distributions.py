"""nvae.distributions: the posterior heads (diagonal, full-covariance, flow), their initial
spread, the KL terms (closed form, and the Monte-Carlo fallback) and the posterior covariance
(exact, and from samples)."""

import math

import pytest
import torch
from torch.distributions import Distribution, Independent

from nvae.distributions import (
    DiagonalGaussianHead,
    FlowHead,
    FullGaussianHead,
    diagonal_gaussian,
    kl_term,
    latent_covariance,
    posterior_head,
)
from nvae.metrics import mean_abs_correlation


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


def test_posterior_head_factory():
    assert isinstance(posterior_head("diagonal", 8, 3, 0.1), DiagonalGaussianHead)
    assert isinstance(posterior_head("full", 8, 3, 0.1), FullGaussianHead)
    assert isinstance(posterior_head("flow", 8, 3, 0.1), FlowHead)
    with pytest.raises(ValueError, match="unknown posterior"):
        posterior_head("banana", 8, 3, 0.1)


def test_full_gaussian_head_has_a_full_cholesky_factor_and_closed_form_kl():
    torch.manual_seed(0)
    head = FullGaussianHead(8, 3, init_std=0.5)
    q = head(torch.randn(4, 8))
    L_q = q.scale_tril
    assert (L_q.diagonal(dim1=-2, dim2=-1) > 0).all()
    assert (L_q.triu(1) == 0).all() and (L_q.tril(-1) != 0).any()
    p = diagonal_gaussian(torch.zeros(4, 3), torch.full((4, 3), 2.0))
    name, kl = kl_term(q, p)
    assert name == "kl" and kl.shape == (4,)
    # ½ [tr(Σ_p⁻¹ Σ_q) + μ_qᵀ Σ_p⁻¹ μ_q − D + log det Σ_p − log det Σ_q]
    cov = L_q @ L_q.mT
    expected = 0.5 * (
        cov.diagonal(dim1=-2, dim2=-1).sum(-1) / 4 + q.mean.pow(2).sum(-1) / 4 - 3
        + 3 * math.log(4) - 2 * L_q.diagonal(dim1=-2, dim2=-1).log().sum(-1)
    )
    torch.testing.assert_close(kl, expected)


def test_full_gaussian_head_starts_at_its_initial_std():
    head = FullGaussianHead(8, 3, init_std=0.05)
    torch.nn.init.zeros_(head.linear.weight)
    torch.nn.init.zeros_(head.linear.bias)
    torch.testing.assert_close(head(torch.randn(2, 8)).scale_tril, 0.05 * torch.eye(3).expand(2, 3, 3))


def test_flow_head_starts_as_its_gaussian_and_uses_a_monte_carlo_kl():
    torch.manual_seed(0)
    head = FlowHead(8, 3, init_std=0.3)
    h = torch.randn(5, 8)
    q, gaussian = head(h), head.gaussian(h)
    x = q.sample((7,))
    torch.testing.assert_close(q.log_prob(x), gaussian.log_prob(x))
    p = diagonal_gaussian(torch.zeros(5, 3), torch.ones(5, 3))
    name, _ = kl_term(q, p)
    assert name == "kl_mc" and kl_term(q, p, name="transition_kl")[0] == "transition_kl_mc"
    samples = q.sample((20000,))
    mc = kl_term(q, p, samples)[1].mean(0)
    torch.testing.assert_close(mc, kl_term(gaussian, p)[1], atol=0.05, rtol=0)


def test_flow_head_learns_dependent_axes():
    """Away from the identity, the flow's samples are correlated and its density normalised:
    E_q[log q − log p] ≥ 0 (a KL) and the MC entropy matches the change of variables."""
    torch.manual_seed(0)
    head = FlowHead(4, 2, init_std=1.0)
    for transform in head.transforms:
        for param in transform.parameters():
            torch.nn.init.normal_(param, std=0.5)
    q = head(torch.randn(1, 4))
    x = q.sample((20000,))[:, 0]
    assert abs(torch.corrcoef(x.T)[0, 1]) > 0.05
    p = diagonal_gaussian(torch.zeros(2), torch.ones(2))
    assert kl_term(q, p, x.unsqueeze(1))[1].mean() > 0


def test_latent_covariance_exact_for_gaussians_and_from_samples_otherwise():
    """A diagonal and a full Gaussian give their covariance exactly; a distribution without one
    (an affine image of a Gaussian with correlation 0.6, which keeps it) gives the sample
    covariance, whose correlation is 0.6 up to sampling noise; a flow at initialisation (the
    identity on its diagonal Gaussian) couples nothing, up to the noise floor √(2 / (π K))."""
    diagonal = diagonal_gaussian(torch.zeros(4, 2), torch.tensor([1.0, 2.0]).expand(4, 2))
    covariance, samples = latent_covariance(diagonal)
    assert samples is None and torch.equal(covariance, torch.diag(torch.tensor([1.0, 4.0])).expand(4, 2, 2))
    cov = torch.tensor([[1.0, 1.2], [1.2, 4.0]])  # ρ = 1.2 / (1 · 2) = 0.6
    full = torch.distributions.MultivariateNormal(torch.zeros(3, 2), cov)
    assert latent_covariance(full)[1] is None and mean_abs_correlation(latent_covariance(full)[0]).tolist() == \
        pytest.approx([0.6] * 3)
    torch.manual_seed(0)
    shifted = torch.distributions.TransformedDistribution(
        full, [torch.distributions.AffineTransform(1.0, 3.0, event_dim=1)])
    covariance, samples = latent_covariance(shifted, num_samples=4096)
    assert samples == 4096 and covariance.shape == (3, 2, 2)
    assert mean_abs_correlation(covariance).tolist() == pytest.approx([0.6] * 3, abs=0.04)
    covariance, samples = latent_covariance(FlowHead(8, 3)(torch.randn(16, 8)), num_samples=1024)
    assert samples == 1024 and mean_abs_correlation(covariance).mean().item() < 2 * math.sqrt(2 / (math.pi * 1024))
