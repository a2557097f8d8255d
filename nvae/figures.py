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
    """A smooth colour for every state of a box-shaped state space, one-to-one for S ≤ 3.

    With n = (s - low) / (high - low) ∈ [0, 1]^S: for S = 2, RGB = (n_0, n_1, 1 - (n_0 + n_1) / 2)
    (red grows along axis 0, green along axis 1, blue fades towards the far corner); for S = 1,
    RGB = (n_0, 1 - n_0, 0.5); for S = 3, RGB = n. Distinct states get distinct colours because
    (R, G) determine the state (S ≤ 2) or RGB is the state itself (S = 3). For S > 3 the colour
    is RGB = (n_0, n_1, mean(n_2 … n_{S-1})): still smooth, but no longer one-to-one (three
    channels cannot tell more than three axes apart), so pairwise panels carry the rest.

    Arguments:
        states: ``(N, S)`` states, any ``S ≥ 1``.
        low: ``(S,)`` lower limits of the state box.
        high: ``(S,)`` upper limits.

    Returns:
        ``(N, 3)`` RGB colours in [0, 1].
    """
    low, high = np.asarray(low, float), np.asarray(high, float)
    span = np.where(high > low, high - low, 1.0)
    n = np.clip((np.asarray(states, float) - low) / span, 0, 1)
    if n.shape[1] == 1:
        return np.stack([n[:, 0], 1 - n[:, 0], np.full(len(n), 0.5)], axis=1)
    if n.shape[1] == 2:
        return np.stack([n[:, 0], n[:, 1], 1 - n.mean(1)], axis=1)
    if n.shape[1] == 3:
        return n
    return np.stack([n[:, 0], n[:, 1], n[:, 2:].mean(1)], axis=1)


def axis_pairs(order: Sequence[int], max_pairs: int = 6) -> list[tuple[int, int]]:
    """Pairs (i, j), i before j in ``order``, for pairwise panels: all pairs of the first axes
    of ``order``, at most ``max_pairs``; a single axis is paired with itself."""
    order = list(order)
    if len(order) == 1:
        return [(order[0], order[0])]
    pairs = [(order[a], order[b]) for a in range(len(order)) for b in range(a + 1, len(order))]
    return pairs[:max_pairs]


