"""Embed to Control (Watter et al. 2015): locally-linear latent dynamics."""

import torch
from torch import Tensor, nn
from torch.distributions import Independent

from models.base import LatentModel
from nvae.distributions import diagonal_gaussian, kl_term
from nvae.elbo import gaussian_image_log_likelihood
from nvae.images import pixels_to_tensor
from nvae.networks import mlp


class LocallyLinearTransition(nn.Module):
    """p(x_{t+1} | x_t, u_t) = N(A(x_t) x_t + B(x_t) u_t + c(x_t), σ² I), with
    A = I + v rᵀ (the rank-one perturbation of Watter et al. 2015, Sec. 3.2), v, r, B, c outputs
    of one MLP of x_t. The output layer starts at zero: A = I, B = 0, c = 0.

    Arguments:
        latent_dim: D.
        action_dim: size of u_t.
        std: σ.
        hidden, layers: the MLP.
    """

    def __init__(self, latent_dim: int, action_dim: int, std: float = 1e-3, hidden: int = 32, layers: int = 3):
        super().__init__()
        self.latent_dim, self.action_dim, self.std = latent_dim, action_dim, std
        self.f = mlp(latent_dim, latent_dim * (3 + action_dim), hidden, layers)
        nn.init.zeros_(self.f[-1].weight)
        nn.init.zeros_(self.f[-1].bias)

    def matrices(self, x_t: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """A ``(..., D, D)``, B ``(..., D, A)`` and c ``(..., D)`` at x_t ``(..., D)``."""
        D, U = self.latent_dim, self.action_dim
        v, r, b, c = self.f(x_t).split([D, D, D * U, D], dim=-1)
        A = torch.eye(D, dtype=x_t.dtype, device=x_t.device) + v.unsqueeze(-1) * r.unsqueeze(-2)
        return A, b.reshape(*x_t.shape[:-1], D, U), c

    def forward(self, x_t: Tensor, u_t: Tensor) -> Independent:
        """Arguments: x_t ``(..., D)``, u_t ``(..., A)``. Returns: p(x_{t+1} | x_t, u_t), batch ``(...)``."""
        A, B, c = self.matrices(x_t)
        loc = (A @ x_t.unsqueeze(-1) + B @ u_t.unsqueeze(-1)).squeeze(-1) + c
        return diagonal_gaussian(loc, torch.full_like(loc, self.std))


class E2C(LatentModel):
    """Embed to Control: a VAE of every frame with a locally-linear latent transition. For each
    pair of frames (I_t, I_{t+1}), t = 0 … T−1, with x_t ~ q(x_t | I_t), the loss is

        −log p(I_t | x_t) − log p(I_{t+1} | x̂_{t+1}) + β KL(q(x_t | I_t) ‖ N(0, I))
            + β KL(q(x_{t+1} | I_{t+1}) ‖ p(x_{t+1} | x_t, u_t)),   x̂_{t+1} ~ p(x_{t+1} | x_t, u_t),

    (Watter et al. 2015, eq. 12; their transition also carries q's covariance forward, here it
    has the fixed σ of :class:`LocallyLinearTransition`, as the NVAE's). Terms: ``reconstruction``,
    ``prediction``, ``kl`` and ``transition_kl`` (``kl_mc``, ``transition_kl_mc`` for a flow).

    Arguments:
        transition_std, transition_hidden, transition_layers: see :class:`LocallyLinearTransition`.
        **kwargs: the shared options of :class:`models.base.LatentModel` (the β schedule
            weighs both KL terms; ``dt`` is accepted so that one command line fits every
            model, and unused).
    """

    def __init__(self, transition_std: float = 1e-3, transition_hidden: int = 32, transition_layers: int = 3, **kwargs):
        super().__init__(**kwargs)
        self.transition = LocallyLinearTransition(self.latent_dim, self.action_dim, transition_std, transition_hidden,
                                                  transition_layers)

    def loss_terms(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        images = pixels_to_tensor(batch["pixels"])  # (B, T+1, 3, H, W)
        features = self.encoder(images)
        x = self.posterior(features).rsample()  # (B, T+1, D)
        q_t, q_next = self.posterior(features[:, :-1]), self.posterior(features[:, 1:])
        p_next = self.transition(x[:, :-1], batch["action"])
        std = self.hparams.likelihood_std
        reconstruction = gaussian_image_log_likelihood(images[:, :-1], self.decoder(x[:, :-1]), std)
        prediction = gaussian_image_log_likelihood(images[:, 1:], self.decoder(p_next.rsample()), std)
        x_t = x[:, :-1]
        kl_name, kl = kl_term(q_t, diagonal_gaussian(x_t.new_zeros(x_t.shape), x_t.new_ones(x_t.shape)), x_t)
        transition_name, transition_kl = kl_term(q_next, p_next, x[:, 1:], name="transition_kl")
        return {
            "reconstruction": -reconstruction.mean(),
            "prediction": -prediction.mean(),
            kl_name: kl.mean(),
            transition_name: transition_kl.mean(),
        }

    def loss_weights(self) -> dict[str, float]:
        beta = self.kl_schedule(self.global_step)
        return {"reconstruction": 1.0, "prediction": 1.0, self.kl_key(): beta, self.kl_key("transition_kl"): beta}
