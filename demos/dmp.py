"""Dynamical movement primitives (DMPs) fitted to latent trajectories, discrete and rhythmic
(seed 000: latent trajectories encoded as DMPs; their goal, amplitude and tempo changed to make
new motions). Every latent axis is one DMP; all axes are fitted and integrated at once in torch.

Discrete DMP, the form of Hoffmann et al. (2009) of Ijspeert et al.'s (2013) system, per axis,
with K = α_z β_z and D = α_z:

    τ v̇ = K (g − y) − D v − K (g − y₀) s + K A f(s),     τ ẏ = v,     τ ṡ = −α_s s,
    f(s) = s Σ_i ψ_i(s) w_i / Σ_i ψ_i(s),                 ψ_i(s) = exp(−h_i (s − c_i)²).

It starts at y₀ at rest with s = 1 and converges to the goal g; τ is the demonstration's
duration (s(τ) = ``S_END``), the centres c_i are evenly spaced in time and h_i = 1 / (c_{i+1} −
c_i)². The forcing term is not multiplied by (g − y₀), as it is in Ijspeert et al. (2013): an
axis whose demonstration ends where it starts (g ≈ y₀, common for a via-point motion in one
axis) is still fitted, and a changed goal moves the attractor without mirroring or inflating the
learned shape. The new-motion knobs are the goal g, the amplitude A of the learned deviation from
the spring's straight path (1: the demonstration's), the start y₀ and the tempo (τ / tempo).

Rhythmic DMP (Ijspeert et al. 2013), per axis:

    τ ż = α_z (β_z (y_m − y) − z) + A f(φ),     τ ẏ = z,     φ = φ₀ + t / τ,     τ = P / 2π,
    f(φ) = Σ_i ψ_i(φ) w_i / Σ_i ψ_i(φ),          ψ_i(φ) = exp(h (cos(φ − c_i) − 1)),

c_i evenly spaced over [0, 2π). The knobs are the baseline y_m, the amplitude A (the oscillation
about y_m scales by A) and the period P (:func:`estimate_period` finds the demonstration's).

Fitting (both): the transformation system is linear, so the positions it integrates to are
affine in the weights, y(w) = y_free + M w (:func:`response_fit`); M is one rollout of the N
kernels at unit weight, and w is the ridge-regularised least-squares fit of y(w) to the
demonstration. This minimises the position error that is reported (the nMSE) rather than the
error of a target forcing term solved from ÿ and ẏ, as the original regression does: no second
differences of noisy latents are needed, and the errors of the forcing do not integrate into a
drift of the path.
Integration: semi-implicit Euler at ``substeps`` per Δt, sampled every Δt.

No DMP package is used: the one well-kept one (``movement_primitives``) has no rhythmic DMP and
works on numpy per primitive, while this is twenty lines of batched torch per form.
"""

import math
from dataclasses import dataclass, replace

import torch
from torch import Tensor

ALPHA_Z = 25.0  # spring constant; β_z = α_z / 4 makes the spring critically damped
S_END = 0.01  # canonical phase s at t = τ: α_s = −ln S_END
BASIS = 30  # kernels per discrete primitive
RHYTHMIC_BASIS = 25  # kernels per period of a rhythmic primitive
SUBSTEPS = 10  # Euler steps per Δt
PEAK_FRACTION = 0.8  # of the highest autocorrelation peak, for the period (estimate_period)
RIDGE = 1e-8  # ridge regularisation, relative to the mean diagonal of the normal equations


def response_fit(free: Tensor, responses: Tensor, y: Tensor) -> Tensor:
    """The weights ``(N, D)`` of a primitive whose positions are affine in its weights,

        y(w) = y_free + M w,

    with ``free`` ``(T+1, D)`` the rollout at w = 0 and ``responses`` M ``(T+1, N)`` the rollout
    of kernel i alone at unit weight from rest at zero (the same for every axis: the
    transformation system is linear and the kernels do not depend on the axis), fitted to ``y``
    ``(T+1, D)`` by ridge-regularised least squares, λ = ``RIDGE`` × the mean diagonal of MᵀM."""
    gram = responses.T @ responses
    ridge = RIDGE * gram.diagonal().mean().clamp_min(1e-300)
    gram = gram + ridge * torch.eye(len(gram), dtype=gram.dtype)
    return torch.linalg.solve(gram, responses.T @ (y - free))


