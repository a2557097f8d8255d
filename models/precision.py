"""The training precision a device supports natively."""

import torch


def default_precision() -> str:
    """``"bf16-mixed"`` where the device training runs on computes in bf16 natively (a CUDA GPU
    that supports it, else a CPU with AMX tiles or AVX-512 BF16, through oneDNN), else
    ``"32-true"``; ``--trainer.precision`` overrides it."""
    if torch.cuda.is_available():
        return "bf16-mixed" if torch.cuda.is_bf16_supported() else "32-true"
    native = [getattr(torch.cpu, name, lambda: False)() for name in ("_is_amx_tile_supported", "_is_avx512_bf16_supported")]
    return "bf16-mixed" if any(native) else "32-true"
