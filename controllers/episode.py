"""The closed-loop episode: a policy drives the simulator from a start state towards the state
shown in a goal image, and the summary of a set of episodes.

Per episode the goal image is rendered and encoded once, x_goal = E[q(x | I_goal)]; then every
step the current frame is encoded, x_t = E[q(x | I_t)], the policy gives u_t from the true state
and x_t, and u_t is applied for one ``env.dt`` (:func:`run_episode`). The pixel controller
(:class:`controllers.latent.LatentPID`) reads only x_t; the oracles of :mod:`controllers.oracle` read
only the true state.

Success of an episode (:func:`summarise`): ‖s_T − s_goal‖₂ < tolerance × the largest side of
the state box; the start/goal pairs are uniform random valid states, reproducible from a seed
(:func:`control_task`). ``eval.control`` writes these episodes' metrics and figures;
:func:`quick_control` is the file-free check run during training.
"""

import math
from typing import Protocol

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torch import Tensor, nn
from torchrl.envs import EnvBase

from controllers.axes import Episodes, control_axes
from controllers.latent import PAPER_GAINS, LatentPID, latent_width, latent_width_of_frames
from controllers.laws import PIDController
from data_gen.kinematics import end_effector_positions
from data_gen.mujoco_env import MujocoEnv
from nvae.encoding import decode_latent, encode_pixels, torch_threads
from nvae.figures import rollout_frame

STEADY_STATE_FRACTION = 0.1
# success radii reported beside an evaluation's own, as fractions of the state box (summarise)
TOLERANCES = (0.025, 0.05, 0.1)


class Policy(Protocol):
    """What :func:`run_episode` drives the environment with: :class:`controllers.latent.LatentPID`,
    or an oracle of :mod:`controllers.oracle` that reads the true state."""

    def reset(self, goal: np.ndarray, x_goal: Tensor) -> None:
        """Start an episode towards the true state ``goal`` ``(S,)``, whose image encodes to
        ``x_goal`` ``(D,)``."""

    def __call__(self, state: Tensor, x_t: Tensor) -> Tensor:
        """The action u_t ``(A,)`` from the true state ``(S,)`` and the latent mean x_t ``(D,)``
        of the current frame."""


def control_from_pixels(
    model: nn.Module,
    env: EnvBase,
    policy: Policy,
    goal_pixels: np.ndarray | Tensor,
    steps: int,
    *,
    reset: TensorDictBase | None = None,
    goal_state: np.ndarray | None = None,
    pixels_key: str = "pixels",
    state_key: str | None = None,
    record_frames: bool = False,
) -> dict:
    """Closed-loop control from pixels on any torchrl environment whose observation holds a uint8
    ``(H, W, 3)`` image under ``pixels_key``: x_goal = E[q(x | I_goal)] once, then for
    t = 0 … T, x_t = E[q(x | I_t)] and u_t = policy(s_t, x_t), applied by ``env.step``; it stops
    early at a step that reports ``done``.

    Arguments:
        model: trained model with ``encode`` (and ``decode`` if ``record_frames``).
        env: the environment (a torchrl ``EnvBase``), its images of the model's size.
        policy: ``reset(goal_state, x_goal)`` then ``policy(s_t, x_t) -> u_t`` (``(A,)``), see
            :class:`Policy`; s_t is None without ``state_key``.
        goal_pixels: uint8 ``(H, W, 3)`` goal image.
        steps: number of control steps T.
        reset: the TensorDict ``env.reset`` is given (e.g. an initial state), or None.
        goal_state: the goal's true state, for a policy that reads it (an oracle), or None.
        pixels_key: the observation key of the image.
        state_key: the observation key of the true state to record and give the policy, or None.
        record_frames: also return the GIF frames (camera | goal | decoded x_t).

    Returns:
        dict of numpy arrays: ``latents (T+1, D)``, ``actions (T, A)``, ``latent_goal (D,)``, and
        ``states (T+1, S)`` with ``state_key``, ``frames`` (``T+1`` uint8 images) if recorded
        (fewer than T steps where the environment reported done).
    """
    goal_pixels = np.asarray(goal_pixels)
    x_goal = encode_pixels(model, goal_pixels)
    policy.reset(goal_state, x_goal)
    td = env.reset(reset)
    latents, actions, states, frames = [], [], [], []
    for t in range(steps + 1):
        x_t, state = encode_pixels(model, td[pixels_key]), td[state_key] if state_key else None
        latents.append(x_t.numpy())
        if state_key:
            states.append(state.numpy())
        if record_frames:
            frames.append(rollout_frame(np.asarray(td[pixels_key]), goal_pixels, decode_latent(model, x_t)))
        if t == steps or (t > 0 and bool(td.get("done", torch.zeros(1, dtype=torch.bool)).any())):
            break
        u_t = policy(state, x_t).float()
        actions.append(u_t.numpy())
        td["action"] = u_t.to(env.action_spec.dtype)
        td = env.step(td)["next"]
    out = {"latents": np.stack(latents), "actions": np.stack(actions).reshape(len(actions), -1),
           "latent_goal": x_goal.numpy()}
    if state_key:
        out["states"] = np.stack(states)
    if record_frames:
        out["frames"] = frames
    return out