def normalised_mse(estimate: Tensor, target: Tensor) -> float:
    """nMSE = Σ (estimate − target)² / Σ (target − mean_t target)²: the mean squared error over
    the samples ``(T, D)`` and axes, divided by the target's variance about its time mean, summed
    over axes (so an axis that hardly moves does not dominate)."""
    target = torch.as_tensor(target, dtype=torch.float64)
    estimate = torch.as_tensor(estimate, dtype=torch.float64)
    return float(((estimate - target) ** 2).sum() / ((target - target.mean(0)) ** 2).sum().clamp_min(1e-12))


@dataclass(frozen=True)
class DiscreteDMP:
    """A fitted discrete DMP, one per latent axis (module doc).

    Arguments:
        weights: ``(N, D)`` kernel weights w.
        start: ``(D,)`` y₀ of the demonstration.
        goal: ``(D,)`` g, the demonstration's last sample.
        duration: τ in seconds.
        dt: the demonstration's sampling period Δt.
        steps: the demonstration's T (samples T+1).
    """

    weights: Tensor
    start: Tensor
    goal: Tensor
    duration: float
    dt: float
    steps: int

    @property
    def alpha_s(self) -> float:
        return -math.log(S_END)

    def kernels(self, s: Tensor) -> Tensor:
        """``(..., N)`` the normalised, s-weighted kernels s ψ_i(s) / Σ ψ(s) at phases ``s``."""
        n = self.weights.shape[0]
        centres = torch.exp(-self.alpha_s * torch.linspace(0, 1, n, dtype=torch.float64))
        widths = 1.0 / torch.cat([centres[1:] - centres[:-1], centres[-1:] - centres[-2:-1]]) ** 2
        psi = torch.exp(-widths * (s[..., None] - centres) ** 2)
        return s[..., None] * psi / psi.sum(-1, keepdim=True).clamp_min(1e-300)

    def rollout(self, steps: int | None = None, *, goal: Tensor | None = None, start: Tensor | None = None,
                amplitude: float = 1.0, tempo: float = 1.0, substeps: int = SUBSTEPS) -> tuple[Tensor, Tensor]:
        """Integrate the primitive from ``start`` at rest towards ``goal``.

        Arguments:
            steps: samples after the start, every Δt (default: the demonstration's, stretched by
                1 / ``tempo``).
            goal, start: ``(D,)`` g and y₀ (default: the demonstration's).
            amplitude: A.
            tempo: the motion runs ``tempo`` times as fast (τ / tempo).
            substeps: Euler steps per Δt.

        Returns:
            ``(positions (steps+1, D), velocities (steps+1, D))`` float64.
        """
        goal = self.goal if goal is None else torch.as_tensor(goal, dtype=torch.float64)
        y0 = self.start if start is None else torch.as_tensor(start, dtype=torch.float64)
        tau = self.duration / tempo
        steps = round(self.steps / tempo) if steps is None else steps
        k, d, h = ALPHA_Z * ALPHA_Z / 4, ALPHA_Z, self.dt / substeps
        y, v, s = y0.clone(), torch.zeros_like(y0), torch.ones((), dtype=torch.float64)
        positions, velocities = [y.clone()], [v.clone()]
        for _ in range(steps):
            for _ in range(substeps):
                forcing = self.kernels(s) @ self.weights
                v = v + h * (k * (goal - y) - d * v - k * (goal - y0) * s + k * amplitude * forcing) / tau
                y = y + h * v / tau
                s = s - h * self.alpha_s * s / tau
            positions.append(y.clone())
            velocities.append(v / tau)
        return torch.stack(positions), torch.stack(velocities)


