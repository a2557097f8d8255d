"""How well a learned latent space matches the true state (correlation, affine fit, local
smoothness), and how much of the image its decoder draws (reconstruction gain).

The latent space of an NVAE is identified only up to an axis permutation, per-axis sign and
scale (and, for the affine metric, any invertible affine map), so every metric here factors
those out before comparing latents ``(N, D)`` with true states ``(N, S)``.
"""

from typing import NamedTuple

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment
from torch import Tensor


def sample_columns(count: int, columns: int) -> np.ndarray:
    """``min(count, columns)`` evenly spaced indices of ``range(count)``: the frames a metric is
    computed on when there are more than it needs."""
    return np.unique(np.linspace(0, count - 1, min(count, columns)).round().astype(int))


class AxisMatch(NamedTuple):
    """The assignment of latent axes to true-state axes, indexed by true axis ``s``.

    Attributes:
        perm: ``(S,)`` long, the latent axis matched to true axis ``s``; -1 where ``D < S``
            leaves ``s`` without a latent axis.
        signs: ``(S,)`` float, the sign of the matched correlation (+1 or -1; 0 if unmatched).
        abs_r: ``(S,)`` float, the matched ``|r|`` (0 if unmatched).
    """

    perm: Tensor
    signs: Tensor
    abs_r: Tensor


def correlation_matrix(latents: Tensor, states: Tensor) -> Tensor:
    """Pearson correlation of every latent axis with every true-state axis.

    r_ds = cov(z_d, s_s) / (std(z_d) std(s_s)); a constant axis gets r = 0.

    Arguments:
        latents: ``(N, D)`` latent means.
        states: ``(N, S)`` true states.

    Returns:
        ``(D, S)`` correlations in [-1, 1].
    """
    z = latents.double() - latents.double().mean(0)
    s = states.double() - states.double().mean(0)
    cov = z.T @ s
    norm = torch.outer(z.norm(dim=0), s.norm(dim=0))
    corr = torch.where(norm > 0, cov / norm.clamp_min(torch.finfo(torch.float64).tiny), 0.0)
    return corr.to(latents.dtype)


def match_axes(corr: Tensor) -> AxisMatch:
    """The one-to-one assignment of latent to true axes maximising Σ |r| (Hungarian algorithm).

    Solves max_π Σ_s |r_{π(s), s}| over injective π with ``scipy.optimize.linear_sum_assignment``;
    works for ``D != S`` (the smaller side is fully matched).

    Arguments:
        corr: ``(D, S)`` correlation matrix from :func:`correlation_matrix`.

    Returns:
        An :class:`AxisMatch` with ``(S,)`` fields.
    """
    corr = corr.detach().cpu()
    num_states = corr.shape[1]
    rows, cols = linear_sum_assignment(corr.abs().numpy(), maximize=True)
    perm = torch.full((num_states,), -1, dtype=torch.long)
    signs = torch.zeros(num_states, dtype=corr.dtype)
    abs_r = torch.zeros(num_states, dtype=corr.dtype)
    rows, cols = torch.as_tensor(rows), torch.as_tensor(cols)
    matched = corr[rows, cols]
    perm[cols] = rows
    signs[cols] = torch.where(matched >= 0, 1.0, -1.0).to(corr.dtype)
    abs_r[cols] = matched.abs()
    return AxisMatch(perm, signs, abs_r)


def mean_abs_correlation(covariance: Tensor) -> Tensor:
    """Mean |off-diagonal correlation| of covariance matrices: how much a posterior couples its
    latent axes.

        ρ̄ = 2 / (D (D − 1)) Σ_{i<j} |Σ_ij| / √(Σ_ii Σ_jj)

    0 for a diagonal covariance (the diagonal posterior's, by construction), 1 where every pair of
    axes is perfectly dependent; an axis of zero variance counts as uncorrelated.

    Arguments:
        covariance: ``(..., D, D)`` covariance matrices, ``D ≥ 2``.

    Returns:
        ``(...)`` values in [0, 1].
    """
    if covariance.shape[-1] < 2:
        raise ValueError(f"need D >= 2 latent axes for an off-diagonal correlation, got {covariance.shape[-1]}")
    cov = covariance.double()
    std = cov.diagonal(dim1=-2, dim2=-1).clamp_min(0).sqrt()
    corr = cov / (std[..., :, None] * std[..., None, :]).clamp_min(torch.finfo(torch.float64).tiny)
    i, j = torch.triu_indices(cov.shape[-1], cov.shape[-1], 1)
    return corr[..., i, j].abs().mean(-1).clamp_max(1.0).to(covariance.dtype)


