"""Which latent axes drive which action, and in which direction: the mixing M ``(A, D)`` of the
pixel controller's error, e = M (x_goal − x) / w (:class:`controllers.latent.LatentPID`).

The NVAE's diagonal C ties latent axis i to action i (``"model"``: M = 1). Models without a
Newtonian latent (VAE, VRNN, E2C) tie no axis to an action; for them the axes are matched to the
actions, on the true states of validation frames (``"matched"``) or on their images and actions
alone (``"actions"``), by the Hungarian method on |Pearson r|: M then holds one ±1 per row. A
latent whose axes are a mixture of the actions' directions (rotated, not only reordered) is
driven through the inverse of its measured response to the actions instead (``"response"``),
also from the images and actions alone (:func:`control_axes`).
"""

from typing import Literal, NamedTuple, get_args

import numpy as np
import torch
from torch import Tensor, nn

from data_gen.mujoco_env import MujocoEnv
from nvae.encoding import encode_frames
from nvae.errors import UserError
from nvae.metrics import AxisMatch, correlation_matrix, match_axes, sample_columns

# which latent axes drive each action: the model's own, matched to the actions on the validation
# episodes' true states or on their actions alone, or the inverse of the latent's response to the
# actions (control_axes)
Axes = Literal["model", "matched", "actions", "response"]
AXES = get_args(Axes)
# An action drives a state axis of its own where it moves that axis at least this many times as
# far as any other in one step; every built-in environment clears it by 7x or more (reacher3's
# shoulder, which swings the other links, is the closest; tests/test_control_axes.py).
DRIVEN_DOMINANCE = 2.0
MATCHING_FRAMES = 4096  # at most this many validation frames, evenly spaced, are matched


class Episodes(NamedTuple):
    """Recorded episodes with their true states and actions, and where they come from.

    Attributes:
        pixels: uint8 ``(N, T+1, H, W, 3)``.
        state: ``(N, T+1, S)``.
        action: ``(N, T, A)``, action t taken between frames t and t+1.
        source: where they come from, in words.
    """

    pixels: Tensor
    state: Tensor
    action: Tensor
    source: str

    @classmethod
    def of(cls, episodes, source: str) -> "Episodes":
        """The episodes of a recording's ``{"pixels", "state", "action"}`` (e.g. a DataModule's
        ``val_episodes()``), from ``source``."""
        return cls(episodes["pixels"], episodes["state"], episodes["action"], source)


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


def selection_mixing(axes: Tensor, signs: Tensor, latent_dim: int) -> Tensor:
    """The mixing ``(A, D)`` that drives action a from latent axis ``axes[a]`` alone, with sign
    ``signs[a]``: M[a, axes[a]] = signs[a], every other entry 0."""
    axes = torch.as_tensor(axes, dtype=torch.long)
    mixing = torch.zeros(len(axes), latent_dim)
    mixing[torch.arange(len(axes)), axes] = torch.as_tensor(signs, dtype=torch.float32)
    return mixing


def dominant_axes(mixing: Tensor) -> Tensor:
    """``(A,)`` long: the latent axis that weighs most in each action's row of ``mixing``, the
    axis a selection mixing drives it from."""
    return mixing.abs().argmax(dim=1)


