"""What the evaluation entry points share: loading, held-out data, writing results, the command line."""

import argparse
import json
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch
from matplotlib.figure import Figure
from PIL import Image
from torch import Tensor, nn

from controllers.axes import Episodes
from data_gen import make_env
from data_gen.datamodule import dataset_directory, validation_count
from data_gen.dataset import load_dataset
from data_gen.mujoco_env import MujocoEnv
from models import CheckpointError, load_checkpoint
from nvae.errors import OneLineArgumentParser, UserError


def load_model_and_env(checkpoint: Path, device: str = "cpu", env: str | None = None
                       ) -> tuple[nn.Module, MujocoEnv | None, dict]:
    """A trained model (eval mode) and a fresh environment of the kind it was trained on.

    Arguments:
        checkpoint: Lightning ``.ckpt`` written by ``train.py``.
        device: torch device for the model.
        env: an environment to evaluate in instead of the checkpoint's (a name as ``--data.env``
            takes: built-in, ``dmc:DOMAIN`` or ``package.module:Class``); it must take the
            model's number of actions.

    Returns:
        ``(model, env, data_hparams)``; the env renders images of the training size from the
        training camera (``--data.camera``; in another ``env``, that env's own camera), and is
        None where neither ``env`` nor the checkpoint names one (a model trained on recordings
        made without a simulator, ``--data.path``); ``data_hparams`` are the DataModule's
        hyper-parameters as the checkpoint records them (``data_hparams["env"]`` names the
        environment it was trained on).
    """
    model, data_hparams = load_checkpoint(checkpoint, device=device)
    if "env" not in data_hparams:
        raise CheckpointError(f"checkpoint {checkpoint} records no environment (not written by train.py)")
    name = env or data_hparams["env"]
    if name is None:
        return model, None, data_hparams
    try:
        camera = data_hparams.get("camera") if name == data_hparams["env"] else None
        made = env_at_dt(name, model.dt, image_size=data_hparams.get("image_size", model.image_size), camera=camera)
    except ValueError as error:
        if env is not None:
            raise UserError(f"--data.env {env}: {' '.join(str(error).split())}") from None
        raise CheckpointError(f"checkpoint {checkpoint}: {error}") from None
    if len(made.action_names) != model.action_dim:
        made.close()
        raise UserError(f"env {name!r} has {len(made.action_names)} actions, the model of {checkpoint} takes "
                        f"{model.action_dim}")
    return model, made, data_hparams


def env_at_dt(name: str, dt: float, **kwargs) -> MujocoEnv:
    """The environment ``name`` stepping ``dt`` seconds per action, the Δt a model was trained at:
    the environment's own where it matches, else ``frame_skip = dt / timestep`` physics steps (an
    environment whose default Δt changed since the model was trained is run as it was then).

    Raises:
        UserError: ``dt`` is no whole number of the environment's physics steps, or the environment
            takes no ``frame_skip``.
    """
    made = make_env(name, **kwargs)
    if math.isclose(made.dt, dt, rel_tol=1e-6):
        return made
    skip = dt / made.timestep
    made.close()
    if not math.isclose(skip, round(skip), rel_tol=1e-6) or round(skip) < 1:
        raise UserError(f"the model was trained at Δt = {dt:g} s, which is no whole number of {name}'s physics "
                        f"steps of {made.timestep:g} s")
    try:
        return make_env(name, frame_skip=round(skip), **kwargs)
    except TypeError:
        raise UserError(f"the model was trained at Δt = {dt:g} s and {name} steps {made.dt:g} s without a "
                        "frame_skip argument to change it") from None


def require_env(env: MujocoEnv | None, program: str, checkpoint: Path, data_hparams: dict,
                alternative: str = "") -> MujocoEnv:
    """``env``, or a one-line :class:`UserError` saying that ``program`` needs an environment,
    which the checkpoint does not name, and how to give one (and ``alternative``, if any)."""
    if env is not None:
        return env
    raise UserError(f"{program} needs an environment to run the robot in, and {checkpoint} names none (it was "
                    f"trained on {data_hparams.get('path')}, a dataset recorded without a simulator); pass "
                    f"--data.env NAME (a built-in name, dmc:DOMAIN or package.module:Class){alternative}")


def training_actions(data_hparams: dict) -> str:
    """The random action scheme (``data_gen.policies``) of the dataset a checkpoint was trained
    on, from its ``data`` hyper-parameters (a checkpoint from before the option: the random walk)."""
    return data_hparams.get("actions", "random_walk")


def training_dataset(data_hparams: dict) -> Path:
    """The dataset directory a checkpoint was trained on: its ``--data.path``, else the cached
    dataset under ``--data.root`` (see :class:`data_gen.datamodule.SequenceDataModule`)."""
    h = data_hparams
    return dataset_directory(h.get("root", "data"), h["env"], h["episodes"], h["steps"], h["seed"], h["image_size"],
                             training_actions(h), h.get("path"), h.get("camera"))


