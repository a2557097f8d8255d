"""Resuming an interrupted run: what a checkpoint must hold, how it is written, which checkpoint
``--ckpt_path`` names and which run directory a resumed run continues; and the checks of a fit's
output directories before anything is built.

A run killed at any moment (SIGKILL included) resumes with ``train.py fit ... --ckpt_path last``
from its latest ``last.ckpt``, which holds the weights, the optimiser, the loop counters (epoch,
global step: the KL and warm-up schedules are functions of the step), the state of every
callback and, through :class:`RNGState`, the random generators of every process.
"""

import importlib
import os
import random
from datetime import timedelta
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
from lightning.fabric.utilities.seed import seed_everything
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.plugins.io import TorchCheckpointIO

from data_gen.datamodule import DEFAULT_ENV, data_action_dim, data_image_size, dataset_directory
from models import CheckpointError, load_checkpoint
from nvae.errors import UserError

LAST = "last"
LAST_FILE = f"{LAST}.ckpt"  # the file every run rewrites, and --ckpt_path last resumes from


def rng_states() -> dict[str, Any]:
    """The states of torch's (CPU and, where initialised, CUDA), numpy's and Python's global
    generators, as tensors and plain Python values (loadable with ``weights_only=True``)."""
    kind, keys, position, has_gauss, cached = np.random.get_state(legacy=True)
    return {
        "torch": torch.get_rng_state(),
        "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_initialized() else [],
        "numpy": [kind, torch.from_numpy(keys.astype(np.int64)), position, has_gauss, cached],
        "python": random.getstate(),
    }


def set_rng_states(states: dict[str, Any]) -> None:
    """Restore generator states taken by :func:`rng_states`."""
    torch.set_rng_state(states["torch"])
    if states["cuda"] and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(states["cuda"])
    kind, keys, position, has_gauss, cached = states["numpy"]
    np.random.set_state((kind, keys.numpy().astype(np.uint32), position, has_gauss, cached))
    version, state, gauss = states["python"]
    random.setstate((version, tuple(state), gauss))


def _distributed() -> bool:
    return torch.distributed.is_available() and torch.distributed.is_initialized()


class RNGState(L.Callback):
    """Keeps the random generators of every process in the checkpoint, and gives each DDP rank
    its own stream.

    At ``setup`` each rank r > 0 of a multi-process run re-seeds with ``seed + r`` (``seed`` from
    ``--seed_everything``), so that the posterior samples differ between ranks (the data split
    between ranks is the sampler's and does not use these generators). At each checkpoint the
    states of all ranks are gathered; on resume each rank gets its own back.
    """

    def setup(self, trainer: L.Trainer, pl_module: L.LightningModule, stage: str) -> None:
        if trainer.world_size > 1 and trainer.global_rank > 0:
            seed = int(os.environ.get("PL_GLOBAL_SEED", torch.initial_seed()))
            seed_everything(seed + trainer.global_rank, workers=True, verbose=False)

    def state_dict(self) -> dict[str, Any]:
        states = rng_states()
        if not _distributed():
            return {"ranks": [states]}
        gathered: list[Any] = [None] * torch.distributed.get_world_size()
        torch.distributed.all_gather_object(gathered, states)
        return {"ranks": gathered}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        rank = torch.distributed.get_rank() if _distributed() else 0
        ranks = state_dict["ranks"]
        if rank < len(ranks):  # a rank the saved run did not have keeps its fresh seed
            set_rng_states(ranks[rank])


class LastCheckpoint(ModelCheckpoint):
    """``last.ckpt`` in the run's ``checkpoints/``, rewritten every ``every_n_train_steps``
    optimiser steps, or every ``every_n_minutes`` of training where that is given, and at the end
    of training. A killed run loses at most the work since the last rewrite.

    Arguments:
        every_n_train_steps: optimiser steps between rewrites.
        every_n_minutes: minutes between rewrites; replaces ``every_n_train_steps`` when set.
    """

    def __init__(self, every_n_train_steps: int = 100, every_n_minutes: float | None = None):
        if every_n_train_steps < 1 or (every_n_minutes is not None and every_n_minutes <= 0):
            raise UserError(
                f"checkpoint.every_n_train_steps ({every_n_train_steps}) and checkpoint.every_n_minutes "
                f"({every_n_minutes}) must be positive"
            )
        timed = every_n_minutes is not None
        super().__init__(
            filename=LAST,
            enable_version_counter=False,
            every_n_train_steps=None if timed else every_n_train_steps,
            train_time_interval=timedelta(minutes=every_n_minutes) if timed else None,
        )

    def on_train_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.global_step != self._last_global_step_saved and not trainer.fast_dev_run:
            trainer.save_checkpoint(Path(self.dirpath) / LAST_FILE)
            self._last_global_step_saved = trainer.global_step


class AtomicCheckpointIO(TorchCheckpointIO):
    """Writes each checkpoint to a temporary file next to it and renames it into place, so that a
    kill during the write leaves the previous checkpoint intact (fsspec's transaction stages the
    file in the system temp directory, which may be another file system, where the final move is
    a copy)."""

    def save_checkpoint(self, checkpoint: dict[str, Any], path, storage_options: Any | None = None) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_name(f".{path.stem}.{os.getpid()}.partial")
        torch.save(checkpoint, partial)
        os.replace(partial, path)


