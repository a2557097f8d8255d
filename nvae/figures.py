"""Figures for latent maps and closed-loop control; pictures only, no file I/O.

Every function returns a ``matplotlib.figure.Figure`` bound to an Agg canvas (no pyplot, so no
GUI backend and no global figure registry) or a uint8 image array; callers save them.
"""

from collections.abc import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from numpy.typing import ArrayLike
from PIL import Image, ImageDraw


def _figure(ncols: int, width: float = 5.0, height: float = 4.6) -> tuple[Figure, np.ndarray]:
    """A new Agg-backed figure with ``ncols`` side-by-side axes."""
    fig = Figure(figsize=(width * ncols, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, np.atleast_1d(fig.subplots(1, ncols))


def state_colors(states: ArrayLike, low: ArrayLike, high: ArrayLike) -> np.ndarray:
    """A smooth, one-to-one colour for every state of a box-shaped state space.

    With n = (s - low) / (high - low) ∈ [0, 1]^S: for S = 2, RGB = (n_0, n_1, 1 - (n_0 + n_1) / 2)
    (red grows along axis 0, green along axis 1, blue fades towards the far corner); for S = 1,
    RGB = (n_0, 1 - n_0, 0.5); for S = 3, RGB = n. Distinct states get distinct colours because
    (R, G) determine the state (S ≤ 2) or RGB is the state itself (S = 3).

    Arguments:
        states: ``(N, S)`` states, ``S`` in {1, 2, 3}.
        low: ``(S,)`` lower limits of the state box.
        high: ``(S,)`` upper limits.

    Returns:
        ``(N, 3)`` RGB colours in [0, 1].
    """
    low, high = np.asarray(low, float), np.asarray(high, float)
    n = np.clip((np.asarray(states, float) - low) / (high - low), 0, 1)
    if n.shape[1] == 1:
        return np.stack([n[:, 0], 1 - n[:, 0], np.full(len(n), 0.5)], axis=1)
    if n.shape[1] == 2:
        return np.stack([n[:, 0], n[:, 1], 1 - n.mean(1)], axis=1)
    if n.shape[1] == 3:
        return n
    raise ValueError(f"state_colors supports 1 to 3 state axes, got {n.shape[1]}")


def latent_map_figure(
    states: ArrayLike,
    latents: ArrayLike,
    low: ArrayLike,
    high: ArrayLike,
    state_names: Sequence[str],
    latent_axes: tuple[int, int] = (0, 1),
) -> Figure:
    """True state space (left) and latent means (right), both coloured by the true state.

    Arguments:
        states: ``(N, S)`` true states (the first two axes are drawn).
        latents: ``(N, D)`` latent means of the images of those states, ``D ≥ 2``.
        low: ``(S,)`` lower state limits, for the colours and the left panel's range.
        high: ``(S,)`` upper state limits.
        state_names: ``S`` axis names.
        latent_axes: the two latent axes drawn on the right.

    Returns:
        A two-panel figure.
    """
    states, latents = np.asarray(states), np.asarray(latents)
    colors = state_colors(states[:, :3], np.asarray(low)[:3], np.asarray(high)[:3])
    fig, (ax_true, ax_latent) = _figure(2)
    ax_true.scatter(states[:, 0], states[:, 1], c=colors, s=14)
    ax_true.set(title="true state", xlabel=state_names[0], ylabel=state_names[1], aspect="equal")
    i, j = latent_axes
    ax_latent.scatter(latents[:, i], latents[:, j], c=colors, s=14)
    ax_latent.set(title="latent mean (coloured by true state)", xlabel=f"$x_{i}$", ylabel=f"$x_{j}$",
                  aspect="equal")
    ax_latent.set_adjustable("datalim")
    ax_latent.locator_params(nbins=5)
    return fig


def trajectories_figure(
    latent_trajs: Sequence[ArrayLike],
    state_trajs: Sequence[ArrayLike],
    latent_goals: ArrayLike,
    state_goals: ArrayLike,
    low: ArrayLike,
    high: ArrayLike,
    state_names: Sequence[str],
    latent_axes: tuple[int, int] = (0, 1),
) -> Figure:
    """Closed-loop trajectories in latent space (left) and true state space (right).

    Each episode has its own colour; a circle marks its start and a star its goal (in the
    latent panel, the encoded goal image).

    Arguments:
        latent_trajs: ``E`` arrays ``(T+1, D)`` of latent means along each episode.
        state_trajs: ``E`` arrays ``(T+1, S)`` of true states.
        latent_goals: ``(E, D)`` encoded goal images.
        state_goals: ``(E, S)`` true goal states.
        low: ``(S,)`` lower state limits (right panel's range).
        high: ``(S,)`` upper state limits.
        state_names: ``S`` axis names.
        latent_axes: the two latent axes drawn on the left.

    Returns:
        A two-panel figure.
    """
    fig, (ax_latent, ax_true) = _figure(2)
    i, j = latent_axes
    panels = [
        (ax_latent, latent_trajs, np.asarray(latent_goals)[:, [i, j]], (i, j)),
        (ax_true, state_trajs, np.asarray(state_goals)[:, :2], (0, 1)),
    ]
    for ax, trajs, goals, (a, b) in panels:
        for k, (traj, goal) in enumerate(zip(trajs, goals)):
            traj, color = np.asarray(traj), f"C{k % 10}"
            ax.plot(traj[:, a], traj[:, b], "-", color=color, lw=1.2, alpha=0.8)
            ax.plot(traj[0, a], traj[0, b], "o", color=color, ms=7, mfc="none", mew=1.5)
            ax.plot(goal[0], goal[1], "*", color=color, ms=13, mec="k", mew=0.6)
    ax_latent.set(title="latent trajectory (o start, * encoded goal)", xlabel=f"$x_{i}$", ylabel=f"$x_{j}$",
                  aspect="equal")
    ax_latent.set_adjustable("datalim")
    ax_latent.locator_params(nbins=5)
    low, high = np.asarray(low), np.asarray(high)
    margin = 0.04 * (high - low)
    ax_true.set(title="true trajectory (o start, * goal)", xlabel=state_names[0], ylabel=state_names[1],
                aspect="equal", xlim=(low[0] - margin[0], high[0] + margin[0]),
                ylim=(low[1] - margin[1], high[1] + margin[1]))
    ax_true.add_patch(Rectangle(low[:2], *(high - low)[:2], fill=False, ls=":", color="0.5"))
    return fig


def errors_figure(errors: ArrayLike, dt: float, tolerance: float, unit: str = "m") -> Figure:
    """True distance to the goal over time for every episode, with the success tolerance.

    Arguments:
        errors: ``(E, T+1)`` distance ‖s_t - s_goal‖ per episode and step.
        dt: control period in seconds (x axis in seconds).
        tolerance: success threshold, drawn as a dashed line.
        unit: unit of the distance, for the axis label.

    Returns:
        A one-panel figure: thin line per episode, median in black.
    """
    errors = np.asarray(errors)
    time = np.arange(errors.shape[1]) * dt
    fig, (ax,) = _figure(1, width=6.0, height=4.0)
    ax.plot(time, errors.T, color="C0", lw=0.7, alpha=0.35)
    ax.plot(time, np.median(errors, axis=0), color="k", lw=2, label="median")
    ax.axhline(tolerance, color="C3", ls="--", label=f"tolerance {tolerance:.3g} {unit}")
    ax.set(xlabel="time [s]", ylabel=f"distance to goal [{unit}]", yscale="log",
           title=f"closed-loop distance to goal, {len(errors)} episodes")
    ax.legend()
    return fig


def rollout_frame(
    camera: np.ndarray,
    goal: np.ndarray,
    decoded: np.ndarray,
    scale: int = 4,
    labels: Sequence[str] = ("camera", "goal", "decoded x_t"),
) -> np.ndarray:
    """One animation frame: camera | goal | decoded latent, upscaled (nearest) and labelled.

    Arguments:
        camera: ``(H, W, 3)`` uint8 current camera image I_t.
        goal: ``(H, W, 3)`` uint8 goal image.
        decoded: ``(H, W, 3)`` uint8 decoding of the current latent mean x_t.
        scale: integer upscaling factor.
        labels: a caption per panel.

    Returns:
        ``(H * scale, 3 * W * scale, 3)`` uint8 frame.
    """
    strip = Image.fromarray(np.concatenate([camera, goal, decoded], axis=1))
    strip = strip.resize((strip.width * scale, strip.height * scale), Image.Resampling.NEAREST)
    draw, panel = ImageDraw.Draw(strip), camera.shape[1] * scale
    for k, label in enumerate(labels):
        draw.text((k * panel + 4, 3), label, fill=(255, 255, 255), stroke_width=2, stroke_fill=(0, 0, 0))
    return np.asarray(strip)
