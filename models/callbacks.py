"""Training-time pictures and checks for TensorBoard: latent maps, one-step predictions,
closed-loop control success and whether each action moves its own latent axis.

Drawn in callbacks, not inside the models, and only at validation.
"""

import lightning as L
import numpy as np
import torch
from torch import Tensor

from controllers.axes import AXES, Axes, Episodes, action_step_correlation, model_axes_agree
from controllers.episode import quick_control
from data_gen import make_env
from nvae.distributions import latent_mean
from nvae.encoding import encode_frames
from nvae.figures import latent_map_figure
from nvae.images import pixels_to_tensor
from nvae.metrics import (
    affine_r2,
    correlation_matrix,
    latent_axis_order,
    local_smoothness,
    match_axes,
    reconstruction_gain,
)


def _experiment(trainer: L.Trainer):
    """The TensorBoard ``SummaryWriter`` of the run, or None without a TensorBoard logger."""
    logger = trainer.logger
    experiment = getattr(logger, "experiment", None) if logger is not None else None
    return experiment if hasattr(experiment, "add_figure") else None


class LatentMapLogger(L.Callback):
    """At each validation, encode frames of the held-out episodes, log the latent map as a
    figure (pairwise panels; end-effector space too where the dataset records ``ee_pos``), and
    log ``val/pearson_min`` (the worst true axis's |r| with its matched latent axis),
    ``val/affine_r2``, ``val/local_smoothness`` (:func:`nvae.metrics.local_smoothness`, k = 10)
    and ``val/reconstruction_gain`` (:func:`nvae.metrics.reconstruction_gain` of the frames
    decoded from E[q(x | I)], over ``decoded_frames`` evenly spaced frames), and the same gain of
    the drawing decoder, where the model trains one, as ``val/drawing_reconstruction_gain``.

    Arguments:
        max_frames: frames of the validation episodes to encode.
        decoded_frames: frames among those that are decoded and scored.
    """

    def __init__(self, max_frames: int = 1500, decoded_frames: int = 500):
        self.max_frames, self.decoded_frames = max_frames, decoded_frames

    @torch.no_grad()
    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.sanity_checking:
            return
        datamodule = trainer.datamodule
        episodes = datamodule.val_episodes()
        pixels = episodes["pixels"].flatten(0, 1)[: self.max_frames]
        states = episodes["state"].flatten(0, 1)[: self.max_frames].float()
        latents = encode_frames(pl_module, pixels, batch_size=256)
        columns = torch.linspace(0, len(pixels) - 1, min(len(pixels), self.decoded_frames)).long()
        scored = latents[columns].to(pl_module.device)
        decoded = pl_module.decode(scored)
        targets = pixels_to_tensor(pixels[columns]).to(decoded)
        match = match_axes(correlation_matrix(latents, states))
        logged = {"val/pearson_min": match.abs_r.min(), "val/affine_r2": affine_r2(latents, states),
                  "val/reconstruction_gain": reconstruction_gain(decoded, targets)}
        if getattr(pl_module, "drawing_decoder", None) is not None:
            logged["val/drawing_reconstruction_gain"] = reconstruction_gain(pl_module.drawing_decoder(scored), targets)
        if len(states) > 10:
            logged["val/local_smoothness"] = local_smoothness(latents, states, k=10)
        pl_module.log_dict(logged)
        experiment = _experiment(trainer)
        if experiment is not None:
            meta = datamodule.meta
            ee_pos = episodes["ee_pos"].flatten(0, 1)[: self.max_frames].numpy() if "ee_pos" in episodes.keys() else None
            order = latent_axis_order(match, latents.shape[1])
            figure = latent_map_figure(states.numpy(), latents.numpy(), meta["state_low"], meta["state_high"],
                                       meta["state_names"], order, ee_pos)
            experiment.add_figure("latent_map", figure, global_step=trainer.global_step)


class ControlLogger(L.Callback):
    """At each validation, run a few short P-control episodes from pixels in the training
    environment (:func:`controllers.episode.quick_control`: u = clip(Kp (x_goal − x_t) / w_x), the
    paper's Kp = 8 per latent workspace width) and log ``val/control_success`` and
    ``val/control_final_error`` (median final true-state distance), so that training progress
    shows as controllability, not only as loss. Skipped for datasets that name no environment
    to run (``--data.path`` of recordings made without a simulator), and for models whose latent
    size does not fit ``axes``.

    Arguments:
        episodes: random start/goal pairs per validation (the same pairs every time).
        horizon_seconds: simulated seconds per episode (``round(horizon_seconds / Δt)``
            control steps).
        kp: P gain, action per latent width.
        tolerance: success radius, fraction of the largest side of the state box.
        seed: seed of the pairs.
        axes: the latent axes of each action, as in :func:`controllers.axes.control_axes`:
            ``"model"`` (axis i drives action i, the NVAE's; needs latent size = action size) or
            ``"matched"``, ``"actions"`` or ``"response"`` (measured again at each validation, on
            the true states or on the actions of the validation episodes, for models without the
            NVAE's tie of axis to action; need latent size ≥ action size). ``train.py
            --eval_axes`` sets it.
    """

    def __init__(self, episodes: int = 4, horizon_seconds: float = 15.0, kp: float = 8.0, tolerance: float = 0.05,
                 seed: int = 0, axes: Axes = "model"):
        if axes not in AXES:
            raise ValueError(f"unknown axes {axes!r}; valid: {', '.join(AXES)}")
        self.episodes, self.horizon_seconds, self.kp, self.tolerance, self.seed, self.axes = (
            episodes, horizon_seconds, kp, tolerance, seed, axes)
        self._env = None

    @torch.no_grad()
    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.sanity_checking or self.episodes < 1:
            return
        datamodule = trainer.datamodule
        hparams = datamodule.hparams
        if hparams.env is None:
            return
        if self._env is None:
            self._env = make_env(hparams.env, image_size=hparams.image_size, camera=hparams.get("camera"))
        actions = len(self._env.action_names)
        if pl_module.latent_dim != actions and not (self.axes != "model" and pl_module.latent_dim > actions):
            return
        was_training = pl_module.training
        pl_module.eval()
        validation = Episodes.of(datamodule.val_episodes(), "the validation episodes") if self.axes != "model" else None
        horizon = max(1, round(self.horizon_seconds / self._env.dt))
        summary = quick_control(pl_module, self._env, self.episodes, horizon, self.kp, self.tolerance, self.seed,
                                self.axes, validation)
        pl_module.train(was_training)
        pl_module.log_dict({"val/control_success": summary["success_rate"],
                            "val/control_final_error": summary["final_error_median"]})

    def teardown(self, trainer: L.Trainer, pl_module: L.LightningModule, stage: str) -> None:
        if self._env is not None:
            self._env.close()
            self._env = None


