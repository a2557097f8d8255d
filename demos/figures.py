"""Figures of goal identification and of latent movement primitives; pictures only, no file I/O
(callers save them)."""

from collections.abc import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle
from numpy.typing import ArrayLike


def goal_identification_figure(runs: Sequence[dict], low: ArrayLike, high: ArrayLike, radius: float,
                               state_names: Sequence[str]) -> Figure:
    """One row per demonstration: (left) its latent trajectory x_t (latent axes 0, 1) with the
    identified goals x*_k (stars) and the latents of the true goals' images (circles); (middle)
    the actions u_t and the fitted law clip(K_p (x*_k − x_t)) against the step, identified
    switching times dashed, recorded ones dotted; (right) the execution from a new start in the
    true state (axes 0, 1) with the demonstrated goals and their visiting radius.

    Arguments:
        runs: dicts with ``latents (T+1, D)``, ``actions (T, A)``, ``fit``
            (:class:`demos.segmentation.SwitchingFit`), ``goal_latents (K, D)``, ``true_goals (K, S)``,
            ``states (T'+1, S)`` of the execution and ``true_switches``.
        low, high: ``(S,)`` the state box.
        radius: the visiting radius in state units.
        state_names: ``S`` names.

    Returns:
        The figure.
    """
    fig = Figure(figsize=(15, 4.6 * len(runs)), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_2d(fig.subplots(len(runs), 3))
    low, high = np.asarray(low), np.asarray(high)
    for (ax_latent, ax_time, ax_state), run in zip(axes, runs):
        x, fit = run["latents"], run["fit"]
        ax_latent.plot(x[:, 0], x[:, 1], "-", color="0.6", lw=1)
        ax_latent.scatter(x[:, 0], x[:, 1], c=np.arange(len(x)), cmap="viridis", s=12, zorder=2)
        for k, (goal, seen) in enumerate(zip(fit.goals, run["goal_latents"])):
            ax_latent.scatter(*seen[:2], s=140, facecolors="none", edgecolors=f"C{k}", lw=2, zorder=3)
            ax_latent.scatter(*goal[:2], marker="*", s=180, color=f"C{k}", zorder=4, label=f"x*_{k + 1}")
        ax_latent.set(xlabel="latent 0", ylabel="latent 1",
                      title="demonstration latents; * identified, o true goal's image")
        ax_latent.legend(fontsize=8)
        steps = np.arange(len(run["actions"]))
        fitted = fit.actions(x[:len(steps)])
        for a in range(run["actions"].shape[1]):
            ax_time.plot(steps, run["actions"][:, a], color=f"C{a}", lw=1.5, label=f"u_{a} demonstrated")
            ax_time.plot(steps, fitted[:, a], "--", color=f"C{a}", lw=1, label=f"u_{a} fitted law")
        for tau in fit.switches:
            ax_time.axvline(tau, color="k", ls="--", lw=1)
        for tau in run["true_switches"]:
            ax_time.axvline(tau, color="r", ls=":", lw=1.5)
        ax_time.set(xlabel="step t", ylabel="action", title="switches: identified -- (black), recorded : (red)")
        ax_time.legend(fontsize=7, ncol=2)
        states = run["states"]
        ax_state.add_patch(Rectangle(low[:2], *(high - low)[:2], fill=False, color="0.5"))
        ax_state.plot(states[:, 0], states[:, 1], "-o", ms=2, color="0.3", lw=1)
        ax_state.scatter(*states[0, :2], marker="s", color="k", zorder=3, label="new start")
        for k, goal in enumerate(run["true_goals"]):
            ax_state.add_patch(Circle(goal[:2], radius, color=f"C{k}", alpha=0.35))
            ax_state.annotate(str(k + 1), goal[:2], ha="center", va="center", fontsize=11)
        ax_state.set(xlabel=state_names[0], ylabel=state_names[1], aspect="equal",
                     title="execution from pixels: true state, goals in order")
        ax_state.legend(fontsize=8)
    return fig


def primitive_paths_figure(run: dict, low: ArrayLike, high: ArrayLike, state_names: Sequence[str],
                           metrics: dict) -> Figure:
    """One row per executed primitive of one demonstration (reproduction, then each changed one):
    (left) in latent space (axes 0, 1), the demonstration's latents, the primitive's path and the
    latents executed from pixels; (right) in the true state (axes 0, 1), the demonstration and the
    execution, with a changed goal and its radius.

    Arguments:
        run: ``latents (T+1, D)`` and ``states (T+1, S)`` of the demonstration, ``paths`` (name →
            ``(T'+1, D)`` primitive path) and ``runs`` (name → episode dict with ``latents`` and
            ``states``), as :func:`demos.primitives.run_primitives` keeps them.
        low, high: ``(S,)`` the state box.
        state_names: ``S`` names.
        metrics: the run's metrics (the changed parameters, the goal radius, the scores of
            demonstration 0).

    Returns:
        The figure.
    """
    names = list(run["paths"])
    fig = Figure(figsize=(10, 4.4 * len(names)), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_2d(fig.subplots(len(names), 2))
    low, high = np.asarray(low), np.asarray(high)
    row0 = metrics["per_demo"][0]
    changed = {"goal": "goal moved", "amplitude": f"amplitude x{metrics['amplitude']:g}",
               "tempo": f"tempo x{metrics['tempo']:.3g}", "reproduction": "unchanged"}
    for (ax_latent, ax_state), name in zip(axes, names):
        path, executed = np.asarray(run["paths"][name]), run["runs"][name]
        x = run["latents"]
        ax_latent.plot(x[:, 0], x[:, 1], "-", color="0.7", lw=3, label="demonstration")
        ax_latent.plot(path[:, 0], path[:, 1], "--", color="C0", lw=1.5, label="primitive")
        ax_latent.plot(executed["latents"][:, 0], executed["latents"][:, 1], "-", color="C1", lw=1,
                       label="executed from pixels")
        scores = ", ".join(f"{space} {value:.2g}" for space, value in row0[name].items()
                           if space in ("latent", "joint", "task"))
        ax_latent.set(xlabel="latent 0", ylabel="latent 1", title=f"{changed[name]}: nMSE {scores}")
        ax_latent.legend(fontsize=8)
        states = run["states"]
        ax_state.add_patch(Rectangle(low[:2], *(high - low)[:2], fill=False, color="0.5"))
        ax_state.plot(states[:, 0], states[:, 1], "-", color="0.7", lw=3, label="demonstration")
        ax_state.plot(executed["states"][:, 0], executed["states"][:, 1], "-", color="C1", lw=1, label="executed")
        ax_state.scatter(*states[0, :2], marker="s", color="k", zorder=3, label="start")
        if name == "goal":
            goal = np.asarray(row0["goal"]["goal_state"])
            ax_state.add_patch(Circle(goal[:2], metrics["tolerance_m"], color="C2", alpha=0.4, label="new goal"))
        ax_state.set(xlabel=state_names[0], ylabel=state_names[1], aspect="equal", title="true state")
        ax_state.legend(fontsize=8)
    return fig


def synthesis_figure(runs: Sequence[dict], latents: np.ndarray, harmonics, low: ArrayLike, high: ArrayLike,
                     state_names: Sequence[str], radius: float) -> Figure:
    """Motions synthesised from motion harmonics: (left) in latent space (axes 0, 1), the
    demonstrations' latents, their mean curve, and per new pair the synthesised curve (dashed) and
    the latents executed from pixels; (right) in the true state (axes 0, 1), the demonstrations,
    and per new pair the expert's arc (wide, pale), the execution of the synthesised curve (solid)
    and P control to the goal image (dotted), with the goal's radius.

    Arguments:
        runs: dicts of :func:`demos.synthesis.run_pair` (``curve``, ``synthesised``, ``p_control``,
            ``demonstrator``, ``goal``).
        latents: ``(N, T+1, D)`` the demonstrations' latents.
        harmonics: their :class:`demos.harmonics.MotionHarmonics`.
        low, high: ``(S,)`` the state box.
        state_names: ``S`` names.
        radius: the goal radius in state units.

    Returns:
        The figure.
    """
    fig = Figure(figsize=(11, 5), layout="constrained")
    FigureCanvasAgg(fig)
    ax_latent, ax_state = fig.subplots(1, 2)
    low, high = np.asarray(low), np.asarray(high)
    for x in latents:
        ax_latent.plot(x[:, 0], x[:, 1], color="0.8", lw=0.8)
    mean = np.asarray(harmonics.mean)
    ax_latent.plot(mean[:, 0], mean[:, 1], color="k", lw=1.5, label=f"mean of {len(latents)} demonstrations")
    ax_state.add_patch(Rectangle(low[:2], *(high - low)[:2], fill=False, color="0.5"))
    for k, run in enumerate(runs):
        color = f"C{k}"
        curve, executed = np.asarray(run["curve"]), run["synthesised"]
        ax_latent.plot(curve[:, 0], curve[:, 1], "--", color=color, lw=1.5,
                       label="synthesised (dashed), executed (solid)" if k == 0 else None)
        ax_latent.plot(executed["latents"][:, 0], executed["latents"][:, 1], color=color, lw=1)
        expert, p_path = run["demonstrator"]["states"], run["p_control"]["states"]
        ax_state.plot(expert[:, 0], expert[:, 1], color=color, lw=6, alpha=0.25,
                      label="expert's arc" if k == 0 else None)
        ax_state.plot(executed["states"][:, 0], executed["states"][:, 1], color=color, lw=1.5,
                      label="harmonics, from pixels" if k == 0 else None)
        ax_state.plot(p_path[:, 0], p_path[:, 1], ":", color=color, lw=1.5,
                      label="P control, from pixels" if k == 0 else None)
        ax_state.scatter(*expert[0, :2], marker="s", color=color, zorder=3)
        ax_state.add_patch(Circle(np.asarray(run["goal"])[:2], radius, color=color, alpha=0.3))
    ax_latent.set(xlabel="latent 0", ylabel="latent 1",
                  title=f"latent space: {len(harmonics.variances)} harmonics")
    ax_latent.legend(fontsize=8)
    ax_state.set(xlabel=state_names[0], ylabel=state_names[1], aspect="equal", title="true state: new start/goal pairs")
    ax_state.legend(fontsize=8)
    return fig
