"""Shared fixtures: the real configuration, shrunk (tiny dataset, few steps, CPU)."""

import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from models.resume import LAST_FILE  # noqa: E402 - after MUJOCO_GL, which MuJoCo reads on import

ROOT = Path(__file__).resolve().parents[1]

# The default `train.py` configuration, shrunk: 16 × 16 images, an 8-episode dataset, 4 steps.
TINY_TRAIN_ARGS = [
    "--data.image_size", "16",
    "--data.episodes", "8",
    "--data.steps", "6",
    "--data.seq_len", "4",
    "--data.batch_size", "4",
    "--data.val_fraction", "0.25",
    "--data.workers", "1",
    "--model.encoder_channels", "[8, 16]",
    "--model.decoder_channels", "[16, 8]",
    "--model.feature_dim", "32",
    "--model.kl_begin_step", "1",
    "--model.kl_end_step", "3",
    "--trainer.max_steps", "4",
    "--trainer.val_check_interval", "2",
    "--trainer.limit_val_batches", "1",
    "--trainer.log_every_n_steps", "1",
    "--trainer.enable_progress_bar", "false",
    "--eval_episodes", "2",
    "--decoder_refit_steps", "20",
]


def tiny_train_args(tmp: Path) -> list[str]:
    """``train.py fit`` arguments for the tiny run, writing under ``tmp``."""
    return ["fit", *TINY_TRAIN_ARGS, "--data.root", str(tmp / "data"), "--trainer.logger.init_args.save_dir", str(tmp / "runs")]


def untrained_model(env):
    """A freshly initialised small NVAE for ``env``'s images and actions, in eval mode."""
    from models import NVAE

    return NVAE(image_size=env.image_size, action_dim=len(env.action_names), encoder_channels=(8, 16),
                decoder_channels=(16, 8), feature_dim=32).eval()


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    """Run directory of a tiny `train.py fit` (4 steps), with its checkpoints and eval outputs."""
    from train import main

    tmp = tmp_path_factory.mktemp("tiny_run")
    cli = main(tiny_train_args(tmp))
    return Path(cli.trainer.log_dir)


@pytest.fixture(scope="session")
def tiny_checkpoint(tiny_run: Path) -> Path:
    """The last checkpoint of the tiny run."""
    return tiny_run / "checkpoints" / LAST_FILE
