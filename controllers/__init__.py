"""Controllers in the learned latent space and from the true state: the laws, the pixel controller,
the episode loop, the oracles and the matching of latent axes to actions.

Layers, from the bottom: :mod:`controllers.laws` (the PID law and resolved motion rate control, on
any error), :mod:`controllers.latent` (the PID law on latent errors in latent workspace widths, to a goal or along a path),
:mod:`controllers.axes` (which latent axis drives which action), :mod:`controllers.episode` (one
closed-loop episode under any policy, and its summary), :mod:`controllers.oracle` (the true-state
controllers). The package reads models only through ``model.encode`` / ``model.decode`` and
environments through :class:`data_gen.mujoco_env.MujocoEnv`; ``models`` (the training-time
control check), ``eval`` and ``experiments`` import it, never the other way round.
"""

from controllers.axes import AXES, Axes, Episodes, control_axes, driven_state_axes
from controllers.episode import Policy, control_from_pixels, control_task, quick_control, run_episode, summarise
from controllers.latent import PAPER_GAINS, LatentPID, LatentTracker, latent_width, latent_width_of_frames, width_of_latents
from controllers.laws import PIDController, resolved_motion_rate
from controllers.oracle import ResolvedMotionRateOracle, StatePID, make_oracle

__all__ = [
    "AXES", "Axes", "Episodes", "LatentPID", "LatentTracker", "PAPER_GAINS", "PIDController", "Policy", "ResolvedMotionRateOracle",
    "StatePID", "control_axes", "control_from_pixels", "control_task", "driven_state_axes", "latent_width",
    "latent_width_of_frames", "make_oracle", "quick_control", "resolved_motion_rate", "run_episode", "summarise",
    "width_of_latents",
]