def fit_discrete_dmp(y: Tensor, dt: float, basis: int = BASIS) -> DiscreteDMP:
    """Fit a :class:`DiscreteDMP` to a trajectory ``y`` ``(T+1, D)`` sampled every ``dt``: τ = T Δt,
    y₀ = y_0, g = y_T, and w by least squares on the positions the primitive integrates to
    (:func:`response_fit`).

    Raises:
        ValueError: no more samples than kernels, or not a ``(T+1, D)`` trajectory.
    """
    y = torch.as_tensor(y, dtype=torch.float64)
    if y.dim() != 2 or len(y) <= basis:
        raise ValueError(f"a discrete DMP of {basis} kernels needs a (T+1, D) trajectory of more than {basis} "
                         f"samples, got shape {tuple(y.shape)}")
    steps = len(y) - 1
    dmp = DiscreteDMP(torch.zeros(basis, y.shape[1], dtype=torch.float64), y[0], y[-1], steps * dt, dt, steps)
    zeros = torch.zeros(basis, dtype=torch.float64)
    unit = replace(dmp, weights=torch.eye(basis, dtype=torch.float64), start=zeros, goal=zeros)
    return replace(dmp, weights=response_fit(dmp.rollout()[0], unit.rollout()[0], y))


@dataclass(frozen=True)
class RhythmicDMP:
    """A fitted rhythmic DMP, one per latent axis (module doc).

    Arguments:
        weights: ``(N, D)`` kernel weights w.
        baseline: ``(D,)`` y_m, the demonstration's mean over whole periods.
        period: P in seconds.
        start: ``(D,)`` the demonstration's first sample.
        start_velocity: ``(D,)`` its velocity there.
        dt: the demonstration's sampling period Δt.
    """

    weights: Tensor
    baseline: Tensor
    period: float
    start: Tensor
    start_velocity: Tensor
    dt: float

    def kernels(self, phi: Tensor) -> Tensor:
        """``(..., N)`` the normalised kernels ψ_i(φ) / Σ ψ(φ) at phases ``phi``."""
        n = self.weights.shape[0]
        centres = torch.arange(n, dtype=torch.float64) * 2 * math.pi / n
        psi = torch.exp(n * (torch.cos(phi[..., None] - centres) - 1))  # h = N: neighbours overlap at ψ ≈ 0.8
        return psi / psi.sum(-1, keepdim=True)

    def rollout(self, steps: int, *, baseline: Tensor | None = None, amplitude: float = 1.0,
                period: float | None = None, substeps: int = SUBSTEPS) -> tuple[Tensor, Tensor]:
        """Integrate the primitive for ``steps`` samples after the start, every Δt, from the
        demonstration's first sample and velocity mapped to the new baseline and amplitude
        (y(0) = y_m' + A (y_0 − y_m), ẏ(0) = A ẏ_0 P / P'), so that an unchanged primitive
        starts on its limit cycle.

        Arguments:
            steps: samples after the start.
            baseline: ``(D,)`` y_m (default: the demonstration's).
            amplitude: A.
            period: P in seconds (default: the demonstration's).
            substeps: Euler steps per Δt.

        Returns:
            ``(positions (steps+1, D), velocities (steps+1, D))`` float64.
        """
        baseline = self.baseline if baseline is None else torch.as_tensor(baseline, dtype=torch.float64)
        period = self.period if period is None else period
        tau, h = period / (2 * math.pi), self.dt / substeps
        y = baseline + amplitude * (self.start - self.baseline)
        z = tau * amplitude * self.start_velocity * self.period / period
        phi = torch.zeros((), dtype=torch.float64)
        positions, velocities = [y.clone()], [z / tau]
        for _ in range(steps):
            for _ in range(substeps):
                forcing = self.kernels(phi) @ self.weights
                z = z + h * (ALPHA_Z * (ALPHA_Z / 4 * (baseline - y) - z) + amplitude * forcing) / tau
                y = y + h * z / tau
                phi = phi + h / tau
            positions.append(y.clone())
            velocities.append(z / tau)
        return torch.stack(positions), torch.stack(velocities)