def to_jsonable(value: Any) -> Any:
    """Tensors and numpy values (also nested in dicts, lists, tuples) as plain Python."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, (Tensor, np.ndarray, np.generic)):
        return np.asarray(value).tolist()
    return value


def error_text(value: float, unit: str) -> str:
    """An error in the state's unit: millimetres to one decimal for metres, else three decimals
    and the unit; an error too small for those decimals (but not 0) in two significant digits."""
    value, unit, decimals = (value * 1000, "mm", 1) if unit == "m" else (value, unit, 3)
    shown = f"{value:.{decimals}f}"
    return f"{value:.2g} {unit}" if value != 0 and float(shown) == 0 else f"{shown} {unit}"


def write_json(data: dict, path: Path) -> Path:
    """Write ``data`` (tensors and arrays allowed) as indented JSON; returns ``path``."""
    path.write_text(json.dumps(to_jsonable(data), indent=2) + "\n")
    return path


MAX_FIGURE_SIDE = 1000  # px, the longest side of a saved figure (results/README.md: what is committed)
PALETTE_COLOURS = 128  # of a saved PNG: a dense latent map of seven joints stays under 300 KB


def save_figure(fig: Figure, path: Path, dpi: int = 120) -> Path:
    """Save a figure at ``dpi``, lowered where its longest side would exceed
    :data:`MAX_FIGURE_SIDE` pixels; a PNG is then stored in a palette of :data:`PALETTE_COLOURS`
    (:func:`compact_png`). Returns ``path``."""
    fig.savefig(path, dpi=min(dpi, MAX_FIGURE_SIDE / max(fig.get_size_inches())))
    if Path(path).suffix.lower() == ".png":
        compact_png(path)
    return path


def compact_png(path: Path, max_side: int = MAX_FIGURE_SIDE) -> Path:
    """Rewrite a PNG at most ``max_side`` pixels on its longest side (downscaled with a Lanczos
    filter where larger) in a palette of :data:`PALETTE_COLOURS` colours (median cut, no
    dithering), which the flat colours, lines and scatter points of a plot keep; returns ``path``."""
    with Image.open(path) as image:
        image = image.convert("RGB")
    scale = max_side / max(image.size)
    if scale < 1:
        image = image.resize((round(image.width * scale), round(image.height * scale)), Image.Resampling.LANCZOS)
    palette = image.quantize(colors=PALETTE_COLOURS, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    palette.save(path, optimize=True)
    return path


def save_gif(frames: list[np.ndarray], path: Path, frame_ms: int = 200) -> Path:
    """Write uint8 ``(H, W, 3)`` frames as a looping GIF with PIL; returns ``path``."""
    images = [Image.fromarray(f) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=frame_ms, loop=0)
    return path


# ----- held-out data ----------------------------------------------------------------------

HELDOUT_SEED = 987_654_321  # dataset seeds are small integers; this one is used by no dataset


def heldout_episodes(env: MujocoEnv, episodes: int, steps: int, actions: str = "random_walk",
                     seed: int = HELDOUT_SEED) -> dict[str, Tensor]:
    """Fresh random-action episodes, recorded like a dataset but from a seed no dataset uses.

    Start states are continuous uniform samples, so none is a training state.

    Returns:
        A batch: ``pixels`` uint8 ``(B, T+1, H, W, 3)``, ``state`` ``(B, T+1, S)``, ``action`` ``(B, T, A)``.
    """
    from data_gen.recording import record_episode

    recorded = [record_episode(env, seed, k, steps, actions) for k in range(episodes)]
    return {key: torch.as_tensor(np.stack([r[key] for r in recorded])) for key in ("pixels", "state", "action")}


def validation_episodes(env: MujocoEnv, data_hparams: dict) -> Episodes:
    """The validation episodes of the dataset a checkpoint was trained on: its last
    ceil(val_fraction · N) episodes, the DataModule's split.

    They are read from the dataset directory (:func:`training_dataset`) where it is still there;
    else a generated dataset's are recorded again in ``env`` (episode k of a dataset of seed S is
    :func:`data_gen.recording.record_episode` of ``(S, k)``, so they are the same episodes).

    Arguments:
        env: the environment the checkpoint was trained on, at its image size.
        data_hparams: the DataModule's hyper-parameters, as the checkpoint records them.

    Raises:
        UserError: the checkpoint was trained without validation episodes, or on a dataset of
            ``--data.path`` that is no longer there.
    """
    from data_gen.recording import record_episode

    h = data_hparams
    count = h["episodes"]
    first = count - validation_count(h.get("val_fraction", 0.0), count)
    if first == count:
        raise UserError("the checkpoint was trained without validation episodes (--data.val_fraction 0)")
    path = training_dataset(h)
    name = f"validation episodes {first}..{count - 1} of {path}"
    if (path / "meta.json").is_file():
        episodes, _ = load_dataset(path, verify=False)
        return Episodes(episodes["pixels"][first:], episodes["state"][first:], episodes["action"][first:], name)
    if h.get("path") is not None:
        raise UserError(f"the dataset the checkpoint was trained on, {path}, is not there")
    recorded = [record_episode(env, h["seed"], k, h["steps"], training_actions(h))
                for k in range(first, count)]
    return Episodes(*(torch.as_tensor(np.stack([r[key] for r in recorded])) for key in ("pixels", "state", "action")),
                    f"{name}, recorded again")


def validation_episodes_if_any(env: MujocoEnv, data_hparams: dict) -> Episodes | None:
    """:func:`validation_episodes`, or None where the checkpoint has none to give (trained
    without validation episodes, or on a ``--data.path`` dataset that is gone): for checks that
    use them where they exist, such as the action agreement on the model's own axes."""
    try:
        return validation_episodes(env, data_hparams)
    except UserError:
        return None


