"""Refit a trained NVAE's transition on its own frozen latents, so that it predicts.

The arms' recipe holds A, B, C at their initial values for the whole run (learning them shrinks
the latent while it forms), so its transition predicts with the prior's fixed push, not with the
latent's own step, and a frame decoded from its prediction shows the arm in the wrong place.
This stage fits the transition afterwards to the latent means of the training episodes, with the
encoder frozen, so the latent that control acts on is left exactly as it was:

    min_ψ  Σ_t ‖x̄_t + Δt v_{t+1} − x̄_{t+1}‖² / ‖x̄_{t+1} − x̄_t‖²_mean,
    v_{t+1} = v̄_t + Δt (A x̄_t + B v̄_t + C u_t),   [A, B, C] = f_ψ(x̄_t, v̄_t, u_t),
    x̄_t = E[q(x | I_t)],   v̄_t = (x̄_t − x̄_{t−1}) / Δt,

the squared error of the prior's mean (:class:`nvae.transition.NewtonianTransition`, its
parameterisation and constraints unchanged) over the mean squared step, by Adam from the trained
ψ over random transitions, with the learning rate decayed to 0 along a half cosine. The
denominator is a constant: it only makes the loss read as a share of the step (0: every step
predicted, 1: no better than standing still).

A refit can only help: the refit transition replaces the trained one only if the one-step
prediction gain on the validation episodes (:func:`prediction_gain`: the decoded predictions of
:meth:`models.nvae.NVAE.one_step_predictions` against the frames one step ahead) is higher;
otherwise the checkpoint keeps its transition, and the record says which was kept. The
validation episodes are thereby the selection set; the evaluation's latent map scores the
prediction gain on other held-out sequences.
"""

import time
from pathlib import Path

import torch
from torch import Tensor
from tqdm import tqdm

from models import LatentModel, load_checkpoint
from models.decoder_refit import write_checkpoint
from nvae.encoding import encode_frames
from nvae.images import pixels_to_tensor, tensor_to_pixels
from nvae.metrics import reconstruction_gain
from nvae.transition import NewtonianTransition, transition_inputs

RECORD_KEY = "transition_refit"
STEPS, LR, BATCH_SIZE = 2000, 3e-3, 256
EPISODES = 500  # random training episodes whose transitions are fitted (0: all of them)
VAL_EPISODES = 64  # validation episodes scored (the first ones)


def refittable(model: LatentModel) -> bool:
    """Whether the model has a Newtonian transition with parameters to refit: an NVAE whose A, B, C
    are not the fixed double integrator (the E2C's locally linear transition is another model)."""
    transition = getattr(model, "transition", None)
    return isinstance(transition, NewtonianTransition) and any(True for _ in transition.parameters())


@torch.no_grad()
def latent_transitions(model: LatentModel, episodes) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """The transitions of whole episodes (``pixels`` uint8 ``(N, T+1, H, W, 3)``, ``action``
    ``(N, T, A)``) in the frozen latent: x̄_t, v̄_t, u_t and x̄_{t+1}, each ``(N·(T−1), ·)``,
    for t = 1 … T−1 (v̄_t needs x̄_{t−1}), as the model's loss pairs them."""
    pixels, actions = episodes["pixels"], episodes["action"]
    n, frames = pixels.shape[:2]
    x = encode_frames(model, pixels.flatten(0, 1)).reshape(n, frames, -1)
    x_t, v_t, u_t = transition_inputs(x, actions.to(x.dtype), model.transition.dt)
    return tuple(part.flatten(0, 1) for part in (x_t, v_t, u_t, x[:, 2:]))


def mean_squared_step(x_t: Tensor, x_next: Tensor) -> Tensor:
    """‖x̄_{t+1} − x̄_t‖² averaged over the transitions, the loss's constant denominator (at least
    the smallest positive float, so that a latent that never moves divides by no zero)."""
    return (x_next - x_t).pow(2).sum(-1).mean().clamp_min(torch.finfo(x_t.dtype).tiny)


def relative_step_error(model: LatentModel, transitions: tuple[Tensor, Tensor, Tensor, Tensor]) -> float:
    """The loss of the module docstring: the mean squared error of the prior's mean over the mean
    squared step of the latent, on the given transitions."""
    x_t, v_t, u_t, x_next = transitions
    device = model.device
    with torch.no_grad():
        prior, _ = model.transition(x_t.to(device), v_t.to(device), u_t.to(device))
        error = (prior.mean.cpu() - x_next).pow(2).sum(-1).mean()
    return float(error / mean_squared_step(x_t, x_next))


