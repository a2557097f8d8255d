"""What do the frames show of each state axis? The models' encoder trained to read the true state.

    python -m experiments.encoder_from_state [--envs panda fetch panda_base3 reacher2] [--actions uniform]
        [--camera NAME] [--steps 2000] [--every 500] [--batch 128] [--lr 1e-3] [--image-size 64]
        [--encoder-channels 16 32 64 128] [--out DIR]

The best case for an encoder of the robot's frames: the models' own
:class:`nvae.networks.ConvEncoder` (its widths, ``--encoder-channels`` as the models'
``--model.encoder_channels``, one per stride-2 stage, so 128 px images take five; and its
feature size) with a linear head, trained by
Adam on the squared error to the true state, scaled to [−1, 1] per axis, of random frames of the
first 95% of episodes of the environment's dataset of the training size (``--actions`` and
``--camera`` as ``train.py``'s ``--data.*``; recorded into ``data/`` if missing). Every
``--every`` steps, on the first 1000 frames of the held-out episodes (the encoder in eval mode, as every
evaluation encodes), it reports each axis's |r| between the read and the true value and its R²,
and the R² on 1000 fixed random training frames: a reader that scores well on those and badly on
the held-out ones has fitted its frames, not the angles (too few frames for the state's
dimension), while one that scores badly on both has not found the axis in the pixels.

A self-supervised latent can hold at most what the pixels show, and this is what a supervised
reader of the same capacity and a comparable number of frames finds there: an axis that it
reads (|r| near 1) and the model loses was lost by the model's objective or its optimisation,
not by the camera; an axis that it cannot read is not shown well enough by these frames at
this resolution, whatever the model. The NVAE's |r| on the same robots: ``results/study``.
Writes ``OUT/results.json`` and ``OUT/results.md`` with the machine and the time taken.
"""

import argparse
import sys
import time
from pathlib import Path

import torch
from torch import Tensor, nn

from benchmarks.machine import machine, write_results
from data_gen.policies import ACTION_SCHEMES
from eval.tables import markdown_table
from experiments.decoder_from_state import HELD_OUT_FRAMES, load
from models.precision import default_precision
from nvae.images import pixels_to_tensor
from nvae.metrics import correlation_matrix
from nvae.networks import ENCODER_CHANNELS, ConvEncoder

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_ENVS = ("panda", "fetch", "panda_base3", "reacher2")  # the three that fail, and an arm that works


def axis_scores(read: Tensor, true: Tensor) -> tuple[list[float], list[float]]:
    """Per axis, |r| between the read and the true values and the R² of the read ones."""
    r = correlation_matrix(read, true).diagonal()
    read, true = read.double(), true.double()
    r2 = 1 - (read - true).pow(2).sum(0) / (true - true.mean(0)).pow(2).sum(0).clamp_min(1e-12)
    return [round(float(v), 3) for v in r.abs()], [round(float(v), 3) for v in r2]


def read_frames(reader: nn.Module, pixels: Tensor) -> Tensor:
    """The reader's state of each uint8 frame, 250 frames at a time."""
    return torch.cat([reader(pixels_to_tensor(chunk)).float() for chunk in pixels.split(250)])


def train_reader(data: dict, steps: int, every: int, batch: int, lr: float, precision: str, seed: int = 0,
                 channels: tuple[int, ...] = ENCODER_CHANNELS) -> dict:
    """Train the encoder (of widths ``channels``) and its linear head on the true state; each
    axis's |r| and R² on the held-out frames every ``every`` steps, and the time per step."""
    torch.manual_seed(seed)
    encoder = ConvEncoder(data["train_pixels"].shape[-2], channels)
    reader = nn.Sequential(encoder, nn.Linear(encoder.feature_dim, data["train_state"].shape[1]))
    optimiser = torch.optim.Adam(reader.parameters(), lr=lr)
    generator = torch.Generator().manual_seed(seed)
    autocast = dict(device_type="cpu", dtype=torch.bfloat16, enabled=precision == "bf16-mixed")
    seen = torch.randperm(len(data["train_state"]), generator=torch.Generator().manual_seed(seed))[:HELD_OUT_FRAMES]
    curve, seconds = [], 0.0
    for step in range(1, steps + 1):
        start = time.perf_counter()
        reader.train()
        index = torch.randint(len(data["train_state"]), (batch,), generator=generator)
        with torch.autocast(**autocast):
            read = reader(pixels_to_tensor(data["train_pixels"][index]))
        loss = (read.float() - data["train_state"][index]).pow(2).mean()
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
        seconds += time.perf_counter() - start
        if step % every == 0 or step == steps:
            reader.eval()
            with torch.no_grad(), torch.autocast(**autocast):
                r, r2 = axis_scores(read_frames(reader, data["val_pixels"]), data["val_state"])
                _, train_r2 = axis_scores(read_frames(reader, data["train_pixels"][seen]), data["train_state"][seen])
            curve.append({"step": step, "abs_r": r, "r2": r2, "train_r2": train_r2})
    return {"step_ms": round(1000 * seconds / steps, 1), "curve": curve}


