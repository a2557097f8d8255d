"""nvae.metrics on inputs with known answers: axis matching, affine R², correlations (also within
a covariance), how far a matrix is from diagonal, local smoothness (also binned along one true axis), reconstruction gain, the
Jacobian spectrum."""

import pytest
import torch

from nvae.metrics import (
    affine_r2,
    affine_r2_per_axis,
    binned_scores,
    correlation_matrix,
    jacobian_spectrum,
    latent_axis_order,
    local_smoothness,
    local_smoothness_per_state,
    match_axes,
    mean_abs_correlation,
    off_diagonal_share,
    pearson_per_axis,
    reconstruction_gain,
)


def test_match_axes_recovers_permutation_and_signs(states):
    noise = 0.01 * torch.randn(500, 2, generator=torch.Generator().manual_seed(1))
    latents = states[:, [1, 0]] * torch.tensor([-1.0, 2.0]) + noise
    match = match_axes(correlation_matrix(latents, states))
    assert match.perm.tolist() == [1, 0]  # true x is latent 1, true y is latent 0
    assert match.signs.tolist() == [1.0, -1.0]
    assert (match.abs_r > 0.99).all()
    assert torch.equal(pearson_per_axis(latents, states), match.abs_r)


def test_match_axes_with_more_or_fewer_latent_axes(states):
    extra = torch.cat([torch.randn(500, 1, generator=torch.Generator().manual_seed(2)), -states], dim=1)
    match = match_axes(correlation_matrix(extra, states))
    assert match.perm.tolist() == [1, 2] and match.signs.tolist() == [-1.0, -1.0]
    fewer = match_axes(correlation_matrix(states[:, 1:], states))
    assert fewer.perm.tolist() == [-1, 0] and fewer.abs_r[0] == 0


def test_affine_r2_exact_and_independent(states):
    mix = torch.tensor([[2.0, -1.0, 0.5], [0.3, 1.0, 4.0]])
    exact = states @ mix + torch.tensor([1.0, -2.0, 3.0])
    assert affine_r2(exact, states) == pytest.approx(1.0, abs=1e-9)
    assert torch.allclose(affine_r2_per_axis(exact, states), torch.ones(2))
    noise = torch.randn(500, 2, generator=torch.Generator().manual_seed(3))
    assert abs(affine_r2(noise, states)) < 0.03


def test_correlation_of_constant_axis_is_zero(states):
    latents = torch.cat([states[:, :1], torch.ones(500, 1)], dim=1)
    corr = correlation_matrix(latents, states)
    assert corr.shape == (2, 2) and torch.all(corr[1] == 0)


def test_latent_axis_order_follows_the_true_axes_then_the_rest():
    match = match_axes(torch.tensor([[0.1, 0.9], [0.0, 0.1], [0.8, 0.2]]))  # D = 3 latents, S = 2 states
    assert latent_axis_order(match, 3) == [2, 0, 1]


def test_match_axes_recovers_three_axis_permutation_with_signs():
    states = torch.rand(400, 3, generator=torch.Generator().manual_seed(4))
    latents = states[:, [2, 0, 1]] * torch.tensor([1.0, -3.0, 0.5])
    match = match_axes(correlation_matrix(latents, states))
    assert match.perm.tolist() == [1, 2, 0] and match.signs.tolist() == [-1.0, 1.0, 1.0]


def test_local_smoothness_of_warped_and_scrambled_maps(states):
    warped = torch.stack([torch.sinh(3 * states[:, 0]), -states[:, 1]], dim=1)  # monotone per axis
    assert local_smoothness(warped, states, k=5) > 0.85
    assert local_smoothness(states, states, k=5) == pytest.approx(1.0)
    scrambled = states[torch.randperm(len(states), generator=torch.Generator().manual_seed(5))]
    assert local_smoothness(scrambled, states, k=5) < 0.05


def test_binned_scores_find_where_the_map_is_scrambled(states):
    """A map that is exact for x < 0.1 and scrambled above (the latents of those states shuffled
    among themselves, so that each latent axis keeps its spread): the bins below are smooth with
    |r| = 1, the top bin is not; the bins' weighted mean is the global smoothness."""
    latents = states.clone()
    high = torch.nonzero(states[:, 0] >= 0.1).squeeze(1)
    latents[high] = states[high[torch.randperm(len(high), generator=torch.Generator().manual_seed(6))]]
    binned = binned_scores(latents, states, axis=0, low=-0.3, high=0.3, bins=3, k=5)
    assert torch.allclose(binned.edges, torch.tensor([-0.3, -0.1, 0.1, 0.3], dtype=torch.float64))
    assert binned.counts.sum() == len(states) and binned.counts[2] == len(high)
    assert binned.smoothness[0] == pytest.approx(1.0) and binned.smoothness[2] < 0.2
    assert torch.allclose(binned.abs_r[0], torch.ones(2, dtype=torch.float64))
    assert (binned.abs_r[2] < 0.3).all()
    weighted = (binned.smoothness * binned.counts).sum() / binned.counts.sum()
    assert float(weighted) == pytest.approx(local_smoothness(latents, states, k=5))
    assert local_smoothness_per_state(latents, states, k=5).shape == (len(states),)


