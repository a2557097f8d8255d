"""Training-time pictures for TensorBoard: latent maps and one-step predictions.

Drawn in callbacks, not inside the models, and only at validation.
"""

import lightning as L
import numpy as np
import torch
from torch import Tensor

from nvae.distributions import latent_mean
from nvae.figures import latent_map_figure
from nvae.metrics import affine_r2, pearson_per_axis


def _experiment(trainer: L.Trainer):
    """The TensorBoard ``SummaryWriter`` of the run, or None without a TensorBoard logger."""
    logger = trainer.logger
    experiment = getattr(logger, "experiment", None) if logger is not None else None
    return experiment if hasattr(experiment, "add_figure") else None


class LatentMapLogger(L.Callback):
    """At each validation, encode frames of the held-out episodes, log the latent map as a
    figure, and log ``val/pearson_min`` (the worst true axis's |r| with its matched latent
    axis) and ``val/affine_r2``.

    Arguments:
        max_frames: frames of the validation episodes to encode.
    """

    def __init__(self, max_frames: int = 1500):
        self.max_frames = max_frames

    @torch.no_grad()
    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.sanity_checking:
            return
        datamodule = trainer.datamodule
        episodes = datamodule.val_episodes()
        pixels = episodes["pixels"].flatten(0, 1)[: self.max_frames]
        states = episodes["state"].flatten(0, 1)[: self.max_frames].float()
        latents = torch.cat([latent_mean(pl_module.encode(chunk.to(pl_module.device))).cpu() for chunk in pixels.split(256)])
        pearson = pearson_per_axis(latents, states)
        pl_module.log_dict({"val/pearson_min": pearson.min(), "val/affine_r2": affine_r2(latents, states)})
        experiment = _experiment(trainer)
        if experiment is not None:
            meta = datamodule.meta
            figure = latent_map_figure(
                states.numpy(), latents.numpy(), meta["state_low"], meta["state_high"], meta["state_names"]
            )
            experiment.add_figure("latent_map", figure, global_step=trainer.global_step)


class PredictionLogger(L.Callback):
    """At each validation, log an image grid of one held-out window: rows are the target
    frames I_{t+1}, the one-step predictions decoded from the transition prior, and the
    posterior reconstructions (for models that provide ``one_step_predictions``).

    Arguments:
        max_steps: columns (time steps) in the grid.
    """

    def __init__(self, max_steps: int = 8):
        self.max_steps = max_steps

    @torch.no_grad()
    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        experiment = _experiment(trainer)
        if trainer.sanity_checking or experiment is None or not hasattr(pl_module, "one_step_predictions"):
            return
        batch = next(iter(trainer.datamodule.val_dataloader()))
        batch = {key: value[:1].to(pl_module.device) for key, value in batch.items()}
        rows = pl_module.one_step_predictions(batch)
        grid = image_grid([rows[name][0, : self.max_steps] for name in ("target", "prediction", "reconstruction")])
        experiment.add_image("one_step_predictions", grid, global_step=trainer.global_step)


def image_grid(rows: list[Tensor], pad: int = 1) -> np.ndarray:
    """Stack rows of images ``(N, 3, H, W)`` into one ``(3, rows·(H+pad), N·(W+pad))`` array."""
    padded = [torch.nn.functional.pad(row.clamp(0, 1).cpu(), (0, pad, 0, pad), value=1.0) for row in rows]
    return torch.cat([torch.cat(list(row), dim=-1) for row in padded], dim=-2).numpy()
