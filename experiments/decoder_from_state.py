"""How fast can a decoder learn to draw the robot? Decoders trained from the true state alone.

    python -m experiments.decoder_from_state [--env pointmass] [--decoders conv broadcast mlp fourier fourier-mlp]
        [--widths 1 2] [--lrs 1e-3 3e-3 1e-2] [--schedules constant cosine] [--batches 288 72] [--blurs 0 4]
        [--steps 1000] [--every 250] [--out DIR]

The best case for any decoder of a 2-D latent: its input is the true state itself, scaled to
[−1, 1] per axis, so nothing about the latent can be wrong or moving. Each decoder is trained
with Adam on the squared error (the Gaussian likelihood of σ = 0.1, as in the models) on random
frames of the first 95% of episodes of the environment's dataset of the training size, its
actions ``--actions`` (recorded into ``data/`` if missing), and every ``--every`` steps its
:func:`nvae.metrics.reconstruction_gain` is measured on 1000 frames of the held-out episodes. Decoders: ``conv``, the models'
:class:`nvae.networks.ConvDecoder`; ``fourier``, the same on the
:class:`nvae.networks.FourierFeatures` of its input (the decoder of
:mod:`models.decoder_refit`); ``fourier-mlp``, the same with an MLP stem of two hidden layers of
``STEM_HIDDEN`` (the refit's ``stem_hidden``); ``broadcast``, a spatial-broadcast decoder (the latent and
two coordinate channels tiled over a 16 × 16 grid, two 1 × 1 convolutions, then two transposed
convolutions to 64 × 64); ``mlp``, two hidden layers of 512 straight to the pixels. With
``--blurs S``, the training targets are first blurred by a Gaussian whose σ falls linearly from S
pixels to 0 over the first half of the steps (coarse to fine: a blurred object is a smoother
function of the state). With ``--schedules cosine``, the learning rate is annealed from its value
to 0 over the steps (cosine), as in :mod:`models.decoder_refit`, instead of held. The gain is
always measured on the sharp held-out frames. ``--widths K`` makes every stage of the ``conv``
and ``fourier`` decoders K times as wide as the models'. With
``--latents CKPT ...`` the input is instead each trained model's latent means E[q(x | I)] of the
same frames (its encoder frozen), each axis standardised over the training frames: can a fresh
decoder draw from what the model learned, given the steps? (The broadcast decoder needs an image
size divisible by 16.) Writes
``OUT/results.json`` and ``OUT/results.md`` with the machine and the time taken.
"""

import argparse
import inspect
import itertools
import json
import sys
import time
from pathlib import Path

import torch
from torch import Tensor, nn

from benchmarks.machine import machine, write_results
from data_gen.datamodule import SequenceDataModule
from data_gen.policies import ACTION_SCHEMES
from eval.tables import markdown_table
from models.decoder_refit import FOURIER_BANDS
from nvae.elbo import gaussian_image_log_likelihood
from nvae.encoding import encode_frames
from nvae.images import pixels_to_tensor
from nvae.metrics import reconstruction_gain
from nvae.networks import ConvDecoder

ROOT = Path(__file__).resolve().parents[1]
HELD_OUT_FRAMES = 1000  # frames of the held-out episodes each decoder (or reader) is scored on


class BroadcastDecoder(nn.Module):
    """Spatial broadcast (Watters et al. 2019) at a quarter of the image size, then upsampling."""

    def __init__(self, latent_dim: int, image_size: int = 64, hidden: int = 64):
        super().__init__()
        self.size, self.image_size = image_size // 4, image_size
        grid = torch.linspace(-1, 1, self.size)
        self.register_buffer("coords", torch.stack(torch.meshgrid(grid, grid, indexing="xy"))[None])
        self.net = nn.Sequential(
            nn.Conv2d(latent_dim + 2, hidden, 1), nn.ELU(), nn.Conv2d(hidden, hidden, 1), nn.ELU(),
            nn.ConvTranspose2d(hidden, 32, 4, 2, 1), nn.ELU(), nn.ConvTranspose2d(32, 3, 4, 2, 1))

    def forward(self, x: Tensor) -> Tensor:
        tiled = x[:, :, None, None].expand(-1, -1, self.size, self.size)
        return self.net(torch.cat([tiled, self.coords.expand(len(x), -1, -1, -1)], 1))


class MLPDecoder(nn.Module):
    """Two hidden layers straight to every pixel."""

    def __init__(self, latent_dim: int, image_size: int = 64, hidden: int = 512):
        super().__init__()
        self.image_size = image_size
        self.net = nn.Sequential(nn.Linear(latent_dim, hidden), nn.ELU(), nn.Linear(hidden, hidden), nn.ELU(),
                                 nn.Linear(hidden, 3 * image_size**2))

    def forward(self, x: Tensor) -> Tensor:
        return self.net(x).reshape(len(x), 3, self.image_size, self.image_size)


