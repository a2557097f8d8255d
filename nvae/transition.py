"""Latent transition models: the Newtonian prior p(x_{t+1} | x_t, u_t; v_t)."""

from collections.abc import Sequence
from typing import Literal, NamedTuple

import torch
from torch import Tensor, nn
from torch.distributions import Independent

from nvae.distributions import diagonal_gaussian
from nvae.networks import mlp

TransitionMode = Literal["diagonal", "fixed", "full"]
DAMPING_PER_STEP = 0.5  # Δt·d of the default prior: its velocity halves per step without an action


def transition_inputs(x: Tensor, action: Tensor, dt: float) -> tuple[Tensor, Tensor, Tensor]:
    """The transition's inputs at t = 1 … T−1 of latents ``x`` ``(..., T+1, D)`` and their actions
    ``(..., T, A)``: x_t, v_t = (x_t − x_{t−1}) / Δt and u_t, each ``(..., T−1, ·)``, which
    predict x_{t+1} = ``x[..., 2:, :]`` (v_t needs x_{t−1}, so t starts at 1)."""
    return x[..., 1:-1, :], (x[..., 1:-1, :] - x[..., :-2, :]) / dt, action[..., 1:, :]


class Coefficients(NamedTuple):
    """A, B, C: their diagonals, each ``(..., D)``, in modes ``diagonal`` and ``fixed``; the full
    matrices ``(..., D, D)``, ``(..., D, D)``, ``(..., D, A)`` in mode ``full``."""

    A: Tensor
    B: Tensor
    C: Tensor


