"""What the evaluation entry points share: loading, encoding rendered states, writing results."""

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch
from matplotlib.figure import Figure
from PIL import Image
from torch import Tensor, nn

from data_gen import make_env
from data_gen.mujoco_env import MujocoEnv
from models import CheckpointError, load_checkpoint
from nvae.distributions import latent_mean
from nvae.images import tensor_to_pixels


def load_model_and_env(checkpoint: Path, device: str = "cpu") -> tuple[nn.Module, MujocoEnv, dict]:
    """A trained model (eval mode) and a fresh environment of the kind it was trained on.

    Arguments:
        checkpoint: Lightning ``.ckpt`` written by ``train.py``.
        device: torch device for the model.

    Returns:
        ``(model, env, data_hparams)``; the env renders images of the training size and
        ``data_hparams`` are the DataModule's hyper-parameters (``data_hparams["env"]`` names it).
    """
    model, data_hparams = load_checkpoint(checkpoint, device=device)
    env = make_env(data_hparams["env"], image_size=data_hparams["image_size"])
    return model, env, data_hparams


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


def encode_states(model: nn.Module, env: MujocoEnv, states: np.ndarray, batch_size: int = 256) -> Tensor:
    """Render every state at rest and encode the images, in batches.

    Arguments:
        model: a trained model with ``encode``.
        env: the environment that renders the states.
        states: ``(N, S)`` states.
        batch_size: images per encoder call.

    Returns:
        ``(N, D)`` latent means, on the CPU.
    """
    chunks = []
    for start in range(0, len(states), batch_size):
        pixels = np.stack([env.render_state(s) for s in states[start:start + batch_size]])
        chunks.append(encode_pixels(model, pixels))
    return torch.cat(chunks)


def to_jsonable(value: Any) -> Any:
    """Tensors and numpy values (also nested in dicts, lists, tuples) as plain Python."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, (Tensor, np.ndarray, np.generic)):
        return np.asarray(value).tolist()
    return value


def write_json(data: dict, path: Path) -> Path:
    """Write ``data`` (tensors and arrays allowed) as indented JSON; returns ``path``."""
    path.write_text(json.dumps(to_jsonable(data), indent=2) + "\n")
    return path


def save_figure(fig: Figure, path: Path, dpi: int = 120) -> Path:
    """Save a figure as an image file; returns ``path``."""
    fig.savefig(path, dpi=dpi)
    return path


def save_gif(frames: list[np.ndarray], path: Path, frame_ms: int = 200) -> Path:
    """Write uint8 ``(H, W, 3)`` frames as a looping GIF with PIL; returns ``path``."""
    images = [Image.fromarray(f) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=frame_ms, loop=0)
    return path


# ----- command line ---------------------------------------------------------------------


def positive_int(text: str) -> int:
    """argparse type: an integer ≥ 1."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text}")
    return value


def non_negative_float(text: str) -> float:
    """argparse type: a float ≥ 0."""
    value = float(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be non-negative, got {text}")
    return value


def positive_float(text: str) -> float:
    """argparse type: a float > 0."""
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return value


def base_parser(prog: str, description: str) -> argparse.ArgumentParser:
    """Parser with the arguments every evaluation takes: CKPT, ``--out``, ``--device``."""
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("checkpoint", type=Path, metavar="CKPT", help="Lightning checkpoint from train.py")
    parser.add_argument("--out", type=Path, required=True, help="output directory (created)")
    parser.add_argument("--device", default="cpu", help="torch device of the model (default: cpu)")
    return parser


def load_for_cli(checkpoint: Path, device: str) -> tuple[nn.Module, MujocoEnv, dict]:
    """:func:`load_model_and_env`, but a missing or unreadable checkpoint exits with one line."""
    if not checkpoint.is_file():
        sys.exit(f"error: checkpoint not found: {checkpoint}")
    try:
        return load_model_and_env(checkpoint, device)
    except CheckpointError as error:
        sys.exit(f"error: {error}")
