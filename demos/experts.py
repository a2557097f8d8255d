"""Scripted experts: the true-state oracle driven along a demonstration's path.

Both are :class:`controllers.episode.Policy` objects (``reset(goal, x_goal)``, ``policy(s_t, x_t)``)
that read only the true state s_t, so the recorder (:mod:`demos.record`) and an evaluation's
ceiling (:mod:`demos.goals`) run the same expert.

* Discrete motions (:class:`ViaPointExpert`): the oracle of :func:`controllers.oracle.make_oracle`
  (P on the state-box error for the point mass, resolved motion rate control for arms) towards
  goal g_k, k = 1 … K in turn; at frame t it moves on to g_{k+1} once the last ``hold + 1``
  frames were all within ``tolerance_m`` of g_k, or after ``max_steps`` actions towards g_k. The
  switching time τ_k is the index of the first action towards g_{k+1}; after g_K it holds g_K.
* Rhythmic motions (:class:`CurveTracker`): the oracle towards the next point of a closed
  reference curve r_t (:func:`curve_reference`), a new goal every step.
* Shaped reaches (:class:`CurveTracker` on :func:`arc_reference`): from a start to a goal along an
  arc that bulges to the left of the straight line, the family of motions whose shape
  ``demos.harmonics`` learns.
"""

import math

import numpy as np
import torch
from torch import Tensor

from controllers.episode import Policy
from data_gen.mujoco_env import MujocoEnv

CURVES = ("circle", "figure8")


def sample_via_points(env: MujocoEnv, rng: np.random.Generator, start: np.ndarray, count: int,
                      min_separation_m: float, tries: int = 1000) -> np.ndarray:
    """``count`` goals drawn uniformly in the state box, each at least ``min_separation_m`` from the
    one before it (the first from ``start``), by rejection.

    Returns:
        ``(K, S)`` float32 goals.
    """
    goals, previous = [], np.asarray(start, dtype=np.float64)
    for _ in range(count):
        for _ in range(tries):
            goal = env.sample_state(rng)
            if np.linalg.norm(goal - previous) >= min_separation_m:
                break
        goals.append(goal)
        previous = goal
    return np.stack(goals).astype(np.float32)


class ViaPointExpert:
    """The oracle ``oracle`` towards ``goals`` in turn (module doc); ``switches`` holds the switching
    times τ_1 … τ_{K−1} seen so far and ``reached`` whether each goal was within the tolerance.

    Arguments:
        oracle: a true-state policy (:func:`controllers.oracle.make_oracle`).
        goals: ``(K, S)`` via-points.
        tolerance_m: switching radius ‖s_t − g_k‖₂, in state units.
        hold: frames to stay within the radius before switching (0: switch on the first).
        max_steps: actions towards one goal before switching regardless.
    """

    def __init__(self, oracle: Policy, goals: np.ndarray, tolerance_m: float, hold: int, max_steps: int):
        self.oracle, self.goals = oracle, np.asarray(goals, dtype=np.float32)
        self.tolerance_m, self.hold, self.max_steps = tolerance_m, hold, max_steps
        self.reset()

    def reset(self, goal: np.ndarray | None = None, x_goal: Tensor | None = None) -> None:
        self.k, self.t, self.on_goal, self.inside = 0, 0, 0, 0
        self.switches: list[int] = []
        self.reached = [False] * len(self.goals)
        self.oracle.reset(self.goals[0], x_goal)

    def __call__(self, state: Tensor, x_t: Tensor | None = None) -> Tensor:
        near = float(np.linalg.norm(np.asarray(state, dtype=np.float64) - self.goals[self.k])) < self.tolerance_m
        self.inside = self.inside + 1 if near else 0
        self.reached[self.k] |= near
        if self.k < len(self.goals) - 1 and (self.inside > self.hold or self.on_goal >= self.max_steps):
            self.k, self.on_goal, self.inside = self.k + 1, 0, 0
            self.switches.append(self.t)
            self.oracle.reset(self.goals[self.k], x_goal=None)
            self.reached[self.k] |= float(np.linalg.norm(np.asarray(state) - self.goals[self.k])) < self.tolerance_m
        self.t, self.on_goal = self.t + 1, self.on_goal + 1
        return self.oracle(torch.as_tensor(state, dtype=torch.float32), x_t)