class NewtonianTransition(nn.Module):
    """The Newtonian VAE transition (Jaques et al. 2021, eqs. 4-6):

        v_{t+1} = v_t + Δt (A x_t + B v_t + C u_t),
        p(x_{t+1} | x_t, u_t; v_t) = N(x_t + Δt v_{t+1}, σ² I).

    ``mode="diagonal"``: [A, log(−B / d), log(C / c₀)] = f_ψ(x_t, v_t, u_t), an MLP, so B < 0
    (damping) and C > 0 (each action pushes its own latent axis forward). The output layer starts
    at zero, so training starts from the damped double integrator A = 0, B = −d, C = c₀, with d
    the ``initial_damping`` and c₀ the ``initial_gain`` (1 by default). By default d = 0.5/Δt:
    the prior's velocity then decays by 1 − Δt d = 0.5 per step whatever the robot's Δt (d = 1/Δt
    would make the velocity follow the action within one step, v_{t+1} = Δt C u_t, the motion of
    a damping-dominated robot).
    ``mode="fixed"``: A = 0, B = 0, C = 1, the paper's fixed-ABC ablation (a double integrator).
    ``mode="full"``: [A, B, C] = f_ψ(x_t, v_t, u_t) as full, unconstrained D × D, D × D and D × A
    matrices, the paper's "Full-NVAE" ablation; it starts at A = 0, B = −diag(d), C = c₀ I (padded
    or cut where D ≠ A) and has no sign constraints.
    ``acceleration_bias=True`` adds a learned constant g to the acceleration,
    v_{t+1} = v_t + Δt (A x_t + B v_t + C u_t + g), so that a constant force (gravity) has a
    latent term of its own ("latent gravity"); it starts at zero.

    Arguments:
        latent_dim: D; equal to the action size in modes ``diagonal`` and ``fixed``.
        action_dim: size of u_t.
        dt: Δt, seconds per action.
        std: the transition σ (public reproductions use 1e-3).
        hidden, layers: width and depth of f_ψ (paper: 3 × 32).
        mode: ``"diagonal"``, ``"fixed"`` or ``"full"``.
        acceleration_bias: learn the constant acceleration g.
        initial_damping: d, −B at initialisation (1/s): one value for every axis, or one per
            latent axis (B = −diag(d), for axes whose velocities decay at different rates,
            ``experiments.step_dynamics``); None: :data:`DAMPING_PER_STEP` / Δt. Unused in mode
            ``fixed``.
        initial_gain: C at initialisation, c₀ (C = c₀ in mode ``diagonal``, c₀ I in mode
            ``full``). The prior moves a latent axis by Δt² C per unit action from rest, so at a
            given σ the latent's scale in units of σ goes with Δt² c₀: c₀ = (Δt_ref / Δt)² gives
            a robot of step Δt the per-step prior of one of step Δt_ref (with d = 0.5/Δt, both
            keep half their velocity per step). Unused in mode ``fixed``.
    """

    def __init__(
        self,
        latent_dim: int,
        action_dim: int,
        dt: float,
        std: float = 1e-3,
        hidden: int = 32,
        layers: int = 3,
        mode: TransitionMode = "diagonal",
        acceleration_bias: bool = False,
        initial_damping: float | Sequence[float] | None = None,
        initial_gain: float = 1.0,
    ):
        super().__init__()
        initial_damping = DAMPING_PER_STEP / dt if initial_damping is None else initial_damping
        damping = torch.as_tensor(initial_damping, dtype=torch.float32)
        damping = damping.expand(latent_dim).clone() if damping.dim() == 0 else damping
        if damping.shape != (latent_dim,):
            raise ValueError(f"initial_damping needs one value or {latent_dim}, got {initial_damping}")
        if not bool((damping > 0).all()):
            raise ValueError(f"initial_damping must be > 0, got {initial_damping}")
        if not initial_gain > 0:
            raise ValueError(f"initial_gain must be > 0, got {initial_gain}")
        if mode not in ("diagonal", "fixed", "full"):
            raise ValueError(f"unknown transition mode {mode!r}; choose 'diagonal', 'fixed' or 'full'")
        if mode != "full" and latent_dim != action_dim:
            raise ValueError(f"a diagonal C needs latent_dim == action_dim, got {latent_dim} and {action_dim}")
        self.dt, self.std, self.mode, self.initial_gain = dt, std, mode, initial_gain
        self.latent_dim, self.action_dim = latent_dim, action_dim
        self.register_buffer("damping", damping, persistent=False)  # d per axis, rebuilt from the hyper-parameters
        outputs = {"diagonal": 3 * latent_dim, "full": latent_dim * (2 * latent_dim + action_dim)}
        if mode in outputs:
            self.f = mlp(2 * latent_dim + action_dim, outputs[mode], hidden, layers)
            nn.init.zeros_(self.f[-1].weight)
            nn.init.zeros_(self.f[-1].bias)
        if acceleration_bias:
            self.acceleration_bias = nn.Parameter(torch.zeros(latent_dim))
        else:
            self.register_parameter("acceleration_bias", None)

    def coefficients(self, x_t: Tensor, v_t: Tensor, u_t: Tensor) -> Coefficients:
        """A, B, C at (x_t, v_t, u_t) (diagonals, or full matrices in mode ``full``)."""
        if self.mode == "fixed":
            zeros = torch.zeros_like(x_t)
            return Coefficients(zeros, zeros, torch.ones_like(x_t))
        out = self.f(torch.cat([x_t, v_t, u_t], dim=-1))
        if self.mode == "full":
            D, U, lead = self.latent_dim, self.action_dim, out.shape[:-1]
            a, b, c = out.split([D * D, D * D, D * U], dim=-1)
            eye = torch.eye(D, max(D, U), dtype=out.dtype, device=out.device)
            B = b.reshape(*lead, D, D) - torch.diag(self.damping).to(out.dtype)
            return Coefficients(a.reshape(*lead, D, D), B, c.reshape(*lead, D, U) + self.initial_gain * eye[:, :U])
        a, log_neg_b, log_c = out.chunk(3, dim=-1)
        return Coefficients(a, -self.damping.to(out.dtype) * log_neg_b.exp(), self.initial_gain * log_c.exp())

    def acceleration(self, x_t: Tensor, v_t: Tensor, u_t: Tensor) -> Tensor:
        """a_t = A x_t + B v_t + C u_t (+ g), ``(..., D)``."""
        A, B, C = self.coefficients(x_t, v_t, u_t)
        if self.mode == "full":
            terms = [A @ x_t.unsqueeze(-1), B @ v_t.unsqueeze(-1), C @ u_t.unsqueeze(-1)]
            accel = sum(terms).squeeze(-1)
        else:
            accel = A * x_t + B * v_t + C * u_t
        return accel if self.acceleration_bias is None else accel + self.acceleration_bias

    def forward(self, x_t: Tensor, v_t: Tensor, u_t: Tensor) -> tuple[Independent, Tensor]:
        """Prior over x_{t+1} and the velocity v_{t+1}.

        Arguments:
            x_t, v_t: ``(..., D)``; u_t: ``(..., A)``.

        Returns:
            p(x_{t+1} | x_t, u_t; v_t) with batch shape ``(...)``, and v_{t+1} ``(..., D)``.
        """
        v_next = v_t + self.dt * self.acceleration(x_t, v_t, u_t)
        loc = x_t + self.dt * v_next
        return diagonal_gaussian(loc, torch.full_like(loc, self.std)), v_next
