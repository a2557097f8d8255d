"""What the demonstration CLIs (``demos.goals``, ``demos.primitives``, ``demos.synthesis``) share:
the checkpoint, its robot, the demonstrations it can read and the latent width, with every
refusal made before anything is written."""

import argparse
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from torch import Tensor, nn

from controllers.latent import latent_width_of_frames
from data_gen.mujoco_env import MujocoEnv
from demos.record import check_compatible, read_demonstrations
from eval.common import load_for_cli, require_env, validation_episodes
from nvae.errors import UserError


@dataclass
class Opened:
    """A checkpoint and the demonstrations to run on it."""

    model: nn.Module
    env: MujocoEnv
    data: dict  # load_dataset's TensorDict: pixels, state, action per demonstration
    truth: dict  # the sidecar, for scoring only
    width: Tensor  # (D,) latent widths w_x of the checkpoint's validation frames


def require_kind(kind: str, needs: str) -> Callable[[dict, Path], None]:
    """A ``check_kind`` for :func:`open_demonstrations` that refuses demonstrations of any kind
    but ``kind``, saying what the method ``needs`` (``"goal identification needs discrete
    ones"``) and how to record them."""
    def check(truth: dict, path: Path) -> None:
        if truth.get("kind") != kind:
            raise UserError(f"{path} holds {truth.get('kind')!r} demonstrations; {needs} "
                            f"(python -m demos.record --kind {kind})")
    return check


def open_demonstrations(args: argparse.Namespace, program: str,
                        check_kind: Callable[[dict, Path], None] | None = None) -> Opened:
    """The checkpoint ``args.checkpoint`` (on ``args.device``, robot ``args.env``), the
    demonstrations ``args.demos`` and the latent width w_x measured on the checkpoint's
    validation frames (:func:`controllers.latent.latent_width_of_frames`).

    Arguments:
        args: the CLI's arguments (``checkpoint``, ``device``, ``env``, ``demos``, ``out``).
        program: the CLI's name, for the message of a checkpoint without a robot.
        check_kind: ``check_kind(truth, path)`` raises a UserError for demonstrations of a kind
            the CLI cannot use.

    Raises:
        UserError: ``args.out`` holds files; the checkpoint has no robot to run; the
            demonstrations are of another robot, image size, Δt or camera
            (:func:`demos.record.check_compatible`) or of a kind ``check_kind`` refuses.
    """
    if args.out.exists() and any(args.out.iterdir()):
        raise UserError(f"{args.out} exists and is not empty; choose another --out")
    model, env, data_hparams = load_for_cli(args.checkpoint, args.device, args.env)
    env = require_env(env, program, args.checkpoint, data_hparams)
    data, meta, truth = read_demonstrations(args.demos)
    check_compatible(meta, model, env, data_hparams, args.demos)
    if check_kind is not None:
        check_kind(truth, args.demos)
    width = latent_width_of_frames(model, validation_episodes(env, data_hparams).pixels.flatten(0, 1).numpy())
    return Opened(model, env, data, truth, width)