def run_episode(
    model: nn.Module,
    env: MujocoEnv,
    policy: Policy,
    start: np.ndarray,
    goal: np.ndarray,
    horizon: int,
    record_frames: bool = False,
) -> dict:
    """One closed-loop episode in the simulator from the state ``start`` (at rest) towards the
    state ``goal``, shown to the controller as its rendered image (:func:`control_from_pixels`;
    every frame is encoded, the policy may or may not use it).

    Arguments:
        model: trained model with ``encode`` (and ``decode`` if ``record_frames``).
        env: the simulator.
        policy: ``reset(goal, x_goal)`` then ``policy(state_t, x_t) -> u_t`` (``(A,)``), see :class:`Policy`.
        start: ``(S,)`` initial state (at rest).
        goal: ``(S,)`` goal state; the latent controller sees it only through its image.
        horizon: number of control steps T.
        record_frames: also return the GIF frames (camera | goal | decoded x_t).

    Returns:
        dict of numpy arrays: ``states (T+1, S)``, ``latents (T+1, D)``, ``actions (T, A)``,
        ``latent_goal (D,)``, and ``frames`` (``T+1`` uint8 images) if recorded.
    """
    reset = TensorDict({"init_state": torch.as_tensor(start, dtype=torch.float32)}, batch_size=[])
    return control_from_pixels(model, env, policy, env.render_state(goal), horizon, reset=reset, goal_state=goal,
                               state_key="state", record_frames=record_frames)