def off_diagonal_share(matrices: Tensor) -> Tensor:
    """How far square matrices are from diagonal: the off-diagonal entries' share of the
    diagonal's magnitude,

        s = Σ_{i≠j} |M_ij| / Σ_i |M_ii|,

    0 for a diagonal matrix (the NVAE's A, B, C, by construction); a Full-NVAE's learned C at
    s ≪ 1 still drives each latent axis mostly by its own action.

    Arguments:
        matrices: ``(..., D, D)``.

    Returns:
        ``(...)`` shares ≥ 0: 0 for a zero matrix, inf where only the diagonal is 0.
    """
    if matrices.dim() < 2 or matrices.shape[-1] != matrices.shape[-2]:
        raise ValueError(f"need square matrices (..., D, D), got shape {tuple(matrices.shape)}")
    magnitude = matrices.double().abs()
    diagonal = magnitude.diagonal(dim1=-2, dim2=-1).sum(-1)
    off = magnitude.sum((-2, -1)) - diagonal
    return torch.where(off > 0, off / diagonal, 0.0).to(matrices.dtype)


def latent_axis_order(match: AxisMatch, latent_dim: int) -> list[int]:
    """Latent axes in the order of the true axes they are matched to, then the unmatched ones
    (the panel order of latent maps).

    Arguments:
        match: from :func:`match_axes`.
        latent_dim: D.
    """
    order = [int(p) for p in match.perm if p >= 0]
    return order + [d for d in range(latent_dim) if d not in order]


def pearson_per_axis(latents: Tensor, states: Tensor) -> Tensor:
    """For each true axis, ``|r|`` with the latent axis :func:`match_axes` assigns to it.

    Arguments:
        latents: ``(N, D)`` latent means.
        states: ``(N, S)`` true states.

    Returns:
        ``(S,)`` values in [0, 1]; 0 for a true axis left without a latent axis (``D < S``).
    """
    return match_axes(correlation_matrix(latents, states)).abs_r


def affine_r2_per_axis(latents: Tensor, states: Tensor) -> Tensor:
    """Per-axis R² of the least-squares affine map from latents to states.

    Fits ŝ = W z + b by least squares, then R²_s = 1 - Σ_n (s_ns - ŝ_ns)² / Σ_n (s_ns - s̄_s)².

    Arguments:
        latents: ``(N, D)`` latent means.
        states: ``(N, S)`` true states.

    Returns:
        ``(S,)`` R² per true axis (1 = exactly affine; ≈ 0 for unrelated latents).
    """
    ss_res, ss_tot = _affine_sums_of_squares(latents, states)
    return (1.0 - ss_res / ss_tot).to(latents.dtype)


def affine_r2(latents: Tensor, states: Tensor) -> float:
    """R² of the least-squares affine map from latents to states, pooled over true axes.

    R² = 1 - Σ_{n,s} (s_ns - ŝ_ns)² / Σ_{n,s} (s_ns - s̄_s)², with ŝ = W z + b fitted by least
    squares: sums of squares are pooled over axes (not an average of per-axis R²), so axes
    with a larger range weigh more.

    Arguments:
        latents: ``(N, D)`` latent means.
        states: ``(N, S)`` true states.

    Returns:
        The pooled R² (1 = exactly affine; ≈ 0 for unrelated latents).
    """
    ss_res, ss_tot = _affine_sums_of_squares(latents, states)
    return float(1.0 - ss_res.sum() / ss_tot.sum())


def _affine_sums_of_squares(latents: Tensor, states: Tensor) -> tuple[Tensor, Tensor]:
    """Residual and total sums of squares ``(S,)`` of the least-squares affine fit."""
    z, s = latents.double(), states.double()
    design = torch.cat([z, torch.ones_like(z[:, :1])], dim=1)
    coef = torch.linalg.lstsq(design, s, driver="gelsd").solution
    ss_res = (s - design @ coef).square().sum(0)
    ss_tot = (s - s.mean(0)).square().sum(0)
    return ss_res, ss_tot


