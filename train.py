"""Train a latent model of MuJoCo image sequences.

    python train.py                      # NVAE on the point mass, then a short evaluation
    python train.py fit --model NVAE --data.env pointmass --trainer.max_steps 3000
    python train.py fit --config configs/nvae.yaml   # also vae.yaml, vrnn.yaml, e2c.yaml
    python train.py fit --model VRNN --model.posterior flow
    python train.py fit --help           # every option

``--data.env NAME`` reads that environment's settings from ``configs/envs/NAME.yaml`` first (as
the first ``--config``), so every option given here overrides them; NAME is a built-in name,
``dmc:DOMAIN`` (a dm_control suite domain, settings in ``configs/envs/dmc_DOMAIN.yaml``) or
``package.module:Class`` (your own robot, ``docs/own_robot.md``; no settings file, pass yours
with ``--config``). ``--data.path DIR`` trains on an existing dataset directory instead (format in
``data_gen.dataset``), with the settings of the environment its ``meta.json`` names, if any.

LightningCLI conventions: ``--model`` picks a class from ``models`` (NVAE, VAE, VRNN, E2C; each takes
``--model.posterior diagonal|full|flow``), ``--data.*`` configures the
dataset, ``--trainer.*`` the Lightning Trainer. After ``fit`` the best checkpoint keeps the
better of its decoder and the drawing decoder trained alongside it (``--model.drawing_frames``),
its decoder is refit on its frozen latents (``--decoder_refit_steps``, see
:mod:`models.decoder_refit`), then its transition (``--transition_refit_steps``, see
:mod:`models.transition_refit`), each kept only where it scores better on validation frames, the
checkpoint is evaluated (latent map and closed-loop P control from pixels; ``--eval_axes matched``
drives each action from the latent axis matched to it, for models without a Newtonian latent, see
``eval.control``) and the paths of everything are printed.

Interrupted runs (SIGKILL included) resume where their ``last.ckpt`` was written, logging into the
same run directory so that the TensorBoard curves continue:

    python train.py fit ... --ckpt_path last          # the newest runs/nvae/version_*/checkpoints/last.ckpt
    python train.py fit ... --checkpoint.every_n_train_steps 100   # rewrite last.ckpt every 100 steps (default)
    python train.py fit ... --checkpoint.every_n_minutes 10        # or every 10 minutes of training

Multi-process training is Lightning's: ``--trainer.devices N --trainer.num_nodes M --trainer.strategy
ddp``; bf16 mixed precision where the hardware has bf16 arithmetic (:func:`models.precision.default_precision`),
``--trainer.precision 32-true`` for fp32. Training stops on a non-finite loss or
gradient; ``--collapse.*`` tunes the posterior-collapse warning. Bad input gives a one-line
``error: ...`` and exit status 2 (``NVAE_TRACEBACK=1`` for the traceback).
"""

import re
import sys
import warnings
from pathlib import Path
from typing import Optional

import torch
from lightning.pytorch.cli import LightningArgumentParser, LightningCLI
from lightning.pytorch.utilities.exceptions import MisconfigurationException

from controllers.axes import Axes
from data_gen import SequenceDataModule
from data_gen.datamodule import DEFAULT_ENV, data_action_dim, data_dt, data_image_size
from data_gen.dataset import read_meta
from data_gen.registry import env_configs
from models import LatentModel, decoder_refit, model_classes, transition_refit
from models.axis_alignment import ActionAxesAlignment
from models.guards import CollapseMonitor, NumericalGuard
from models.precision import default_precision
from models.resume import LastCheckpoint, RNGState, prepare_fit
from nvae.errors import UserError, exit_on_user_error, fail, traceback_requested

ROOT = Path(__file__).resolve().parent
TRAINER_DEFAULTS = {
    "precision": default_precision(),
    "max_steps": 500,
    "max_epochs": -1,
    "val_check_interval": 100,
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
    {"class_path": "models.callbacks.ActionAxesLogger"},
    {  # controllability during training: P control from pixels on a few short rollouts
        "class_path": "models.callbacks.ControlLogger",
        "init_args": {"episodes": 10, "horizon_seconds": 15.0, "kp": 8.0, "tolerance": 0.05, "seed": 0},
    },
]


PLUGINS_DEFAULT = [{"class_path": "models.resume.AtomicCheckpointIO"}]

def data_option(args: list[str], key: str) -> str | None:
    """The last value of ``--data.KEY`` on a command line, else of ``data.KEY`` in its last
    ``--config`` file that sets it; None if neither does."""
    value, configs = None, []
    for i, arg in enumerate(args):
        name, equals, inline = arg.partition("=")
        given = inline if equals else (args[i + 1] if i + 1 < len(args) else "")
        if name == f"--data.{key}":
            value = given
        elif name in ("--config", "-c"):
            configs.append(given)
    if value is not None:
        return value
    import yaml

    for path in reversed(configs):
        try:
            data = (yaml.safe_load(Path(path).read_text()) or {}).get("data")
        except (OSError, yaml.YAMLError, AttributeError):
            continue  # the CLI reports an unreadable config itself
        if isinstance(data, dict) and data.get(key) is not None:
            return str(data[key])
    return None


