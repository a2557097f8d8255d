"""Posterior heads and the divergences between latent distributions.

Every head maps encoder features to a ``torch.distributions.Distribution`` over the latent with
event shape ``(latent_dim,)``; sampling with ``rsample`` is the reparameterisation trick
(Kingma & Welling 2014, eq. 10), used everywhere through this interface.
"""

import math

import torch
from torch import Tensor, nn
from torch.distributions import Distribution, Independent, Normal
from torch.nn import functional as F


def diagonal_gaussian(loc: Tensor, scale: Tensor) -> Independent:
    """N(loc, diag(scale²)) with event shape ``loc.shape[-1:]``."""
    return Independent(Normal(loc, scale), 1)


class DiagonalGaussianHead(nn.Module):
    """q(x | h) = N(μ(h), diag σ(h)²), σ = softplus(·) + min_std.

    Arguments:
        in_features: size of the features h.
        latent_dim: size of x.
        init_std: σ at initialisation (for h = 0); match it to the prior's scale so that the
            first KL values are not dominated by a scale mismatch.
        min_std: floor on σ.
    """

    def __init__(self, in_features: int, latent_dim: int, init_std: float = 0.1, min_std: float = 1e-5):
        super().__init__()
        if init_std <= min_std:
            raise ValueError(f"init_std ({init_std}) must exceed min_std ({min_std})")
        self.linear = nn.Linear(in_features, 2 * latent_dim)
        self.min_std = min_std
        # softplus⁻¹(init_std − min_std), so that σ = init_std when the linear output is zero.
        self.register_buffer("std_offset", torch.tensor(math.log(math.expm1(init_std - min_std))))

    def forward(self, h: Tensor) -> Independent:
        loc, raw = self.linear(h).chunk(2, dim=-1)
        return diagonal_gaussian(loc, F.softplus(raw + self.std_offset) + self.min_std)


def kl_divergence(q: Distribution, p: Distribution, x: Tensor | None = None) -> Tensor:
    """KL(q ‖ p), in closed form where torch has one, else the one-sample Monte-Carlo estimate
    log q(x) − log p(x) at x ~ q (pass the sample ``x`` used elsewhere in the ELBO).

    Returns:
        Tensor of the batch shape of q.
    """
    try:
        return torch.distributions.kl_divergence(q, p)
    except NotImplementedError:
        if x is None:
            x = q.rsample()
        return q.log_prob(x) - p.log_prob(x)
