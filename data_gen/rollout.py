"""Closed-loop control from pixels: one episode towards the state shown in a goal image, and
the summary of a set of episodes.

Per episode the goal image is rendered and encoded once, x_goal = E[q(x | I_goal)]; then every
step the current frame is encoded, x_t = E[q(x | I_t)], and the policy's action is applied for
one ``env.dt`` (:func:`run_episode`). The pixel controller (:class:`LatentPID`) is

    u_t = clip(Kp e_t + Ki Σ_{j≤t} e_j Δt + Kd (e_t − e_{t−1}) / Δt, −u_max, u_max),
    e_t = (x_goal − x_t) / w_x                                   (elementwise, study eq. 2)

Latent axis i drives action axis i (the NVAE's diagonal C ties them); for a model whose latent
axes are not tied to the actions, :class:`LatentPID` takes the latent axis and sign of each
action instead (``eval.control --axes matched`` matches them to the state axis that each action
drives, :func:`driven_state_axes`). Any :class:`Policy` runs in the same loop, e.g. the
true-state oracles of ``eval.oracle``.

Gains and their units. Jaques et al. (2021) use Kp = 8, Ki = 2, Kd = 0.5 on raw latents, but
a latent's scale is arbitrary (latent std 0.3-2 between runs of the same model), so raw gains
do not transfer between models. Here the error is measured in *latent workspace widths*:
w_x = 2√3 σ_x, σ_x the per-axis std of the latent means of random valid states
(:func:`latent_width`); for a latent that is an affine image of the uniformly sampled state
box, w_x is exactly the width of that image, so e_t ∈ [−1, 1] like the actions. The paper's
gains are the defaults (:data:`PAPER_GAINS`), in these units, and the rescaling for Δt is the
discretisation itself: Ki multiplies ∫e dt and Kd de/dt in seconds, so continuous-time gains
keep their meaning at the environment's Δt (0.5 s point mass and reachers, 0.1 s double reacher and fetch, 0.05 s Panda).
On the point mass this is Kp ≈ 2.3 per latent std, in the range (0.25-2 per std) that worked in
feasibility runs; a full action there moves the ball 4 cm of the 60 cm box per step, so the
unsaturated loop removes about half the error each step.

Success of an episode (:func:`summarise`): ‖s_T − s_goal‖₂ < tolerance × the largest side of
the state box (point mass: 0.05 × 0.6 m = 3 cm); the start/goal pairs are uniform random valid
states, reproducible from a seed (:func:`control_task`). ``eval.control`` writes these episodes'
metrics and figures; :func:`quick_control` is the file-free check run during training.
"""

import math
from typing import Literal, Protocol, get_args

import numpy as np
import torch
from tensordict import TensorDict
from torch import Tensor, nn

from data_gen.kinematics import end_effector_positions
from data_gen.mujoco_env import MujocoEnv
from data_gen.rendering import encode_states
from nvae.control import PIDController
from nvae.encoding import decode_latent, encode_pixels, torch_threads
from nvae.errors import UserError
from nvae.figures import rollout_frame

# which latent axis drives each action: the model's own, or matched to the actions on the validation
# episodes' true states or on their actions alone (eval.control.control_axes)
Axes = Literal["model", "matched", "actions"]
AXES = get_args(Axes)
PAPER_GAINS = {"kp": 8.0, "ki": 2.0, "kd": 0.5}  # Jaques et al. 2021, here per latent width (module doc)
WIDTH_PER_STD = 2.0 * math.sqrt(3.0)  # width of a uniform distribution in standard deviations
STEADY_STATE_FRACTION = 0.1
# An action drives a state axis of its own where it moves that axis at least this many times as
# far as any other in one step; every built-in environment clears it by 7x or more (reacher3's
# shoulder, which swings the other links, is the closest; tests/test_data_gen_rollout.py).
DRIVEN_DOMINANCE = 2.0


