"""Numerical guards for training: stop on a non-finite loss or gradient, never write a bad
checkpoint, and warn when the posterior collapses."""

import lightning as L
import torch
from lightning.pytorch.utilities import rank_zero_warn
from torch import Tensor

from nvae.errors import UserError


class NumericalFault(UserError):
    """A non-finite loss, gradient or parameter: training stops and no checkpoint is written."""


def _terms_text(terms: dict[str, Tensor]) -> str:
    return ", ".join(f"{name}={float(value):.4g}" for name, value in terms.items())


def check_finite_loss(loss: Tensor, terms: dict[str, Tensor], step: int, stage: str = "train") -> None:
    """Raise :class:`NumericalFault` naming the step and the non-finite terms if ``loss`` is not
    finite (one device synchronisation when it is)."""
    if torch.isfinite(loss.detach()):
        return
    bad = [name for name, value in terms.items() if not torch.isfinite(value.detach())]
    culprit = f"loss term {', '.join(repr(n) for n in bad)}" if bad else "the weighted sum of finite loss terms"
    raise NumericalFault(
        f"non-finite {stage} loss at step {step}: {culprit} ({_terms_text(terms)}); training stopped, "
        "checkpoints written before this step are kept; try a lower --model.lr or --trainer.gradient_clip_val"
    )


def first_non_finite(named: dict[str, Tensor]) -> str | None:
    """The name of the first tensor of ``named`` with a non-finite entry, or None (one device
    synchronisation when all are finite)."""
    tensors = [t.detach() for t in named.values()]
    if not tensors or torch.isfinite(torch.nn.utils.get_total_norm(tensors, norm_type=float("inf"))):
        return None
    return next(name for name, t in zip(named, tensors) if not torch.isfinite(t).all())


class NumericalGuard(L.Callback):
    """Stops training before the optimiser applies a non-finite gradient, and refuses to write a
    checkpoint whose parameters are not finite, so the last good checkpoint is never overwritten.

    A non-finite loss is caught earlier, in the model's shared step (:func:`check_finite_loss`).
    With a gradient scaler (``--trainer.precision 16-mixed``) overflowing gradients are the
    scaler's business (it skips the step), so gradients are not checked there.
    """

    def on_before_optimizer_step(self, trainer: L.Trainer, pl_module: L.LightningModule, optimizer) -> None:
        if getattr(trainer.precision_plugin, "scaler", None) is not None:
            return
        grads = {name: p.grad for name, p in pl_module.named_parameters() if p.grad is not None}
        bad = first_non_finite(grads)
        if bad is not None:
            raise NumericalFault(
                f"non-finite gradient at step {trainer.global_step} (first in parameter {bad}; the loss terms "
                "were finite); training stopped before the update, checkpoints written before this step are "
                "kept; try a lower --model.lr or --trainer.gradient_clip_val"
            )

    def on_save_checkpoint(self, trainer: L.Trainer, pl_module: L.LightningModule, checkpoint: dict) -> None:
        bad = first_non_finite(dict(pl_module.named_parameters()))
        if bad is not None:
            raise NumericalFault(f"refusing to write a checkpoint at step {trainer.global_step}: parameter {bad} is not finite")


def latent_information(samples: Tensor) -> Tensor:
    """Per-dimension KL from the posterior to the aggregate posterior, in nats, for Gaussian
    moments: ½ log(1 + Var_I E_q[x_d | I] / E_I Var_q[x_d | I]), the information each latent
    dimension carries about the image (zero for a collapsed dimension, whatever the image).

    Arguments:
        samples: ``(K, N, D)``, K ≥ 2 samples of q(x | I) for each of N images.

    Returns:
        ``(D,)``.
    """
    within = samples.var(0).mean(0)
    between = (samples.mean(0).var(0) - within / len(samples)).clamp_min(0)  # less the K-sample mean's own noise
    return 0.5 * torch.log1p(between / within.clamp_min(1e-12))


class CollapseMonitor(L.Callback):
    """Watches for posterior collapse: every ``every_n_steps`` training steps, logs
    ``collapse/min_information`` (the smallest per-dimension KL of :func:`latent_information`
    over the training batch, nats) and ``collapse/dims``, the number of dimensions below
    ``threshold``; when a dimension has stayed below it for ``patience_steps`` steps, warns in the
    console and in TensorBoard (text ``warnings/posterior_collapse``).

    Arguments:
        threshold: nats under which a latent dimension counts as collapsed.
        patience_steps: steps a dimension must stay collapsed before the warning.
        every_n_steps: steps between checks (one encoder pass over the batch each).
        samples: posterior samples per image.
    """

    def __init__(self, threshold: float = 0.01, patience_steps: int = 500, every_n_steps: int = 50, samples: int = 8):
        self.threshold = threshold
        self.patience_steps = patience_steps
        self.every_n_steps = every_n_steps
        self.samples = samples
        self.collapsed_since: int | None = None
        self.warned = False

    @torch.no_grad()
    def on_train_batch_end(self, trainer: L.Trainer, pl_module: L.LightningModule, outputs, batch, batch_idx: int) -> None:
        step = trainer.global_step
        if step % self.every_n_steps:
            return
        information = trainer.strategy.reduce(self.information(pl_module, batch["pixels"]), reduce_op="mean")
        collapsed = information < self.threshold
        pl_module.log_dict({"collapse/min_information": information.min(), "collapse/dims": collapsed.sum().float()})
        if not collapsed.any():
            self.collapsed_since = None
            return
        self.collapsed_since = step if self.collapsed_since is None else self.collapsed_since
        if step - self.collapsed_since >= self.patience_steps and not self.warned:
            self.warned = True
            self._warn(trainer, collapsed, information, step)

    def information(self, pl_module: L.LightningModule, pixels: Tensor) -> Tensor:
        """:func:`latent_information` ``(D,)`` of the model's posterior over the frames ``pixels``."""
        samples = pl_module.encode(pixels).sample((self.samples,))
        return latent_information(samples.flatten(1, -2).float())  # (K, N, D)

    def _warn(self, trainer: L.Trainer, collapsed: Tensor, information: Tensor, step: int) -> None:
        dims = collapsed.nonzero().flatten().tolist()
        message = (
            f"posterior collapse: latent dimension(s) {dims} have carried less than {self.threshold} nats "
            f"about the image since step {self.collapsed_since} (now step {step}; per-dimension KL to the "
            f"aggregate posterior {[round(v, 4) for v in information.tolist()]})"
        )
        rank_zero_warn(message)
        experiment = getattr(trainer.logger, "experiment", None) if trainer.logger is not None else None
        if trainer.is_global_zero and hasattr(experiment, "add_text"):
            experiment.add_text("warnings/posterior_collapse", message, global_step=step)

    def state_dict(self) -> dict:
        return {"collapsed_since": self.collapsed_since, "warned": self.warned}

    def load_state_dict(self, state_dict: dict) -> None:
        self.collapsed_since, self.warned = state_dict["collapsed_since"], state_dict["warned"]
