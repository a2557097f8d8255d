"""Convolutional encoder and decoder shared by every model, and the random-feature decoder that a
decoder refit can fit in closed form.

Both work at any square image size that is a power of two and at least 8: the number of
stride-2 stages is ``log2(image_size) - 2``, so the feature map is always 4 × 4 at the bottleneck
(four stages at 64 × 64, two at 16 × 16 for tests). Convolutions run in ``channels_last`` memory
format, which is about three times faster on CPU than the default.
"""

import math

import torch
from torch import Tensor, nn

# Octaves of the positional encoding of the decoders fitted to draw the robot (the post-hoc refit's,
# models.decoder_refit, and the drawing decoder trained alongside the model, models.base.LatentModel).
FOURIER_BANDS = 6


def _stages(image_size: int) -> int:
    stages = int(math.log2(image_size)) - 2
    if image_size < 8 or 2 ** (stages + 2) != image_size:
        raise ValueError(f"image_size must be a power of two >= 8, got {image_size}")
    return stages


def _fit_channels(channels: tuple[int, ...], stages: int) -> tuple[int, ...]:
    """Keep the last ``stages`` widths (the deep end) so small images use the same bottleneck."""
    if len(channels) < stages:
        raise ValueError(f"need at least {stages} channel widths for this image size, got {channels}")
    return tuple(channels[len(channels) - stages :])


ENCODER_CHANNELS = (16, 32, 64, 128)  # the encoder's default widths: four stride-2 stages, for 64 px images


class ConvEncoder(nn.Module):
    """Images ``(..., 3, H, W)`` → features ``(..., feature_dim)``.

    Stride-2 4×4 convolutions with ELU, then a linear layer from the 4×4 map and batch
    normalisation. Frames of one robot differ in few pixels, so raw features barely vary between
    images; normalising them over the batch makes the latent means spread over O(1) from the
    first step, on the scale of the transition's initial action gain, instead of collapsing it.

    Arguments:
        image_size: H = W.
        channels: widths of the convolution stages, shallow to deep.
        feature_dim: size of the output features.
    """

    def __init__(self, image_size: int = 64, channels: tuple[int, ...] = ENCODER_CHANNELS, feature_dim: int = 256):
        super().__init__()
        widths = _fit_channels(tuple(channels), _stages(image_size))
        layers: list[nn.Module] = []
        in_ch = 3
        for width in widths:
            layers += [nn.Conv2d(in_ch, width, 4, stride=2, padding=1), nn.ELU()]
            in_ch = width
        self.convs = nn.Sequential(*layers).to(memory_format=torch.channels_last)
        self.head = nn.Sequential(
            nn.Flatten(), nn.Linear(in_ch * 16, feature_dim), nn.BatchNorm1d(feature_dim), nn.ELU()
        )
        self.feature_dim = feature_dim

    def forward(self, images: Tensor) -> Tensor:
        lead = images.shape[:-3]
        flat = images.reshape(-1, *images.shape[-3:]).contiguous(memory_format=torch.channels_last)
        return self.head(self.convs(flat)).reshape(*lead, self.feature_dim)


class FourierFeatures(nn.Module):
    """Positional encoding of a standardised vector (Mildenhall et al. 2020; Tancik et al. 2020):

        γ(x) = (z, sin(π 2^k z_i), cos(π 2^k z_i)),  z = (x − m) / s,  k = 0 … bands − 1,

    for every axis i. A network on x alone is biased towards functions that vary slowly with x,
    while the image of a small object (or a thin arm) changes sharply as it moves; on γ(x) the
    same network can draw it. The frequencies suit z of order 1: the buffers m and s (0 and 1
    until set) hold the location and scale of the inputs.

    Arguments:
        in_features: size of x.
        bands: number of octaves k.
    """

    def __init__(self, in_features: int, bands: int):
        super().__init__()
        self.register_buffer("frequencies", math.pi * 2.0 ** torch.arange(bands, dtype=torch.float32))
        self.register_buffer("loc", torch.zeros(in_features))
        self.register_buffer("scale", torch.ones(in_features))
        self.out_features = in_features * (1 + 2 * bands)

    def forward(self, x: Tensor) -> Tensor:
        z = (x - self.loc) / self.scale
        angles = (z[..., None] * self.frequencies).flatten(-2)
        return torch.cat([z, angles.sin(), angles.cos()], -1)


