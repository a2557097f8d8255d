"""Refit a trained model's decoder on its own frozen latents, so that it draws the robot.

During training the decoder is asked to draw the frame one step ahead from the transition's
noisy prediction while the latent it reads still moves and shrinks, and it learns little more
than the background. The representation itself holds the picture: a decoder trained afterwards
on the frozen latent means draws the robot. This stage trains such a decoder and makes it the
model's own, leaving the encoder, the posterior and the transition (everything control uses)
untouched:

    min_ψ  E_I ‖dec_ψ(x̄(I)) − I‖² / (2σ²),   x̄(I) = E[q(x | I)] with the encoder frozen,

by Adam over random training frames, with the learning rate decayed to 0 along a half cosine.
The new decoder is a :class:`nvae.networks.ConvDecoder` of the model's widths on the
:class:`nvae.networks.FourierFeatures` of the latent, standardised with the mean and std of the
fitted frames' latents: a network on the latent alone learns the sharp edges of a small moving
object several times more slowly. Its stem is linear by default; ``stem_hidden`` gives it two
hidden layers, which draw a thin arm, whose place in the image is a nonlinear function of its
joint angles, in fewer steps (at a lower learning rate: it is less stable).

A refit can only help: the refit decoder replaces the trained one only if its reconstruction
gain on the validation frames is higher than the trained decoder's; otherwise the checkpoint
keeps the trained decoder, and the record says which was kept (:func:`refit_checkpoint`). The
validation frames are thereby the selection set, so the kept decoder's validation gain is biased
upwards; the evaluation's latent map scores other held-out frames (states rendered at rest), or,
for a dataset without a simulator, frames of the same validation episodes.

The same choice settles the drawing decoder, which learns the same map alongside training
(``--model.drawing_frames``, :meth:`models.base.LatentModel.drawing_loss`) at no separate stage:
:func:`keep_drawing_decoder` makes it the checkpoint's decoder where it scores higher, and a
refit after it then has to beat it.
"""

import os
from pathlib import Path

import torch
from torch import Tensor
from tqdm import tqdm

from models import LatentModel, load_checkpoint
from nvae.elbo import gaussian_image_log_likelihood
from nvae.encoding import encode_frames
from nvae.images import pixels_to_tensor
from nvae.metrics import reconstruction_gain
from nvae.networks import FOURIER_BANDS, ConvDecoder

RECORD_KEY = "decoder_refit"
DRAWING_RECORD_KEY = "drawing_decoder"
STEPS, LR, BATCH_SIZE = 3000, 1e-2, 36
STEM_HIDDEN = 0  # a linear stem
FRAMES = 10_000  # random training frames fitted (0: all of them)


@torch.no_grad()
def decoded_gain(model: LatentModel, pixels: Tensor, latents: Tensor | None = None, batch_size: int = 256) -> float:
    """:func:`nvae.metrics.reconstruction_gain` of decode(E[q(x | I)]) on uint8 frames; pass their
    latent means ``latents`` if they are already encoded."""
    x = encode_frames(model, pixels, batch_size) if latents is None else latents
    decoded = torch.cat([model.decode(chunk.to(model.device)) for chunk in x.split(batch_size)])
    return reconstruction_gain(decoded.cpu(), pixels_to_tensor(pixels))


