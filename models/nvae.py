"""The Newtonian VAE (Jaques, Burke & Hospedales, CVPR 2021)."""

from typing import Literal

from torch import Tensor

from models.base import LatentModel
from nvae.distributions import kl_term, latent_mean
from nvae.elbo import gaussian_image_log_likelihood
from nvae.images import pixels_to_tensor
from nvae.transition import NewtonianTransition, TransitionMode, transition_inputs


class NVAE(LatentModel):
    """Newtonian VAE: a stochastic latent position x_t ~ q(x_t | I_t), a deterministic velocity
    v_t = (x_t − x_{t−1}) / Δt, and the Newtonian transition prior of
    :class:`nvae.transition.NewtonianTransition`.

    Loss per step t = 1 … T−1 of a window of T+1 frames (Jaques et al. 2021, eq. 7, with the
    future-frame reconstruction):

        −log p(I_{t+1} | x̂_{t+1}) + β KL(q(x_{t+1} | I_{t+1}) ‖ p(x_{t+1} | x_t, u_t; v_t)),

    where x_{t−1}, x_t ~ q and x̂_{t+1} ~ p(x_{t+1} | x_t, u_t; v_t): the frame one step into the
    future is decoded from the transition's prediction. β follows a
    :class:`nvae.annealing.LinearSchedule` over optimiser steps. With ``reconstruction="present"``
    (the ablation the study reports) the same frames are decoded from their own posterior
    sample instead, −log p(I_{t+1} | x_{t+1}), x_{t+1} ~ q(x_{t+1} | I_{t+1}). With a flow
    posterior the KL is the Monte-Carlo estimate at x_{t+1} and the term is named ``kl_mc``.

    ``latent_dim`` must equal ``action_dim`` unless ``transition="full"``.

    Arguments:
        transition: ``"diagonal"`` (learned A, B, C, B < 0, C > 0), ``"fixed"`` (A = 0, B = 0,
            C = 1) or ``"full"`` (full unconstrained matrices, the "Full-NVAE" ablation).
        acceleration_bias: learn a constant latent acceleration g ("latent gravity").
        reconstruction: ``"future"`` (decode the prediction of I_{t+1}) or ``"present"``.
        transition_std: σ of the transition prior.
        transition_hidden, transition_layers: size of the MLP f_ψ.
        transition_warmup_steps: optimiser steps during which the transition keeps its initial
            coefficients (see :meth:`on_before_optimizer_step`).
        transition_lr: Adam learning rate of the transition; ``None`` means ``lr``. A tenth of
            ``lr`` by default: once released, A, B and C adapt to the latent the warm-up laid out
            instead of shrinking C (and with it the latent) within a few dozen steps, which
            re-lays the latent.
        initial_damping: −B at initialisation, 1/s, for every latent axis or one per axis; None
            (the default) means 0.5/Δt, a prior whose velocity halves per step at any Δt (see
            :class:`nvae.transition.NewtonianTransition`).
        initial_gain: C at initialisation (1 by default); the prior's latent step per unit action
            from rest is Δt² C, so (0.5 s / Δt)² gives a robot of step Δt the per-step prior of one
            of 0.5 s (see :class:`nvae.transition.NewtonianTransition`).
        **kwargs: the shared options of :class:`models.base.LatentModel` (posterior, β
            schedule, learning rates, networks).
    """

    def __init__(
        self,
        transition: TransitionMode = "diagonal",
        acceleration_bias: bool = False,
        reconstruction: Literal["future", "present"] = "future",
        transition_std: float = 1e-3,
        transition_hidden: int = 32,
        transition_layers: int = 3,
        transition_warmup_steps: int = 200,
        transition_lr: float | None = 1e-4,
        initial_damping: float | list[float] | None = None,
        initial_gain: float = 1.0,
        **kwargs,
    ):
        if reconstruction not in ("future", "present"):
            raise ValueError(f"unknown reconstruction {reconstruction!r}; choose 'future' or 'present'")
        super().__init__(**kwargs)
        self.transition = NewtonianTransition(
            self.latent_dim, self.action_dim, self.dt, transition_std, transition_hidden, transition_layers, transition,
            acceleration_bias, initial_damping, initial_gain,
        )

    def module_learning_rates(self) -> dict[str, float | None]:
        """The decoder at ``decoder_lr`` and the transition at ``transition_lr``."""
        return {**super().module_learning_rates(), "transition": self.hparams.transition_lr}

    def on_before_optimizer_step(self, optimizer) -> None:
        """Hold the transition at its initial A = 0, B = −d, C = 1 for the first
        ``transition_warmup_steps`` steps: the encoder then has to lay out the latent so that
        each action pushes its own axis forward, before A, B, C may adapt to the latent."""
        if self.global_step < self.hparams.transition_warmup_steps:
            for parameter in self.transition.parameters():
                parameter.grad = None

    def _posterior_and_prediction(self, batch: dict[str, Tensor]):
        images = pixels_to_tensor(batch["pixels"])  # (B, T+1, 3, H, W)
        features = self.encoder(images)
        x = self.posterior(features).rsample()  # (B, T+1, D)
        p_next, _ = self.transition(*transition_inputs(x, batch["action"], self.dt))  # over x_{t+1}, t = 1 … T−1
        q_next = self.posterior(features[:, 2:])
        return images, x, q_next, p_next

    def loss_terms(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        images, x, q_next, p_next = self._posterior_and_prediction(batch)
        x_decoded = p_next.rsample() if self.hparams.reconstruction == "future" else x[:, 2:]
        log_likelihood = gaussian_image_log_likelihood(images[:, 2:], self.decoder(x_decoded), self.hparams.likelihood_std)
        kl_name, kl = kl_term(q_next, p_next, x[:, 2:])
        return {"reconstruction": -log_likelihood.mean(), kl_name: kl.mean()}

    def one_step_predictions(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """Target frames I_{t+1}, their decoded one-step predictions from the prior mean, and the
        posterior reconstructions, each ``(B, T−1, 3, H, W)``."""
        images, _, q_next, p_next = self._posterior_and_prediction(batch)
        return {
            "target": images[:, 2:],
            "prediction": self.decoder(p_next.mean),
            "reconstruction": self.decoder(latent_mean(q_next)),
        }

    def diagnostics(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """Mean A, B, C over the batch (all entries, in mode ``full``), the posterior σ (not for
        flows), and the spread of the latent means."""
        q = self.encode(batch["pixels"])
        x = latent_mean(q)
        v_t = (x[:, 1:] - x[:, :-1]) / self.dt
        A, B, C = self.transition.coefficients(x[:, 1:], v_t, batch["action"])
        values = {"A": A.mean(), "B": B.mean(), "C": C.mean(), "latent_spread": x.flatten(0, 1).std(0).min()}
        if self.hparams.posterior != "flow":
            values["q_std"] = q.stddev.mean()
        return values