def control_axes(model: nn.Module, env: MujocoEnv, axes: str = "model", validation: Episodes | None = None,
                 width: Tensor | None = None) -> tuple[Tensor, dict]:
    """The mixing M ``(A, D)`` of the pixel controller's error, e = M (x_goal − x) / w, and its
    record for ``metrics.json``.

    ``"model"``: action a is driven by latent axis a with sign +1 (the NVAE's diagonal C ties
    them): M = 1; needs latent_dim = A.

    ``"matched"``: each action a drives one state axis σ(a) in the direction d_a = ±1
    (:func:`driven_state_axes`, which refuses an environment whose actions do
    not drive the state axes one-to-one). The latent means of at most :data:`MATCHING_FRAMES`
    frames of ``validation`` (evenly spaced) are correlated with their true states
    (:func:`nvae.metrics.correlation_matrix`), latent axes are assigned to the driven state axes
    by the Hungarian method on |r| (:func:`nvae.metrics.match_axes`), and action a is driven by
    the latent axis ℓ(a) matched to σ(a) with sign sign(r_ℓ(a)σ(a)) · d_a. This uses the true
    state of the validation frames (the record says so); needs latent_dim ≥ A.

    ``"actions"``: the same matching without the true state, from what a user of the robot has,
    its images and the actions it took. Each action a_t of whole validation episodes (at most
    :data:`MATCHING_FRAMES` frames) is correlated with the step of the latent means it is taken
    in, Δμ_t = μ(I_{t+1}) − μ(I_t); latent axes are assigned to actions by the Hungarian method
    on |r(Δμ_ℓ, a)|, and action a is driven by its axis ℓ(a) with sign sign(r(Δμ_ℓ(a), a)): the
    direction in which the action moves that axis. Needs latent_dim ≥ A.

    ``"response"``: from the same images and actions, the latent's response to the actions in
    widths, G ``(D, A)`` (:func:`action_response`, divided by ``width``, which it needs), is
    inverted, M = g G⁺, so that the step the actions u = Kp e are predicted to take,
    G u = Kp g (x_goal − x) / w, points at the goal on every axis at once, whichever mixture of
    the actions each latent axis follows. g, the geometric mean of G's singular values, keeps the
    loop gain of the other modes: where G = g P for a signed permutation P, M = Pᵀ, the matching
    of ``"actions"``. Needs latent_dim ≥ A.

    Returns:
        ``(M (A, D), record)``: the record has ``mode``, ``uses_true_state`` and ``per_action``
        (each action's ``latent_axis``, the dominant one of its row, and ``sign``; matched: also
        its ``state_axis``, ``direction`` and the matched correlation ``r``; actions: also ``r``;
        response: also its row of M, ``mixing``), and, matched, actions or response, the
        ``source`` and number of ``frames`` matched on and the ``method``; response also
        ``response`` (G, per action, in widths per step) and its ``condition`` number.

    Raises:
        UserError: an unknown ``axes``, a latent_dim that does not fit it, or ``"matched"``,
            ``"actions"`` or ``"response"`` without ``validation`` episodes, ``"response"``
            without ``width`` or with a response of rank < A, or ``"matched"`` with actions that
            do not drive state axes one-to-one.
    """
    names, latent_dim = list(env.action_names), model.latent_dim
    if axes not in AXES:
        raise UserError(f"unknown axes {axes!r}; valid: {', '.join(AXES)}")
    if axes == "model":
        if latent_dim != len(names):
            raise UserError(f"latent axis i drives action i: need latent_dim {latent_dim} == {len(names)} actions "
                            "(use --axes matched, actions or response, or --controller oracle)")
        record = {"mode": "model", "uses_true_state": False,
                  "per_action": [{"action": name, "latent_axis": a, "sign": 1.0} for a, name in enumerate(names)]}
        return torch.eye(latent_dim), record
    if latent_dim < len(names):
        raise UserError(f"--axes {axes} gives each of the {len(names)} actions a latent direction of its own: need "
                        f"latent_dim {latent_dim} >= {len(names)}")
    if validation is None:
        raise UserError(f"--axes {axes} needs the validation episodes of the checkpoint's dataset")
    if axes == "actions":
        perm, signs, record = action_matched_axes(model, names, validation)
        return selection_mixing(perm, signs, latent_dim), record
    if axes == "response":
        if width is None:
            raise UserError("--axes response needs the latent width, to measure the response in widths")
        return response_mixing(model, names, validation, width)
    state_axes, directions = driven_state_axes(env)
    pixels, states = validation.pixels.flatten(0, 1), validation.state.flatten(0, 1)
    chosen = sample_columns(len(pixels), MATCHING_FRAMES)
    latents = encode_frames(model, pixels[chosen].numpy(), progress="encoding validation frames")
    corr = correlation_matrix(latents, states[chosen].to(latents))[:, state_axes]  # (D, A)
    match = match_axes(corr)
    signs = match.signs * torch.as_tensor(directions, dtype=match.signs.dtype)
    per_action = [{"action": name, "state_axis": env.state_names[s], "direction": float(d), "latent_axis": int(l),
                   "r": float(corr[l, a]), "sign": float(sign)}
                  for a, (name, s, d, l, sign) in enumerate(zip(names, state_axes, directions, match.perm, signs))]
    record = {"mode": "matched", "uses_true_state": True, "source": validation.source, "frames": len(chosen),
              "method": "Hungarian matching of |Pearson r| between the latent means and the true states of the "
                        "validation frames (nvae.metrics.match_axes); each action's sign is the matched r's times "
                        "the direction the action drives its state axis (controllers.axes.driven_state_axes)",
              "per_action": per_action}
    return selection_mixing(match.perm, signs.float(), latent_dim), record


