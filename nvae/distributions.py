"""Posterior heads and the divergences between latent distributions.

Every head maps encoder features to a ``torch.distributions.Distribution`` over the latent with
event shape ``(latent_dim,)``; sampling with ``rsample`` is the reparameterisation trick
(Kingma & Welling 2014, eq. 10), used everywhere through this interface. Each head says with
``closed_form_kl`` whether its KL to the (always Gaussian) priors of this project has a closed
form; :func:`kl_term` names the term ``kl`` or ``kl_mc`` accordingly.
"""

import math
from typing import Literal

import torch
import zuko
from torch import Tensor, nn
from torch.distributions import AffineTransform, ComposeTransform, Distribution, Independent, MultivariateNormal, Normal
from torch.nn import functional as F

PosteriorKind = Literal["diagonal", "full", "flow"]


def diagonal_gaussian(loc: Tensor, scale: Tensor) -> Independent:
    """N(loc, diag(scale²)) with event shape ``loc.shape[-1:]``."""
    return Independent(Normal(loc, scale), 1)


def _std_offset(init_std: float, min_std: float) -> Tensor:
    """softplus⁻¹(init_std − min_std), so that σ = init_std when the raw output is zero."""
    if init_std <= min_std:
        raise ValueError(f"init_std ({init_std}) must exceed min_std ({min_std})")
    return torch.tensor(math.log(math.expm1(init_std - min_std)))


class DiagonalGaussianHead(nn.Module):
    """q(x | h) = N(μ(h), diag σ(h)²), σ = softplus(·) + min_std.

    Arguments:
        in_features: size of the features h.
        latent_dim: size of x.
        init_std: σ at initialisation (for h = 0); match it to the prior's scale so that the
            first KL values are not dominated by a scale mismatch.
        min_std: floor on σ.
    """

    closed_form_kl = True

    def __init__(self, in_features: int, latent_dim: int, init_std: float = 0.1, min_std: float = 1e-5):
        super().__init__()
        offset = _std_offset(init_std, min_std)
        self.linear = nn.Linear(in_features, 2 * latent_dim)
        self.min_std = min_std
        self.register_buffer("std_offset", offset)

    def forward(self, h: Tensor) -> Independent:
        """Arguments: h ``(..., in_features)``. Returns: q with batch shape ``(...)``, event ``(D,)``."""
        loc, raw = self.linear(h).chunk(2, dim=-1)
        return diagonal_gaussian(loc, F.softplus(raw + self.std_offset) + self.min_std)