def test_binned_scores_leave_empty_bins_unscored(states):
    binned = binned_scores(states, states, axis=1, low=-0.3, high=0.9, bins=4, k=5)  # no state above 0.3
    assert binned.counts[-2:].tolist() == [0, 0] and binned.smoothness[-2:].isnan().all()
    with pytest.raises(ValueError, match="axis"):
        binned_scores(states, states, axis=2, low=0.0, high=1.0, bins=2)


def test_reconstruction_gain_on_known_answers():
    """1 for the targets themselves, 0 for the mean frame, 0.75 halfway between them (a quarter
    of the squared error), negative for a decoder worse than the mean frame; static pixels,
    equal to the mean frame in every target, are left out."""
    generator = torch.Generator().manual_seed(0)
    targets = torch.full((20, 3, 8, 8), 0.5)
    targets[:, :, 2:5, 2:5] = torch.rand(20, 3, 3, 3, generator=generator)  # the moving part
    mean = targets.mean(0)
    assert reconstruction_gain(targets, targets) == pytest.approx(1.0)
    assert reconstruction_gain(mean.expand_as(targets), targets) == pytest.approx(0.0)
    assert reconstruction_gain((targets + mean) / 2, targets) == pytest.approx(0.75)
    assert reconstruction_gain(2 * mean - targets, targets) == pytest.approx(-3.0)
    wrong_background = targets.clone()
    wrong_background[:, :, 6:, 6:] = 0.0  # pixels that never differ from the mean are not scored
    assert reconstruction_gain(wrong_background, targets) == pytest.approx(1.0)


def test_jacobian_spectrum_rank_and_condition():
    jac = torch.randn(4, 50, 3, generator=torch.Generator().manual_seed(6))
    jac[2:, :, 1] = 0  # two states where latent axis 1 changes no pixel
    spectrum = jacobian_spectrum(jac)
    assert spectrum.rank.tolist() == [3, 3, 2, 2]
    assert torch.isfinite(spectrum.condition[:2]).all() and torch.isinf(spectrum.condition[2:]).all()


def test_off_diagonal_share_of_known_matrices():
    """0 for a diagonal (or zero) matrix, Σ|off-diagonal| / Σ|diagonal| otherwise (signs ignored),
    inf for an off-diagonal matrix, batched; a matrix that is not square is an error."""
    diagonal = torch.diag(torch.tensor([0.4, -0.5]))
    coupled = torch.tensor([[0.4, -0.1], [0.3, -0.5]])
    assert off_diagonal_share(diagonal).item() == 0.0
    assert off_diagonal_share(coupled).item() == pytest.approx(0.4 / 0.9)
    assert off_diagonal_share(torch.stack([coupled, diagonal])).tolist() == pytest.approx([0.4 / 0.9, 0.0])
    assert off_diagonal_share(torch.zeros(2, 2)).item() == 0.0
    assert off_diagonal_share(torch.tensor([[0.0, 1.0], [0.0, 0.0]])).item() == float("inf")
    with pytest.raises(ValueError, match="square"):
        off_diagonal_share(torch.ones(2, 3))


def test_mean_abs_correlation_of_known_covariances():
    """0 for diagonal covariances; the mean |ρ| of the pairs otherwise (here ρ = 0.5, −0.2, 0 with
    standard deviations 1, 2, 3); batched over leading dimensions."""
    assert mean_abs_correlation(torch.diag_embed(torch.tensor([[1.0, 4.0], [0.1, 9.0]]))).tolist() == [0.0, 0.0]
    std = torch.tensor([1.0, 2.0, 3.0])
    corr = torch.tensor([[1.0, 0.5, -0.2], [0.5, 1.0, 0.0], [-0.2, 0.0, 1.0]])
    cov = corr * std[:, None] * std[None, :]
    assert mean_abs_correlation(cov).item() == pytest.approx(0.7 / 3)
    assert mean_abs_correlation(torch.stack([cov, torch.eye(3)])).tolist() == pytest.approx([0.7 / 3, 0.0])
    with pytest.raises(ValueError, match="D >= 2"):
        mean_abs_correlation(torch.ones(1, 1))