def response_mixing(model: nn.Module, names: list[str], validation: Episodes, width: Tensor) -> tuple[Tensor, dict]:
    """:func:`control_axes` for ``"response"``: M = g G⁺ of the response G = :func:`action_response`
    / w, with g the geometric mean of G's singular values."""
    response, frames = action_response(model, validation)
    scaled = response / width.to(response)[:, None]  # (D, A), widths per step per unit action
    singular = torch.linalg.svdvals(scaled)
    if singular.min() <= singular.max() * torch.finfo(scaled.dtype).eps * max(scaled.shape):
        raise UserError(f"--axes response: the latent's response to the actions on {validation.source} has rank < "
                        f"{len(names)} (singular values {singular.tolist()}): some action moves no latent direction "
                        "of its own")
    mixing = singular.log().mean().exp() * torch.linalg.pinv(scaled)  # (A, D)
    dominant = dominant_axes(mixing)
    per_action = [{"action": name, "latent_axis": int(l), "sign": float(torch.sign(row[l])), "mixing": row.tolist()}
                  for name, l, row in zip(names, dominant, mixing)]
    record = {"mode": "response", "uses_true_state": False, "source": validation.source, "frames": frames,
              "method": "least squares of the step of the latent means, mu(I_t+1) - mu(I_t), on the action taken in it "
                        "and a constant, on whole validation episodes, in latent widths (controllers.axes."
                        "action_response); the mixing is g pinv(G), g the geometric mean of G's singular values",
              "response": scaled.T.tolist(), "condition": float(singular.max() / singular.min()),
              "per_action": per_action}
    return mixing.float(), record


