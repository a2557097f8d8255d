"""Re-label the latent axes so that each action moves its own axis forward, from the robot's frames
and actions alone.

While the NVAE holds its transition at A = 0, B = −d, C = 1 (:class:`models.nvae.NVAE`'s warm-up),
the prior is the same on every latent axis, so reordering the axes leaves it unchanged, except
that its action term pushes axis a forward by C u_a. A latent that training laid out with action
a moving axis π(a), or moving it backwards, pays that term on every step, and P control on the
model's axes (axis a drives action a) pushes such axes away from their goals. The check of
:func:`controllers.axes.action_agreement` finds π and the signs s from the steps of the latent
means that the validation episodes' actions are taken in, and

    x'_a = s_a x_π(a)

renames the axes: the posterior's mean and scale rows are reordered (and the means' signs
flipped), and the decoder's input columns take the inverse map, so the model encodes, draws and
scores every frame as before, and only which axis is called a changes. The optimiser's moment
estimates follow their parameters (the first moments with the signs, the second without).
"""

from functools import partial

import lightning as L
import torch
from torch import Tensor, nn

from controllers.axes import Episodes, action_step_correlation, model_axes_agree
from nvae.distributions import DiagonalGaussianHead
from nvae.errors import UserError
from nvae.metrics import match_axes
from nvae.networks import ConvDecoder


def _first_decoder_layer(decoder: nn.Module) -> nn.Linear:
    """The linear layer of a :class:`ConvDecoder` that reads the latent itself."""
    if not isinstance(decoder, ConvDecoder) or decoder.encoding is not None:
        raise UserError("re-labelling the latent axes needs the convolutional decoder without Fourier features of "
                        "the latent (--model.decoder_fourier_bands 0)")
    return next(module for module in decoder.stem if isinstance(module, nn.Linear))


def _rows(tensor: Tensor, latent_dim: int, perm: Tensor, signs: Tensor) -> Tensor:
    """The head's output rows ``(2 D, ...)`` for x'_a = s_a x_π(a): mean rows reordered with their
    signs, scale rows reordered."""
    shape = (-1,) + (1,) * (tensor.dim() - 1)
    loc, raw = tensor[:latent_dim], tensor[latent_dim:]
    return torch.cat([loc[perm] * signs.to(tensor).reshape(shape), raw[perm]])


def _columns(tensor: Tensor, perm: Tensor, signs: Tensor) -> Tensor:
    """The decoder's input columns ``(..., D)`` for x = the inverse map of x': column a of the
    new weight is s_a times column π(a) of the old."""
    return tensor[:, perm] * signs.to(tensor)


def realign_latent_axes(model: nn.Module, perm: Tensor, signs: Tensor,
                        optimizer: torch.optim.Optimizer | None = None) -> None:
    """Rename the model's latent axes to x'_a = s_a x_π(a) (module docstring), in place, with the
    Adam moments of the changed parameters (``optimizer``, if given).

    Raises:
        UserError: the model's posterior is not the diagonal Gaussian, or its decoder reads the
            latent through Fourier features, or it trains a drawing decoder.
    """
    head = model.posterior
    if not isinstance(head, DiagonalGaussianHead):
        raise UserError("re-labelling the latent axes needs the diagonal posterior (--model.posterior diagonal)")
    if getattr(model, "drawing_decoder", None) is not None:
        raise UserError("re-labelling the latent axes does not support a drawing decoder (--model.drawing_frames 0)")
    first = _first_decoder_layer(model.decoder)
    perm, signs, latent_dim = perm.to(head.linear.weight.device), signs.float(), model.latent_dim
    state = optimizer.state if optimizer is not None else {}
    rows, columns = partial(_rows, latent_dim=latent_dim, perm=perm), partial(_columns, perm=perm)
    with torch.no_grad():
        for parameter, renamed in ((head.linear.weight, rows), (head.linear.bias, rows), (first.weight, columns)):
            moments = state.get(parameter, {})
            for key, sign in (("exp_avg", signs), ("exp_avg_sq", signs.abs())):  # g moves with x, g² without sign
                if key in moments:
                    moments[key].copy_(renamed(moments[key], signs=sign))
            parameter.copy_(renamed(parameter, signs=signs))


class ActionAxesAlignment(L.Callback):
    """At the first validation at or after ``step``, while the NVAE's transition is still held at
    its initial values, check on the validation episodes that each action moves its own latent
    axis forward; where it does not, rename the axes so that it does
    (:func:`realign_latent_axes`). Once per run; a resumed run remembers whether it has checked.
    Logs ``val/axes_realigned`` (1 where the axes were renamed) and prints what it did.

    Arguments:
        step: the first step at which to check; None (the default) never checks.
        max_frames: at most this many frames of whole validation episodes, evenly spaced.
    """

    def __init__(self, step: int | None = None, max_frames: int = 4096):
        if step is not None and step < 0:
            raise ValueError(f"step must be >= 0, got {step}")
        self.step, self.max_frames = step, max_frames
        self.checked = False

    def setup(self, trainer: L.Trainer, pl_module: L.LightningModule, stage: str) -> None:
        held = getattr(pl_module.hparams, "transition_warmup_steps", None)
        if self.step is not None and (held is None or self.step >= held):
            raise UserError(f"--align_axes.step {self.step} needs the NVAE with its transition held beyond that step "
                            f"(--model.transition_warmup_steps > {self.step})")

    @torch.no_grad()
    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if self.step is None or self.checked or trainer.sanity_checking or trainer.global_step < self.step:
            return
        self.checked = True
        if trainer.global_step >= pl_module.hparams.transition_warmup_steps:
            return  # the transition has been learning: the axes are no longer interchangeable
        episodes = trainer.datamodule.val_episodes()
        validation = Episodes.of(episodes, "the validation episodes")
        corr, _ = action_step_correlation(pl_module, validation, self.max_frames, progress=None)
        match = match_axes(corr)
        realigned = not model_axes_agree(match)
        if realigned:
            perm, signs = match.perm, match.signs
            realign_latent_axes(pl_module, perm, signs, trainer.optimizers[0] if trainer.optimizers else None)
            names = ", ".join(f"action {a} -> {'' if s > 0 else '-'}x{int(l)}" for a, (l, s) in
                              enumerate(zip(perm.tolist(), signs.tolist())))
            print(f"step {trainer.global_step}: the actions moved other latent axes ({names}); renamed the axes "
                  "so that each action moves its own forward", flush=True)
        pl_module.log("val/axes_realigned", float(realigned))

    def state_dict(self) -> dict:
        return {"checked": self.checked}

    def load_state_dict(self, state_dict: dict) -> None:
        self.checked = state_dict["checked"]
