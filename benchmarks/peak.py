"""How much arithmetic a training step does, and how fast this machine can do arithmetic.

FLOPs are counted by :class:`torch.utils.flop_counter.FlopCounterMode` (a multiply-add counts
as 2 FLOPs; matrix products and convolutions, forward and backward, are counted, elementwise
work is not). The peak rates are measured in this process, in fp32 and in bf16 (through
``torch.autocast``, what ``--trainer.precision bf16-mixed`` runs; oneDNN uses AMX tiles where
the CPU has them):

* ``matmul``: C = A B of two n × n matrices, 2n³ FLOPs, the best of ``repeats`` timings;
* ``conv``: every convolution and transposed convolution of the model, forward, at the input
  shapes a training step gives it, each timed alone; the rate is their FLOPs over their summed
  time, the best rate the network's own layer shapes allow.

A step's share of the peak is its measured rate (images/s × FLOPs per image) over these rates.
"""

import time

import torch
from torch import nn
from torch.utils.flop_counter import FlopCounterMode

DTYPES = {"fp32": None, "bf16": torch.bfloat16}


def autocast(dtype: str):
    """The autocast context of a dtype of :data:`DTYPES` on the CPU (disabled for fp32)."""
    return torch.autocast("cpu", dtype=DTYPES[dtype] or torch.bfloat16, enabled=DTYPES[dtype] is not None)


def step_flops(model: nn.Module, batch: dict[str, torch.Tensor]) -> int:
    """FLOPs of one training step of ``model`` on ``batch``: the weighted loss of its
    ``loss_terms`` and its backward pass (the optimiser's elementwise update is not counted)."""
    with FlopCounterMode(display=False) as counter:
        terms, weights = model.loss_terms(batch), model.loss_weights()
        sum(weights[name] * value for name, value in terms.items()).backward()
    model.zero_grad(set_to_none=True)
    return counter.get_total_flops()


def _best_seconds(run, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best


@torch.no_grad()
def matmul_rate(dtype: str, n: int = 2048, repeats: int = 5) -> float:
    """GFLOP/s of an n × n matrix product in ``dtype``, the best of ``repeats``."""
    a, b = torch.randn(n, n), torch.randn(n, n)
    with autocast(dtype):
        a @ b  # warm-up: oneDNN builds its kernel once
        seconds = _best_seconds(lambda: a @ b, repeats)
    return 2 * n**3 / seconds / 1e9


def conv_layers(model: nn.Module, batch: dict[str, torch.Tensor]) -> list[tuple[nn.Module, torch.Size]]:
    """Every ``Conv2d`` and ``ConvTranspose2d`` of ``model`` with the input shape it gets in the
    loss of ``batch``, in call order."""
    seen: list[tuple[nn.Module, torch.Size]] = []
    hooks = [m.register_forward_pre_hook(lambda m, args: seen.append((m, args[0].shape)))
             for m in model.modules() if isinstance(m, (nn.Conv2d, nn.ConvTranspose2d))]
    try:
        with torch.no_grad():
            model.loss_terms(batch)
    finally:
        for hook in hooks:
            hook.remove()
    return seen


@torch.no_grad()
def conv_rate(layers: list[tuple[nn.Module, torch.Size]], dtype: str, repeats: int = 3) -> float:
    """GFLOP/s of the forward passes of ``layers`` (from :func:`conv_layers`) in ``dtype``: their
    FLOPs over the sum of each one's best time alone."""
    flops, seconds = 0, 0.0
    for layer, shape in layers:
        x = torch.randn(shape).contiguous(memory_format=torch.channels_last)
        with autocast(dtype):
            with FlopCounterMode(display=False) as counter:
                layer(x)
            flops += counter.get_total_flops()
            seconds += _best_seconds(lambda: layer(x), repeats)
    return flops / seconds / 1e9


def peak_rates(model: nn.Module, batch: dict[str, torch.Tensor], repeats: int = 5,
               matmul_size: int = 2048) -> dict[str, dict[str, float]]:
    """``{dtype: {"matmul": GFLOP/s, "conv": GFLOP/s}}`` for fp32 and bf16, the matrix product of
    side ``matmul_size`` (on a CPU without bf16 arithmetic, bf16 is emulated: minutes at 2048)."""
    layers = conv_layers(model, batch)
    return {dtype: {"matmul": matmul_rate(dtype, matmul_size, repeats), "conv": conv_rate(layers, dtype, repeats)}
            for dtype in DTYPES}
