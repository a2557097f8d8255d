"""Train a latent model of MuJoCo image sequences.

    python train.py                      # NVAE on the point mass, then a short evaluation
    python train.py fit --model NVAE --data.env pointmass --trainer.max_steps 3000
    python train.py fit --config configs/nvae.yaml   # also vae.yaml, vrnn.yaml, e2c.yaml
    python train.py fit --model VRNN --model.posterior flow
    python train.py fit --help           # every option

LightningCLI conventions: ``--model`` picks a class from ``models`` (NVAE, VAE, VRNN, E2C; each takes
``--model.posterior diagonal|full|flow``), ``--data.*`` configures the
dataset, ``--trainer.*`` the Lightning Trainer. After ``fit`` the best checkpoint is evaluated
(latent map and closed-loop P control from pixels) and the paths of everything are printed.

Interrupted runs (SIGKILL included) resume where their ``last.ckpt`` was written, logging into the
same run directory so that the TensorBoard curves continue:

    python train.py fit ... --ckpt_path last          # the newest runs/nvae/version_*/checkpoints/last.ckpt
    python train.py fit ... --checkpoint.every_n_train_steps 100   # rewrite last.ckpt every 100 steps (default)
    python train.py fit ... --checkpoint.every_n_minutes 10        # or every 10 minutes of training

Multi-process training is Lightning's: ``--trainer.devices N --trainer.num_nodes M --trainer.strategy
ddp``; ``--trainer.precision bf16-mixed`` for mixed precision. Training stops on a non-finite loss or
gradient; ``--collapse.*`` tunes the posterior-collapse warning. Bad input gives a one-line
``error: ...`` and exit status 2 (``NVAE_TRACEBACK=1`` for the traceback).
"""

import importlib
import os
import re
import sys
from pathlib import Path

import torch
from lightning.pytorch.cli import LightningArgumentParser, LightningCLI
from lightning.pytorch.utilities.exceptions import MisconfigurationException

from data_gen import SequenceDataModule
from data_gen.dataset import dataset_name
from data_gen.registry import env_class
from models import CheckpointError, LatentModel, load_checkpoint
from models.guards import CollapseMonitor, NumericalGuard
from models.resume import LastCheckpoint, RNGState, newest_last_checkpoint, run_root, version_of
from nvae.errors import UserError, exit_on_user_error, fail, traceback_requested

TRAINER_DEFAULTS = {
    "max_steps": 1000,
    "max_epochs": -1,
    "val_check_interval": 250,
    "check_val_every_n_epoch": None,
    "limit_val_batches": 8,
    "log_every_n_steps": 10,
}
LOGGER_DEFAULT = {
    "class_path": "lightning.pytorch.loggers.TensorBoardLogger",
    "init_args": {"save_dir": "runs", "name": "nvae"},
}
CALLBACK_DEFAULTS = [
    {  # the best held-out negative ELBO
        "class_path": "lightning.pytorch.callbacks.ModelCheckpoint",
        "init_args": {"monitor": "val/neg_elbo", "mode": "min", "filename": "best-{step}"},
    },
    {"class_path": "models.callbacks.LatentMapLogger"},
    {"class_path": "models.callbacks.PredictionLogger"},
]


PLUGINS_DEFAULT = [{"class_path": "models.resume.AtomicCheckpointIO"}]


def env_dt(env: str) -> float:
    return env_class(env)().dt


def env_action_dim(env: str) -> int:
    return len(env_class(env).action_names)


def model_names() -> list[str]:
    """The names ``--model`` accepts: every concrete subclass of :class:`LatentModel`."""
    found, stack = set(), [LatentModel]
    while stack:
        cls = stack.pop()
        stack.extend(cls.__subclasses__())
        if cls is not LatentModel:
            found.add(cls.__name__)
    return sorted(found)


def one_line(message: str) -> str:
    """A jsonargparse error message, shortened to the line that names the problem (and the choices)."""
    link = re.search(r"Call to compute_fn of link .*? failed: (.*)", message, re.S)
    if link:
        return link.group(1)
    literal = re.search(r"Expected a typing\.Literal\[(.*?)\]\. Got value: (.*)", message)
    if literal:
        key = ".".join(k for k in re.findall(r'Parser key "([^"]+)"', message) if k != "init_args")
        return f"--{key}: {literal.group(2).strip()!r} is not a valid choice; choose one of {literal.group(1)}"
    model = re.match(r'Parser key "model"', message)
    given = re.search(r"Given value: (.*)", message)
    if model and given and re.search(r"import path|subclass of|no attribute|No module named", message, re.I):
        return f"unknown model {given.group(1).strip()!r}; valid models: {', '.join(model_names())} (--model NAME)"
    return " ".join(message.split())