def env_of(args: list[str]) -> str | None:
    """The environment a command line trains on: the last ``--data.env`` given (or set in its
    ``--config`` files), else that of the dataset ``--data.path`` names (None if it names none,
    or if it cannot be read: the DataModule reports that), else the default."""
    env, path = data_option(args, "env"), data_option(args, "path")
    if env is not None or path is None:
        return env or DEFAULT_ENV
    try:
        return read_meta(path).get("env")
    except UserError:
        return None


def with_env_config(args: list[str]) -> list[str]:
    """``fit`` arguments with the environment's settings files (:func:`env_configs`: a shared
    base, then its own) read first, as the first ``--config`` files, so that every option given
    on the command line or in another config file overrides them; ``--env_config`` records the
    files, joined by ``", "`` (the run prints them, and its ``config.yaml`` keeps them)."""
    if not args or args[0] != "fit":
        return args
    paths = env_configs(env_of(args[1:]))
    if not paths:
        return args
    shown = [str(path.relative_to(ROOT) if path.is_relative_to(ROOT) else path) for path in paths]
    configs = [arg for path in paths for arg in ("--config", str(path))]
    return ["fit", *configs, "--env_config", ", ".join(shown), *args[1:]]


def model_names() -> list[str]:
    """The names ``--model`` accepts: every concrete subclass of :class:`LatentModel`."""
    return sorted(cls.__name__ for cls in model_classes().values())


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
        parser.link_arguments(("data.image_size", "data.path"), "model.init_args.image_size", compute_fn=data_image_size)
        parser.link_arguments(("data.env", "data.path"), "model.init_args.dt", compute_fn=data_dt)
        parser.link_arguments(("data.env", "data.path"), "model.init_args.action_dim", compute_fn=data_action_dim)
        parser.add_lightning_class_args(LastCheckpoint, "checkpoint")
        parser.add_lightning_class_args(CollapseMonitor, "collapse")
        parser.add_lightning_class_args(ActionAxesAlignment, "align_axes")
        parser.add_argument("--eval_episodes", type=int, default=50, help="control episodes evaluated after fit (0: none)")
        parser.add_argument("--eval_horizon", type=int, default=100, help="control steps per episode evaluated after fit")
        parser.add_argument("--eval_seed", type=int, default=0,
                            help="seed of the start/goal pairs (and of the latent width's states) of the control "
                                 "evaluated after fit; the training-time check (ControlLogger) keeps its own seed")
        parser.add_argument("--eval_axes", type=Axes, default="model",
                            help="latent axis of each action in the control evaluated after fit: the model's own "
                                 "(axis i drives action i, the NVAE's), matched to the actions on the true states "
                                 "(matched) or on the actions alone (actions) of the validation episodes (VAE, VRNN, "
                                 "E2C), or the inverse of the latent's response to the actions on those episodes "
                                 "(response; see eval.control)")
        parser.add_argument("--decoder_refit_steps", type=int, default=decoder_refit.STEPS,
                            help="steps of the decoder refit on the frozen latents of the best checkpoint after fit "
                                 "(0: no refit, by either method)")
        parser.add_argument("--decoder_refit_lr", type=float, default=decoder_refit.LR,
                            help="initial Adam learning rate of the decoder refit (annealed to 0 along a half cosine)")
        parser.add_argument("--decoder_refit_batch", type=int, default=decoder_refit.BATCH_SIZE,
                            help="frames of each Adam step of the decoder refit")
        parser.add_argument("--decoder_refit_stem_hidden", type=int, default=decoder_refit.STEM_HIDDEN,
                            help="hidden width of the refit decoder's stem (0: a linear stem)")
        parser.add_argument("--decoder_refit_frames", type=int, default=decoder_refit.FRAMES,
                            help="random training frames the decoder refit fits (0: every training frame)")
        parser.add_argument("--decoder_refit_method", choices=decoder_refit.METHODS, default="descend",
                            help="descend: a convolutional decoder by Adam steps (--decoder_refit_steps, _lr, "
                                 "_stem_hidden); solve: a random-feature decoder by ridge regression in closed form "
                                 "(--decoder_refit_features)")
        parser.add_argument("--decoder_refit_features", type=int, default=decoder_refit.FEATURES,
                            help="random features of the decoder a solved refit fits (method solve)")
        parser.add_argument("--transition_refit_steps", type=int, default=transition_refit.STEPS,
                            help="steps of the transition refit on the frozen latents of the best checkpoint after "
                                 "the decoder refit, kept only if it predicts the validation frames better (0: none)")
        parser.add_argument("--transition_refit_lr", type=float, default=transition_refit.LR,
                            help="initial Adam learning rate of the transition refit (annealed to 0 along a half cosine)")
        parser.add_argument("--env_config", type=Optional[str], default=None,
                            help="the environment's settings file that train.py read first (set by train.py from "
                                 "--data.env; recorded in the run's config.yaml)")

    def parse_arguments(self, parser, args) -> None:
        super().parse_arguments(parser, args)
        if self.config.get("subcommand") == "fit":
            if self.config.fit.env_config:
                print(f"settings          {self.config.fit.env_config} (the environment's), then any other --config "
                      "and the options given", flush=True)
            prepare_fit(self.config.fit)
            check_refit_arguments(self.config.fit)
            control_logger_axes(self.config.fit)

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

        config = self.config_init[self.subcommand]
        best = self.trainer.checkpoint_callback.best_model_path
        drawing = decoder_refit.keep_drawing_decoder(best, decoder_refit.validation_frames(self.trainer.datamodule)) \
            if best else None
        if drawing is not None:
            print(f"drawing decoder   validation reconstruction gain {drawing['val_reconstruction_gain_trained']:.3f} "
                  f"(trained) vs {drawing['val_reconstruction_gain_drawing']:.3f} (drawing): kept the {drawing['kept']} "
                  "decoder")
        seed = config.seed_everything if isinstance(config.seed_everything, int) else 0
        if config.decoder_refit_steps > 0 and best:
            record = decoder_refit.refit_run(best, self.trainer.datamodule, config.decoder_refit_steps, seed=seed,
                                             device=self.trainer.strategy.root_device, precision=self.trainer.precision,
                                             lr=config.decoder_refit_lr, batch_size=config.decoder_refit_batch,
                                             stem_hidden=config.decoder_refit_stem_hidden, frames=config.decoder_refit_frames,
                                             method=config.decoder_refit_method, features=config.decoder_refit_features)
            # a record written before "kept" existed always kept the refit decoder
            refit_gain = record.get("val_reconstruction_gain_refit", record["val_reconstruction_gain_after"])
            fitted = (f"solved ({record['features']} features of width {record['bandwidth']:.3g})"
                      if record.get("method") == "solve" else f"{record['steps']} steps")
            print(f"decoder refit     {fitted}, validation reconstruction gain "
                  f"{record['val_reconstruction_gain_before']:.3f} (trained) vs {refit_gain:.3f} (refit): "
                  f"kept the {record.get('kept', 'refit')} decoder{took(record)}")
        if config.transition_refit_steps > 0 and best:
            record = transition_refit.refit_run(best, self.trainer.datamodule, config.transition_refit_steps, seed=seed,
                                                device=self.trainer.strategy.root_device, lr=config.transition_refit_lr)
            if record is not None:
                print(f"transition refit  {record['steps']} steps, validation prediction gain "
                      f"{record['val_prediction_gain_before']:.3f} (trained) vs {record['val_prediction_gain_refit']:.3f} "
                      f"(refit): kept the {record['kept']} transition{took(record)}")
        report_run(self.trainer, config.eval_episodes, config.eval_horizon, config.eval_axes, config.eval_seed)