def refit_decoder(model: LatentModel, train_pixels: Tensor, steps: int = STEPS, *, lr: float = LR, batch_size: int = BATCH_SIZE,
                  fourier_bands: int = FOURIER_BANDS, stem_hidden: int = STEM_HIDDEN, seed: int = 0,
                  precision: str = "32-true", progress: bool = True) -> None:
    """Replace ``model.decoder`` by a new decoder fitted to the frozen latent means of
    ``train_pixels`` (uint8 ``(N, H, W, 3)``) in ``steps`` Adam steps of ``batch_size`` random
    frames (see the module docstring), and record its ``decoder_fourier_bands`` and
    ``decoder_stem_hidden`` in ``model.hparams``. With ``precision="bf16-mixed"`` the decoder's forward pass runs under
    ``torch.autocast`` in bf16 (its weights stay fp32), as training does. The model is left in
    eval mode."""
    model.eval()
    x = encode_frames(model, train_pixels).to(model.device)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        decoder = ConvDecoder(model.latent_dim, model.image_size, model.hparams.decoder_channels, fourier_bands,
                              stem_hidden)
    decoder.encoding.loc.copy_(x.mean(0))
    decoder.encoding.scale.copy_(x.std(0).clamp_min(torch.finfo(x.dtype).eps))
    decoder.to(model.device).train()
    optimiser = torch.optim.Adam(decoder.parameters(), lr=lr)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, T_max=max(steps, 1))
    generator = torch.Generator().manual_seed(seed)
    for _ in tqdm(range(steps), desc="decoder refit", unit="step", leave=False, disable=None if progress else True):
        index = torch.randint(len(x), (batch_size,), generator=generator)
        images = pixels_to_tensor(train_pixels[index]).to(model.device)
        with torch.autocast(model.device.type, dtype=torch.bfloat16, enabled=precision == "bf16-mixed"):
            decoded = decoder(x[index])
        likelihood = gaussian_image_log_likelihood(images, decoded.float(), model.hparams.likelihood_std)
        optimiser.zero_grad(set_to_none=True)
        (-likelihood.mean()).backward()
        optimiser.step()
        schedule.step()
    model.decoder = decoder.eval()
    model.hparams.decoder_fourier_bands = fourier_bands
    model.hparams.decoder_stem_hidden = stem_hidden


def refit_run(path: str | Path, datamodule, steps: int = STEPS, frames: int = FRAMES, seed: int = 0,
              device: str | torch.device = "cpu", precision: str = "32-true", *, lr: float = LR,
              stem_hidden: int = STEM_HIDDEN) -> dict:
    """:func:`refit_checkpoint` on ``frames`` random frames of the training episodes of a set-up
    :class:`data_gen.datamodule.SequenceDataModule` (0: all of them), scored on
    :func:`validation_frames`."""
    train = datamodule.train_episodes()["pixels"].flatten(0, 1)
    chosen = torch.randperm(len(train), generator=torch.Generator().manual_seed(seed))[:frames or None]
    return refit_checkpoint(path, train[chosen], validation_frames(datamodule), steps, lr=lr, stem_hidden=stem_hidden,
                            seed=seed, device=device, precision=precision)


def validation_frames(datamodule, count: int = 1000) -> Tensor:
    """The first ``count`` frames of the validation episodes of a set-up
    :class:`data_gen.datamodule.SequenceDataModule`, uint8 ``(count, H, W, 3)``: the frames on
    which a decoder stage chooses between two decoders."""
    return datamodule.val_episodes()["pixels"].flatten(0, 1)[:count]


def refit_checkpoint(path: str | Path, train_pixels: Tensor, val_pixels: Tensor, steps: int = STEPS, *, lr: float = LR,
                     batch_size: int = BATCH_SIZE, stem_hidden: int = STEM_HIDDEN, seed: int = 0,
                     device: str | torch.device = "cpu", precision: str = "32-true") -> dict:
    """Refit the decoder of the checkpoint at ``path`` (see :func:`refit_decoder`), keep the
    refit decoder only if its reconstruction gain on ``val_pixels`` is higher than the trained
    decoder's (else the state dict and hyper-parameters are left as they are), and write the
    checkpoint back in place, atomically, with a record of the fit under ``"decoder_refit"``:
    the steps, the learning rate, the batch size, the stem's hidden width, ``kept`` (``"refit"``
    or ``"trained"``) and the reconstruction gains of ``val_pixels``:
    ``val_reconstruction_gain_before`` (the trained decoder's), ``val_reconstruction_gain_refit``
    (the refit decoder's) and ``val_reconstruction_gain_after`` (the kept decoder's). A
    checkpoint that already holds the record is left as it is (the stage is not redone when a
    finished run is resumed).

    Returns:
        The record.
    """
    path = Path(path)
    checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    if RECORD_KEY in checkpoint:
        return checkpoint[RECORD_KEY]
    model, _ = load_checkpoint(path, device)
    val_latents = encode_frames(model, val_pixels)  # the encoder is frozen: one encoding serves both scores
    before = decoded_gain(model, val_pixels, val_latents)
    refit_decoder(model, train_pixels, steps, lr=lr, batch_size=batch_size, stem_hidden=stem_hidden, seed=seed,
                  precision=precision)
    refit = decoded_gain(model, val_pixels, val_latents)
    kept = "refit" if refit > before else "trained"  # a diverged refit's NaN gain keeps the trained decoder
    record = {"steps": steps, "lr": lr, "batch_size": batch_size, "stem_hidden": stem_hidden,
              "frames": len(train_pixels), "precision": precision, "kept": kept,
              "val_reconstruction_gain_before": before, "val_reconstruction_gain_refit": refit,
              "val_reconstruction_gain_after": refit if kept == "refit" else before}
    if kept == "refit":
        checkpoint["state_dict"] = {k: v.cpu() for k, v in model.state_dict().items()}
        for name in ("decoder_fourier_bands", "decoder_stem_hidden"):
            checkpoint["hyper_parameters"][name] = model.hparams[name]
    checkpoint[RECORD_KEY] = record
    write_checkpoint(checkpoint, path)
    return record