class OneLineParser(LightningArgumentParser):
    """The LightningCLI parser, with one-line errors (no usage block) and exit status 2; a
    traceback with ``NVAE_TRACEBACK=1``."""

    def error(self, message: str, ex: Exception | None = None):  # noqa: D102 - jsonargparse API
        if not self.exit_on_error:  # jsonargparse parsing a nested value: keep its control flow
            return super().error(message, ex)
        if traceback_requested():
            raise UserError(message) from ex
        fail(one_line(message))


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
    if model.image_size != config.data.image_size:
        raise UserError(f"{path} was trained on {model.image_size} px images, this run's data are "
                        f"{config.data.image_size} px; resume with --data.image_size {model.image_size}")
    action_dim = env_action_dim(config.data.env)
    if model.hparams.get("action_dim", action_dim) != action_dim:
        raise UserError(f"{path} was trained with {model.hparams.action_dim} action dimensions, "
                        f"env {config.data.env!r} has {action_dim}")


def logger_init_args(config):
    """The init arguments of the TensorBoard logger of a ``fit`` namespace, or None."""
    logger = config.trainer.logger
    if isinstance(logger, list):
        logger = logger[0] if logger else None
    if logger is None or isinstance(logger, bool) or "TensorBoardLogger" not in str(logger.get("class_path")):
        return None
    return logger.init_args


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
    dataset = Path(data.root) / dataset_name(data.env, data.episodes, data.steps, data.seed, data.image_size, data.actions)
    if not dataset.exists():
        require_writable(Path(data.root), "dataset directory", "--data.root")
    if config.ckpt_path is None:
        return
    if config.ckpt_path == "last":
        last = newest_last_checkpoint(root) if tensorboard is not None else root / "checkpoints" / "last.ckpt"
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


class TrainCLI(LightningCLI):
    def add_arguments_to_parser(self, parser) -> None:
        parser.set_defaults(
            {
                "model": {"class_path": "models.NVAE"},
                "trainer.logger": LOGGER_DEFAULT,
                "trainer.callbacks": CALLBACK_DEFAULTS,
                "trainer.plugins": PLUGINS_DEFAULT,
            }
        )
        parser.link_arguments("data.image_size", "model.init_args.image_size")
        parser.link_arguments("data.env", "model.init_args.dt", compute_fn=env_dt)
        parser.link_arguments("data.env", "model.init_args.action_dim", compute_fn=env_action_dim)
        parser.add_lightning_class_args(LastCheckpoint, "checkpoint")
        parser.add_lightning_class_args(CollapseMonitor, "collapse")
        parser.add_argument("--eval_episodes", type=int, default=50, help="control episodes evaluated after fit (0: none)")

    def parse_arguments(self, parser, args) -> None:
        super().parse_arguments(parser, args)
        if self.config.get("subcommand") == "fit":
            prepare_fit(self.config.fit)

    def instantiate_classes(self) -> None:
        """Build the model, data and trainer; a constructor's rejection of its arguments (a
        ``ValueError`` or Lightning's ``MisconfigurationException``) is a one-line user error."""
        try:
            super().instantiate_classes()
        except (ValueError, MisconfigurationException) as error:
            cause = error.__cause__ if isinstance(error.__cause__, Exception) else error
            raise UserError(f"invalid arguments: {' '.join(str(cause).split())}") from error

    def after_fit(self) -> None:
        """Evaluate the best checkpoint, in one process: after multi-process training the others
        leave the process group and exit, so that rank 0 evaluates alone."""
        if self.trainer.fast_dev_run:  # a smoke test writes no checkpoint to evaluate
            return
        if torch.distributed.is_available() and torch.distributed.is_initialized():
            self.trainer.strategy.barrier("evaluation")
            torch.distributed.destroy_process_group()
        if not self.trainer.is_global_zero:
            return
        from eval.report import report_run

        report_run(self.trainer, self.config_init[self.subcommand].eval_episodes)


@exit_on_user_error
def main(args: list[str] | None = None) -> TrainCLI:
    if args is None and len(sys.argv) == 1:
        args = ["fit"]
    return TrainCLI(
        LatentModel,
        SequenceDataModule,
        subclass_mode_model=True,
        seed_everything_default=0,
        trainer_defaults={**TRAINER_DEFAULTS, "callbacks": [NumericalGuard(), RNGState()]},
        parser_class=OneLineParser,
        save_config_kwargs={"overwrite": True},
        args=args,
    )


if __name__ == "__main__":
    main()
