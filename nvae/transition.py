"""Latent transition models: the Newtonian prior p(x_{t+1} | x_t, u_t; v_t)."""

from typing import Literal, NamedTuple

import torch
from torch import Tensor, nn
from torch.distributions import Independent

from nvae.distributions import diagonal_gaussian
from nvae.networks import mlp

TransitionMode = Literal["diagonal", "fixed"]


class Coefficients(NamedTuple):
    """Diagonals of A, B, C, each ``(..., D)``."""

    A: Tensor
    B: Tensor
    C: Tensor


class NewtonianTransition(nn.Module):
    """The Newtonian VAE transition (Jaques et al. 2021, eqs. 4-6):

        v_{t+1} = v_t + Δt (A x_t + B v_t + C u_t),
        p(x_{t+1} | x_t, u_t; v_t) = N(x_t + Δt v_{t+1}, σ² I).

    ``mode="diagonal"``: [A, log(−B), log C] = f_ψ(x_t, v_t, u_t), an MLP, so B < 0 (damping)
    and C > 0 (each action pushes its own latent axis forward). The output layer starts at zero,
    so training starts from the damped double integrator A = 0, B = −1, C = 1.
    ``mode="fixed"``: A = 0, B = 0, C = 1, the paper's fixed-ABC ablation (a double integrator).

    Arguments:
        latent_dim: D; equal to the action size, since C is diagonal.
        action_dim: size of u_t.
        dt: Δt, seconds per action.
        std: the transition σ (public reproductions use 1e-3).
        hidden, layers: width and depth of f_ψ (paper: 3 × 32).
        mode: ``"diagonal"`` or ``"fixed"``.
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
    ):
        super().__init__()
        if latent_dim != action_dim:
            raise ValueError(f"a diagonal C needs latent_dim == action_dim, got {latent_dim} and {action_dim}")
        if mode not in ("diagonal", "fixed"):
            raise ValueError(f"unknown transition mode {mode!r}; choose 'diagonal' or 'fixed'")
        self.dt, self.std, self.mode = dt, std, mode
        self.latent_dim = latent_dim
        if mode == "diagonal":
            self.f = mlp(2 * latent_dim + action_dim, 3 * latent_dim, hidden, layers)
            nn.init.zeros_(self.f[-1].weight)
            nn.init.zeros_(self.f[-1].bias)

    def coefficients(self, x_t: Tensor, v_t: Tensor, u_t: Tensor) -> Coefficients:
        """Diagonals of A, B, C at (x_t, v_t, u_t), each ``(..., D)``."""
        if self.mode == "fixed":
            zeros = torch.zeros_like(x_t)
            return Coefficients(zeros, zeros, torch.ones_like(x_t))
        a, log_neg_b, log_c = self.f(torch.cat([x_t, v_t, u_t], dim=-1)).chunk(3, dim=-1)
        return Coefficients(a, -log_neg_b.exp(), log_c.exp())

    def forward(self, x_t: Tensor, v_t: Tensor, u_t: Tensor) -> tuple[Independent, Tensor]:
        """Prior over x_{t+1} and the velocity v_{t+1}.

        Arguments:
            x_t, v_t: ``(..., D)``; u_t: ``(..., A)``.

        Returns:
            p(x_{t+1} | x_t, u_t; v_t) with batch shape ``(...)``, and v_{t+1} ``(..., D)``.
        """
        A, B, C = self.coefficients(x_t, v_t, u_t)
        v_next = v_t + self.dt * (A * x_t + B * v_t + C * u_t)
        loc = x_t + self.dt * v_next
        return diagonal_gaussian(loc, torch.full_like(loc, self.std)), v_next
