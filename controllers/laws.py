"""The control laws: the discrete PID law on an error e_t, and resolved motion rate control of a
kinematic chain.

They know nothing of latents or images: :mod:`controllers.latent` applies the PID law to latent
errors, :mod:`controllers.oracle` applies both to true-state errors."""

from dataclasses import dataclass, field

import torch
from torch import Tensor


@dataclass
class PIDController:
    """Discrete PID controller with a saturated output, one independent loop per axis.

    u_k = clip(Kp e_k + Ki Σ_{j≤k} e_j Δt + Kd (e_k - e_{k-1}) / Δt, -u_max, u_max),

    the rectangle-rule / backward-difference discretisation of the PID law
    u(t) = Kp e(t) + Ki ∫_0^t e dτ + Kd de/dt (Eq. 2 of *On the Limitations of Proportional
    Control from Pixels via Physical Latent Spaces*; Jaques et al. 2021 use Kp=8, Ki=2, Kd=0.5
    on raw latents). The derivative term is zero on the first step after :meth:`reset` (no previous error). P and
    PI control are this class with ``ki = kd = 0`` or ``kd = 0``. No anti-windup: the integral
    keeps accumulating while the output saturates, exactly as the equation says.

    Arguments:
        kp: proportional gain (action per error unit).
        ki: integral gain (action per error unit and second).
        kd: derivative gain (action per error unit per second).
        dt: control period Δt in seconds.
        u_max: output bound; actions are clipped to [-u_max, u_max].
    """

    kp: float
    ki: float = 0.0
    kd: float = 0.0
    dt: float = 1.0
    u_max: float = 1.0
    _integral: Tensor | None = field(default=None, init=False, repr=False)
    _prev_error: Tensor | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if min(self.kp, self.ki, self.kd) < 0:
            raise ValueError(f"gains must be non-negative, got {self.kp=}, {self.ki=}, {self.kd=}")
        if self.dt <= 0 or self.u_max <= 0:
            raise ValueError(f"dt and u_max must be positive, got {self.dt=}, {self.u_max=}")

    def reset(self) -> None:
        """Forget the integral and the previous error (call at the start of every episode)."""
        self._integral = None
        self._prev_error = None

    def __call__(self, error: Tensor) -> Tensor:
        """One control step.

        Arguments:
            error: ``(A,)`` current error e_k (one entry per controlled axis).

        Returns:
            ``(A,)`` action u_k in [-u_max, u_max].
        """
        if self._integral is None:
            self._integral = torch.zeros_like(error)
        self._integral = self._integral + error * self.dt
        previous = error if self._prev_error is None else self._prev_error
        derivative = (error - previous) / self.dt
        self._prev_error = error
        u = self.kp * error + self.ki * self._integral + self.kd * derivative
        return u.clamp(-self.u_max, self.u_max)


def resolved_motion_rate(
    jacobian: Tensor, task_velocity: Tensor, cost_gradient: Tensor, alpha: float = 1.0, damping: float = 1e-3
) -> Tensor:
    """Joint velocities of resolved motion rate control with null-space optimisation.

        θ̇ = J⁺ ẋ − α (I − J⁺ J) ∂g/∂θ          (Liégeois 1977),

    J⁺ the damped least-squares pseudo-inverse Jᵀ (J Jᵀ + λ² I)⁻¹ (λ = ``damping``; λ → 0 gives the
    Moore-Penrose J⁺, λ > 0 keeps θ̇ bounded at singular configurations such as a stretched arm).
    The second term descends a secondary cost g (e.g. distance to the middle of the joint ranges)
    without disturbing the task motion, in the null space of J.

    Arguments:
        jacobian: ``(..., M, S)`` task Jacobian J = ∂x/∂θ.
        task_velocity: ``(..., M)`` desired task-space velocity ẋ.
        cost_gradient: ``(..., S)`` ∂g/∂θ.
        alpha: step size α of the null-space term.
        damping: λ.

    Returns:
        ``(..., S)`` joint velocities θ̇.
    """
    eye_m = torch.eye(jacobian.shape[-2], dtype=jacobian.dtype, device=jacobian.device)
    eye_s = torch.eye(jacobian.shape[-1], dtype=jacobian.dtype, device=jacobian.device)
    jt = jacobian.transpose(-1, -2)
    pinv = jt @ torch.linalg.inv(jacobian @ jt + damping**2 * eye_m)
    null = eye_s - pinv @ jacobian
    return (pinv @ task_velocity[..., None] - alpha * null @ cost_gradient[..., None])[..., 0]