class ActionAxesLogger(L.Callback):
    """At each validation, check without the true state that each action moves the latent axis
    that the model ties to it forward, as the evaluation does
    (:func:`controllers.axes.action_agreement`): r_a, the Pearson r of action a with the step
    μ_{t+1,a} − μ_{t,a} of its own latent axis over whole validation episodes, and whether the
    Hungarian matching of |r| between actions and latent steps is the identity with positive
    signs. Logs ``val/action_own_r_min`` (min_a r_a), ``val/action_agreement`` (1 where the
    matching is the model's own axes, else 0) and ``val/action_axes_margin``, how much better the
    matched axes follow the actions than the model's own: Σ_a |r_π(a),a| − Σ_a r_a ≥ 0 (0 where
    they agree). Skipped for models whose latent size is not the number of actions (no axis is
    tied to an action).

    Arguments:
        max_frames: at most this many frames of whole validation episodes, evenly spaced.
    """

    def __init__(self, max_frames: int = 1024):
        self.max_frames = max_frames

    @torch.no_grad()
    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.sanity_checking:
            return
        episodes = trainer.datamodule.val_episodes()
        if pl_module.latent_dim != episodes["action"].shape[-1]:
            return
        validation = Episodes.of(episodes, "the validation episodes")
        corr, _ = action_step_correlation(pl_module, validation, self.max_frames, progress=None)
        match = match_axes(corr)
        pl_module.log_dict({"val/action_own_r_min": corr.diagonal().min(),
                            "val/action_agreement": float(model_axes_agree(match)),
                            "val/action_axes_margin": match.abs_r.sum() - corr.diagonal().sum()})


class PredictionLogger(L.Callback):
    """At each validation, for models that predict frames
    (:meth:`models.base.LatentModel.one_step_predictions`), log ``val/prediction_gain``
    (:func:`nvae.metrics.reconstruction_gain` of the one-step predictions of the first
    ``windows`` held-out windows) and an image grid of the first of those windows, from the same
    pass of the model: rows are the target frames I_{t+1}, the one-step predictions decoded from
    the transition prior, and the posterior reconstructions, then, where the model trains a
    drawing decoder (:meth:`models.base.LatentModel.drawing_step`), its drawing of the targets
    from their latent means.

    Arguments:
        max_steps: columns (time steps) in the grid.
        windows: held-out windows whose predictions are scored.
    """

    def __init__(self, max_steps: int = 8, windows: int = 16):
        self.max_steps, self.windows = max_steps, windows

    @torch.no_grad()
    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.sanity_checking:
            return
        batch = next(iter(trainer.datamodule.val_dataloader()))
        windows = {key: value[: self.windows].to(pl_module.device) for key, value in batch.items()}
        cuda = [pl_module.device.index or 0] if pl_module.device.type == "cuda" else []
        with torch.random.fork_rng(devices=cuda):  # the pass leaves the training's random streams alone
            rows = pl_module.one_step_predictions(windows)  # one pass: scored, and its first window drawn
        if rows is None:
            return
        pl_module.log("val/prediction_gain", reconstruction_gain(rows["prediction"].flatten(0, 1),
                                                                 rows["target"].flatten(0, 1)))
        experiment = _experiment(trainer)
        if experiment is not None:
            shown = [rows[name][0, : self.max_steps] for name in ("target", "prediction", "reconstruction")]
            if getattr(pl_module, "drawing_decoder", None) is not None:
                shown.append(pl_module.drawing_decoder(latent_mean(pl_module.encode(shown[0]))))
            grid = image_grid(shown)
            experiment.add_image("one_step_predictions", grid, global_step=trainer.global_step)


def image_grid(rows: list[Tensor], pad: int = 1) -> np.ndarray:
    """Stack rows of images ``(N, 3, H, W)`` into one ``(3, rows·(H+pad), N·(W+pad))`` array."""
    padded = [torch.nn.functional.pad(row.clamp(0, 1).cpu(), (0, pad, 0, pad), value=1.0) for row in rows]
    return torch.cat([torch.cat(list(row), dim=-1) for row in padded], dim=-2).numpy()