class FullGaussianHead(nn.Module):
    """q(x | h) = N(μ(h), L(h) L(h)ᵀ), a full covariance through its Cholesky factor L:
    diag L = softplus(·) + min_std > 0, the strictly lower triangle unconstrained, both linear
    in h. It can express that latent axes become dependent once the image is observed.

    Arguments:
        in_features: size of the features h.
        latent_dim: size of x, D.
        init_std: diag L at initialisation (for h = 0).
        min_std: floor on diag L.
    """

    closed_form_kl = True

    def __init__(self, in_features: int, latent_dim: int, init_std: float = 0.1, min_std: float = 1e-5):
        super().__init__()
        offset = _std_offset(init_std, min_std)
        self.latent_dim, self.min_std = latent_dim, min_std
        self.linear = nn.Linear(in_features, 2 * latent_dim + latent_dim * (latent_dim - 1) // 2)
        self.register_buffer("std_offset", offset)
        self.register_buffer("tril_index", torch.tril_indices(latent_dim, latent_dim, -1), persistent=False)

    def forward(self, h: Tensor) -> MultivariateNormal:
        """Arguments: h ``(..., in_features)``. Returns: q with batch shape ``(...)``, event ``(D,)``."""
        D = self.latent_dim
        loc, raw_diag, off = at_least_float32(self.linear(h)).split([D, D, D * (D - 1) // 2], dim=-1)
        lower = loc.new_zeros(*loc.shape, D)
        lower[..., self.tril_index[0], self.tril_index[1]] = off
        scale_tril = lower + torch.diag_embed(F.softplus(raw_diag + self.std_offset) + self.min_std)
        return MultivariateNormal(loc, scale_tril=scale_tril)


class ShapePreservingFlow(zuko.distributions.NormalizingFlow):
    """A zuko ``NormalizingFlow`` whose transform keeps the base's event shape. zuko infers the
    event shape from the transform, which broadcasts it with a batched affine map's parameters."""

    @property
    def event_shape(self) -> torch.Size:
        return self.base.event_shape


class FlowHead(nn.Module):
    """A normalising-flow posterior on top of the encoder's diagonal Gaussian:

        x = μ(h) + σ(h) ⊙ g_K ∘ … ∘ g_1(ε),  ε ~ N(0, I),
        log q(x | h) = log N(ε; 0, I) − Σ_k log |det ∂g_k| − Σ_i log σ_i(h),

    μ, σ from a :class:`DiagonalGaussianHead`, each g_k a masked autoregressive affine transform
    conditioned on h (MAF, Papamakarios et al. 2017, eq. 3, via ``zuko``), with alternating
    feature orders. The transforms start at the identity, so q starts as the diagonal posterior;
    they act on the standardised noise, where the dependencies between axes are O(1). Sampling
    takes one pass per transform, log q(x) D passes (the autoregressive inverse).
    The KL to a Gaussian prior has no closed form: use the Monte-Carlo estimate.

    Arguments:
        in_features: size of the features h.
        latent_dim: size of x, D.
        init_std: σ at initialisation (for h = 0).
        transforms: K.
        hidden_features: widths of each transform's hyper network.
    """

    closed_form_kl = False

    def __init__(
        self,
        in_features: int,
        latent_dim: int,
        init_std: float = 0.1,
        transforms: int = 2,
        hidden_features: tuple[int, ...] = (64, 64),
    ):
        super().__init__()
        self.gaussian = DiagonalGaussianHead(in_features, latent_dim, init_std)
        orders = [torch.arange(latent_dim).flip(0) if k % 2 else torch.arange(latent_dim) for k in range(transforms)]
        self.transforms = nn.ModuleList(
            zuko.flows.MaskedAutoregressiveTransform(latent_dim, in_features, order=order, hidden_features=hidden_features)
            for order in orders
        )
        for transform in self.transforms:
            last = [m for m in transform.hyper.modules() if isinstance(m, nn.Linear)][-1]
            nn.init.zeros_(last.weight)
            nn.init.zeros_(last.bias)

    def forward(self, h: Tensor) -> ShapePreservingFlow:
        """Arguments: h ``(..., in_features)``. Returns: q with batch shape ``(...)``, event ``(D,)``."""
        gaussian = self.gaussian(h)
        loc, scale = gaussian.mean, gaussian.stddev
        # zuko's transform runs from data to base: x ↦ ε, i.e. the inverse affine map first.
        to_noise = [AffineTransform(loc, scale, event_dim=1).inv] + [t(h).inv for t in reversed(self.transforms)]
        noise = diagonal_gaussian(torch.zeros_like(loc), torch.ones_like(loc))
        return ShapePreservingFlow(ComposeTransform(to_noise), noise)


def posterior_head(kind: PosteriorKind, in_features: int, latent_dim: int, init_std: float) -> nn.Module:
    """The posterior head q(x | h) of a kind: ``"diagonal"`` (:class:`DiagonalGaussianHead`),
    ``"full"`` (:class:`FullGaussianHead`) or ``"flow"`` (:class:`FlowHead`)."""
    heads = {"diagonal": DiagonalGaussianHead, "full": FullGaussianHead, "flow": FlowHead}
    if kind not in heads:
        raise ValueError(f"unknown posterior {kind!r}; choose one of {', '.join(heads)}")
    return heads[kind](in_features, latent_dim, init_std=init_std)


def latent_mean(q: Distribution, num_samples: int = 64) -> Tensor:
    """E_q[x] ``(..., D)``: exact where torch knows it, else averaged over ``num_samples`` samples."""
    try:
        return q.mean
    except NotImplementedError:
        return q.sample((num_samples,)).mean(0)


def latent_covariance(q: Distribution, num_samples: int = 1024) -> tuple[Tensor, int | None]:
    """Cov_q[x] ``(..., D, D)``: exact for a Gaussian (diagonal or full covariance), else the
    sample covariance of ``num_samples`` samples (a flow),
    1/(K − 1) Σ_k (x_k − x̄)(x_k − x̄)ᵀ.

    Returns:
        The covariance, and the number of samples it was estimated from (None where exact).
    """
    exact = _as_multivariate(q)
    if isinstance(exact, MultivariateNormal):
        return exact.covariance_matrix, None
    x = q.sample((num_samples,))
    centred = x - x.mean(0)
    return torch.einsum("k...i,k...j->...ij", centred, centred) / (num_samples - 1), num_samples


def at_least_float32(t: Tensor) -> Tensor:
    """``t`` in float32 if it is in a narrower float type (bf16 or fp16 under mixed precision),
    unchanged otherwise: torch's triangular solves, which a ``MultivariateNormal`` needs, have no
    bf16 kernel on CPU."""
    return t.to(torch.promote_types(t.dtype, torch.float32))


def _as_multivariate(d: Distribution) -> Distribution:
    """N(μ, diag σ²) as a MultivariateNormal (scale_tril = diag σ; at least float32), other
    distributions unchanged."""
    if isinstance(d, Independent) and isinstance(d.base_dist, Normal) and d.reinterpreted_batch_ndims == 1:
        return MultivariateNormal(at_least_float32(d.mean), scale_tril=torch.diag_embed(at_least_float32(d.stddev)))
    return d


def kl_term(q: Distribution, p: Distribution, x: Tensor | None = None, name: str = "kl") -> tuple[str, Tensor]:
    """KL(q ‖ p) and the name to log it under.

    In closed form where torch has one (a diagonal Gaussian facing a full-covariance one is first
    converted to a MultivariateNormal, for which torch has it), named ``name``; else the
    one-sample Monte-Carlo estimate log q(x) − log p(x) at x ~ q (pass the sample ``x`` used
    elsewhere in the ELBO), named ``name + "_mc"``.

    Returns:
        The name, and a tensor of the broadcast batch shape of q and p.
    """
    q_exact, p_exact = q, p
    if isinstance(q, MultivariateNormal) or isinstance(p, MultivariateNormal):
        q_exact, p_exact = _as_multivariate(q), _as_multivariate(p)
    try:
        return name, torch.distributions.kl_divergence(q_exact, p_exact)
    except NotImplementedError:
        if x is None:
            x = q.rsample()
        return f"{name}_mc", q.log_prob(x) - p.log_prob(x)
