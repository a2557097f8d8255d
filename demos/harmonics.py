"""Motion harmonics (seed 002): functional principal components of demonstrated trajectories, and
the trajectory that meets new start and goal constraints while staying as close to the
demonstrations as the components allow.

Every demonstration is a latent trajectory sampled at the same T+1 times, a curve y_n(t) in R^D;
flattened to a vector of (T+1)·D samples, the functional PCA of equally sampled curves is the PCA
of these vectors (the uniform sampling is the quadrature of the L² inner product, so no basis
expansion is needed, and no functional-data package):

    y(t) = μ(t) + Σ_k c_k φ_k(t),     c_k ~ N(0, σ_k²) over the demonstrations,

with μ the mean curve, φ_k the harmonics (orthonormal) and σ_k² their variances, K components
keeping ``explained`` of the variance (:func:`fit_harmonics`).

Synthesis (:meth:`MotionHarmonics.synthesise`): the constraints y(0) = a and y(T) = b are linear
in c, A (μ + Φᵀ c) = r. Under the demonstrations' Gaussian prior on c the most probable c that
meets them is the conditional mean

    c = Λ Φ_Aᵀ (Φ_A Λ Φ_Aᵀ + ε I)⁻¹ (r − A μ),     Φ_A = A Φᵀ,  Λ = diag(σ²),

which meets the constraints exactly when the K harmonics can (ε, a ridge relative to the
largest variance, only keeps the solve stable) and in least squares otherwise. It is the
minimum-Mahalanobis-norm change of the mean curve: the closest to the demonstrations the
harmonics allow. Seed 002's limit constraints are not modelled.
"""

from dataclasses import dataclass

import torch
from torch import Tensor

EXPLAINED = 0.999  # fraction of the variance the kept harmonics explain
RIDGE = 1e-9  # ε, relative to the largest harmonic variance


@dataclass(frozen=True)
class MotionHarmonics:
    """The mean curve and harmonics of a set of demonstrations (module doc).

    Arguments:
        mean: ``(T+1, D)`` μ.
        components: ``(K, T+1, D)`` φ_k, orthonormal as flattened vectors.
        variances: ``(K,)`` σ_k².
        explained: ``(K,)`` cumulative fraction of the variance explained.
    """

    mean: Tensor
    components: Tensor
    variances: Tensor
    explained: Tensor

    def curve(self, coefficients: Tensor) -> Tensor:
        """``(T+1, D)`` μ + Σ_k c_k φ_k for ``coefficients`` ``(K,)``."""
        return self.mean + torch.einsum("k,ktd->td", coefficients, self.components)

    def synthesise(self, start: Tensor, goal: Tensor) -> Tensor:
        """The most probable curve with y(0) = ``start`` and y(T) = ``goal`` (``(D,)`` each),
        ``(T+1, D)`` (module doc)."""
        start, goal = (torch.as_tensor(v, dtype=self.mean.dtype) for v in (start, goal))
        constrained = torch.cat([self.components[:, 0], self.components[:, -1]], 1)  # (K, 2D): Φ_Aᵀ
        residual = torch.cat([start - self.mean[0], goal - self.mean[-1]])
        prior = self.variances
        gram = constrained.T @ (prior[:, None] * constrained)
        gram = gram + RIDGE * float(prior.max()) * torch.eye(len(gram), dtype=gram.dtype)
        return self.curve(prior * (constrained @ torch.linalg.solve(gram, residual)))


def fit_harmonics(trajectories: Tensor, explained: float = EXPLAINED, max_components: int | None = None
                  ) -> MotionHarmonics:
    """The functional PCA of ``trajectories`` ``(N, T+1, D)``: the mean curve and the fewest
    harmonics that explain ``explained`` of the variance (at most ``max_components`` and N − 1).

    Raises:
        ValueError: fewer than two trajectories, or not ``(N, T+1, D)``.
    """
    y = torch.as_tensor(trajectories, dtype=torch.float64)
    if y.dim() != 3 or len(y) < 2:
        raise ValueError(f"motion harmonics need at least two (T+1, D) trajectories, got shape {tuple(y.shape)}")
    n, samples, dims = y.shape
    mean = y.mean(0)
    _, singular, vt = torch.linalg.svd((y - mean).reshape(n, -1), full_matrices=False)
    variances = singular ** 2 / (n - 1)
    cumulative = torch.cumsum(variances, 0) / variances.sum().clamp_min(1e-300)
    keep = int(torch.searchsorted(cumulative, torch.tensor(explained, dtype=cumulative.dtype))) + 1
    keep = min(keep, n - 1, max_components or n)
    return MotionHarmonics(mean, vt[:keep].reshape(keep, samples, dims), variances[:keep], cumulative[:keep])