class Policy(Protocol):
    """What :func:`run_episode` drives the environment with: :class:`LatentPID`, or an oracle that
    reads the true state."""

    def reset(self, goal: np.ndarray, x_goal: Tensor) -> None:
        """Start an episode towards the true state ``goal`` ``(S,)``, whose image encodes to
        ``x_goal`` ``(D,)``."""

    def __call__(self, state: Tensor, x_t: Tensor) -> Tensor:
        """The action u_t ``(A,)`` from the true state ``(S,)`` and the latent mean x_t ``(D,)``
        of the current frame."""


def latent_width(model: nn.Module, env: MujocoEnv, rng: np.random.Generator, num_states: int = 256) -> Tensor:
    """Per-axis latent workspace width w_x = 2√3 σ_x, the unit of the latent error.

    σ_x is the std of the latent means of ``num_states`` random valid states (the width of an
    affine image of the uniform state box is exactly 2√3 σ_x).

    Returns:
        ``(D,)`` widths (floored at the smallest float, so a collapsed axis saturates the action
        instead of dividing by zero).
    """
    states = np.stack([env.sample_state(rng) for _ in range(num_states)])
    sigma = encode_states(model, env, states).std(0)
    return (WIDTH_PER_STD * sigma).clamp_min(torch.finfo(torch.float32).tiny)


