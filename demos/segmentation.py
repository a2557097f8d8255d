"""Goal identification: a switching P law fitted piecewise to a demonstration's latents and actions.

A demonstration that visits K goals in turn under a P controller obeys, on segment k = 1 … K,

    u_t = clip(K_p (x*_k − x_t), −u_max, u_max),     τ_{k−1} ≤ t < τ_k,  τ_0 = 0, τ_K = T,

with x_t = E[q(x | I_t)] the latent of frame t and u_t the action taken at frame t.
:func:`fit_switching_p` finds the switching times τ_1 … τ_{K−1}, the latent goals x*_k and the
gain K_p, diagonal (one gain per latent axis, latent axis i with action i, as the NVAE's diagonal
C ties them) and shared by the segments (one expert, one gain). The expert's gain is known only
in its own units (action per state-box width), so K_p is fitted, in action per latent unit.

Segmentation by dynamic programming (Bellman 1961; Bai & Perron 1998 for regressions with
breaks). With the cost C(i, j) of segment [i, j) additive over segments, the best K segments of
0 … T are D_K(T), D_k(j) = min_i D_{k−1}(i) + C(i, j): exact, O(K T²) once C is known. This is
chosen over EM on a mixture of P controllers because the goals of a demonstration are visited in
turn, so the segments are contiguous: the DP searches exactly that set, finds its global
optimum, needs no initialisation and has no local optima, while EM (a mixture, or an HMM) gives
soft assignments, depends on its start and would be needed only for goals that recur or for
demonstrations too long for T².

Saturated steps. Where |u_t,i| = u_max the linear law does not hold: a saturated step says only
that K_p,i (x*_k,i − x_t,i) ≥ u_max in its direction. Each axis is fitted on its unsaturated steps
(an implied goal y_t = x_t + u_t / K_p per step), and a saturated step costs what the clipped law
misses, relu(u_max − sign(u_t) K_p (x*_k − x_t))² (zero where the law saturates too). Without
that term a switch inside a saturated run could move anywhere in it at no cost.

The gain is shared, so C(i, j) depends on it: the fit alternates (1) a DP with a free gain per
segment and axis (the RSS of a straight-line fit of u on x over the unsaturated steps: prefix
sums, no saturation term) for a first segmentation, (2) the gain pooled over the segments (the
within-segment least-squares slope), (3) a DP with that gain, the saturation term included;
(2)-(3) repeat until the switching times stop changing. Each DP is exact for its gain.

Goals near the fixed point (``near_goal``). The latent is the robot's state seen through a
nonlinear map, so one gain per axis fits the law only near one point: where the gain is off by a
factor, the implied goal y_t = x_t + u_t / K_p of a step is off by |u_t| / K_p times that factor's
error, most on the steps that move fastest. With ``near_goal = ε``, once the segments are found,
each goal is re-estimated as the mean of y_t over the segment's unsaturated steps weighted by
1 / (|u_t| + ε)², so that the steps where the law has nearly come to rest, those nearest its fixed
point, pin it. Where the segment's last action is itself at rest, ‖u_{τ_k − 1}‖_∞ < ε (a
demonstrator that held the goal before moving on), the goal is that frame's latent,
x*_k = x_{τ_k − 1}: the fixed point as the demonstration shows it, with no gain in between, whose
error of a factor on an axis that moves little in the demonstration would move the goal by
|u_t| / K_p times that factor.
"""

from dataclasses import dataclass

import numpy as np

from nvae.errors import UserError

MIN_SUPPORT = 2  # unsaturated steps per segment and latent axis that a goal is fitted on
SATURATED = 1 - 1e-4  # |u| >= this × u_max is saturated
MAX_ITERATIONS = 20


@dataclass
class SwitchingFit:
    """A switching P law fitted to one demonstration.

    Attributes:
        goals: ``(K, D)`` latent goals x*_k.
        gain: ``(D,)`` K_p, action per latent unit.
        switches: ``(K−1,)`` switching times τ_k (index of the first action of segment k+1).
        cost: the clipped law's residual sum of squares Σ_t ‖u_t − clip(K_p (x*_k − x_t))‖².
        rmse: sqrt(cost / (T D)), in action units.
        saturated: share of the action entries that were saturated.
        iterations: DP passes with the shared gain.
    """

    goals: np.ndarray
    gain: np.ndarray
    switches: np.ndarray
    cost: float
    rmse: float
    saturated: float
    iterations: int

    def actions(self, x: np.ndarray, u_max: float = 1.0) -> np.ndarray:
        """The fitted law's actions clip(K_p (x*_k − x_t)) on the latents ``(T, D)`` of the fit."""
        segment = np.searchsorted(self.switches, np.arange(len(x)), side="right")
        return np.clip(self.gain * (self.goals[segment] - x), -u_max, u_max)


