"""The training precision a device supports natively."""

import torch


def cpu_bf16_units() -> str | None:
    """The CPU's native bf16 arithmetic, which oneDNN uses under ``torch.autocast``: ``"AMX"``
    (tiles), ``"AVX-512 BF16"``, or None where it has neither. Two CPUs of one model name can
    differ here (AMD EPYC machines with and without AVX-512 BF16)."""
    if getattr(torch.cpu, "_is_amx_tile_supported", lambda: False)():
        return "AMX"
    if getattr(torch.cpu, "_is_avx512_bf16_supported", lambda: False)():
        return "AVX-512 BF16"
    return None


def default_precision() -> str:
    """``"bf16-mixed"`` where the device training runs on computes in bf16 natively (a CUDA GPU
    that supports it, else a CPU with AMX tiles or AVX-512 BF16, :func:`cpu_bf16_units`), else
    ``"32-true"``; ``--trainer.precision`` overrides it."""
    if torch.cuda.is_available():
        return "bf16-mixed" if torch.cuda.is_bf16_supported() else "32-true"
    return "bf16-mixed" if cpu_bf16_units() else "32-true"
