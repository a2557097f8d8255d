"""Conversion between simulator/disk images and model inputs."""

import torch
from torch import Tensor


def pixels_to_tensor(pixels: Tensor) -> Tensor:
    """uint8 images ``(..., H, W, 3)`` to float ``(..., 3, H, W)`` in [0, 1]."""
    if pixels.dtype != torch.uint8:
        raise TypeError(f"expected uint8 pixels, got {pixels.dtype}")
    return pixels.movedim(-1, -3).float().div_(255.0)


def tensor_to_pixels(images: Tensor) -> Tensor:
    """float ``(..., 3, H, W)`` images in [0, 1] to uint8 ``(..., H, W, 3)``."""
    return images.detach().clamp(0, 1).mul(255).round().to(torch.uint8).movedim(-3, -1)