def reconstruction_gain(decoded: Tensor, targets: Tensor) -> float:
    """The share of the mean frame's squared error that the decoded images remove, over the
    pixels that differ from the mean frame.

        gain = 1 − Σ_m (Î − I)² / Σ_m (Ī − I)²,

    summed over the frames, colour channels and pixels m where |I − Ī| > ½ / 255 in any channel
    (the target differs from the mean frame after rounding to 8 bits). 1 is a perfect
    reconstruction, 0 is no better than the mean frame (a decoder that draws only the
    background scores about 0), and it is negative for decoders worse than the mean frame.

    Arguments:
        decoded: ``(N, 3, H, W)`` decoded images Î.
        targets: ``(N, 3, H, W)`` true images I in [0, 1]; their mean is the mean frame Ī.

    Returns:
        The gain, a float ≤ 1 (NaN if no pixel differs from the mean frame).
    """
    targets = targets.double()
    reference = targets.mean(0)
    changed = (targets - reference).abs().amax(-3, keepdim=True) > 0.5 / 255
    error = ((decoded.double() - targets).pow(2) * changed).sum()
    baseline = ((reference - targets).pow(2) * changed).sum()
    return float(1 - error / baseline) if baseline > 0 else float("nan")


def local_smoothness_per_state(latents: Tensor, states: Tensor, k: int = 10) -> Tensor:
    """For each state, the fraction of its true neighbours that stay its neighbours in latent space.

    With N_k^s(i) the k nearest neighbours of state i in the true space and N_k^z(i) those of
    its latent mean in latent space (Euclidean, each space standardised per axis over all N
    states so that no axis dominates by its units), the score of state i is
    |N_k^s(i) ∩ N_k^z(i)| / k.

    Arguments:
        latents: ``(N, D)`` latent means.
        states: ``(N, S)`` true states.
        k: neighbourhood size, ``1 ≤ k < N``.

    Returns:
        ``(N,)`` float64 scores in [0, 1].
    """
    if not 1 <= k < len(states):
        raise ValueError(f"k must be in 1..{len(states) - 1}, got {k}")
    true_nn, latent_nn = (_neighbours(_standardise(a.double()), k) for a in (states, latents))
    shared = (true_nn[:, :, None] == latent_nn[:, None, :]).any(-1).sum(-1)
    return shared.double() / k


def local_smoothness(latents: Tensor, states: Tensor, k: int = 10) -> float:
    """Fraction of each state's true neighbours that stay its neighbours in latent space.

        smoothness = 1/N Σ_i |N_k^s(i) ∩ N_k^z(i)| / k,

    the mean of :func:`local_smoothness_per_state`. 1 means the encoder keeps every
    neighbourhood (a smooth, untangled map, up to any monotone warping); a random map scores
    about k / (N - 1). Local patches of smoothness that are glued together in the wrong order
    score high inside the patches and low at their seams.

    Arguments:
        latents: ``(N, D)`` latent means.
        states: ``(N, S)`` true states.
        k: neighbourhood size, ``1 ≤ k < N``.

    Returns:
        The score in [0, 1].
    """
    return float(local_smoothness_per_state(latents, states, k).mean())


class BinnedScores(NamedTuple):
    """Local smoothness and per-axis |r| of the states in each bin of one true axis.

    Attributes:
        edges: ``(B + 1,)`` bin edges along the binned axis.
        counts: ``(B,)`` long, states per bin.
        smoothness: ``(B,)`` mean of :func:`local_smoothness_per_state` over the bin's states
            (NaN for an empty bin).
        abs_r: ``(B, S)`` :func:`pearson_per_axis` of the bin's states alone (NaN for a bin of
            fewer than 3 states).
    """

    edges: Tensor
    counts: Tensor
    smoothness: Tensor
    abs_r: Tensor


