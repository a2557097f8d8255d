"""Lightning modules of every model family, and the checkpoint loader."""

import pickle
from pathlib import Path

import torch

from models.base import LatentModel
from models.e2c import E2C
from models.nvae import NVAE
from models.vae import VAE
from models.vrnn import VRNN
from nvae.errors import UserError

__all__ = ["CheckpointError", "E2C", "LatentModel", "NVAE", "VAE", "VRNN", "best_checkpoint", "load_checkpoint",
           "model_classes"]


class CheckpointError(UserError, ValueError):
    """A path that is not a readable checkpoint of this project (a :class:`nvae.errors.UserError`,
    so entry points report it on one line)."""


def model_classes() -> dict[str, type[LatentModel]]:
    """Every concrete model class of this project, by its ``"module:Class"`` path: the imported
    subclasses of :class:`LatentModel` (the only classes a checkpoint may name)."""
    found, stack = {}, [LatentModel]
    while stack:
        cls = stack.pop()
        stack.extend(cls.__subclasses__())
        if cls is not LatentModel:
            found[f"{cls.__module__}:{cls.__qualname__}"] = cls
    return found


def best_checkpoint(run_dir: str | Path) -> Path:
    """The checkpoint of a ``train.py`` run directory that evaluation reads: its
    ``checkpoints/best-step=K.ckpt`` (the lowest held-out negative ELBO; the largest K where
    several are kept), or ``checkpoints/last.ckpt`` where there is none.

    Raises:
        CheckpointError: the directory holds neither.
    """
    folder = Path(run_dir) / "checkpoints"
    best = sorted(folder.glob("best-step=*.ckpt"), key=lambda p: int(p.stem.split("=")[1]))
    if best:
        return best[-1]
    if (folder / "last.ckpt").is_file():
        return folder / "last.ckpt"
    raise CheckpointError(f"no best-step=*.ckpt or last.ckpt in {folder}; train the run first")


def load_checkpoint(path: str | Path, device: str | torch.device = "cpu") -> tuple[LatentModel, dict]:
    """Load a checkpoint written by ``train.py``, without running code from it.

    The file is read once with ``torch.load(weights_only=True)``, which unpickles only tensors
    and plain containers (a file holding any other object is refused, and nothing in it runs);
    the model class must be one of :func:`model_classes`, and it is built from the recorded
    hyper-parameters and given the recorded weights.

    Returns:
        The model (in eval mode, on ``device``) and the hyper-parameters of the DataModule it was
        trained with (``env``, ``image_size``, ...), so that evaluation needs only the path.

    Raises:
        CheckpointError: a missing, unreadable or foreign file, or one holding objects that are
            not plain data.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint not found: {path}")
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # noqa: BLE001 - any unreadable file is the same user error
        if isinstance(error, pickle.UnpicklingError) and "Unsupported global" in str(error):
            raise CheckpointError(f"refused to load {path}: it holds objects other than tensors and plain data, "
                                  "which could run code (checkpoints are loaded with weights_only=True)") from None
        raise CheckpointError(f"not a readable checkpoint: {path} ({type(error).__name__})") from None
    if not isinstance(checkpoint, dict) or "model_class" not in checkpoint:
        raise CheckpointError(f"not a checkpoint of this project (no model class recorded): {path}")
    classes = model_classes()
    model_class = classes.get(str(checkpoint["model_class"]))
    if model_class is None:
        raise CheckpointError(f"checkpoint {path} names an unknown model class {checkpoint['model_class']!r}; "
                              f"valid: {', '.join(sorted(classes))}")
    hparams = {k: v for k, v in checkpoint.get("hyper_parameters", {}).items() if not str(k).startswith("_")}
    try:
        model = model_class(**hparams)
        model.load_state_dict(checkpoint["state_dict"])
    except (KeyError, TypeError, ValueError, RuntimeError) as error:
        raise CheckpointError(f"checkpoint {path} does not match {checkpoint['model_class']}: "
                              f"{' '.join(str(error).split())[:300]}") from None
    model.to(device).eval()
    return model, dict(checkpoint.get("datamodule_hyper_parameters", {}))
