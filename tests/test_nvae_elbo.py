"""nvae.elbo: the Gaussian image log-likelihood, by hand and against torch."""

import math

import pytest
import torch
from torch.distributions import Normal

from nvae.elbo import gaussian_image_log_likelihood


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
