"""The VAE baseline (Kingma & Welling 2014): frames as i.i.d. samples."""

from torch import Tensor

from models.base import LatentModel
from nvae.annealing import LinearSchedule
from nvae.distributions import PosteriorKind, diagonal_gaussian, kl_term
from nvae.elbo import gaussian_image_log_likelihood
from nvae.images import pixels_to_tensor


class VAE(LatentModel):
    """A VAE of single frames, blind to time and actions: every frame I_t of a window is an
    independent sample, with the prior p(x) = N(0, I) and the loss per frame

        −E_q log p(I_t | x_t) + β KL(q(x_t | I_t) ‖ N(0, I)),   x_t ~ q(x_t | I_t)

    (Kingma & Welling 2014, eq. 10), β following a :class:`nvae.annealing.LinearSchedule`
    (the same default as :class:`models.NVAE`). With a flow posterior the KL is the
    Monte-Carlo estimate at x_t and the term is named ``kl_mc``.

    Arguments:
        action_dim, dt: accepted so that one command line fits every model (the CLI links them
            to the environment); unused.
        posterior: family of q(x_t | I_t), see :class:`models.base.LatentModel`.
        kl_start, kl_end, kl_begin_step, kl_end_step: the β schedule.
        Other arguments: see :class:`models.base.LatentModel`.
    """

    def __init__(
        self,
        image_size: int = 64,
        latent_dim: int | None = None,
        action_dim: int = 2,
        dt: float = 0.5,
        posterior: PosteriorKind = "diagonal",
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
        latent_dim = action_dim if latent_dim is None else latent_dim
        super().__init__(
            image_size, latent_dim, lr, likelihood_std, posterior_init_std, encoder_channels, decoder_channels, feature_dim,
            posterior=posterior,
        )
        self.save_hyperparameters()
        self.kl_schedule = LinearSchedule(kl_start, kl_end, kl_begin_step, kl_end_step)

    def loss_terms(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        images = pixels_to_tensor(batch["pixels"])  # (B, T+1, 3, H, W)
        q = self.encode(images)
        x = q.rsample()
        log_likelihood = gaussian_image_log_likelihood(images, self.decoder(x), self.hparams.likelihood_std)
        kl_name, kl = kl_term(q, diagonal_gaussian(x.new_zeros(x.shape), x.new_ones(x.shape)), x)
        return {"reconstruction": -log_likelihood.mean(), kl_name: kl.mean()}

    def loss_weights(self) -> dict[str, float]:
        return {"reconstruction": 1.0, self.kl_key(): self.kl_schedule(self.global_step)}