def summarise(
    env: MujocoEnv, starts: np.ndarray, goals: np.ndarray, states: np.ndarray, tolerance_m: float
) -> tuple[dict, np.ndarray]:
    """Success rate, final / steady-state error, time inside the tolerance, per episode.

    Beside the success rate at ``tolerance_m``, the success at each fraction f of
    :data:`TOLERANCES`, by two rules: ``success_by_tolerance``, ‖s_T − s_goal‖₂ < f × the largest
    side of the state box; and ``success_per_axis_by_tolerance``, |s_T,i − s_goal,i| < f × the
    side of axis i for every axis i (per joint, for arms: a small joint is held to its own range).

    Arguments:
        env: the environment (its state box; its kinematic chain, if any, for the end effector).
        starts, goals: ``(E, S)``.
        states: ``(E, T+1, S)`` true trajectories.
        tolerance_m: success radius in state units.

    Returns:
        The summary dict (numpy values) and the distances ``(E, T+1)`` ‖s_t − s_goal‖₂.
    """
    errors = np.linalg.norm(states - goals[:, None], axis=-1)  # (E, T+1)
    horizon = errors.shape[1] - 1
    tail = max(1, math.ceil(STEADY_STATE_FRACTION * horizon))
    final, success = errors[:, -1], errors[:, -1] < tolerance_m
    steady = errors[:, -tail:].mean(1)
    inside = (errors[:, 1:] < tolerance_m).mean(1) if horizon else np.zeros(len(errors))
    summary = {
        "success_rate": float(success.mean()),
        "final_error_mean": float(final.mean()),
        "final_error_median": float(np.median(final)),
        "final_error_p90": float(np.percentile(final, 90)),
        "steady_state_error": float(steady.mean()),
        "steady_state_steps": tail,
        "within_tolerance_pct": float(100 * inside.mean()),
        "final_bias": (states[:, -1] - goals).mean(0),
    }
    sides = np.asarray(env.state_high, dtype=np.float64) - np.asarray(env.state_low, dtype=np.float64)
    offsets = np.abs(states[:, -1] - goals)
    summary["success_by_tolerance"] = {f"{f:g}": float((final < f * sides.max()).mean()) for f in TOLERANCES}
    summary["success_per_axis_by_tolerance"] = {f"{f:g}": float((offsets < f * sides).all(1).mean())
                                                for f in TOLERANCES}
    ee_goal, ee_final = end_effector_positions(env, goals), end_effector_positions(env, states[:, -1])
    if ee_goal is not None:
        ee_error = np.linalg.norm(ee_final - ee_goal, axis=-1)
        summary.update({"ee_final_error_mean": float(ee_error.mean()), "ee_final_error_median": float(np.median(ee_error)),
                        "ee_final_error_p90": float(np.percentile(ee_error, 90))})
    summary["per_episode"] = [
        {"start": s, "goal": g, "final_state": f, "final_error": float(e), "steady_state_error": float(ss),
         "within_tolerance_pct": float(100 * w), "success": bool(ok)}
        for s, g, f, e, ss, w, ok in zip(starts, goals, states[:, -1], final, steady, inside, success)
    ]
    return summary, errors


def control_task(
    model: nn.Module, env: MujocoEnv, episodes: int, tolerance: float, seed: int, width_states: int = 256,
    width_frames: Tensor | None = None,
) -> tuple[Tensor, list[tuple[np.ndarray, np.ndarray]], float]:
    """What a control evaluation fixes from its seed: the latent width, the start/goal pairs and
    the success radius. The width is that of ``width_states`` states the simulator samples and
    renders, or, where ``width_frames`` (uint8 ``(N, H, W, 3)``) are given, that of those frames
    alone (:func:`~controllers.latent.latent_width_of_frames`); the pairs are the same either way.

    Returns:
        ``(w_x (D,), [(start (S,), goal (S,))] * episodes, tolerance × the largest side of the
        state box)``; the widths and the pairs come from independent streams of ``seed``.
    """
    width_rng, episode_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
    width = (latent_width(model, env, width_rng, num_states=width_states) if width_frames is None
             else latent_width_of_frames(model, width_frames))
    pairs = [(env.sample_state(episode_rng), env.sample_state(episode_rng)) for _ in range(episodes)]
    return width, pairs, tolerance * float(np.max(env.state_high - env.state_low))


def quick_control(
    model: nn.Module, env: MujocoEnv, episodes: int = 4, horizon: int = 30, kp: float = PAPER_GAINS["kp"],
    tolerance: float = 0.05, seed: int = 0, axes: str = "model", validation: Episodes | None = None,
) -> dict:
    """P control from pixels over a few random start/goal pairs, no files: the training-time
    check of :class:`models.callbacks.ControlLogger`. Same law, units and success criterion as
    ``eval.control``, on the mixing of :func:`controllers.axes.control_axes` for ``axes`` (and
    ``validation``, the episodes it matches on).

    Returns:
        ``{"success_rate", "final_error_median", "steady_state_error", ...}`` (see :func:`summarise`).
    """
    width, pairs, tolerance_m = control_task(model, env, episodes, tolerance, seed, width_states=64)
    mixing, _ = control_axes(model, env, axes, validation, width)
    policy = LatentPID(model, PIDController(kp, dt=env.dt), width, mixing)
    with torch_threads(1):
        states = np.stack([run_episode(model, env, policy, start, goal, horizon)["states"] for start, goal in pairs])
    summary, _ = summarise(env, np.stack([p[0] for p in pairs]), np.stack([p[1] for p in pairs]), states, tolerance_m)
    return summary
