"""The reconstruction term of the ELBO."""

import math

from torch import Tensor


def gaussian_image_log_likelihood(target: Tensor, mean: Tensor, std: float) -> Tensor:
    """log N(target | mean, std² I), summed over the image dimensions ``(3, H, W)``.

    log p(I | x) = −‖I − μ(x)‖² / (2σ²) − n log(σ √(2π)), n = 3·H·W.

    Arguments:
        target: images ``(..., 3, H, W)`` in [0, 1].
        mean: decoded means, same shape.
        std: the fixed likelihood σ; 0.1 weighs the squared error by 50.

    Returns:
        ``(...)`` log-likelihoods in nats.
    """
    n = target.shape[-3:].numel()
    squared = (target - mean).pow(2).flatten(-3).sum(-1)
    return -squared / (2 * std**2) - n * math.log(std * math.sqrt(2 * math.pi))