def _prefix(values: np.ndarray) -> np.ndarray:
    """Cumulative sums over axis 0 with a leading zero row: S[j] − S[i] sums rows i … j−1."""
    return np.concatenate([np.zeros((1, *values.shape[1:])), np.cumsum(values, 0)])


def _segment_sums(values: np.ndarray) -> np.ndarray:
    """``(T+1, T+1, ...)``: entry [i, j] is the sum of rows i … j−1 of ``values`` (j > i)."""
    prefix = _prefix(values)
    return prefix[None, :] - prefix[:, None]


def free_gain_costs(x: np.ndarray, u: np.ndarray, valid: np.ndarray, min_support: int = MIN_SUPPORT) -> np.ndarray:
    """C(i, j), the residual sum of squares of a straight line u = a − K x fitted per axis to the
    unsaturated steps of [i, j) (an intercept only where x does not vary), summed over the axes;
    inf where a segment has fewer than ``min_support`` unsaturated steps on an axis.

    Arguments:
        x, u: ``(T, D)`` latents and actions; valid: ``(T, D)`` unsaturated.

    Returns:
        ``(T+1, T+1)`` costs (inf for j ≤ i).
    """
    w = valid.astype(np.float64)
    n, sx, su = (_segment_sums(v) for v in (w, w * x, w * u))
    sxx, sxu, suu = (_segment_sums(v) for v in (w * x * x, w * x * u, w * u * u))
    with np.errstate(divide="ignore", invalid="ignore"):
        vxx, vxu, vuu = sxx - sx * sx / n, sxu - sx * su / n, suu - su * su / n
        rss = np.where(vxx > 1e-12 * (1 + sxx), vuu - vxu * vxu / vxx, vuu)
    rss = np.where(n >= min_support, np.maximum(rss, 0.0), np.inf).sum(-1)
    return np.where(np.triu(np.ones_like(rss, dtype=bool), 1), rss, np.inf)


def shared_gain_costs(x: np.ndarray, u: np.ndarray, valid: np.ndarray, gain: np.ndarray, u_max: float,
                      min_support: int = MIN_SUPPORT) -> tuple[np.ndarray, np.ndarray]:
    """C(i, j) of the clipped law with the gain ``gain``: on the unsaturated steps,
    Σ (u_t − K (x* − x_t))² at the least-squares goal x* = mean(x_t + u_t / K); on the saturated
    ones, relu(u_max − sign(u_t) K (x* − x_t))²; summed over the axes (module doc).

    Returns:
        ``(T+1, T+1)`` costs (inf for j ≤ i, or under ``min_support`` unsaturated steps on an
        axis) and ``(T+1, T+1, D)`` the goals x*.
    """
    w = valid.astype(np.float64)
    y = x + u / gain
    n, sy, syy = (_segment_sums(v) for v in (w, w * y, w * y * y))
    with np.errstate(divide="ignore", invalid="ignore"):
        goal = sy / n
        cost = gain**2 * np.maximum(syy - sy * goal, 0.0)
    steps = len(x)
    rows, cols = np.arange(steps + 1)[:, None], np.arange(steps + 1)[None, :]
    for t in np.flatnonzero(~valid.all(1)):
        sign = np.where(valid[t], 0.0, np.sign(u[t]))
        miss = np.maximum(u_max - sign * gain * (goal - x[t]), 0.0) ** 2 * (sign != 0)
        cost += np.where(((rows <= t) & (cols > t))[..., None], np.nan_to_num(miss), 0.0)
    cost = np.where(n >= min_support, cost, np.inf).sum(-1)
    return np.where(rows < cols, cost, np.inf), goal


def optimal_segments(costs: np.ndarray, segments: int) -> tuple[np.ndarray, float]:
    """The best split of 0 … T into ``segments`` contiguous segments under the segment costs
    C(i, j) (``(T+1, T+1)``), by dynamic programming, D_k(j) = min_i D_{k−1}(i) + C(i, j).

    Returns:
        ``(boundaries (K+1,) from 0 to T, total cost)``; the cost is inf where no split has finite
        cost.
    """
    steps = len(costs) - 1
    best = np.full((segments + 1, steps + 1), np.inf)
    best[0, 0] = 0.0
    came_from = np.zeros((segments + 1, steps + 1), dtype=int)
    for k in range(1, segments + 1):
        total = best[k - 1][:, None] + costs
        came_from[k], best[k] = total.argmin(0), total.min(0)
    bounds = [steps]
    for k in range(segments, 0, -1):
        bounds.append(came_from[k, bounds[-1]])
    return np.asarray(bounds[::-1]), float(best[segments, steps])


