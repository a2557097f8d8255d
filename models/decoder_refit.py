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

The same map can be solved for instead of descended (``method="solve"``, :func:`solve_decoder`):
a :class:`nvae.networks.RandomFeatureDecoder`, linear in random Fourier features of the
standardised latent, is fitted by ridge regression in closed form, which is kernel ridge
regression of the frames on their latents. It costs a few passes over the fitted frames instead
of many thousands of Adam steps, but it has no spatial prior: it draws well where the fitted
frames are dense in the latent (few latent axes), and its weights hold features × 3 H W numbers.

A refit can only help: the refit decoder replaces the trained one only if its reconstruction
gain on the validation frames is higher than the trained decoder's; otherwise the checkpoint
keeps the trained decoder, and the record says which was kept (:func:`refit_checkpoint`). The
validation frames are thereby the selection set, so the kept decoder's validation gain is biased
upwards; the evaluation's latent map scores other held-out frames (states rendered at rest), or,
for a dataset without a simulator, frames of the same validation episodes.

The same choice settles the drawing decoder, which learns the same map alongside training
(``--model.drawing_frames``, :meth:`models.base.LatentModel.drawing_step`) at no separate stage:
:func:`keep_drawing_decoder` makes it the checkpoint's decoder where it scores higher, and a
refit after it then has to beat it.
"""

import math
import os
import time
from pathlib import Path

import torch
from torch import Tensor
from tqdm import tqdm

from models import LatentModel, load_checkpoint
from models.base import DRAWING_OPTIMISER_KEY
from nvae.elbo import gaussian_image_log_likelihood
from nvae.encoding import encode_frames
from nvae.images import pixels_to_tensor
from nvae.metrics import reconstruction_gain
from nvae.networks import FOURIER_BANDS, ConvDecoder, RandomFeatureDecoder

RECORD_KEY = "decoder_refit"
DRAWING_RECORD_KEY = "drawing_decoder"
STEPS, LR, BATCH_SIZE = 3000, 1e-2, 36
STEM_HIDDEN = 0  # a linear stem
FRAMES = 10_000  # random training frames fitted (0: all of them)
# How the refit decoder is fitted: "descend", a convolutional decoder by Adam steps
# (refit_decoder); "solve", a random-feature decoder by ridge regression in closed form
# (solve_decoder).
METHODS = ("descend", "solve")
FEATURES, RIDGE = 1024, 1e-3  # solve_decoder's
SELECTION = 0.1  # the share of the fitted frames on which solve_decoder chooses the kernel's width
# Its candidate widths, in even spacings: 1, √2 and 2. On the frozen latents of development seed 0
# of the point mass (2 axes) and of fetch (3 axes), √2 scored best of 1/√2 ... 4 on both.
WIDTHS = (1.0, math.sqrt(2), 2.0)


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
    ``decoder_stem_hidden`` (and ``decoder_features`` 0) in ``model.hparams``. With ``precision="bf16-mixed"`` the decoder's forward pass runs under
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
    model.hparams.decoder_features = 0


def even_spacing(count: int, dim: int) -> float:
    """The spacing of ``count`` points spread evenly over a box of ``dim`` sides 2√3 long (the
    side of a uniform distribution of unit std): 2√3 · count^(−1/dim). A kernel that blends the
    fitted frames needs a width of about this to reach a neighbour in every direction."""
    return 2 * math.sqrt(3) * count ** (-1 / dim)


@torch.no_grad()
def fit_ridge(decoder: RandomFeatureDecoder, latents: Tensor, pixels: Tensor, ridge: float = RIDGE,
              batch_size: int = 1024) -> None:
    """Set the weights of ``decoder`` (its ``loc`` and ``scale`` already set) to the solution of
    ridge regression of the frames ``pixels`` (uint8 ``(N, H, W, 3)``) on the features of their
    ``latents`` ``(N, D)``, in closed form:

        min_{W, b} Σ_n ‖b + φ(z_n) W − I_n‖² + λ ‖W‖²
        ⇒ W = (Φ̃ᵀ Φ̃ + λ 1)⁻¹ Φ̃ᵀ Ĩ,   b = Ī − φ̄ W,   λ = ridge · tr(Φ̃ᵀ Φ̃) / M,

    where Φ̃ and Ĩ are the features and frames minus their means φ̄ and Ī; the sums are
    accumulated over chunks of ``batch_size`` frames and the system (symmetric positive definite)
    is solved by its Cholesky factor in float64."""
    features, device = decoder.weight.shape[0], decoder.weight.device
    gram = torch.zeros(features, features, device=device)
    cross = torch.zeros_like(decoder.weight)
    feature_sum, frame_sum = torch.zeros(features, device=device), torch.zeros_like(decoder.bias)
    for start in range(0, len(latents), batch_size):
        phi = decoder.features(latents[start:start + batch_size].to(device))
        images = pixels_to_tensor(pixels[start:start + batch_size]).to(device).flatten(1)
        gram += phi.T @ phi
        cross += phi.T @ images
        feature_sum += phi.sum(0)
        frame_sum += images.sum(0)
    count = len(latents)
    feature_mean, frame_mean = feature_sum.double() / count, frame_sum.double() / count
    gram = gram.double() - count * torch.outer(feature_mean, feature_mean)
    cross = cross.double() - count * torch.outer(feature_mean, frame_mean)
    penalty = ridge * gram.diagonal().sum() / features
    factor = torch.linalg.cholesky(gram + penalty * torch.eye(features, dtype=gram.dtype, device=device))
    weight = torch.cholesky_solve(cross, factor)
    decoder.weight.copy_(weight.float())
    decoder.bias.copy_((frame_mean - feature_mean @ weight).float())


@torch.no_grad()
def solve_decoder(model: LatentModel, train_pixels: Tensor, features: int = FEATURES, ridge: float = RIDGE,
                  seed: int = 0) -> dict:
    """Replace ``model.decoder`` by a :class:`nvae.networks.RandomFeatureDecoder` of ``features``
    features on the frozen latent means of ``train_pixels`` (uint8 ``(N, H, W, 3)``, N ≥ 2),
    standardised by their mean and std, fitted in closed form (:func:`fit_ridge`).

    The kernel's width ℓ is chosen on held-out frames: a random :data:`SELECTION` of the frames
    is held out, the rest fitted once for each width of :data:`WIDTHS` (in units of
    :func:`even_spacing` of the fitted frames in the latent's dimensions), and the decoder whose
    reconstruction gain on the held-out frames is highest is kept. Records ``decoder_features``
    and ``decoder_bandwidth`` in ``model.hparams``; the model is left in eval mode.

    Returns:
        ``{"bandwidth": ℓ, "even_spacing": its unit, "selection_frames": how many were held out,
        "selection_gains": the held-out gain of each width of WIDTHS}``.
    """
    model.eval()
    x = encode_frames(model, train_pixels).float()
    order = torch.randperm(len(x), generator=torch.Generator().manual_seed(seed))
    held = max(1, round(SELECTION * len(x)))
    chosen, fitted = order[:held], order[held:]
    held_images = pixels_to_tensor(train_pixels[chosen])
    unit = even_spacing(len(fitted), model.latent_dim)
    loc, scale = x[fitted].mean(0), x[fitted].std(0).clamp_min(torch.finfo(x.dtype).eps)
    best, best_gain, gains = None, -math.inf, []
    for width in tqdm(WIDTHS, desc="decoder solve", unit="width", leave=False, disable=None):
        decoder = RandomFeatureDecoder(model.latent_dim, model.image_size, features, unit * width, seed)
        decoder.loc.copy_(loc)
        decoder.scale.copy_(scale)
        decoder.to(model.device).eval()
        fit_ridge(decoder, x[fitted], train_pixels[fitted], ridge)
        gains.append(reconstruction_gain(decoder(x[chosen].to(model.device)).cpu(), held_images))
        if best is None or math.isnan(best_gain) or gains[-1] > best_gain:  # a NaN gain never beats a number
            best, best_gain = decoder, gains[-1]
    model.decoder = best
    model.hparams.decoder_features = features
    model.hparams.decoder_bandwidth = best.bandwidth
    return {"bandwidth": best.bandwidth, "even_spacing": unit, "selection_frames": held,
            "selection_gains": dict(zip([f"{w:.3g}" for w in WIDTHS], gains))}


def refit_run(path: str | Path, datamodule, steps: int = STEPS, frames: int = FRAMES, seed: int = 0,
              device: str | torch.device = "cpu", precision: str = "32-true", *, lr: float = LR,
              batch_size: int = BATCH_SIZE, stem_hidden: int = STEM_HIDDEN, method: str = "descend",
              features: int = FEATURES) -> dict:
    """:func:`refit_checkpoint` on ``frames`` random frames of the training episodes of a set-up
    :class:`data_gen.datamodule.SequenceDataModule` (0: all of them), scored on
    :func:`validation_frames`."""
    train = datamodule.train_episodes()["pixels"].flatten(0, 1)
    chosen = torch.randperm(len(train), generator=torch.Generator().manual_seed(seed))[:frames or None]
    return refit_checkpoint(path, train[chosen], validation_frames(datamodule), steps, lr=lr, batch_size=batch_size,
                            stem_hidden=stem_hidden, seed=seed, device=device, precision=precision, method=method,
                            features=features)


def validation_frames(datamodule, count: int = 1000) -> Tensor:
    """The first ``count`` frames of the validation episodes of a set-up
    :class:`data_gen.datamodule.SequenceDataModule`, uint8 ``(count, H, W, 3)``: the frames on
    which a decoder stage chooses between two decoders."""
    return datamodule.val_episodes()["pixels"].flatten(0, 1)[:count]


def refit_checkpoint(path: str | Path, train_pixels: Tensor, val_pixels: Tensor, steps: int = STEPS, *, lr: float = LR,
                     batch_size: int = BATCH_SIZE, stem_hidden: int = STEM_HIDDEN, seed: int = 0,
                     device: str | torch.device = "cpu", precision: str = "32-true", method: str = "descend",
                     features: int = FEATURES) -> dict:
    """Refit the decoder of the checkpoint at ``path`` on ``train_pixels``, by Adam steps
    (``method="descend"``, :func:`refit_decoder`) or in closed form (``"solve"``,
    :func:`solve_decoder` with ``features`` features), keep the refit decoder only if its
    reconstruction gain on ``val_pixels`` is higher than the trained decoder's (else the state
    dict and hyper-parameters are left as they are), and write the checkpoint back in place,
    atomically, with a record of the fit under ``"decoder_refit"``: the ``method``; descend: the
    steps, the learning rate, the batch size and the stem's hidden width; solve: the features,
    the ridge and what :func:`solve_decoder` returns (the width chosen and the held-out gain of
    each); then the ``frames`` fitted, ``kept`` (``"refit"``
    or ``"trained"``) and the reconstruction gains of ``val_pixels``:
    ``val_reconstruction_gain_before`` (the trained decoder's), ``val_reconstruction_gain_refit``
    (the refit decoder's) and ``val_reconstruction_gain_after`` (the kept decoder's), and the
    stage's wall ``seconds`` (loading, encoding, fitting and scoring; not the writing). A
    checkpoint that already holds the record is left as it is (the stage is not redone when a
    finished run is resumed).

    Returns:
        The record.

    Raises:
        ValueError: an unknown ``method``.
    """
    if method not in METHODS:
        raise ValueError(f"unknown decoder refit method {method!r}; choose one of {', '.join(METHODS)}")
    path = Path(path)
    checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    if RECORD_KEY in checkpoint:
        return checkpoint[RECORD_KEY]
    start = time.perf_counter()
    model, _ = load_checkpoint(path, device)
    val_latents = encode_frames(model, val_pixels)  # the encoder is frozen: one encoding serves both scores
    before = decoded_gain(model, val_pixels, val_latents)
    if method == "descend":
        refit_decoder(model, train_pixels, steps, lr=lr, batch_size=batch_size, stem_hidden=stem_hidden, seed=seed,
                      precision=precision)
        fit = {"steps": steps, "lr": lr, "batch_size": batch_size, "stem_hidden": stem_hidden, "precision": precision}
    else:
        fit = {"features": features, "ridge": RIDGE, **solve_decoder(model, train_pixels, features, seed=seed)}
    refit = decoded_gain(model, val_pixels, val_latents)
    kept = "refit" if refit > before else "trained"  # a diverged refit's NaN gain keeps the trained decoder
    record = {"method": method, **fit, "frames": len(train_pixels), "kept": kept,
              "val_reconstruction_gain_before": before, "val_reconstruction_gain_refit": refit,
              "val_reconstruction_gain_after": refit if kept == "refit" else before,
              "seconds": round(time.perf_counter() - start, 1)}
    if kept == "refit":
        checkpoint["state_dict"] = {k: v.cpu() for k, v in model.state_dict().items()}
        for name in ("decoder_fourier_bands", "decoder_stem_hidden", "decoder_features", "decoder_bandwidth"):
            if name in model.hparams:
                checkpoint["hyper_parameters"][name] = model.hparams[name]
    checkpoint[RECORD_KEY] = record
    write_checkpoint(checkpoint, path)
    return record


def keep_drawing_decoder(path: str | Path, val_pixels: Tensor) -> dict | None:
    """Make the drawing decoder of the checkpoint at ``path`` (the one trained alongside the model,
    :meth:`models.base.LatentModel.drawing_step`) its decoder if its reconstruction gain on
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
        hparams["decoder_features"] = 0  # the drawing decoder is convolutional
    hparams["drawing_frames"] = 0
    checkpoint["state_dict"] = state
    checkpoint.pop(DRAWING_OPTIMISER_KEY, None)
    # the model's optimiser held the drawing decoder's parameters in checkpoints written before it had its own
    checkpoint.pop("optimizer_states", None)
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