class ConvDecoder(nn.Module):
    """Latents ``(..., latent_dim)`` → mean images ``(..., 3, H, W)``.

    Optionally the :class:`FourierFeatures` of the latent, then a stem to a 4×4 map (one linear
    layer, or with ``stem_hidden`` an MLP of two hidden ELU layers), then stride-2 4×4 transposed
    convolutions, mirroring :class:`ConvEncoder`. The output is unbounded; it is the mean of the
    Gaussian image likelihood. The transposed convolutions are local, so where in the image the
    robot is drawn must already be laid out in the 4×4 map; a linear stem makes that map an
    affine function of the (encoded) latent, an MLP stem a nonlinear one.

    Arguments:
        latent_dim: size of the latent.
        image_size: H = W.
        channels: widths of the transposed-convolution stages, deep to shallow; the last stage
            outputs the 3 colour channels.
        fourier_bands: octaves of the positional encoding of the latent; 0 feeds the latent to
            the stem as it is.
        stem_hidden: width of the stem's two hidden layers; 0 for a linear stem.
    """

    def __init__(self, latent_dim: int, image_size: int = 64, channels: tuple[int, ...] = (64, 32, 32, 16),
                 fourier_bands: int = 0, stem_hidden: int = 0):
        super().__init__()
        stages = _stages(image_size)
        widths = tuple(channels)[: stages]
        if len(widths) < stages:
            raise ValueError(f"need at least {stages} channel widths for this image size, got {channels}")
        if fourier_bands < 0:
            raise ValueError(f"fourier_bands must be >= 0, got {fourier_bands}")
        if stem_hidden < 0:
            raise ValueError(f"stem_hidden must be >= 0, got {stem_hidden}")
        encoding = FourierFeatures(latent_dim, fourier_bands) if fourier_bands else None
        stem_in = encoding.out_features if encoding else latent_dim
        self.encoding = encoding
        self.stem = nn.Sequential(*mlp(stem_in, widths[0] * 16, stem_hidden, 2 if stem_hidden else 0), nn.ELU())
        layers: list[nn.Module] = []
        for in_ch, out_ch in zip(widths, widths[1:] + (3,)):
            layers += [nn.ConvTranspose2d(in_ch, out_ch, 4, stride=2, padding=1), nn.ELU()]
        self.deconvs = nn.Sequential(*layers[:-1]).to(memory_format=torch.channels_last)
        self.latent_dim = latent_dim
        self.image_size = image_size
        self._base_channels = widths[0]

    def forward(self, x: Tensor) -> Tensor:
        lead = x.shape[:-1]
        x = x.reshape(-1, self.latent_dim)
        h = self.stem(x if self.encoding is None else self.encoding(x)).reshape(-1, self._base_channels, 4, 4)
        images = self.deconvs(h.contiguous(memory_format=torch.channels_last))
        return images.reshape(*lead, 3, self.image_size, self.image_size)


class RandomFeatureDecoder(nn.Module):
    """Latents ``(..., latent_dim)`` → mean images ``(..., 3, H, W)``, linear in random Fourier
    features of the standardised latent (Rahimi & Recht 2007):

        Î(x) = b + φ(z) W,   φ(z) = √(2/M) cos(z Ω + φ₀),   z = (x − m) / s,

    with Ω ~ N(0, I / ℓ²) ``(D, M)`` and phases φ₀ ~ U[0, 2π) drawn once from ``seed``. Then
    φ(z)·φ(z') approximates the Gaussian kernel exp(−‖z − z'‖² / 2ℓ²), so the W and b that ridge
    regression fits to frames and their latents (:func:`models.decoder_refit.solve_decoder`) make
    Î kernel ridge regression of the frames on the latent: it draws a latent as a blend of the
    fitted frames whose latents lie within about ℓ of it. It has no spatial prior; it needs fitted
    frames whose latents are dense at the scale ℓ. m, s, Ω and φ₀ are buffers, W and b parameters,
    all in the state dict (W holds M × 3 H W numbers).

    Arguments:
        latent_dim: size of the latent, D.
        image_size: H = W.
        features: number of random features, M.
        bandwidth: the kernel's width ℓ, in standard deviations of the latent.
        seed: the seed Ω and φ₀ are drawn from.
    """

    def __init__(self, latent_dim: int, image_size: int = 64, features: int = 1024, bandwidth: float = 0.1,
                 seed: int = 0):
        super().__init__()
        if features < 1 or not bandwidth > 0:
            raise ValueError(f"need features >= 1 and bandwidth > 0, got {features=}, {bandwidth=}")
        generator = torch.Generator().manual_seed(seed)
        self.register_buffer("loc", torch.zeros(latent_dim))
        self.register_buffer("scale", torch.ones(latent_dim))
        self.register_buffer("frequencies", torch.randn(latent_dim, features, generator=generator) / bandwidth)
        self.register_buffer("phases", 2 * math.pi * torch.rand(features, generator=generator))
        self.weight = nn.Parameter(torch.zeros(features, 3 * image_size ** 2))
        self.bias = nn.Parameter(torch.zeros(3 * image_size ** 2))
        self.latent_dim, self.image_size, self.bandwidth = latent_dim, image_size, bandwidth

    def features(self, x: Tensor) -> Tensor:
        """φ(z) ``(N, M)`` of latents ``(N, D)``."""
        z = (x - self.loc) / self.scale
        return math.sqrt(2 / self.phases.numel()) * torch.cos(z @ self.frequencies + self.phases)

    def forward(self, x: Tensor) -> Tensor:
        lead = x.shape[:-1]
        images = torch.addmm(self.bias, self.features(x.reshape(-1, self.latent_dim).float()), self.weight)
        return images.reshape(*lead, 3, self.image_size, self.image_size)


def mlp(in_features: int, out_features: int, hidden: int = 32, layers: int = 3) -> nn.Sequential:
    """``layers`` hidden layers of width ``hidden`` with ELU, then a linear output layer."""
    modules: list[nn.Module] = []
    width = in_features
    for _ in range(layers):
        modules += [nn.Linear(width, hidden), nn.ELU()]
        width = hidden
    modules.append(nn.Linear(width, out_features))
    return nn.Sequential(*modules)