def refit_transition(model: LatentModel, transitions: tuple[Tensor, Tensor, Tensor, Tensor], steps: int = STEPS, *,
                     lr: float = LR, batch_size: int = BATCH_SIZE, seed: int = 0, progress: bool = True) -> None:
    """Fit ``model.transition`` in place to ``transitions`` (:func:`latent_transitions`) in
    ``steps`` Adam steps of ``batch_size`` random transitions, from its trained parameters (see the
    module docstring). The model is left in eval mode."""
    model.eval()
    device = model.device
    x_t, v_t, u_t, x_next = (part.to(device) for part in transitions)
    step_scale = mean_squared_step(x_t, x_next)
    transition = model.transition.train()
    optimiser = torch.optim.Adam(transition.parameters(), lr=lr)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, T_max=max(steps, 1))
    generator = torch.Generator().manual_seed(seed)
    for _ in tqdm(range(steps), desc="transition refit", unit="step", leave=False, disable=None if progress else True):
        index = torch.randint(len(x_t), (batch_size,), generator=generator).to(device)
        prior, _ = transition(x_t[index], v_t[index], u_t[index])
        loss = (prior.mean - x_next[index]).pow(2).sum(-1).mean() / step_scale
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
        schedule.step()
    transition.eval()


@torch.no_grad()
def prediction_gain(model: LatentModel, episodes, seed: int = 0, batch_size: int = 16) -> float:
    """:func:`nvae.metrics.reconstruction_gain` of the model's decoded one-step predictions of
    whole episodes against the frames one step ahead (:meth:`models.nvae.NVAE.one_step_predictions`,
    its posterior sampled with ``seed``), rounded to 8 bits as the evaluation's are."""
    model.eval()
    predicted, targets = [], []
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        for start in range(0, len(episodes["pixels"]), batch_size):
            batch = {key: episodes[key][start:start + batch_size].to(model.device) for key in ("pixels", "action")}
            rows = model.one_step_predictions(batch)
            predicted.append(tensor_to_pixels(rows["prediction"].flatten(0, 1)).cpu())
            targets.append(tensor_to_pixels(rows["target"].flatten(0, 1)).cpu())
    return reconstruction_gain(pixels_to_tensor(torch.cat(predicted)), pixels_to_tensor(torch.cat(targets)))


def refit_checkpoint(path: str | Path, train_episodes, val_episodes, steps: int = STEPS, *, lr: float = LR,
                     batch_size: int = BATCH_SIZE, seed: int = 0, device: str | torch.device = "cpu") -> dict | None:
    """Refit the transition of the checkpoint at ``path`` on ``train_episodes`` (see
    :func:`refit_transition`), keep the refit transition only if its :func:`prediction_gain` on
    ``val_episodes`` is higher than the trained one's (else the state dict is left as it is), and
    write the checkpoint back in place, atomically, with a record under ``"transition_refit"``:
    the steps, the learning rate, the batch size, the transitions fitted, ``kept`` (``"refit"`` or
    ``"trained"``), the validation prediction gains ``val_prediction_gain_before`` (the trained
    transition's), ``_refit`` and ``_after`` (the kept one's), and the same for
    ``val_relative_step_error`` (:func:`relative_step_error`), and the stage's wall ``seconds``
    (loading, encoding, fitting and scoring; not the writing). A checkpoint that already holds the
    record is left as it is; None, and the file untouched, for a model without a transition to
    refit (:func:`refittable`).

    Returns:
        The record, or None.
    """
    path = Path(path)
    checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    if RECORD_KEY in checkpoint:
        return checkpoint[RECORD_KEY]
    start = time.perf_counter()
    model, _ = load_checkpoint(path, device)
    if not refittable(model):
        return None
    fitted = latent_transitions(model, train_episodes)
    validation = latent_transitions(model, val_episodes)
    gain_before, error_before = prediction_gain(model, val_episodes, seed), relative_step_error(model, validation)
    refit_transition(model, fitted, steps, lr=lr, batch_size=batch_size, seed=seed)
    gain_refit, error_refit = prediction_gain(model, val_episodes, seed), relative_step_error(model, validation)
    kept = "refit" if gain_refit > gain_before else "trained"  # a diverged refit's NaN gain keeps the trained one
    record = {"steps": steps, "lr": lr, "batch_size": batch_size, "transitions": len(fitted[0]), "kept": kept,
              "val_prediction_gain_before": gain_before, "val_prediction_gain_refit": gain_refit,
              "val_prediction_gain_after": gain_refit if kept == "refit" else gain_before,
              "val_relative_step_error_before": error_before, "val_relative_step_error_refit": error_refit,
              "val_relative_step_error_after": error_refit if kept == "refit" else error_before,
              "seconds": round(time.perf_counter() - start, 1)}
    if kept == "refit":
        checkpoint["state_dict"] = {k: v.cpu() for k, v in model.state_dict().items()}
    checkpoint[RECORD_KEY] = record
    write_checkpoint(checkpoint, path)
    return record


def refit_run(path: str | Path, datamodule, steps: int = STEPS, episodes: int = EPISODES, seed: int = 0,
              device: str | torch.device = "cpu", *, lr: float = LR) -> dict | None:
    """:func:`refit_checkpoint` on ``episodes`` random training episodes of a set-up
    :class:`data_gen.datamodule.SequenceDataModule` (0: all of them), scored on its first
    :data:`VAL_EPISODES` validation episodes."""
    train = datamodule.train_episodes()
    chosen = torch.randperm(len(train), generator=torch.Generator().manual_seed(seed))[:episodes or None]
    return refit_checkpoint(path, train[chosen], datamodule.val_episodes()[:VAL_EPISODES], steps, lr=lr, seed=seed,
                            device=device)