# ----- TensorBoard ----------------------------------------------------------------------


def log_to_tensorboard(log_dir: Path | None, tag: str, figures: dict[str, Figure], scalars: dict[str, float],
                       step: int = 0) -> None:
    """Add figures and scalars under ``tag/`` to the TensorBoard event files in ``log_dir``
    (e.g. an existing run's ``runs/nvae/version_0``); nothing if ``log_dir`` is None."""
    if log_dir is None:
        return
    from torch.utils.tensorboard import SummaryWriter

    writer = SummaryWriter(log_dir=str(log_dir))
    try:
        for name, fig in figures.items():
            writer.add_figure(f"{tag}/{name}", fig, global_step=step)
        for name, value in scalars.items():
            writer.add_scalar(f"{tag}/{name}", value, global_step=step)
    finally:
        writer.close()


# ----- command line ---------------------------------------------------------------------


def positive_int(text: str) -> int:
    """argparse type: an integer ≥ 1."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text}")
    return value


def non_negative_int(text: str) -> int:
    """argparse type: an integer ≥ 0."""
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text}")
    return value


def non_negative_float(text: str) -> float:
    """argparse type: a finite float ≥ 0."""
    value = float(text)
    if not 0 <= value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a non-negative number, got {text}")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite float > 0."""
    value = float(text)
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def device_name(text: str) -> str:
    """argparse type: ``cpu``, ``cuda`` or ``cuda:N``."""
    if text != "cpu" and not (text == "cuda" or (text.startswith("cuda:") and text[5:].isdigit())):
        raise argparse.ArgumentTypeError(f"unknown device {text!r}; valid: cpu, cuda, cuda:N")
    return text


def base_parser(prog: str, description: str) -> argparse.ArgumentParser:
    """Parser with the arguments every evaluation takes: CKPT, ``--out``, ``--device``,
    ``--tensorboard`` and ``--data.env`` (as ``env``); its errors are one line (exit status 2)."""
    parser = OneLineArgumentParser(prog=prog, description=description)
    parser.add_argument("checkpoint", type=Path, metavar="CKPT", help="Lightning checkpoint from train.py")
    parser.add_argument("--out", type=Path, required=True, help="output directory (created)")
    parser.add_argument("--device", type=device_name, default="cpu", help="torch device of the model: cpu, cuda, "
                        "cuda:N (default: cpu)")
    parser.add_argument("--tensorboard", type=Path, default=None, metavar="DIR",
                        help="also add the figures and headline numbers to the TensorBoard event files in DIR "
                             "(e.g. the run's runs/nvae/version_0)")
    parser.add_argument("--data.env", dest="env", default=None, metavar="NAME",
                        help="evaluate in this environment instead of the checkpoint's: a built-in name, dmc:DOMAIN "
                             "or package.module:Class (default: the one the checkpoint records)")
    return parser


def add_heldout_state_args(parser: argparse.ArgumentParser, grid: int, max_states: int) -> None:
    """``--grid``, ``--max-states`` and ``--seed``: the held-out true states an evaluation encodes
    (see :func:`eval.latent_map.heldout_states`)."""
    parser.add_argument("--grid", type=positive_int, default=grid, help=f"held-out grid states per axis (default: {grid})")
    parser.add_argument("--max-states", type=positive_int, default=max_states,
                        help=f"largest grid; above it, this many uniform held-out states (default: {max_states})")
    parser.add_argument("--seed", type=int, default=0, help="seed of the uniform states (and of any other sampling; default: 0)")


def writable_dir(path: Path) -> Path:
    """Create ``path`` if needed and check that files can be written in it.

    Raises:
        UserError: it cannot be created or written.
    """
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path):
            pass
    except OSError as error:
        raise UserError(f"cannot write to output directory {path}: {error.strerror or error}") from None
    return path


def load_for_cli(checkpoint: Path, device: str, env: str | None = None) -> tuple[nn.Module, MujocoEnv | None, dict]:
    """:func:`load_model_and_env` for an entry point: a missing, unreadable or foreign
    checkpoint, an unknown ``env`` or an unavailable device raises a one-line :class:`UserError`."""
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise UserError(f"--device {device}: CUDA is not available on this machine; valid: cpu")
    return load_model_and_env(checkpoint, device, env)
