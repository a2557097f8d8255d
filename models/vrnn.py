"""The variational recurrent neural network (Chung et al. 2015), with actions."""

import torch
from torch import Tensor, nn
from torch.distributions import Distribution

from models.base import LatentModel
from nvae.distributions import DiagonalGaussianHead, kl_term
from nvae.elbo import gaussian_image_log_likelihood
from nvae.images import pixels_to_tensor
from nvae.networks import mlp


class VRNN(LatentModel):
    """A VRNN: a deterministic recurrent state h_t (a GRU) carries the history, and every step
    has a learned prior and a posterior that both read it (Chung et al. 2015, eqs. 5-11):

        p(x_t | h_{t−1}, u_{t−1}) = N(μ_p, diag σ_p²)   (an MLP of [h_{t−1}, u_{t−1}]),
        q(x_t | I_t, h_{t−1})                            (the posterior head on [e(I_t), h_{t−1}]),
        h_t = GRU([e(I_t), x_t, u_t], h_{t−1}),   h_{−1} = 0, u_{−1} = 0,

    with e the shared conv encoder, and the per-step ELBO, averaged over frames t = 0 … T:

        −E_q log p(I_t | x_t) + β KL(q(x_t | I_t, h_{t−1}) ‖ p(x_t | h_{t−1}, u_{t−1})).

    The decoder reads x_t only (Chung et al. also feed it h_{t−1}), so that :meth:`decode` of a
    latent works as for every other model. :meth:`encode` of lone frames is the first-step
    posterior q(x_0 | I_0, h_{−1} = 0). With a flow posterior the KL is the Monte-Carlo
    estimate at x_t and the term is named ``kl_mc``.

    Arguments:
        hidden_dim: size of h_t.
        prior_hidden, prior_layers: the prior MLP.
        **kwargs: the shared options of :class:`models.base.LatentModel` (the posterior is
            q(x_t | I_t, h_{t−1}); ``dt`` is accepted so that one command line fits every
            model, and unused).
    """

    def __init__(self, hidden_dim: int = 64, prior_hidden: int = 64, prior_layers: int = 2, **kwargs):
        super().__init__(**kwargs)
        latent_dim, action_dim, feature_dim = self.latent_dim, self.action_dim, self.hparams.feature_dim
        self.prior = nn.Sequential(
            mlp(hidden_dim + action_dim, prior_hidden, prior_hidden, prior_layers - 1), nn.ELU(),
            DiagonalGaussianHead(prior_hidden, latent_dim, init_std=1.0),
        )
        self.rnn = nn.GRUCell(feature_dim + latent_dim + action_dim, hidden_dim)

    def posterior_context_dim(self) -> int:
        """The posterior reads h_{t−1} besides the image's features."""
        return self.hparams.hidden_dim

    def encode(self, pixels: Tensor) -> Distribution:
        """q(x_0 | I, h_{−1} = 0) for uint8 pixels ``(..., H, W, 3)`` or float images ``(..., 3, H, W)``."""
        images = pixels_to_tensor(pixels) if pixels.dtype == torch.uint8 else pixels
        features = self.encoder(images)
        h = features.new_zeros(*features.shape[:-1], self.hparams.hidden_dim)
        return self.posterior(torch.cat([features, h], dim=-1))

    def filter(self, batch: dict[str, Tensor]) -> tuple[Tensor, Tensor, list[tuple[str, Tensor]]]:
        """Run the recurrence over a window.

        Returns:
            The images ``(B, T+1, 3, H, W)``, the posterior samples x ``(B, T+1, D)`` and the
            per-step ``(name, KL)`` pairs, each KL ``(B,)``.
        """
        images = pixels_to_tensor(batch["pixels"])
        features, actions = self.encoder(images), batch["action"]  # (B, T+1, F), (B, T, A)
        B, steps = features.shape[:2]
        h = features.new_zeros(B, self.hparams.hidden_dim)
        u_prev = actions.new_zeros(B, actions.shape[-1])
        samples, kls = [], []
        for t in range(steps):
            p_t = self.prior(torch.cat([h, u_prev], dim=-1))
            q_t = self.posterior(torch.cat([features[:, t], h], dim=-1))
            x_t = q_t.rsample()
            samples.append(x_t)
            kls.append(kl_term(q_t, p_t, x_t))
            if t < steps - 1:
                u_prev = actions[:, t]
                h = self.rnn(torch.cat([features[:, t], x_t, u_prev], dim=-1), h)
        return images, torch.stack(samples, dim=1), kls

    def loss_terms(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        images, x, kls = self.filter(batch)
        log_likelihood = gaussian_image_log_likelihood(images, self.decoder(x), self.hparams.likelihood_std)
        kl_name = kls[0][0]
        return {"reconstruction": -log_likelihood.mean(), kl_name: torch.stack([kl for _, kl in kls], 1).mean()}
