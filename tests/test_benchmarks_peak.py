"""benchmarks.peak: the FLOPs of a training step and the machine's peak rates."""

import torch
from torch import nn
from torch.utils.flop_counter import FlopCounterMode

from benchmarks.peak import conv_layers, conv_rate, matmul_rate, step_flops


def tiny_nvae_and_batch(batch_size=2, frames=5):
    from models import NVAE

    torch.manual_seed(0)
    model = NVAE(image_size=16, encoder_channels=(8, 16), decoder_channels=(16, 8), feature_dim=32)
    batch = {"pixels": torch.randint(0, 255, (batch_size, frames, 16, 16, 3), dtype=torch.uint8),
             "action": torch.rand(batch_size, frames - 1, 2) * 2 - 1, "state": torch.zeros(batch_size, frames, 2)}
    return model, batch


def test_conv_layers_see_the_shapes_of_a_training_step():
    """The encoder's convolutions get all B·(L+1) frames, the decoder's the B·(L−1) predicted ones."""
    model, batch = tiny_nvae_and_batch(batch_size=2, frames=5)
    layers = conv_layers(model, batch)
    encoder = [shape for layer, shape in layers if isinstance(layer, nn.Conv2d)]
    decoder = [shape for layer, shape in layers if isinstance(layer, nn.ConvTranspose2d)]
    assert encoder == [torch.Size([10, 3, 16, 16]), torch.Size([10, 8, 8, 8])]
    assert decoder == [torch.Size([6, 16, 4, 4]), torch.Size([6, 8, 8, 8])]


def test_step_flops_count_the_backward_pass():
    """Backward costs about twice the forward (the first convolution needs no input gradient), so a
    step is between 2 and 3 times the forward pass alone."""
    model, batch = tiny_nvae_and_batch()
    with torch.no_grad(), FlopCounterMode(display=False) as forward:
        model.loss_terms(batch)
    total = step_flops(model, batch)
    assert 2 * forward.get_total_flops() < total <= 3 * forward.get_total_flops()
    assert all(p.grad is None for p in model.parameters())  # the count leaves no gradients behind


def test_bf16_rates_are_measured_in_bf16():
    """The bf16 measurements run their products in bf16 (through autocast), the fp32 ones in fp32."""
    from benchmarks.peak import autocast

    a = torch.randn(8, 8)
    for dtype, expected in (("fp32", torch.float32), ("bf16", torch.bfloat16)):
        with autocast(dtype):
            assert (a @ a).dtype == expected
        assert matmul_rate(dtype, n=64, repeats=1) > 0
    model, batch = tiny_nvae_and_batch()
    assert conv_rate(conv_layers(model, batch), "bf16", repeats=1) > 0