def run_root(logger_args: dict[str, Any]) -> Path:
    """``save_dir/name`` of a TensorBoard logger's init arguments: the parent of its version dirs."""
    return Path(logger_args.get("save_dir") or ".") / str(logger_args.get("name") or "lightning_logs")


def newest_last_checkpoint(root: Path) -> Path | None:
    """The most recently written ``version_*/checkpoints/last.ckpt`` under ``root``, if any."""
    candidates = list(root.glob(f"version_*/checkpoints/{LAST_FILE}"))
    return max(candidates, key=lambda path: path.stat().st_mtime) if candidates else None


def version_of(checkpoint: Path, root: Path) -> str | None:
    """The version directory name of ``root`` that holds ``checkpoint`` in its ``checkpoints/``
    (e.g. ``version_3``), or None if the checkpoint lies elsewhere."""
    run_dir = checkpoint.resolve().parent.parent
    if checkpoint.parent.name == "checkpoints" and run_dir.parent == root.resolve():
        return run_dir.name
    return None


def require_writable(directory: Path, what: str, flag: str) -> None:
    """Create ``directory`` if needed; raise :class:`UserError` if that fails or it is not writable."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UserError(f"cannot create the {what} {directory} ({error.strerror}); choose another with {flag}") from None
    if not os.access(directory, os.W_OK | os.X_OK):
        raise UserError(f"cannot write to the {what} {directory} (permission denied); choose another with {flag}")


def model_class(class_path: str) -> type:
    """The class named by a ``--model`` class path such as ``models.NVAE``."""
    module, _, name = class_path.rpartition(".")
    return getattr(importlib.import_module(module), name)


def check_resumable(path: Path, config) -> None:
    """Raise :class:`UserError` unless ``path`` is a checkpoint of this project of the configured
    model class, image size and action size (``config``: the ``fit`` namespace)."""
    try:
        model, _ = load_checkpoint(path)
    except CheckpointError as error:
        raise UserError(f"{error}; pass a .ckpt file written by train.py, or --ckpt_path last") from None
    expected = model_class(config.model.class_path)
    if type(model) is not expected:
        raise UserError(f"{path} is a checkpoint of {type(model).__name__}, not {expected.__name__}; "
                        f"resume it with --model {type(model).__name__}")
    image_size = data_image_size(config.data.image_size, config.data.path)
    if model.image_size != image_size:
        raise UserError(f"{path} was trained on {model.image_size} px images, this run's data are "
                        f"{image_size} px; resume with --data.image_size {model.image_size}")
    action_dim = data_action_dim(config.data.env, config.data.path)
    if model.hparams.get("action_dim", action_dim) != action_dim:
        data = f"the dataset {config.data.path}" if config.data.path else f"env {config.data.env or DEFAULT_ENV!r}"
        raise UserError(f"{path} was trained with {model.hparams.action_dim} action dimensions, "
                        f"{data} has {action_dim}")


def logger_init_args(config):
    """The init arguments of the TensorBoard logger of a ``fit`` namespace, or None."""
    logger = config.trainer.logger
    if isinstance(logger, list):
        logger = logger[0] if logger else None
    if logger is None or isinstance(logger, bool) or "TensorBoardLogger" not in str(logger.get("class_path")):
        return None
    return logger.init_args


def _last_checkpoint(root: Path, tensorboard) -> Path | None:
    """The ``last.ckpt`` that ``--ckpt_path last`` names: the newest of the run family, or that of
    the version the logger is pinned to; without a TensorBoard logger, ``root/checkpoints``'s."""
    if tensorboard is None:
        return root / "checkpoints" / LAST_FILE
    version = tensorboard.version
    if version is None:
        return newest_last_checkpoint(root)
    version_dir = version if isinstance(version, str) else f"version_{version}"
    return root / version_dir / "checkpoints" / LAST_FILE


def prepare_fit(config) -> None:
    """Check the output directories and resolve ``--ckpt_path`` before anything is built.

    ``last`` becomes the newest ``last.ckpt`` of the run family (``save_dir/name/version_*``; none:
    a fresh run). A checkpoint inside a version directory makes the run log into that directory,
    so that its TensorBoard curves continue the interrupted run's.
    """
    tensorboard = logger_init_args(config)
    if tensorboard is not None:
        require_writable(Path(tensorboard.save_dir), "run directory", "--trainer.logger.init_args.save_dir")
        root = run_root(tensorboard)
    else:
        root = Path(config.trainer.default_root_dir or os.getcwd())
        require_writable(root, "output directory", "--trainer.default_root_dir")
    data = config.data
    if data.path is None:  # a dataset to generate unless it is cached
        dataset = dataset_directory(data.root, data.env, data.episodes, data.steps, data.seed, data.image_size,
                                    data.actions, camera=data.camera)
        if not dataset.exists():
            require_writable(Path(data.root), "dataset directory", "--data.root")
    if config.ckpt_path is None:
        return
    if config.ckpt_path == "last":
        last = _last_checkpoint(root, tensorboard)
        if last is None or not last.is_file():
            print(f"--ckpt_path last: no last.ckpt under {root} yet, starting a new run", flush=True)
            config.ckpt_path = None
            return
        config.ckpt_path = str(last)
    path = Path(config.ckpt_path)
    check_resumable(path, config)
    version = version_of(path, root)
    if tensorboard is not None and tensorboard.version is None and version is not None:
        tensorboard.version = version
    print(f"Resuming from {path}", flush=True)