MODEL_CHANNELS = inspect.signature(ConvDecoder).parameters["channels"].default  # the models' decoder widths


def conv_decoder(latent_dim: int, image_size: int = 64, width: int = 1, fourier_bands: int = 0,
                 stem_hidden: int = 0) -> ConvDecoder:
    """The models' decoder, its stages ``width`` times as wide."""
    return ConvDecoder(latent_dim, image_size, channels=tuple(width * c for c in MODEL_CHANNELS),
                       fourier_bands=fourier_bands, stem_hidden=stem_hidden)


STEM_HIDDEN = 256  # the width of fourier-mlp's stem, that of configs/envs/reacher2.yaml's refit


def fourier_decoder(latent_dim: int, image_size: int = 64, width: int = 1, stem_hidden: int = 0) -> ConvDecoder:
    """The models' decoder on the positional encoding of its input, as the decoder refit uses it,
    its stages ``width`` times as wide, its stem an MLP of two hidden layers of ``stem_hidden``
    (0: linear)."""
    return conv_decoder(latent_dim, image_size, width, FOURIER_BANDS, stem_hidden)


def fourier_mlp_decoder(latent_dim: int, image_size: int = 64, width: int = 1) -> ConvDecoder:
    """:func:`fourier_decoder` with a stem of two hidden layers of ``STEM_HIDDEN``."""
    return fourier_decoder(latent_dim, image_size, width, STEM_HIDDEN)


DECODERS = {"conv": conv_decoder, "fourier": fourier_decoder, "fourier-mlp": fourier_mlp_decoder,
            "broadcast": BroadcastDecoder, "mlp": MLPDecoder}
WIDENED = ("conv", "fourier", "fourier-mlp")  # the decoders that --widths widens


def gaussian_blur(images: Tensor, sigma: float) -> Tensor:
    """Images ``(N, C, H, W)`` blurred by a separable Gaussian of std ``sigma`` pixels (reflecting
    at the borders); unchanged for ``sigma`` below 0.3."""
    if sigma < 0.3:
        return images
    radius = int(3 * sigma + 0.5)
    taps = torch.exp(-0.5 * (torch.arange(-radius, radius + 1, dtype=images.dtype) / sigma) ** 2)
    taps = taps / taps.sum()
    channels = images.shape[1]
    out = images
    for kernel in (taps.view(1, 1, 1, -1), taps.view(1, 1, -1, 1)):
        pad = (radius, radius, 0, 0) if kernel.shape[-1] > 1 else (0, 0, radius, radius)
        out = nn.functional.conv2d(nn.functional.pad(out, pad, mode="reflect"), kernel.expand(channels, 1, -1, -1),
                                   groups=channels)
    return out


SCHEDULES = ("constant", "cosine")  # cosine: annealed to 0 over the steps, as models.decoder_refit does


def train_decoder(name: str, lr: float, batch: int, blur: float, steps: int, every: int, data: dict,
                  seed: int = 0, schedule: str = "constant", width: int = 1) -> dict:
    """Train one decoder from the true state; its gain every ``every`` steps and its step time."""
    torch.manual_seed(seed)
    sizes = (data["train_state"].shape[1], data["val_images"].shape[-1])
    decoder = DECODERS[name](*sizes, width=width) if name in WIDENED else DECODERS[name](*sizes)
    optimiser = torch.optim.Adam(decoder.parameters(), lr=lr)
    annealing = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, T_max=steps) if schedule == "cosine" else None
    generator = torch.Generator().manual_seed(seed)
    curve, seconds = [], 0.0
    for step in range(1, steps + 1):
        start = time.perf_counter()
        index = torch.randint(len(data["train_state"]), (batch,), generator=generator)
        images = gaussian_blur(pixels_to_tensor(data["train_pixels"][index]), blur * max(0.0, 1 - 2 * step / steps))
        loss = -gaussian_image_log_likelihood(images, decoder(data["train_state"][index]), 0.1).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        if annealing is not None:
            annealing.step()
        seconds += time.perf_counter() - start
        if step % every == 0:
            with torch.no_grad():
                decoded = torch.cat([decoder(x) for x in data["val_state"].split(250)])
            curve.append((step, round(reconstruction_gain(decoded, data["val_images"]), 3)))
    return {"decoder": name, "width": width if name in WIDENED else None, "lr": lr, "schedule": schedule,
            "batch": batch, "blur": blur, "parameters": sum(p.numel() for p in decoder.parameters()),
            "step_ms": round(1000 * seconds / steps, 1), "gain": curve}


@torch.no_grad()
def standardised_latents(checkpoint: Path, train_pixels: Tensor, val_pixels: Tensor) -> tuple[Tensor, Tensor]:
    """A trained model's latent means of the frames, standardised with the training frames'
    mean and std per axis."""
    from models import load_checkpoint

    model, _ = load_checkpoint(checkpoint)
    train, val = (encode_frames(model, pixels, batch_size=512) for pixels in (train_pixels, val_pixels))
    mean, std = train.mean(0), train.std(0)
    return (train - mean) / std, (val - mean) / std