def keep_drawing_decoder(path: str | Path, val_pixels: Tensor) -> dict | None:
    """Make the drawing decoder of the checkpoint at ``path`` (the one trained alongside the model,
    :meth:`models.base.LatentModel.drawing_loss`) its decoder if its reconstruction gain on
    ``val_pixels`` is higher than the trained decoder's, and drop it from the checkpoint either
    way (``drawing_frames`` becomes 0), written back atomically with a record under
    ``"drawing_decoder"``: ``kept`` (``"drawing"`` or ``"trained"``) and the validation gains
    ``val_reconstruction_gain_trained``, ``val_reconstruction_gain_drawing`` and
    ``val_reconstruction_gain_after`` (the kept decoder's). None, and the file untouched, for a
    checkpoint without a drawing decoder; a checkpoint that holds the record returns it."""
    path = Path(path)
    checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    if DRAWING_RECORD_KEY in checkpoint:
        return checkpoint[DRAWING_RECORD_KEY]
    if not checkpoint.get("hyper_parameters", {}).get("drawing_frames"):
        return None
    model, _ = load_checkpoint(path)
    latents = encode_frames(model, val_pixels)
    trained = decoded_gain(model, val_pixels, latents)
    model.decoder = model.drawing_decoder
    drawing = decoded_gain(model, val_pixels, latents)
    kept = "drawing" if drawing > trained else "trained"  # a NaN gain keeps the trained decoder
    state = checkpoint["state_dict"]
    prefix = "drawing_decoder."
    drawn = {name[len(prefix):]: value for name, value in state.items() if name.startswith(prefix)}
    state = {name: value for name, value in state.items() if not name.startswith(prefix)}
    hparams = checkpoint["hyper_parameters"]
    if kept == "drawing":
        state = {name: value for name, value in state.items() if not name.startswith("decoder.")}
        state.update({f"decoder.{name}": value for name, value in drawn.items()})
        hparams["decoder_fourier_bands"] = FOURIER_BANDS
        hparams["decoder_stem_hidden"] = hparams["drawing_stem_hidden"]
    hparams["drawing_frames"] = 0
    checkpoint["state_dict"] = state
    checkpoint.pop("optimizer_states", None)  # its groups held the dropped decoder's parameters
    record = {"kept": kept, "val_reconstruction_gain_trained": trained, "val_reconstruction_gain_drawing": drawing,
              "val_reconstruction_gain_after": drawing if kept == "drawing" else trained}
    checkpoint[DRAWING_RECORD_KEY] = record
    write_checkpoint(checkpoint, path)
    return record


def write_checkpoint(checkpoint: dict, path: Path) -> None:
    """Write ``checkpoint`` to ``path`` atomically (a partial file, then a rename)."""
    partial = path.with_name(f".{path.stem}.{os.getpid()}.partial")
    torch.save(checkpoint, partial)
    os.replace(partial, path)
