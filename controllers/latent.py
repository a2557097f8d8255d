"""The pixel controller: the PID law on latent errors measured in latent workspace widths.

Per episode the goal image is encoded once, x_goal = E[q(x | I_goal)]; every step the current
frame is encoded, x_t = E[q(x | I_t)], and (:class:`LatentPID`)

    u_t = clip(Kp e_t + Ki Σ_{j≤t} e_j Δt + Kd (e_t − e_{t−1}) / Δt, −u_max, u_max),
    e_t = (x_goal − x_t) / w_x                                   (elementwise, study eq. 2)

Latent axis i drives action axis i (the NVAE's diagonal C ties them); for a model whose latent
axes are not tied to the actions, :class:`LatentPID` takes the mixing of latent axes that drives
each action instead (:func:`controllers.axes.control_axes`).

Gains and their units. Jaques et al. (2021) use Kp = 8, Ki = 2, Kd = 0.5 on raw latents, but
a latent's scale is arbitrary (it differs between runs of the same model), so raw gains do not
transfer between models. Here the error is measured in *latent workspace widths*:
w_x = 2√3 σ_x, σ_x the per-axis std of the latent means of random valid states
(:func:`latent_width`); for a latent that is an affine image of the uniformly sampled state
box, w_x is exactly the width of that image, so e_t ∈ [−1, 1] like the actions. The paper's
gains are the defaults (:data:`PAPER_GAINS`), in these units, and the rescaling for Δt is the
discretisation itself: Ki multiplies ∫e dt and Kd de/dt in seconds, so continuous-time gains
keep their meaning at the environment's Δt.

The width is calibrated on states that the simulator samples and renders: the controller then
has seen images of random valid states, which a robot without a simulator would have to record.
"""

import math

import numpy as np
import torch
from torch import Tensor, nn

from controllers.laws import PIDController
from data_gen.mujoco_env import MujocoEnv
from data_gen.rendering import encode_states
from nvae.encoding import encode_frames

PAPER_GAINS = {"kp": 8.0, "ki": 2.0, "kd": 0.5}  # Jaques et al. 2021, here per latent width (module doc)
WIDTH_PER_STD = 2.0 * math.sqrt(3.0)  # width of a uniform distribution in standard deviations


def width_of_latents(latents: Tensor) -> Tensor:
    """Per-axis latent workspace width w_x = 2√3 σ_x of latent means ``(N, D)``, the unit of the
    latent error (the width of an affine image of a uniform box is exactly 2√3 σ_x).

    Returns:
        ``(D,)`` widths (floored at the smallest float, so a collapsed axis saturates the action
        instead of dividing by zero).
    """
    return (WIDTH_PER_STD * latents.std(0)).clamp_min(torch.finfo(torch.float32).tiny)


def latent_width(model: nn.Module, env: MujocoEnv, rng: np.random.Generator, num_states: int = 256) -> Tensor:
    """:func:`width_of_latents` of the images of ``num_states`` random valid states that the
    simulator samples and renders.

    Returns:
        ``(D,)`` widths.
    """
    states = np.stack([env.sample_state(rng) for _ in range(num_states)])
    return width_of_latents(encode_states(model, env, states))


def latent_width_of_frames(model: nn.Module, frames: np.ndarray | Tensor) -> Tensor:
    """:func:`width_of_latents` of uint8 frames ``(N, H, W, 3)`` of the robot, e.g. its training
    frames: the width without a simulator to sample states from.

    Returns:
        ``(D,)`` widths.
    """
    return width_of_latents(encode_frames(model, frames))


class LatentPID:
    """The pixel controller: PID on the latent error in widths, x from the encoder, mixed into
    the actions by ``mixing`` M ``(A, D)``,

        e_t = M (x_goal − x_t) / w_x,

    by default M = 1, latent axis a driving action a (the NVAE's); a row with one ±1 drives an
    action from one latent axis with a sign (:func:`controllers.axes.control_axes`). A
    :class:`controllers.episode.Policy`.

    Arguments:
        model: the trained model.
        pid: the PID law on the A-dimensional error.
        width: ``(D,)`` latent widths w_x (:func:`latent_width`).
        mixing: ``(A, D)``, default the identity (which needs D = A).
    """

    def __init__(self, model: nn.Module, pid: PIDController, width: Tensor, mixing: Tensor | None = None):
        self.model, self.pid, self.width = model, pid, width
        self.mixing = torch.eye(len(width)) if mixing is None else torch.as_tensor(mixing, dtype=torch.float32)
        self.x_goal: Tensor | None = None

    def reset(self, goal: np.ndarray, x_goal: Tensor) -> None:
        self.x_goal = x_goal
        self.pid.reset()

    def __call__(self, state: Tensor, x_t: Tensor) -> Tensor:
        return self.pid(((self.x_goal - x_t) / self.width) @ self.mixing.T)


class LatentTracker:
    """Tracking of a latent reference path from pixels: the PID law on the error to the reference
    one step ahead, where the action applied at step t lands,

        e_t = (x_ref[t+1] − x_t) / w_x,     u_t = clip(Kp e_t + Kd (e_t − e_{t−1}) / Δt),

    so that Kd (e_t − e_{t−1}) / Δt = Kd (v_ref − v_t) / w_x with both velocities by backward
    differences: u = Kp (x_ref − x) + Kd (v_ref − v) in latent widths. The last reference
    sample is held once the path ends. Latent axis i drives action i. A
    :class:`controllers.episode.Policy`.

    Arguments:
        pid: the law on the error (``PIDController(kp, kd=..., dt=...)``).
        width: ``(D,)`` latent widths w_x.
        reference: ``(T+1, D)`` latent path x_ref, sampled every Δt.
    """

    def __init__(self, pid: PIDController, width: Tensor, reference: Tensor):
        self.pid, self.width = pid, width
        self.reference = torch.as_tensor(reference, dtype=torch.float32)
        self.t = 0

    def reset(self, goal: np.ndarray | None = None, x_goal: Tensor | None = None) -> None:
        self.t = 0
        self.pid.reset()

    def __call__(self, state: Tensor, x_t: Tensor) -> Tensor:
        self.t += 1
        return self.pid((self.reference[min(self.t, len(self.reference) - 1)] - x_t) / self.width)