def latent_map_figure(
    states: ArrayLike,
    latents: ArrayLike,
    low: ArrayLike,
    high: ArrayLike,
    state_names: Sequence[str],
    latent_order: Sequence[int] | None = None,
    ee_pos: ArrayLike | None = None,
    max_pairs: int = 6,
) -> Figure:
    """Latent map: the true space and the latent means, both coloured by the true state.

    One row of pairwise scatter panels per space (as the study draws 3+ dimensions): the true
    joint/state space, the end-effector space (x-y, x-z, y-z of the first end effector, leaving
    out a coordinate that never changes, such as a planar arm's height) if ``ee_pos`` is given,
    and the latent space. Two axes give one panel per row.

    Arguments:
        states: ``(N, S)`` true states.
        latents: ``(N, D)`` latent means of the images of those states.
        low: ``(S,)`` lower state limits, for the colours and the ranges.
        high: ``(S,)`` upper state limits.
        state_names: ``S`` axis names.
        latent_order: latent axes in the order to pair them (e.g. matched to true axes 0, 1, …);
            default 0 … D-1.
        ee_pos: ``(N, 3 E)`` end-effector positions, or None.
        max_pairs: at most this many panels per row.

    Returns:
        The figure.
    """
    states, latents = np.asarray(states), np.asarray(latents)
    colors = state_colors(states, low, high)
    order = list(range(latents.shape[1])) if latent_order is None else list(latent_order)
    rows = [("true state", states, axis_pairs(range(states.shape[1]), max_pairs), list(state_names))]
    if ee_pos is not None:
        ee = np.asarray(ee_pos)[:, :3]
        moving = [k for k in range(3) if np.ptp(ee[:, k]) > 1e-6]  # a planar arm's height is constant
        if moving:
            rows.append(("end effector", ee, axis_pairs(moving, max_pairs), ["ee x", "ee y", "ee z"]))
    rows.append(("latent mean", latents, axis_pairs(order, max_pairs),
                 [f"$x_{d}$" for d in range(latents.shape[1])]))
    ncols = max(len(pairs) for _, _, pairs, _ in rows)
    fig = Figure(figsize=(4.2 * ncols, 4.0 * len(rows)), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.asarray(fig.subplots(len(rows), ncols, squeeze=False))
    for r, (title, points, pairs, names) in enumerate(rows):
        for c in range(ncols):
            ax = axes[r, c]
            if c >= len(pairs):
                ax.set_axis_off()
                continue
            i, j = pairs[c]
            ys = points[:, j] if i != j else np.asarray(states)[:, 0]
            ax.scatter(points[:, i], ys, c=colors, s=10)
            ax.set(title=f"{title} ({names[i]}, {names[j] if i != j else state_names[0]})",
                   xlabel=names[i], ylabel=names[j] if i != j else state_names[0])
            ax.locator_params(nbins=5)
    return fig


def heatmap_figure(
    states: ArrayLike,
    values: dict[str, ArrayLike],
    low: ArrayLike,
    high: ArrayLike,
    state_names: Sequence[str],
    bins: int = 20,
    limits: dict[str, tuple[float, float]] | None = None,
) -> Figure:
    """Heatmaps of per-state quantities over the first two true-state axes.

    Each quantity is averaged within the cells of a ``bins`` × ``bins`` grid over axes 0 and 1
    (exactly one state per cell for a 2-D grid of that size; with more axes, the mean over the
    others). A one-axis state space gives line plots.

    Arguments:
        states: ``(N, S)`` true states.
        values: name → ``(N,)`` values (e.g. the smallest singular value of ∂I/∂x).
        low: ``(S,)`` lower state limits.
        high: ``(S,)`` upper state limits.
        state_names: ``S`` axis names.
        bins: cells per axis.
        limits: name → (vmin, vmax) of the colour scale where it should not follow the data
            (e.g. a rank, 0 … D).

    Returns:
        One panel per quantity.
    """
    states = np.asarray(states, float)
    low, high = np.asarray(low, float), np.asarray(high, float)
    fig, axes = _figure(len(values), width=4.6, height=4.0)
    for ax, (name, value) in zip(axes, values.items()):
        value = np.asarray(value, float)
        if states.shape[1] == 1:
            order = np.argsort(states[:, 0])
            ax.plot(states[order, 0], value[order])
            ax.set(title=name, xlabel=state_names[0])
            continue
        box = [[low[0], high[0]], [low[1], high[1]]]
        total, xe, ye = np.histogram2d(states[:, 0], states[:, 1], bins=bins, range=box, weights=value)
        count, _, _ = np.histogram2d(states[:, 0], states[:, 1], bins=bins, range=box)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = total / count
        vmin, vmax = (limits or {}).get(name, (None, None))
        image = ax.imshow(mean.T, origin="lower", extent=(xe[0], xe[-1], ye[0], ye[-1]), aspect="auto",
                          cmap="viridis", vmin=vmin, vmax=vmax)
        fig.colorbar(image, ax=ax, shrink=0.8)
        ax.set(title=name, xlabel=state_names[0], ylabel=state_names[1])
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

    A one-dimensional latent or state is drawn against the control step instead (the goal at
    the last step).

    Returns:
        A two-panel figure.
    """
    fig, (ax_latent, ax_true) = _figure(2)
    i, j = latent_axes
    one_latent, one_state = np.asarray(latent_goals).shape[1] == 1, np.asarray(state_goals).shape[1] == 1
    panels = [
        (ax_latent, latent_trajs, latent_goals, (0, None) if one_latent else (i, j)),
        (ax_true, state_trajs, state_goals, (0, None) if one_state else (0, 1)),
    ]
    for ax, trajs, goals, (a, b) in panels:
        for k, (traj, goal) in enumerate(zip(trajs, np.asarray(goals))):
            traj, color = np.asarray(traj), f"C{k % 10}"
            xs, ys = (np.arange(len(traj)), traj[:, a]) if b is None else (traj[:, a], traj[:, b])
            ax.plot(xs, ys, "-", color=color, lw=1.2, alpha=0.8)
            ax.plot(xs[0], ys[0], "o", color=color, ms=7, mfc="none", mew=1.5)
            ax.plot(xs[-1] if b is None else goal[a], goal[a] if b is None else goal[b], "*", color=color, ms=13,
                    mec="k", mew=0.6)
    ax_latent.set(title="latent trajectory (o start, * encoded goal)",
                  xlabel="control step" if one_latent else f"$x_{i}$", ylabel="$x_0$" if one_latent else f"$x_{j}$")
    if not one_latent:
        ax_latent.set(aspect="equal")
        ax_latent.set_adjustable("datalim")
    ax_latent.locator_params(nbins=5)
    low, high = np.asarray(low), np.asarray(high)
    margin = 0.04 * (high - low)
    ax_true.set(title="true trajectory (o start, * goal)")
    if one_state:
        ax_true.set(xlabel="control step", ylabel=state_names[0], ylim=(low[0] - margin[0], high[0] + margin[0]))
    else:
        ax_true.set(xlabel=state_names[0], ylabel=state_names[1], aspect="equal",
                    xlim=(low[0] - margin[0], high[0] + margin[0]), ylim=(low[1] - margin[1], high[1] + margin[1]))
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


def image_rows_figure(rows: dict[str, np.ndarray], title: str = "") -> Figure:
    """Rows of images side by side, one row per entry, labelled with its key (e.g. real
    held-out frames above their decodings).

    Arguments:
        rows: name → uint8 images ``(N, H, W, 3)``; shorter rows leave their last panels empty.
        title: figure title.

    Returns:
        The figure.
    """
    n = max(len(images) for images in rows.values())
    fig = Figure(figsize=(1.1 * n + 1.2, 1.2 * len(rows) + 0.4), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_2d(fig.subplots(len(rows), n, squeeze=False))
    for r, (name, images) in enumerate(rows.items()):
        for c in range(n):
            if c < len(images):
                axes[r, c].imshow(images[c])
            else:
                axes[r, c].set_axis_off()
            axes[r, c].set_xticks([])
            axes[r, c].set_yticks([])
        axes[r, 0].set_ylabel(name, fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def side_by_side_figure(images: dict[str, np.ndarray], title: str = "", width: float = 4.0,
                        columns: int | None = None) -> Figure:
    """Images side by side, one panel each, titled with its key (e.g. the latent map of each model),
    in rows of ``columns`` panels (default: one row).

    Arguments:
        images: name → uint8 image ``(H, W, 3)`` or ``(H, W, 4)``; sizes may differ.
        title: figure title.
        width: inches per panel.
        columns: panels per row (None: all in one row).

    Returns:
        The figure.
    """
    aspect = max(image.shape[0] / image.shape[1] for image in images.values())
    columns = len(images) if columns is None else max(1, min(columns, len(images)))
    rows = -(-len(images) // columns)
    fig = Figure(figsize=(width * columns, (width * aspect + 0.5) * rows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(rows, columns, squeeze=False).ravel())
    for ax in axes:
        ax.set_axis_off()
    for ax, (name, image) in zip(axes, images.items()):
        ax.imshow(image)
        ax.set_title(name, fontsize=10)
    if title:
        fig.suptitle(title, fontsize=11)
    return fig


def error_cdf_figure(curves: dict[str, ArrayLike], tolerance: float, unit: str = "m", title: str = "") -> Figure:
    """The empirical distribution of final errors: for each controller, the share of episodes
    whose final distance to the goal is at most e, against e (log scale), with the success
    tolerance. A curve to the left of another reaches the goal more closely more often.

    Arguments:
        curves: label → final errors ``(E,)`` of its episodes (all seeds pooled).
        tolerance: success threshold, drawn as a dashed line.
        unit: unit of the distance, for the axis label.
        title: figure title.

    Returns:
        A one-panel figure.
    """
    fig, (ax,) = _figure(1, width=6.0, height=4.0)
    floor = min(float(np.min(np.asarray(v, dtype=float))) for v in curves.values())
    floor = max(floor, tolerance * 1e-4)
    for k, (label, errors) in enumerate(curves.items()):
        errors = np.sort(np.maximum(np.asarray(errors, dtype=float), floor))
        share = np.arange(1, len(errors) + 1) / len(errors)
        ax.step(np.concatenate([[floor], errors]), np.concatenate([[0.0], share]), where="post", color=f"C{k}",
                lw=1.8, label=f"{label} ({len(errors)} episodes)")
    ax.axvline(tolerance, color="k", ls="--", lw=1, label=f"tolerance {tolerance:.3g} {unit}")
    ax.set(xscale="log", xlabel=f"final distance to goal [{unit}]", ylabel="share of episodes", ylim=(0, 1.02),
           title=title or "final errors")
    ax.legend(fontsize=8, loc="upper left")
    return fig
