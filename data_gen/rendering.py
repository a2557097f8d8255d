"""Images of given true states, each rendered at rest, and the latent means a model gives them."""

import numpy as np
from torch import Tensor, nn
from tqdm.auto import tqdm

from data_gen.mujoco_env import MujocoEnv
from nvae.encoding import encode_frames


def render_states(env: MujocoEnv, states: np.ndarray, progress: str | None = None) -> np.ndarray:
    """uint8 images ``(N, H, W, 3)`` of every state ``(N, S)``, each rendered at rest, with a
    progress bar over the states (on stderr) labelled ``progress`` (none if None)."""
    return np.stack([env.render_state(s) for s in tqdm(states, desc=progress, unit="state", leave=False,
                                                         disable=progress is None)])


def encode_states(model: nn.Module, env: MujocoEnv, states: np.ndarray, batch_size: int = 256) -> Tensor:
    """Render every state at rest and encode the images (see :func:`nvae.encoding.encode_frames`).

    Arguments:
        model: a trained model with ``encode``.
        env: the environment that renders the states.
        states: ``(N, S)`` states.
        batch_size: images per encoder call.

    Returns:
        ``(N, D)`` latent means, on the CPU.
    """
    return encode_frames(model, render_states(env, states), batch_size)
