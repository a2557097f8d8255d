"""The Newtonian VAE (Jaques, Burke & Hospedales, CVPR 2021)."""

import torch
from torch import Tensor

from models.base import LatentModel
from nvae.annealing import LinearSchedule
from nvae.distributions import kl_divergence
from nvae.elbo import gaussian_image_log_likelihood
from nvae.images import pixels_to_tensor
from nvae.transition import NewtonianTransition, TransitionMode


class NVAE(LatentModel):
    """Newtonian VAE: a stochastic latent position x_t ~ q(x_t | I_t), a deterministic velocity
    v_t = (x_t − x_{t−1}) / Δt, and the Newtonian transition prior of
    :class:`nvae.transition.NewtonianTransition`.

    Loss per step t = 1 … T−1 of a window of T+1 frames (Jaques et al. 2021, eq. 7, with the
    future-frame reconstruction):

        −log p(I_{t+1} | x̂_{t+1}) + β KL(q(x_{t+1} | I_{t+1}) ‖ p(x_{t+1} | x_t, u_t; v_t)),

    where x_{t−1}, x_t ~ q and x̂_{t+1} ~ p(x_{t+1} | x_t, u_t; v_t): the frame one step into the
    future is decoded from the transition's prediction. β follows a
    :class:`nvae.annealing.LinearSchedule` over optimiser steps.

    Arguments:
        action_dim: size of u_t (equal to ``latent_dim``).
        dt: Δt of the environment, seconds per action.
        transition: ``"diagonal"`` (learned A, B, C) or ``"fixed"`` (A = 0, B = 0, C = 1).
        transition_std: σ of the transition prior.
        transition_hidden, transition_layers: size of the MLP f_ψ.
        kl_start, kl_end, kl_begin_step, kl_end_step: the β schedule.
        Other arguments: see :class:`models.base.LatentModel`.
    """

    def __init__(
        self,
        image_size: int = 64,
        latent_dim: int = 2,
        action_dim: int = 2,
        dt: float = 0.5,
        transition: TransitionMode = "diagonal",
        transition_std: float = 1e-3,
        transition_hidden: int = 32,
        transition_layers: int = 3,
        kl_start: float = 1e-3,
        kl_end: float = 1.0,
        kl_begin_step: int = 200,
        kl_end_step: int = 600,
        lr: float = 1e-3,
        likelihood_std: float = 0.1,
        posterior_init_std: float = 0.01,
        encoder_channels: tuple[int, ...] = (16, 32, 64, 128),
        decoder_channels: tuple[int, ...] = (64, 32, 32, 16),
        feature_dim: int = 256,
    ):
        super().__init__(
            image_size, latent_dim, lr, likelihood_std, posterior_init_std, encoder_channels, decoder_channels, feature_dim
        )
        self.save_hyperparameters()
        self.dt = dt
        self.transition = NewtonianTransition(
            latent_dim, action_dim, dt, transition_std, transition_hidden, transition_layers, transition
        )
        self.kl_schedule = LinearSchedule(kl_start, kl_end, kl_begin_step, kl_end_step)

    def _posterior_and_prediction(self, batch: dict[str, Tensor]):
        images = pixels_to_tensor(batch["pixels"])  # (B, T+1, 3, H, W)
        features = self.encoder(images)
        x = self.posterior(features).rsample()  # (B, T+1, D)
        v_t = (x[:, 1:-1] - x[:, :-2]) / self.dt  # v_t, t = 1 … T−1
        p_next, _ = self.transition(x[:, 1:-1], v_t, batch["action"][:, 1:])  # over x_{t+1}
        q_next = self.posterior(features[:, 2:])
        return images, x, q_next, p_next

    def loss_terms(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        images, x, q_next, p_next = self._posterior_and_prediction(batch)
        predicted = self.decoder(p_next.rsample())
        log_likelihood = gaussian_image_log_likelihood(images[:, 2:], predicted, self.hparams.likelihood_std)
        kl = kl_divergence(q_next, p_next, x[:, 2:])
        return {"reconstruction": -log_likelihood.mean(), "kl": kl.mean()}

    def loss_weights(self) -> dict[str, float]:
        return {"reconstruction": 1.0, "kl": self.kl_schedule(self.global_step)}

    def one_step_predictions(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """Target frames I_{t+1}, their decoded one-step predictions from the prior mean, and the
        posterior reconstructions, each ``(B, T−1, 3, H, W)``."""
        images, _, q_next, p_next = self._posterior_and_prediction(batch)
        return {
            "target": images[:, 2:],
            "prediction": self.decoder(p_next.mean),
            "reconstruction": self.decoder(q_next.mean),
        }

    def diagnostics(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """Mean A, B, C over the batch, the posterior σ, and the spread of the latent means."""
        q = self.encode(batch["pixels"])
        x = q.mean
        v_t = (x[:, 1:] - x[:, :-1]) / self.dt
        A, B, C = self.transition.coefficients(x[:, 1:], v_t, batch["action"])
        return {
            "A": A.mean(),
            "B": B.mean(),
            "C": C.mean(),
            "q_std": q.stddev.mean(),
            "latent_spread": x.flatten(0, 1).std(0).min(),
        }
