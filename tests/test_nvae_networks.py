"""nvae.networks: encoder and decoder shapes, the Fourier positional encoding, bad sizes."""

import pytest
import torch

from nvae.networks import ConvDecoder, ConvEncoder, FourierFeatures


@pytest.mark.parametrize("image_size, fourier_bands", [(16, 0), (64, 0), (16, 4)])
def test_encoder_decoder_shapes(image_size, fourier_bands):
    """The encoder maps (B, T, 3, H, W) images to (B, T, feature_dim) features and the decoder (B,
    T, D) latents back to images, at 16 and 64 px, with and without the Fourier encoding."""
    encoder = ConvEncoder(image_size, feature_dim=32)
    decoder = ConvDecoder(latent_dim=3, image_size=image_size, fourier_bands=fourier_bands)
    features = encoder(torch.rand(2, 5, 3, image_size, image_size))
    assert features.shape == (2, 5, 32)
    assert decoder(torch.randn(2, 5, 3)).shape == (2, 5, 3, image_size, image_size)


def test_fourier_features_are_the_positional_encoding():
    encoding = FourierFeatures(in_features=2, bands=3)
    x = torch.tensor([[0.25, -0.5]])
    angles = torch.pi * torch.tensor([0.25, 0.5, 1.0, -0.5, -1.0, -2.0])  # axis-major, octaves 1, 2, 4
    expected = torch.cat([x[0], angles.sin(), angles.cos()])
    assert encoding.out_features == 14
    torch.testing.assert_close(encoding(x)[0], expected)
    encoding.loc.copy_(torch.tensor([1.0, 2.0]))
    encoding.scale.copy_(torch.tensor([3.0, 5.0]))
    torch.testing.assert_close(encoding(torch.tensor([[1.75, -0.5]]))[0], expected)  # z = (x − m) / s
    with pytest.raises(ValueError, match="fourier_bands"):
        ConvDecoder(latent_dim=2, fourier_bands=-1)


def test_networks_reject_bad_image_size():
    with pytest.raises(ValueError, match="power of two"):
        ConvEncoder(48)