def driven_state_axes(env: MujocoEnv, num_states: int = 8, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The state axis that each action drives, and the direction it drives it in, measured in the
    simulator.

    From each of ``num_states`` uniform random states at rest (from ``seed``), action a alone is
    held at +1 and at −1 for one step; its response R_a is the mean over the states of the central
    difference (Δs(+e_a) − Δs(−e_a)) / 2 in widths of the state box (so that a constant drift such
    as gravity cancels). Action a drives the state axis σ(a) = argmax_s |R_as|, in the direction
    sign R_aσ(a).

    Returns:
        ``(σ (A,) int, direction (A,) ±1.0)``.

    Raises:
        UserError: the actions do not drive the state axes one-to-one: an action moves no axis,
            moves another axis more than 1 / DRIVEN_DOMINANCE as far as its own, or drives the
            same axis as another action.
    """
    rng = np.random.default_rng(seed)
    width = env.state_high - env.state_low
    response = np.zeros((len(env.action_names), len(env.state_names)))
    for start in (env.sample_state(rng) for _ in range(num_states)):
        for a, sign in np.ndindex(len(env.action_names), 2):
            env.place(start)
            env.advance(np.eye(len(env.action_names), dtype=np.float32)[a] * (1 - 2 * sign))
            response[a] += (1 - 2 * sign) * (env.current_state() - start) / (2 * width * num_states)
    axes = np.abs(response).argmax(1)
    for a, name in enumerate(env.action_names):
        own, others = abs(response[a, axes[a]]), np.delete(np.abs(response[a]), axes[a])
        if own == 0 or (others.size and others.max() * DRIVEN_DOMINANCE > own):
            raise UserError(f"{type(env).__name__}: action {name!r} drives no state axis of its own (one-step "
                            f"response per state axis {np.round(response[a], 4).tolist()} in state-box widths)")
    if len(set(axes.tolist())) < len(axes):
        raise UserError(f"{type(env).__name__}: actions {list(env.action_names)} drive the state axes "
                        f"{[env.state_names[s] for s in axes]}, not one each")
    return axes, np.sign(response[np.arange(len(axes)), axes])


class LatentPID:
    """The pixel controller: PID on e_t = (x_goal − x_t) / w_x, x from the encoder, action a on
    latent axis ``axes[a]`` with sign ``signs[a]``,

        e_{t,a} = signs_a (x_goal − x_t)_{axes_a} / w_{axes_a},

    by default latent axis a with sign +1 (the NVAE's).

    Arguments:
        model: the trained model.
        pid: the PID law on the A-dimensional error.
        width: ``(D,)`` latent widths w_x (:func:`latent_width`).
        axes: ``(A,)`` latent axis of each action (default: 0 … D−1, which needs D = A).
        signs: ``(A,)`` ±1 per action (default: +1).
    """

    def __init__(self, model: nn.Module, pid: PIDController, width: Tensor, axes: Tensor | None = None,
                 signs: Tensor | None = None):
        self.model, self.pid, self.width = model, pid, width
        self.axes = torch.arange(len(width)) if axes is None else torch.as_tensor(axes, dtype=torch.long)
        self.signs = torch.ones(len(self.axes)) if signs is None else torch.as_tensor(signs, dtype=torch.float32)
        self.x_goal: Tensor | None = None

    def reset(self, goal: np.ndarray, x_goal: Tensor) -> None:
        self.x_goal = x_goal
        self.pid.reset()

    def __call__(self, state: Tensor, x_t: Tensor) -> Tensor:
        return self.pid(self.signs * ((self.x_goal - x_t) / self.width)[..., self.axes])


def run_episode(
    model: nn.Module,
    env: MujocoEnv,
    policy: Policy,
    start: np.ndarray,
    goal: np.ndarray,
    horizon: int,
    record_frames: bool = False,
) -> dict:
    """One closed-loop episode; every frame is encoded (the policy may or may not use it).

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
    goal_image = env.render_state(goal)
    x_goal = encode_pixels(model, goal_image)
    policy.reset(goal, x_goal)
    td = env.reset(TensorDict({"init_state": torch.as_tensor(start, dtype=torch.float32)}, batch_size=[]))
    states, latents, actions, frames = [], [], [], []
    for t in range(horizon + 1):
        x_t = encode_pixels(model, td["pixels"])
        states.append(td["state"].numpy())
        latents.append(x_t.numpy())
        if record_frames:
            frames.append(rollout_frame(td["pixels"].numpy(), goal_image, decode_latent(model, x_t)))
        if t == horizon:
            break
        u_t = policy(td["state"], x_t).float()
        actions.append(u_t.numpy())
        td["action"] = u_t
        td = env.step(td)["next"]
    out = {
        "states": np.stack(states),
        "latents": np.stack(latents),
        "actions": np.stack(actions).reshape(horizon, -1),
        "latent_goal": x_goal.numpy(),
    }
    if record_frames:
        out["frames"] = frames
    return out


def summarise(
    env: MujocoEnv, starts: np.ndarray, goals: np.ndarray, states: np.ndarray, tolerance_m: float
) -> tuple[dict, np.ndarray]:
    """Success rate, final / steady-state error, time inside the tolerance, per episode.

    Arguments:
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
    model: nn.Module, env: MujocoEnv, episodes: int, tolerance: float, seed: int, width_states: int = 256
) -> tuple[Tensor, list[tuple[np.ndarray, np.ndarray]], float]:
    """What a control evaluation fixes from its seed: the latent width, the start/goal pairs and
    the success radius.

    Returns:
        ``(w_x (D,), [(start (S,), goal (S,))] * episodes, tolerance × the largest side of the
        state box)``; the widths and the pairs come from independent streams of ``seed``.
    """
    width_rng, episode_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
    width = latent_width(model, env, width_rng, num_states=width_states)
    pairs = [(env.sample_state(episode_rng), env.sample_state(episode_rng)) for _ in range(episodes)]
    return width, pairs, tolerance * float(np.max(env.state_high - env.state_low))


def quick_control(
    model: nn.Module, env: MujocoEnv, episodes: int = 4, horizon: int = 30, kp: float = PAPER_GAINS["kp"],
    tolerance: float = 0.05, seed: int = 0, axes: Tensor | None = None, signs: Tensor | None = None,
) -> dict:
    """P control from pixels over a few random start/goal pairs, no files: the training-time
    check of :class:`models.callbacks.ControlLogger`. Same law, units and success criterion as
    :func:`eval.control.run_control`; ``axes`` and ``signs`` as in :class:`LatentPID`.

    Returns:
        ``{"success_rate", "final_error_median", "steady_state_error", ...}`` (see :func:`summarise`).
    """
    width, pairs, tolerance_m = control_task(model, env, episodes, tolerance, seed, width_states=64)
    policy = LatentPID(model, PIDController(kp, dt=env.dt), width, axes, signs)
    with torch_threads(1):
        states = np.stack([run_episode(model, env, policy, start, goal, horizon)["states"] for start, goal in pairs])
    summary, _ = summarise(env, np.stack([p[0] for p in pairs]), np.stack([p[1] for p in pairs]), states, tolerance_m)
    return summary