def binned_scores(latents: Tensor, states: Tensor, axis: int, low: float, high: float, bins: int,
                  k: int = 10) -> BinnedScores:
    """Local smoothness and |r| per bin of the true axis ``axis``: where in the state space the map is good.

    The states are split into ``bins`` equal bins of [low, high] along ``axis`` (bin b holds
    edges_b ≤ s < edges_{b+1}; the last bin also holds s = high). A bin's smoothness is the mean
    over its states of their neighbourhood overlap, the neighbours found among all N states (so
    that the bins' smoothness averaged with weights ``counts`` is :func:`local_smoothness`); its
    |r| is that of the axis matching of its states alone, so the binned axis's own |r| is taken
    over the bin's narrow range.

    Arguments:
        latents: ``(N, D)`` latent means.
        states: ``(N, S)`` true states.
        axis: the true axis to bin along, ``0 ≤ axis < S``.
        low, high: the range of the bins, ``low < high``.
        bins: number of bins, ≥ 1.
        k: neighbourhood size of the smoothness, ``1 ≤ k < N``.

    Returns:
        A :class:`BinnedScores`.
    """
    if not 0 <= axis < states.shape[1] or bins < 1 or not low < high:
        raise ValueError(f"need 0 <= axis < {states.shape[1]}, bins >= 1 and low < high; got {axis=}, {bins=}, "
                         f"{low=}, {high=}")
    per_state = local_smoothness_per_state(latents, states, k)
    edges = torch.linspace(low, high, bins + 1, dtype=torch.float64)
    which = torch.bucketize(states[:, axis].double(), edges[1:-1], right=True)
    counts = torch.bincount(which, minlength=bins)
    smoothness = torch.full((bins,), float("nan"), dtype=torch.float64)
    abs_r = torch.full((bins, states.shape[1]), float("nan"), dtype=torch.float64)
    for b in range(bins):
        chosen = which == b
        if counts[b] > 0:
            smoothness[b] = per_state[chosen].mean()
        if counts[b] > 2:
            abs_r[b] = pearson_per_axis(latents[chosen], states[chosen]).double()
    return BinnedScores(edges, counts, smoothness, abs_r)


def _standardise(a: Tensor) -> Tensor:
    """Zero-mean, unit-std columns (a constant column stays 0)."""
    centred = a - a.mean(0)
    return centred / centred.std(0).clamp_min(torch.finfo(a.dtype).tiny)


def _neighbours(a: Tensor, k: int) -> Tensor:
    """``(N, k)`` indices of the k nearest other rows of ``a`` (Euclidean)."""
    distances = torch.cdist(a, a)
    distances.fill_diagonal_(float("inf"))
    return distances.topk(k, largest=False).indices


class Spectrum(NamedTuple):
    """Singular values of a batch of Jacobians and what they say about observability.

    Attributes:
        singular_values: ``(N, D)`` in descending order.
        rank: ``(N,)`` long, numerical rank: #{σ_i > rtol · σ_max(all)}.
        condition: ``(N,)`` σ_1 / σ_D (inf where σ_D = 0).
    """

    singular_values: Tensor
    rank: Tensor
    condition: Tensor


def jacobian_spectrum(jacobians: Tensor, rtol: float = 1e-3) -> Spectrum:
    """Singular values, numerical rank and condition number of output matrices ∂I/∂x.

    The decoder Jacobian C(x) = ∂ vec(I) / ∂x ``(P, D)`` plays the part of the output matrix of
    a linear(ised) system y = C x: a latent direction in its null space changes no pixel and
    cannot be observed (study seed 001, future work). rank = #{i : σ_i > rtol · σ_ref}, with
    σ_ref the largest singular value over the whole batch, so that a region where the decoder
    is flat in every direction counts as rank 0 instead of being judged against its own tiny
    σ_1. condition = σ_1 / σ_D.

    Arguments:
        jacobians: ``(N, P, D)``, one Jacobian per state.
        rtol: relative threshold for the rank.

    Returns:
        A :class:`Spectrum`.
    """
    sv = torch.linalg.svdvals(jacobians.double())
    reference = sv.max().clamp_min(torch.finfo(torch.float64).tiny)
    rank = (sv > rtol * reference).sum(-1)
    condition = torch.where(sv[:, -1] > 0, sv[:, 0] / sv[:, -1].clamp_min(torch.finfo(torch.float64).tiny),
                            torch.full_like(sv[:, 0], float("inf")))
    return Spectrum(sv, rank, condition)