def markdown(summary: dict) -> str:
    lines = [f"Measured on {summary['machine']}, {summary['precision']} precision, in {summary['minutes']:.1f} min: "
             f"`{summary['command']}`.", "",
             "Each axis's |r| (and R²) between the state that the models' encoder, trained on the true state, reads "
             f"from {HELD_OUT_FRAMES} held-out frames and the true state, by training step, and after the slash the R² "
             f"on {HELD_OUT_FRAMES} of its training frames (the module docstring says what they bound).", ""]
    for run in summary["runs"]:
        names = run["state_names"]
        lines += [f"### {run['env']}", "",
                  f"{run['actions']} actions, camera {run['camera'] or 'the environment’s own'}, "
                  f"{run['train_frames']:,} training frames of {run['image_size']} px, encoder widths "
                  f"{run['encoder_channels']}, {run['step_ms']} ms per step of "
                  f"{summary['batch']}.", "",
                  *markdown_table(["step", *(f"\\|r\\| {n} (R² / training R²)" for n in names)],
                                  ([point["step"], *(f"{r:.3f} ({r2:.2f} / {fit:.2f})" for r, r2, fit
                                                     in zip(point["abs_r"], point["r2"], point["train_r2"]))]
                                   for point in run["curve"])), ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m experiments.encoder_from_state",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=list(DEFAULT_ENVS), metavar="NAME")
    parser.add_argument("--actions", default="random_walk", choices=ACTION_SCHEMES,
                        help="action scheme of the datasets (data_gen.policies; default: random_walk)")
    parser.add_argument("--camera", default=None, help="named camera of every environment (default: its own)")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--every", type=int, default=500)
    parser.add_argument("--batch", type=int, default=128, help="frames per step")
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--episodes", type=int, default=1000, help="dataset size (default: the training default)")
    parser.add_argument("--image-size", type=int, default=64)
    parser.add_argument("--encoder-channels", type=int, nargs="+", default=list(ENCODER_CHANNELS),
                        help="widths of the encoder's stride-2 stages, shallow to deep: log2(size) - 2 of them "
                             "(default: the models', for 64 px)")
    parser.add_argument("--data-root", type=Path, default=ROOT / "data")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "encoder_from_state")
    args = parser.parse_args(argv)
    if args.steps < 1 or args.every < 1 or args.batch < 2:
        parser.error("--steps and --every must be >= 1 and --batch >= 2 (batch normalisation)")
    try:  # the encoder's own check of the image size and of one width per stage
        ConvEncoder(args.image_size, tuple(args.encoder_channels))
    except ValueError as error:
        parser.error(f"--image-size {args.image_size} with --encoder-channels {args.encoder_channels}: {error}")
    started, precision = time.perf_counter(), default_precision()
    runs = []
    for env in args.envs:
        data = load(env, args.episodes, args.image_size, args.data_root, actions=args.actions, camera=args.camera)
        result = train_reader(data, args.steps, args.every, args.batch, args.lr, precision,
                              channels=tuple(args.encoder_channels))
        runs.append({"env": env, "actions": args.actions, "camera": args.camera, "state_names": data["state_names"],
                     "train_frames": len(data["train_state"]), "image_size": args.image_size,
                     "encoder_channels": args.encoder_channels, **result})
        print(f"{env}: |r| {runs[-1]['curve'][-1]['abs_r']}", flush=True)
    command = "python -m experiments.encoder_from_state " + " ".join(sys.argv[1:] if argv is None else argv)
    summary = {"machine": machine(), "precision": precision, "command": command.strip(), "batch": args.batch,
               "lr": args.lr, "minutes": round((time.perf_counter() - started) / 60, 1), "runs": runs}
    write_results(args.out, "results", summary, markdown(summary).splitlines())
    return summary


if __name__ == "__main__":
    main()
