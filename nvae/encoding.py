"""Images to latent means and back, for any trained model with ``encode`` / ``decode``.

x = E[q(x | I)] of uint8 camera images (batched or one at a time), the uint8 decoding of one
latent, and the torch thread count that one-image-at-a-time encoding runs best with.
"""

import contextlib

import numpy as np
import torch
from torch import Tensor, nn
from tqdm.auto import tqdm

from nvae.distributions import latent_mean
from nvae.images import tensor_to_pixels


@torch.no_grad()
def encode_pixels(model: nn.Module, pixels: Tensor | np.ndarray) -> Tensor:
    """Latent means of uint8 images.

    Arguments:
        model: a trained model with ``encode(pixels) -> Distribution``.
        pixels: uint8 ``(..., H, W, 3)``.

    Returns:
        ``(..., D)`` latent means, on the CPU.
    """
    pixels = torch.as_tensor(pixels).to(model.device)
    return latent_mean(model.encode(pixels)).cpu()


@torch.no_grad()
def decode_latent(model: nn.Module, x: Tensor) -> np.ndarray:
    """uint8 decoding of one latent position.

    Arguments:
        model: a trained model with ``decode(x) -> (..., 3, H, W)`` float images.
        x: ``(D,)`` latent position.

    Returns:
        ``(H, W, 3)`` uint8 image.
    """
    return tensor_to_pixels(model.decode(x.to(model.device))).cpu().numpy()


def encode_frames(model: nn.Module, pixels: np.ndarray, batch_size: int = 256, progress: str | None = None) -> Tensor:
    """Latent means of uint8 images ``(N, H, W, 3)``, ``batch_size`` per encoder call, with a
    progress bar labelled ``progress`` (none if None).

    Returns:
        ``(N, D)`` latent means, on the CPU.
    """
    starts = range(0, len(pixels), batch_size)
    if progress is not None:
        starts = tqdm(starts, desc=progress, unit="batch", leave=False)
    return torch.cat([encode_pixels(model, pixels[start:start + batch_size]) for start in starts])


@contextlib.contextmanager
def torch_threads(num_threads: int):
    """Run the block with ``torch.set_num_threads(num_threads)``, then restore the old count.

    Closed-loop control encodes one image at a time, too little work to share between threads:
    on this 2-core machine, busy with other jobs, two threads once made each 16×16 convolution
    take 14 ms instead of < 1 ms (cProfile); on an idle machine the two are about equal
    (``benchmarks.control`` measures both).
    """
    previous = torch.get_num_threads()
    torch.set_num_threads(num_threads)
    try:
        yield
    finally:
        torch.set_num_threads(previous)
