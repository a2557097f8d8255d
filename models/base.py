"""The base LightningModule: one shared step, loss-term bookkeeping, optimiser, encode/decode."""

import math
from abc import abstractmethod

import lightning as L
import torch
from torch import Tensor
from torch.distributions import Distribution

from models.guards import check_finite_loss
from nvae.annealing import LinearSchedule
from nvae.distributions import PosteriorKind, latent_mean, posterior_head
from nvae.elbo import gaussian_image_log_likelihood
from nvae.errors import UserError
from nvae.images import pixels_to_tensor
from nvae.networks import ENCODER_CHANNELS, FOURIER_BANDS, ConvDecoder, ConvEncoder, RandomFeatureDecoder

# Per-step weight of the newest batch in the drawing decoder's running standardisation of its input.
DRAWING_STANDARDISATION_MOMENTUM = 0.05
DRAWING_OPTIMISER_KEY = "drawing_optimiser"  # the drawing decoder's Adam state in a checkpoint


class LatentModel(L.LightningModule):
    """A latent-variable model of image sequences with the shared encoder, posterior head and
    decoder, the shared options, the β schedule and the optimiser.

    Subclasses implement :meth:`loss_terms` (a dict of named, unweighted loss terms); the
    default :meth:`loss_weights` weighs ``reconstruction`` by 1 and the KL term by β. The shared
    step checks that terms and weights have the same keys, so a forgotten or misspelt term fails
    loudly (a KL term is named ``kl`` where it is exact and ``kl_mc`` where it is a Monte-Carlo
    estimate, see :meth:`kl_key`), and logs every term under ``{stage}/{name}``, the weighted
    ``{stage}/loss`` and the unweighted sum ``{stage}/neg_elbo`` (the negative ELBO, the
    quantity used to pick the best checkpoint). Subclasses take their own options and pass the
    rest on as ``**kwargs``, so every model accepts all of the options below.

    Batches are dicts with ``pixels`` uint8 ``(B, T+1, H, W, 3)``, ``action`` ``(B, T, A)`` and
    ``state`` ``(B, T+1, S)`` (the true state, used only for diagnostics).

    Arguments:
        image_size: H = W of the images.
        latent_dim: size of the latent position x; ``None`` means the action size (which the
            NVAE's diagonal C requires).
        action_dim: size of u_t (the CLI links it to the environment).
        dt: Δt of the environment, seconds per action (the CLI links it to the environment).
        posterior: the family of q(x | I): ``"diagonal"`` Gaussian, ``"full"``-covariance
            Gaussian or normalising ``"flow"`` (see :func:`nvae.distributions.posterior_head`).
        kl_start, kl_end, kl_begin_step, kl_end_step: the β schedule of the KL terms
            (:class:`nvae.annealing.LinearSchedule` over optimiser steps).
        lr: Adam learning rate.
        decoder_lr: Adam learning rate of the decoder; ``None`` means ``lr``.
        likelihood_std: σ of the Gaussian image likelihood.
        posterior_init_std: σ of q(x | I) at initialisation.
        encoder_channels, decoder_channels, feature_dim: network widths.
        decoder_fourier_bands: octaves of the positional encoding of the decoder's input
            (:class:`nvae.networks.FourierFeatures`); 0 for none.
        decoder_stem_hidden: width of the hidden layers of the decoder's stem
            (:class:`nvae.networks.ConvDecoder`); 0 for a linear stem.
        decoder_features, decoder_bandwidth: with ``decoder_features`` M > 0 the decoder is a
            :class:`nvae.networks.RandomFeatureDecoder` of M features of width
            ``decoder_bandwidth`` (what a decoder refit solved in closed form writes) in place of
            the convolutional one; 0 (the default) for the convolutional decoder.
        bn_frames: training frames on which the encoder's batch-norm statistics are re-estimated
            before each validation (:meth:`on_validation_epoch_start`); 0 keeps the running
            averages of training.
        drawing_frames: frames of each training batch that each step of the drawing decoder fits
            (see :meth:`drawing_step`); 0 (the default) trains none.
        drawing_updates: Adam steps of the drawing decoder per training step, each on its own
            ``drawing_frames`` random training frames (:meth:`drawing_pixels`).
        drawing_lr: the drawing decoder's initial Adam learning rate, annealed to 0 along a half
            cosine over the trainer's ``max_steps``.
        drawing_stem_hidden: width of the hidden layers of the drawing decoder's stem; 0 for a
            linear stem.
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
        kl_begin_step: int = 100,
        kl_end_step: int = 400,
        lr: float = 1e-3,
        decoder_lr: float | None = None,
        likelihood_std: float = 0.1,
        posterior_init_std: float = 0.01,
        encoder_channels: tuple[int, ...] = ENCODER_CHANNELS,
        decoder_channels: tuple[int, ...] = (64, 32, 32, 16),
        feature_dim: int = 256,
        decoder_fourier_bands: int = 0,
        decoder_stem_hidden: int = 0,
        decoder_features: int = 0,
        decoder_bandwidth: float = 0.1,
        bn_frames: int = 2048,
        drawing_frames: int = 0,
        drawing_lr: float = 3e-3,
        drawing_stem_hidden: int = 256,
        drawing_updates: int = 1,
    ):
        super().__init__()
        self.save_hyperparameters()
        self.latent_dim = action_dim if latent_dim is None else latent_dim
        self.action_dim = action_dim
        self.dt = dt
        self.image_size = image_size
        self.encoder = ConvEncoder(image_size, encoder_channels, feature_dim)
        self.posterior = posterior_head(posterior, feature_dim + self.posterior_context_dim(), self.latent_dim,
                                        posterior_init_std)
        self.decoder = (RandomFeatureDecoder(self.latent_dim, image_size, decoder_features, decoder_bandwidth)
                        if decoder_features else ConvDecoder(self.latent_dim, image_size, decoder_channels,
                                                             decoder_fourier_bands, decoder_stem_hidden))
        self.kl_schedule = LinearSchedule(kl_start, kl_end, kl_begin_step, kl_end_step)
        if drawing_frames < 0 or drawing_frames == 1:
            raise ValueError(f"drawing_frames must be 0 (none) or >= 2 (its standardisation takes a std), "
                             f"got {drawing_frames}")
        if drawing_updates < 1:
            raise ValueError(f"drawing_updates must be >= 1, got {drawing_updates}")
        self.drawing_decoder = (ConvDecoder(self.latent_dim, image_size, decoder_channels, FOURIER_BANDS,
                                            drawing_stem_hidden) if drawing_frames else None)
        self._drawing_optimiser: torch.optim.Optimizer | None = None
        self._drawing_optimiser_state: dict | None = None  # a resumed run's, loaded when the optimiser is made

    def posterior_context_dim(self) -> int:
        """Features besides the image's that the posterior head reads (the VRNN's recurrent
        state); none by default. Called by ``__init__`` once the hyper-parameters are saved."""
        return 0

    # ----- the model's interface -----
    def encode(self, pixels: Tensor) -> Distribution:
        """q(x | I) for uint8 pixels ``(..., H, W, 3)`` or float images ``(..., 3, H, W)``."""
        images = pixels_to_tensor(pixels) if pixels.dtype == torch.uint8 else pixels
        return self.posterior(self.encoder(images))

    def decode(self, x: Tensor) -> Tensor:
        """Mean images ``(..., 3, H, W)`` of p(I | x) for latents ``(..., D)``."""
        return self.decoder(x)

    def kl_key(self, name: str = "kl") -> str:
        """The key of a KL term of this model's posterior to a Gaussian prior: ``name`` where the
        KL has a closed form, ``name + "_mc"`` where it is the Monte-Carlo estimate (flows)."""
        return name if self.posterior.closed_form_kl else f"{name}_mc"

    @abstractmethod
    def loss_terms(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """Unweighted scalar loss terms, to be minimised."""

    def loss_weights(self) -> dict[str, float]:
        """The weight of each term of :meth:`loss_terms` at the current step: 1 for the
        reconstruction and β for the KL term."""
        return {"reconstruction": 1.0, self.kl_key(): self.kl_schedule(self.global_step)}

    def diagnostics(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """Extra scalars logged during training; none by default."""
        return {}

    def one_step_predictions(self, batch: dict[str, Tensor]) -> dict[str, Tensor] | None:
        """Frames I_{t+1} of a batch (``target``), their decodings predicted from step t
        (``prediction``) and from their own posterior (``reconstruction``), each
        ``(B, T', 3, H, W)``; None for models that do not predict frames (the default)."""
        return None

    # ----- Lightning -----
    def _shared_step(self, batch: dict[str, Tensor], stage: str) -> Tensor:
        terms = self.loss_terms(batch)
        weights = self.loss_weights()
        if terms.keys() != weights.keys():
            raise KeyError(f"loss terms {sorted(terms)} do not match loss weights {sorted(weights)}")
        loss = sum(weights[name] * value for name, value in terms.items())
        check_finite_loss(loss, terms, self.global_step, stage)
        batch_size = batch["pixels"].shape[0]
        logged = {f"{stage}/{name}": value.detach() for name, value in terms.items()}
        logged[f"{stage}/loss"] = loss.detach()
        logged[f"{stage}/neg_elbo"] = sum(terms.values()).detach()
        self.log_dict(logged, batch_size=batch_size, prog_bar=False, sync_dist=True)
        self.log(f"{stage}_loss", loss.detach(), batch_size=batch_size, prog_bar=True, logger=False)
        return loss

    def drawing_step(self, frames: Tensor) -> Tensor:
        """Train the drawing decoder on uint8 ``frames`` ``(drawing_updates · drawing_frames, H, W,
        3)`` (:meth:`drawing_pixels` draws a training step's): a decoder that learns to draw from
        the model's latent alongside training, as :mod:`models.decoder_refit` does afterwards. It
        takes ``drawing_updates`` Adam steps of its own optimiser (:meth:`drawing_optimiser`), each
        on the next ``drawing_frames`` of ``frames``, on

            −log p(I | x̄(I)) = ‖dec_ψ(x̄(I)) − I‖² / (2σ²) + const,   x̄(I) = E[q(x | I)],

        with x̄ encoded without gradient by the encoder in evaluation mode (its batch-norm running
        statistics, as every evaluation encodes), so it trains the drawing decoder alone and
        leaves the latent to the model's own loss. The decoder reads the
        :class:`nvae.networks.FourierFeatures` of x̄ standardised by a running mean and std of
        the steps' x̄ (momentum :data:`DRAWING_STANDARDISATION_MOMENTUM` per training step, the
        first step's own), which follow the latent as it moves and shrinks.

        Returns:
            The mean loss of its steps, detached.
        """
        count = self.hparams.drawing_frames
        modules = (self.encoder, self.posterior)
        modes = [module.training for module in modules]
        with torch.no_grad():
            for module in modules:
                module.eval()
            x = latent_mean(self.encode(frames)).float()
            for module, mode in zip(modules, modes):
                module.train(mode)
            encoding = self.drawing_decoder.encoding
            momentum = 1.0 if self.global_step == 0 else DRAWING_STANDARDISATION_MOMENTUM
            encoding.loc.lerp_(x.mean(0), momentum)
            encoding.scale.lerp_(x.std(0).clamp_min(torch.finfo(x.dtype).eps), momentum)
        optimiser = self.drawing_optimiser()
        losses = []
        for chunk, latents in zip(frames.split(count), x.split(count)):
            loss = -gaussian_image_log_likelihood(pixels_to_tensor(chunk), self.drawing_decoder(latents),
                                                  self.hparams.likelihood_std).mean()
            check_finite_loss(loss, {"drawing_reconstruction": loss}, self.global_step)
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
            losses.append(loss.detach())
        return torch.stack(losses).mean()

    def drawing_pixels(self, batch: dict[str, Tensor]) -> Tensor:
        """The ``drawing_updates · drawing_frames`` random frames, uint8 ``(N, H, W, 3)``, that the
        drawing decoder's steps of a training step fit: drawn from every frame of the training
        episodes where the trainer's datamodule holds them (memory-mapped), else from the batch's.
        A batch holds a few dozen poses in windows of consecutive frames, too few for many steps
        in a row on the same batch."""
        count = self.hparams.drawing_frames * self.hparams.drawing_updates
        datamodule = getattr(self._trainer, "datamodule", None)
        if hasattr(datamodule, "train_episodes"):
            episodes = datamodule.train_episodes()["pixels"]
            index = torch.randint(episodes.shape[0] * episodes.shape[1], (count,))
            return episodes[index // episodes.shape[1], index % episodes.shape[1]].to(batch["pixels"].device)
        frames = batch["pixels"].flatten(0, 1)
        return frames[torch.randint(len(frames), (count,), device=frames.device)]

    def drawing_optimiser(self) -> torch.optim.Optimizer:
        """The drawing decoder's own Adam, at ``drawing_lr``, made at its first use (once the
        model is on its device) with a resumed run's state where the checkpoint holds one. It is
        apart from the model's optimiser, which cannot step more than once per training step."""
        if self._drawing_optimiser is None:
            self._drawing_optimiser = torch.optim.Adam(self.drawing_decoder.parameters(), lr=self.hparams.drawing_lr)
            if self._drawing_optimiser_state is not None:
                self._drawing_optimiser.load_state_dict(self._drawing_optimiser_state)
                self._drawing_optimiser_state = None
        return self._drawing_optimiser

    def training_step(self, batch: dict[str, Tensor], batch_idx: int) -> Tensor:
        loss = self._shared_step(batch, "train")
        if self.drawing_decoder is not None:
            self.log("train/drawing_reconstruction", self.drawing_step(self.drawing_pixels(batch)),
                     batch_size=self.hparams.drawing_frames)
        self.log_dict({f"weight/{k}": float(v) for k, v in self.loss_weights().items()})
        if self.global_step % 50 == 0:
            with torch.no_grad():
                self.log_dict({f"diag/{k}": v for k, v in self.diagnostics(batch).items()}, sync_dist=True)
        return loss

    def validation_step(self, batch: dict[str, Tensor], batch_idx: int) -> Tensor:
        return self._shared_step(batch, "val")

    def on_validation_epoch_start(self) -> None:
        """Re-estimate the encoder's batch-norm statistics before each validation (precise BN):
        the running mean and variance become the plain mean and variance of the features of
        ``bn_frames`` training frames (a fixed random choice) under the current weights, by
        :func:`torch.optim.swa_utils.update_bn`. In training the encoder normalises its features
        over the batch; validation, the checkpoints and every evaluation use the running
        statistics instead, and a running average lags behind weights that move, which can fold
        the evaluated latent while the trained one is fine. No global random state is used."""
        datamodule = getattr(self.trainer, "datamodule", None)
        if self.hparams.bn_frames <= 0 or not hasattr(datamodule, "train_episodes"):
            return
        pixels = datamodule.train_episodes()["pixels"]  # (N, T+1, H, W, 3), memory-mapped
        frames_per_episode = pixels.shape[1]
        count = min(self.hparams.bn_frames, pixels.shape[0] * frames_per_episode)
        index = torch.randperm(pixels.shape[0] * frames_per_episode, generator=torch.Generator().manual_seed(0))[:count]
        frames = pixels[index // frames_per_episode, index % frames_per_episode]
        batches = [pixels_to_tensor(chunk.to(self.device)) for chunk in frames.split(512)]
        torch.optim.swa_utils.update_bn(batches, self.encoder)

    def setup(self, stage: str) -> None:
        """Check that the dataset (loaded by the DataModule's ``setup``, which runs first) has the
        image size and action size this model was built for."""
        datamodule = self.trainer.datamodule
        meta = getattr(datamodule, "meta", None)
        if meta is None:
            return
        where = f"the dataset {getattr(datamodule, 'path', '')}"
        if meta["image_size"] != self.image_size:
            raise UserError(
                f"{where} has {meta['image_size']} px images but the model takes {self.image_size} px; "
                "regenerate the dataset or delete it, or pass the matching --data.image_size"
            )
        if self.drawing_decoder is not None and self.trainer.world_size > 1:
            raise UserError("the drawing decoder (--model.drawing_frames) trains in one process only; with several, "
                            "leave it out and refit the decoder after fit (--decoder_refit_steps)")
        action_dim = self.hparams.get("action_dim")
        if action_dim is not None and len(meta["action_names"]) != action_dim:
            raise UserError(f"{where} has {len(meta['action_names'])} action dimensions but the model takes {action_dim}")

    def module_learning_rates(self) -> dict[str, float | None]:
        """Learning rates of named submodules that do not train at ``lr`` (None: at ``lr``): the
        decoder at ``decoder_lr``."""
        return {"decoder": self.hparams.decoder_lr}

    def configure_optimizers(self) -> torch.optim.Optimizer:
        """Adam, each submodule of :meth:`module_learning_rates` at its own rate (its parameter
        group named after it), the rest at ``lr``; the drawing decoder has its own
        (:meth:`drawing_optimiser`)."""
        groups = []
        claimed = {id(p) for p in self.drawing_decoder.parameters()} if self.drawing_decoder is not None else set()
        for name, lr in self.module_learning_rates().items():
            params = list(self.get_submodule(name).parameters())
            claimed |= {id(p) for p in params}
            groups.append({"params": params, "lr": self.hparams.lr if lr is None else lr, "name": name})
        rest = [p for p in self.parameters() if id(p) not in claimed]
        return torch.optim.Adam([{"params": rest}, *groups], lr=self.hparams.lr)

    def on_train_batch_start(self, batch, batch_idx: int) -> None:
        """Anneal the drawing decoder's learning rate along a half cosine, from ``drawing_lr`` at
        step 0 to 0 at the trainer's ``max_steps``: lr_k = drawing_lr · (1 + cos(π k / K)) / 2."""
        steps = self.trainer.max_steps
        if self.drawing_decoder is None or steps is None or steps <= 0:
            return
        fraction = min(self.global_step / steps, 1.0)
        for group in self.drawing_optimiser().param_groups:
            group["lr"] = self.hparams.drawing_lr * 0.5 * (1.0 + math.cos(math.pi * fraction))

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        checkpoint["model_class"] = f"{type(self).__module__}:{type(self).__qualname__}"
        if self._drawing_optimiser is not None:
            checkpoint[DRAWING_OPTIMISER_KEY] = self._drawing_optimiser.state_dict()

    def on_load_checkpoint(self, checkpoint: dict) -> None:
        """Keep a resumed run's drawing-decoder optimiser state for :meth:`drawing_optimiser`."""
        self._drawing_optimiser_state = checkpoint.get(DRAWING_OPTIMISER_KEY)