def curve_reference(kind: str, centre: np.ndarray, radii: np.ndarray, axes: tuple[int, int], rest: np.ndarray,
                    period: float, phase: float, steps: int) -> np.ndarray:
    """The reference states r_t, t = 0 … T, of a closed curve in the state axes ``axes``:

        circle:      r_t = c + (ρ_a cos φ_t, ρ_b sin φ_t)
        figure-eight: r_t = c + (ρ_a sin φ_t, ρ_b sin 2φ_t)        (a 1:2 Lissajous curve)

    with φ_t = φ_0 + 2π t / P; the other state axes stay at ``rest``.

    Arguments:
        kind: ``"circle"`` or ``"figure8"``.
        centre, radii: ``(2,)`` c and (ρ_a, ρ_b) in state units.
        axes: the two state axes (a, b) the curve moves.
        rest: ``(S,)`` the state the other axes hold.
        period: P, steps per cycle.
        phase: φ_0 in radians.
        steps: T.

    Returns:
        ``(T+1, S)`` float32 reference.
    """
    phi = phase + 2 * math.pi * np.arange(steps + 1) / period
    a, b = (np.cos(phi), np.sin(phi)) if kind == "circle" else (np.sin(phi), np.sin(2 * phi))
    reference = np.tile(np.asarray(rest, dtype=np.float64), (steps + 1, 1))
    reference[:, axes[0]] = centre[0] + radii[0] * a
    reference[:, axes[1]] = centre[1] + radii[1] * b
    return reference.astype(np.float32)


def arc_reference(start: np.ndarray, goal: np.ndarray, axes: tuple[int, int], bulge: float, move_steps: int,
                  steps: int) -> np.ndarray:
    """The reference states r_t, t = 0 … T, of a reach from ``start`` to ``goal`` along an arc in
    the state axes ``axes`` (the other axes stay at the start's):

        r_t = s + (g − s) m(u) + β ‖g − s‖ n sin(π m(u)),   u = min(t / M, 1),
        m(u) = 10u³ − 15u⁴ + 6u⁵ (minimum jerk),

    n the unit normal to the left of g − s (rotated by +90° in the two axes), β = ``bulge`` and
    M = ``move_steps``; from t = M on it holds g.

    Returns:
        ``(T+1, S)`` float32 reference.
    """
    start, goal = np.asarray(start, dtype=np.float64), np.asarray(goal, dtype=np.float64)
    u = np.minimum(np.arange(steps + 1) / move_steps, 1.0)
    m = 10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5
    axes = list(axes)
    chord = goal[axes] - start[axes]
    normal = np.array([-chord[1], chord[0]])
    reference = np.tile(start, (steps + 1, 1))
    reference[:, axes] = start[axes] + m[:, None] * chord + bulge * np.sin(np.pi * m)[:, None] * normal
    return reference.astype(np.float32)


def sample_arc(env: MujocoEnv, rng: np.random.Generator, axes: tuple[int, int], bulge: float, move_steps: int,
               steps: int, min_separation_m: float, tries: int = 1000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A start and a goal drawn uniformly in the state box, at least ``min_separation_m`` apart in
    the two axes, whose arc (:func:`arc_reference`) stays inside the box, by rejection.

    Returns:
        ``(start (S,), goal (S,), reference (T+1, S))``; the goal's other axes are the start's.

    Raises:
        RuntimeError: no such pair found in ``tries`` draws.
    """
    axes_list = list(axes)
    for _ in range(tries):
        start, goal = env.sample_state(rng), env.sample_state(rng)
        others = np.setdiff1d(np.arange(len(start)), axes_list)
        goal[others] = start[others]
        if np.linalg.norm(goal[axes_list] - start[axes_list]) < min_separation_m:
            continue
        reference = arc_reference(start, goal, axes, bulge, move_steps, steps)
        if np.all(reference >= env.state_low) and np.all(reference <= env.state_high):
            return start.astype(np.float32), goal.astype(np.float32), reference
    raise RuntimeError(f"no start and goal {min_separation_m:g} apart whose arc of bulge {bulge:g} stays in the box "
                       f"in {tries} draws")


class CurveTracker:
    """The oracle towards r_{t+1} at step t: a closed curve tracked one step ahead (module doc).

    Arguments:
        oracle: a true-state policy (:func:`controllers.oracle.make_oracle`).
        reference: ``(T+1, S)`` reference states (:func:`curve_reference`).
    """

    def __init__(self, oracle: Policy, reference: np.ndarray):
        self.oracle, self.reference = oracle, np.asarray(reference, dtype=np.float32)
        self.t = 0

    def reset(self, goal: np.ndarray | None = None, x_goal: Tensor | None = None) -> None:
        self.t = 0

    def __call__(self, state: Tensor, x_t: Tensor | None = None) -> Tensor:
        self.t += 1
        self.oracle.reset(self.reference[min(self.t, len(self.reference) - 1)], x_goal=None)
        return self.oracle(torch.as_tensor(state, dtype=torch.float32), x_t)