def estimate_period(y: Tensor, dt: float) -> float:
    """The period in seconds of an oscillating trajectory ``y`` ``(T+1, D)``: the lag of the
    first local maximum of its autocorrelation (summed over axes, about the time mean) after the
    first zero crossing that reaches ``PEAK_FRACTION`` of the highest one, refined by a parabola
    through the peak and its neighbours. Needs at least one and a half periods.

    Raises:
        ValueError: no oscillation found.
    """
    y = torch.as_tensor(y, dtype=torch.float64)
    y = y - y.mean(0)
    n = len(y)
    spectrum = torch.fft.rfft(y, n=2 * n, dim=0)
    correlation = torch.fft.irfft(spectrum * spectrum.conj(), dim=0)[:n].sum(1)
    correlation = correlation / (n - torch.arange(n, dtype=torch.float64))  # unbiased: each lag's mean product
    negative = torch.nonzero(correlation < 0).flatten()
    if len(negative) == 0:
        raise ValueError("no oscillation: the autocorrelation never goes negative")
    upper = (2 * (n - 1)) // 3 + 2  # lags up to two thirds of the span: at least 1.5 periods seen
    first = int(negative[0])
    lags = torch.arange(first + 1, upper - 1)
    if len(lags) == 0:
        raise ValueError("the trajectory is too short to show a whole period")
    values = correlation[lags]
    local = (values >= correlation[lags - 1]) & (values >= correlation[lags + 1]) & (values > 0)
    if not local.any():
        raise ValueError("no period found within the trajectory")
    # the first peak nearly as high as the highest: not a multiple of the period, which noise may raise
    peaks = lags[local]
    peak = int(peaks[correlation[peaks] >= PEAK_FRACTION * correlation[peaks].max()][0])
    left, centre, right = (float(correlation[peak + i]) for i in (-1, 0, 1))
    curvature = left - 2 * centre + right
    offset = 0.5 * (left - right) / curvature if curvature < 0 else 0.0
    return (peak + offset) * dt


def fit_rhythmic_dmp(y: Tensor, dt: float, period: float | None = None, basis: int = RHYTHMIC_BASIS) -> RhythmicDMP:
    """Fit a :class:`RhythmicDMP` to a trajectory ``y`` ``(T+1, D)`` sampled every ``dt``: P by
    :func:`estimate_period` (unless given), y_m the mean over the whole periods, the start and its
    velocity (central differences) the demonstration's, and w by least squares on the positions
    the primitive integrates to (:func:`response_fit`).

    Raises:
        ValueError: no period found, or not more than one period of samples.
    """
    y = torch.as_tensor(y, dtype=torch.float64)
    if y.dim() != 2:
        raise ValueError(f"a rhythmic DMP needs a (T+1, D) trajectory, got shape {tuple(y.shape)}")
    period = estimate_period(y, dt) if period is None else period
    cycle = round(period / dt)
    if cycle < 4 or len(y) <= cycle:
        raise ValueError(f"a rhythmic DMP needs more than one period ({period:g} s, {cycle} samples) of a "
                         f"trajectory of {len(y)} samples")
    baseline = y[:(len(y) - 1) // cycle * cycle].mean(0)
    velocity = torch.gradient(y, spacing=dt, dim=0, edge_order=2)[0][0]
    dmp = RhythmicDMP(torch.zeros(basis, y.shape[1], dtype=torch.float64), baseline, period, y[0], velocity, dt)
    zeros = torch.zeros(basis, dtype=torch.float64)
    unit = replace(dmp, weights=torch.eye(basis, dtype=torch.float64), baseline=zeros, start=zeros,
                   start_velocity=zeros)
    steps = len(y) - 1
    return replace(dmp, weights=response_fit(dmp.rollout(steps)[0], unit.rollout(steps)[0], y))
