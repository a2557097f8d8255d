"""Lightning modules of every model family, and the checkpoint loader."""

import importlib
from pathlib import Path

import torch

from models.base import LatentModel
from models.e2c import E2C
from models.nvae import NVAE
from models.vae import VAE
from models.vrnn import VRNN
from nvae.errors import UserError

__all__ = ["E2C", "LatentModel", "NVAE", "VAE", "VRNN", "load_checkpoint"]


class CheckpointError(UserError, ValueError):
    """A path that is not a readable checkpoint of this project (a :class:`nvae.errors.UserError`,
    so entry points report it on one line)."""


def load_checkpoint(path: str | Path, device: str | torch.device = "cpu") -> tuple[LatentModel, dict]:
    """Load a checkpoint written by ``train.py``.

    Returns:
        The model (in eval mode, on ``device``) and the hyper-parameters of the DataModule it was
        trained with (``env``, ``image_size``, ...), so that evaluation needs only the path.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint not found: {path}")
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as error:  # noqa: BLE001 - any unreadable file is the same user error
        raise CheckpointError(f"not a readable checkpoint: {path} ({type(error).__name__})") from None
    if not isinstance(checkpoint, dict) or "model_class" not in checkpoint:
        raise CheckpointError(f"not a checkpoint of this project (no model class recorded): {path}")
    module_name, _, class_name = str(checkpoint["model_class"]).partition(":")
    try:
        model_class = getattr(importlib.import_module(module_name), class_name)
    except (ImportError, AttributeError, ValueError):
        raise CheckpointError(f"checkpoint {path} names an unknown model class {checkpoint['model_class']!r}; "
                              f"valid: {', '.join(f'models.{name}' for name in ('NVAE', 'VAE', 'VRNN', 'E2C'))}") from None
    if not (isinstance(model_class, type) and issubclass(model_class, LatentModel)):
        raise CheckpointError(f"checkpoint {path}: {checkpoint['model_class']!r} is not a model of this project")
    model = model_class.load_from_checkpoint(path, map_location=device)
    model.eval()
    return model, dict(checkpoint.get("datamodule_hyper_parameters", {}))
