"""The VAE baseline (Kingma & Welling 2014): frames as i.i.d. samples."""

from torch import Tensor

from models.base import LatentModel
from nvae.distributions import diagonal_gaussian, kl_term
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
        **kwargs: the shared options of :class:`models.base.LatentModel`; ``action_dim`` and
            ``dt`` are accepted so that one command line fits every model, and unused.
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)

    def loss_terms(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        images = pixels_to_tensor(batch["pixels"])  # (B, T+1, 3, H, W)
        q = self.encode(images)
        x = q.rsample()
        log_likelihood = gaussian_image_log_likelihood(images, self.decoder(x), self.hparams.likelihood_std)
        kl_name, kl = kl_term(q, diagonal_gaussian(x.new_zeros(x.shape), x.new_ones(x.shape)), x)
        return {"reconstruction": -log_likelihood.mean(), kl_name: kl.mean()}