@torch.no_grad()
def latent_steps(model: nn.Module, validation: Episodes, max_frames: int = MATCHING_FRAMES,
                 progress: str | None = "encoding validation episodes") -> tuple[Tensor, Tensor, int]:
    """The steps of the latent means Δμ_t = μ(I_{t+1}) − μ(I_t) over whole validation episodes,
    evenly spaced (at most ``max_frames`` frames; ``progress``: the progress bar's label, None for
    none), and the action a_t taken in each.

    Returns:
        ``(Δμ (N T, D), a (N T, A), frames encoded)``.
    """
    count, length = validation.pixels.shape[:2]
    chosen = sample_columns(count, max(1, max_frames // length))  # whole episodes: the steps need both frames
    pixels = validation.pixels[chosen].flatten(0, 1).numpy()
    latents = encode_frames(model, pixels, progress=progress).reshape(len(chosen), length, -1)
    steps = (latents[:, 1:] - latents[:, :-1]).flatten(0, 1)
    return steps, validation.action[chosen].flatten(0, 1).to(steps), len(chosen) * length


def action_response(model: nn.Module, validation: Episodes, max_frames: int = MATCHING_FRAMES) -> tuple[Tensor, int]:
    """The latent's step per unit action, G ``(D, A)``, by least squares over the steps of
    :func:`latent_steps`:

        min_{G, c} Σ_t ‖μ(I_{t+1}) − μ(I_t) − G a_t − c‖²,

    the constant c taking up any drift. With actions drawn independently at each step (uniform
    random actions) G is the mean step an action causes whatever the latent's velocity was.

    Returns:
        ``(G (D, A) float64, frames encoded)``.
    """
    steps, actions, frames = latent_steps(model, validation, max_frames)
    steps, actions = steps.double(), actions.double()
    design = torch.cat([actions, torch.ones(len(actions), 1, dtype=actions.dtype)], dim=1)
    solution = torch.linalg.lstsq(design, steps).solution  # (A + 1, D)
    return solution[:-1].T, frames


def action_step_correlation(model: nn.Module, validation: Episodes, max_frames: int = MATCHING_FRAMES,
                            progress: str | None = "encoding validation episodes") -> tuple[Tensor, int]:
    """Pearson r between each latent axis's step Δμ_t = μ(I_{t+1}) − μ(I_t) and each action a_t
    taken in it (:func:`latent_steps`).

    Returns:
        ``(r (D, A), frames encoded)``.
    """
    steps, actions, frames = latent_steps(model, validation, max_frames, progress)
    return correlation_matrix(steps, actions), frames


def action_matched_axes(model: nn.Module, names: list[str], validation: Episodes) -> tuple[Tensor, Tensor, dict]:
    """:func:`control_axes` for ``"actions"``: latent axes matched to the actions on the steps of
    the latent means that the actions of whole validation episodes are taken in
    (:func:`action_step_correlation`)."""
    return actions_matching(*action_step_correlation(model, validation), names, validation.source)


def actions_matching(corr: Tensor, frames: int, names: list[str], source: str) -> tuple[Tensor, Tensor, dict]:
    """:func:`action_matched_axes` from the correlation ``corr`` ``(D, A)`` of
    :func:`action_step_correlation` on ``frames`` frames of ``source``."""
    match = match_axes(corr)
    per_action = [{"action": name, "latent_axis": int(l), "r": float(corr[l, a]), "sign": float(sign)}
                  for a, (name, l, sign) in enumerate(zip(names, match.perm, match.signs))]
    record = {"mode": "actions", "uses_true_state": False, "source": source, "frames": frames,
              "method": "Hungarian matching of |Pearson r| between each action and the step of the latent means it "
                        "is taken in, mu(I_t+1) - mu(I_t), on whole validation episodes (nvae.metrics.match_axes); "
                        "each action's sign is the matched r's",
              "per_action": per_action}
    return match.perm, match.signs.float(), record


def model_axes_agree(match: AxisMatch) -> bool:
    """Whether ``match``, the Hungarian matching of |r| (:func:`nvae.metrics.match_axes`) of the
    correlation of :func:`action_step_correlation`, pairs each action a with latent axis a, with
    a positive r."""
    return bool((match.perm == torch.arange(len(match.perm))).all() and (match.signs > 0).all())


def action_agreement(model: nn.Module, names: list[str], validation: Episodes) -> dict:
    """Whether each action a moves the latent axis that the model ties to it (axis a, ``"model"``)
    forward, measured without the true state: the axes matched to the actions
    (:func:`action_matched_axes`) are the model's own, with positive signs. Where they are not,
    P control on the model's axes pushes some axis away from its goal, and ``--axes actions``
    controls on the matched ones.

    Returns:
        The matched axes' record of :func:`action_matched_axes`, with ``agrees`` and, per action,
        ``own_r``, the r of the action with the step of its own axis a.
    """
    corr, frames = action_step_correlation(model, validation)
    _, _, record = actions_matching(corr, frames, names, validation.source)
    for a, entry in enumerate(record["per_action"]):
        entry["own_r"] = float(corr[a, a])
    record["agrees"] = model_axes_agree(match_axes(corr))
    return record