def took(record: dict) -> str:
    """", in 42 s": the wall time of a stage after fit from its record (empty for a record
    written before stages were timed)."""
    return f", in {record['seconds']:.0f} s" if "seconds" in record else ""


def check_refit_arguments(config) -> None:
    """Reject a decoder or transition refit that would fail only after training: a learning rate
    that is not positive, a batch of no frames, a negative stem width, a negative number of frames or
    no features."""
    if config.decoder_refit_lr <= 0:
        raise UserError(f"--decoder_refit_lr must be positive, got {config.decoder_refit_lr}")
    if config.decoder_refit_batch < 1:
        raise UserError(f"--decoder_refit_batch must be >= 1, got {config.decoder_refit_batch}")
    if config.decoder_refit_stem_hidden < 0:
        raise UserError(f"--decoder_refit_stem_hidden must be >= 0, got {config.decoder_refit_stem_hidden}")
    if config.decoder_refit_frames < 0:
        raise UserError(f"--decoder_refit_frames must be >= 0 (0: every training frame), got {config.decoder_refit_frames}")
    if config.decoder_refit_features < 1:
        raise UserError(f"--decoder_refit_features must be >= 1, got {config.decoder_refit_features}")
    if config.transition_refit_lr <= 0:
        raise UserError(f"--transition_refit_lr must be positive, got {config.transition_refit_lr}")


def control_logger_axes(config) -> None:
    """Give the training-time control check (``models.callbacks.ControlLogger``) the latent axes
    of ``--eval_axes``, so that ``val/control_success`` measures the control evaluated after fit."""
    for callback in config.trainer.callbacks or []:
        if callback.class_path == "models.callbacks.ControlLogger":
            callback.init_args.axes = config.eval_axes


@exit_on_user_error
def main(args: list[str] | None = None) -> TrainCLI:
    if args is None:  # the command line, passed on as args with the environment's config added
        warnings.filterwarnings("ignore", message="LightningCLI's args parameter is intended to run from within Python")
        args = sys.argv[1:] or ["fit"]
    return TrainCLI(
        LatentModel,
        SequenceDataModule,
        subclass_mode_model=True,
        seed_everything_default=0,
        trainer_defaults={**TRAINER_DEFAULTS, "callbacks": [NumericalGuard(), RNGState()]},
        parser_class=OneLineParser,
        save_config_kwargs={"overwrite": True},
        args=with_env_config(args),
    )


if __name__ == "__main__":
    main()