def pooled_gain(x: np.ndarray, u: np.ndarray, valid: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """K_p per axis, shared by the segments: minus the least-squares slope of u on x within the
    segments (x and u centred per segment), over the unsaturated steps.

    Returns:
        ``(D,)`` gains.
    """
    num, den = np.zeros(x.shape[1]), np.zeros(x.shape[1])
    for i, j in zip(bounds[:-1], bounds[1:]):
        w = valid[i:j].astype(np.float64)
        count = np.maximum(w.sum(0), 1)
        dx = (x[i:j] - (w * x[i:j]).sum(0) / count) * w
        du = (u[i:j] - (w * u[i:j]).sum(0) / count) * w
        num, den = num + (dx * du).sum(0), den + (dx * dx).sum(0)
    return -num / np.maximum(den, 1e-300)


def near_goal_estimates(x: np.ndarray, u: np.ndarray, valid: np.ndarray, gain: np.ndarray, bounds: np.ndarray,
                        epsilon: float) -> np.ndarray:
    """``(K, D)`` goals: per segment [τ_{k−1}, τ_k), the latent x_{τ_k − 1} of its last step where
    that step's action is at rest, ‖u‖_∞ < ε; otherwise, per axis, the mean of y_t = x_t + u_t / K_p
    over the unsaturated steps weighted by 1 / (|u_t| + ε)² (module doc)."""
    weights = valid / (np.abs(u) + epsilon) ** 2
    implied = x + u / gain
    return np.stack([x[j - 1] if np.abs(u[j - 1]).max() < epsilon
                     else (weights[i:j] * implied[i:j]).sum(0) / weights[i:j].sum(0)
                     for i, j in zip(bounds[:-1], bounds[1:])])


def fit_switching_p(x: np.ndarray, u: np.ndarray, segments: int, u_max: float = 1.0,
                    min_support: int = MIN_SUPPORT, max_iterations: int = MAX_ITERATIONS,
                    near_goal: float | None = None) -> SwitchingFit:
    """Fit the switching P law of the module doc to one demonstration.

    Arguments:
        x: ``(T+1, D)`` or ``(T, D)`` latents x_t (a last frame without an action is dropped).
        u: ``(T, D)`` actions u_t, action i on latent axis i.
        segments: K, the number of goals.
        u_max: the actions' bound.
        min_support: unsaturated steps a segment needs per axis.
        near_goal: ε of the goals' re-estimate near the law's fixed point (module doc), in action
            units; None: the least-squares goals of the DP (the fit's ``cost`` and ``rmse`` are the
            DP's either way).

    Returns:
        The :class:`SwitchingFit`.

    Raises:
        UserError: a demonstration shorter than K × ``min_support`` steps; K larger than its
            segments can support (no split into K segments with ``min_support`` unsaturated steps
            on every axis); a latent axis that does not follow its action (fitted gain ≈ 0);
            latents and actions of other sizes.
    """
    x, u = np.asarray(x, dtype=np.float64), np.asarray(u, dtype=np.float64)
    steps = len(u)
    x = x[:steps]
    if x.shape != u.shape:
        raise UserError(f"latents {x.shape} and actions {u.shape} differ: the fit ties latent axis i to action i")
    if segments < 1:
        raise UserError(f"the number of goals must be positive, got {segments}")
    if steps < segments * min_support:
        raise UserError(f"the demonstration has {steps} actions, shorter than {segments} goals need "
                        f"({min_support} unsaturated steps each, {segments * min_support} in all)")
    valid = np.abs(u) < SATURATED * u_max
    bounds, cost = optimal_segments(free_gain_costs(x, u, valid, min_support), segments)
    if not np.isfinite(cost):
        unsaturated = int(valid.all(1).sum())
        raise UserError(f"{segments} goals are more than the demonstration's {steps} actions can support: no split "
                        f"into {segments} segments has {min_support} unsaturated steps on every latent axis in each "
                        f"({unsaturated} steps unsaturated on all axes)")
    for iteration in range(1, max_iterations + 1):
        gain = pooled_gain(x, u, valid, bounds)
        if np.any(np.abs(gain) < 1e-9):
            raise UserError(f"latent axes {np.flatnonzero(np.abs(gain) < 1e-9).tolist()} do not follow their actions "
                            "(fitted gain 0): the latent is not P-controllable along them")
        costs, goals = shared_gain_costs(x, u, valid, gain, u_max, min_support)
        new_bounds, cost = optimal_segments(costs, segments)
        done = np.array_equal(new_bounds, bounds)
        bounds = new_bounds
        if done:
            break
    goals = (np.stack([goals[i, j] for i, j in zip(bounds[:-1], bounds[1:])]) if near_goal is None
             else near_goal_estimates(x, u, valid, gain, bounds, near_goal))
    return SwitchingFit(goals=goals, gain=gain, switches=bounds[1:-1], cost=cost,
                        rmse=float(np.sqrt(cost / u.size)), saturated=float((~valid).mean()), iterations=iteration)