def load(env: str, episodes: int, image_size: int, root: Path, latents: Path | None = None,
         actions: str = "random_walk", camera: str | None = None) -> dict:
    """Frames and decoder inputs of a dataset of the environment seen by ``camera`` (None: its
    own; recorded into ``root`` if missing): true states scaled to [−1, 1], or the standardised
    latents of a checkpoint; the first ``HELD_OUT_FRAMES`` held-out frames as uint8 ``val_pixels`` and as images
    ``val_images``, and the state's axis names."""
    datamodule = SequenceDataModule(env=env, episodes=episodes, image_size=image_size, root=str(root), actions=actions,
                                    camera=camera)
    datamodule.prepare_data()
    datamodule.setup()
    low, high = (torch.tensor(datamodule.meta[k]) for k in ("state_low", "state_high"))

    def frames(episodes):
        return episodes["pixels"].flatten(0, 1), 2 * (episodes["state"].flatten(0, 1) - low) / (high - low) - 1

    train_pixels, train_state = frames(datamodule.train_episodes())
    val_pixels, val_state = frames(datamodule.val_episodes())
    if latents is not None:
        train_state, val_state = standardised_latents(latents, train_pixels, val_pixels[:HELD_OUT_FRAMES])
    val_pixels = val_pixels[:HELD_OUT_FRAMES]
    return {"train_pixels": train_pixels, "train_state": train_state.float(),
            "val_state": val_state[:HELD_OUT_FRAMES].float(), "val_pixels": val_pixels,
            "val_images": pixels_to_tensor(val_pixels),
            "state_names": list(datamodule.meta["state_names"])}


def markdown(summary: dict) -> str:
    steps = [step for step, _ in summary["runs"][0]["gain"]]

    def row(r: dict) -> list[object]:
        width = f"{r['width']}×" if r.get("width") else "-"
        return [r["input"], r["decoder"], width, f"{r['lr']:g}", r.get("schedule", "constant"), r["batch"],
                f"{r['blur']:g}", r["step_ms"], *(f"{g:.3f}" for _, g in r["gain"])]

    lines = [f"Measured on {summary['machine']} in {summary['minutes']:.1f} min: `{summary['command']}`.", "",
             *markdown_table(["input", "decoder", "width", "lr", "schedule", "batch", "blur", "ms per step",
                              *(f"gain at {s}" for s in steps)], map(row, summary["runs"]))]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="pointmass")
    parser.add_argument("--decoders", nargs="+", default=["conv", "broadcast", "mlp"], choices=sorted(DECODERS))
    parser.add_argument("--lrs", type=float, nargs="+", default=[1e-3, 3e-3, 1e-2])
    parser.add_argument("--batches", type=int, nargs="+", default=[288, 72])
    parser.add_argument("--blurs", type=float, nargs="+", default=[0.0], help="initial target blur σ, pixels")
    parser.add_argument("--schedules", nargs="+", default=["constant"], choices=SCHEDULES,
                        help="learning rate: constant, or cosine-annealed to 0 over the steps (the decoder refit's)")
    parser.add_argument("--widths", type=int, nargs="+", default=[1],
                        help=f"stage widths of the {' and '.join(WIDENED)} decoders, in multiples of the models' "
                             f"{MODEL_CHANNELS}")
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--every", type=int, default=250)
    parser.add_argument("--episodes", type=int, default=1000, help="dataset size (default: the training default)")
    parser.add_argument("--actions", default="random_walk", choices=ACTION_SCHEMES,
                        help="action scheme of the dataset (data_gen.policies; default: random_walk)")
    parser.add_argument("--image-size", type=int, default=64)
    parser.add_argument("--data-root", type=Path, default=ROOT / "data")
    parser.add_argument("--latents", type=Path, nargs="+", default=None, metavar="CKPT",
                        help="decode these trained models' latent means instead of the true state")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "decoder_from_state")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    runs = []
    for source in args.latents or [None]:
        data = load(args.env, args.episodes, args.image_size, args.data_root, source, args.actions)
        for name, width, lr, schedule, batch, blur in itertools.product(args.decoders, args.widths, args.lrs,
                                                                        args.schedules, args.batches, args.blurs):
            if width != 1 and name not in WIDENED:
                continue
            runs.append({"input": "true state" if source is None else str(source),
                         **train_decoder(name, lr, batch, blur, args.steps, args.every, data, schedule=schedule,
                                         width=width)})
            print(json.dumps(runs[-1]), flush=True)
    command = "python -m experiments.decoder_from_state " + " ".join(sys.argv[1:] if argv is None else argv)
    summary = {"machine": machine(), "env": args.env, "command": command.strip(),
               "minutes": round((time.perf_counter() - started) / 60, 1), "runs": runs}
    write_results(args.out, "results", summary, markdown(summary).splitlines())
    return summary


if __name__ == "__main__":
    main()
