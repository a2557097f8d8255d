"""Training speed of the default NVAE: the Lightning pipeline against a bare PyTorch loop.

    python -m benchmarks.training [--episodes 200] [--timed-steps 100] [--repeats 5]

Measured side by side in one run, in this process, alternating ``--repeats`` times:

* ``bare``: a plain loop over the same network, batch and loss on in-memory tensors: windows cut
  once from the episodes in RAM, then ``loss_terms`` → weighted sum → ``backward`` → Adam step;
  the floor the pipeline can reach;
* ``pipeline``: ``Trainer.fit`` of the same model on the :class:`data_gen.SequenceDataModule`
  (shuffled ``DataLoader`` with ``--num-workers`` workers, data loading included), with the
  callbacks ``train.py`` always adds (numerical guard, RNG state, collapse monitor, ``last.ckpt``
  every 100 steps), no logger and no validation;
* ``loader``: the ``DataLoader`` alone, iterated as training would, to show whether data loading
  can keep up.

Each rate is training images/s, frames of the windows (B · (L+1) per step), over
``--timed-steps`` steps after ``--warmup`` untimed ones. Two figures of pipeline / bare are
reported: the ratio of the best rates, and the median of the ratios of each repeat's pair, which
ran next to each other (a burst of other work on the machine slows one pair, not the median).
Beside wall time, each rate is also taken in this process's CPU time, which time taken by other
virtual machines on the host (steal) does not count; its ratio says how much more work the
pipeline does. The host's steal share over the run is reported too. Writes
``results/benchmarks/training.json`` and ``.md``.
"""

import argparse
import statistics
import tempfile
import time
from datetime import datetime, timezone
from itertools import cycle, islice
from pathlib import Path

import lightning as L
import torch

from data_gen import SequenceDataModule
from data_gen.datamodule import WindowDataset, data_action_dim, data_dt
from benchmarks.machine import StealMeter, machine, steal_text, write_results
from models import NVAE
from models.guards import CollapseMonitor, NumericalGuard
from models.resume import LastCheckpoint, RNGState

ROOT = Path(__file__).resolve().parents[1]


def build_model(args: argparse.Namespace, **overrides) -> NVAE:
    """The default NVAE for the benchmark's environment and image size (with the NVAE arguments
    ``overrides``), seeded identically."""
    torch.manual_seed(0)
    return NVAE(image_size=args.image_size, dt=data_dt(args.env), action_dim=data_action_dim(args.env), **overrides)


def in_memory_batches(datamodule: SequenceDataModule, count: int, seed: int = 0) -> list[dict[str, torch.Tensor]]:
    """``count`` batches of random training windows, cut once (by the loader's own batched
    gather, :meth:`data_gen.datamodule.WindowDataset.__getitems__`)."""
    windows = WindowDataset(datamodule._train, datamodule.hparams.seq_len)  # noqa: SLF001 - the loaded episodes
    generator = torch.Generator().manual_seed(seed)
    return [windows.__getitems__(torch.randint(len(windows), (datamodule.hparams.batch_size,),
                                               generator=generator).tolist())
            for _ in range(count)]


def now() -> tuple[float, float]:
    """(wall time, this process's CPU time over all its threads), in seconds."""
    return time.perf_counter(), time.process_time()


def rates(args: argparse.Namespace, start: tuple[float, float], end: tuple[float, float]) -> dict[str, float]:
    """Images/s of ``--timed-steps`` steps between two :func:`now` readings, in wall and CPU time."""
    frames = images(args) * args.timed_steps
    return {"wall": frames / (end[0] - start[0]), "cpu": frames / (end[1] - start[1])}


def bare_rate(args: argparse.Namespace, batches: list[dict[str, torch.Tensor]], **overrides) -> dict[str, float]:
    """Images/s of the plain loop: loss, backward, Adam step on in-memory batches (of the
    default NVAE, or with the NVAE arguments ``overrides``)."""
    model = build_model(args, **overrides).train()
    optimizer = torch.optim.Adam(model.parameters(), lr=model.hparams.lr)
    start = None
    for step, batch in enumerate(islice(cycle(batches), args.warmup + args.timed_steps)):
        if step == args.warmup:
            start = now()
        terms, weights = model.loss_terms(batch), model.loss_weights()
        loss = sum(weights[name] * value for name, value in terms.items())
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
    return rates(args, start, now())


class StepTimer(L.Callback):
    """:func:`now` at the end of step ``warmup`` and at the end of the last step."""

    def __init__(self, warmup: int):
        self.warmup = warmup
        self.start = self.end = (0.0, 0.0)

    def on_train_batch_end(self, trainer: L.Trainer, *args) -> None:
        self.end = now()
        if trainer.global_step == self.warmup:
            self.start = self.end


def pipeline_rate(args: argparse.Namespace, datamodule: SequenceDataModule) -> dict[str, float]:
    """Images/s of ``Trainer.fit`` on the DataModule, with train.py's permanent callbacks."""
    timer = StepTimer(args.warmup)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = L.Trainer(
            max_steps=args.warmup + args.timed_steps, limit_val_batches=0, logger=False, default_root_dir=tmp,
            callbacks=[NumericalGuard(), RNGState(), CollapseMonitor(), LastCheckpoint(), timer],
            enable_progress_bar=False, enable_model_summary=False, accelerator="cpu", devices=1,
        )
        trainer.fit(build_model(args), datamodule=datamodule)
    return rates(args, timer.start, timer.end)


def loader_rate(args: argparse.Namespace, datamodule: SequenceDataModule) -> dict[str, float]:
    """Images/s of iterating the training DataLoader alone (epochs restarted as needed)."""
    batches = (batch for _ in cycle([None]) for batch in datamodule.train_dataloader())
    for _ in range(args.warmup):
        next(batches)
    start = now()
    for _ in range(args.timed_steps):
        next(batches)
    return rates(args, start, now())


def images(args: argparse.Namespace) -> int:
    """Frames per training step, B · (L+1)."""
    return args.batch_size * (args.seq_len + 1)


def parse_args(argv: list[str] | None, timed_steps: int = 100, repeats: int = 5) -> argparse.Namespace:
    """The benchmark's options (shared by :mod:`benchmarks.step_variants`, with its own defaults
    of ``--timed-steps`` and ``--repeats``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="pointmass")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--steps", type=int, default=30, help="actions per recorded episode")
    parser.add_argument("--image-size", type=int, default=64)
    parser.add_argument("--seq-len", type=int, default=10)
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--num-workers", type=int, default=0, help="DataLoader workers of the pipeline")
    parser.add_argument("--warmup", type=int, default=10)
    parser.add_argument("--timed-steps", type=int, default=timed_steps)
    parser.add_argument("--repeats", type=int, default=repeats)
    parser.add_argument("--root", default="data", help="dataset cache")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks")
    return parser.parse_args(argv)


def prepared_datamodule(args: argparse.Namespace) -> SequenceDataModule:
    """The DataModule of the benchmark's dataset (recorded into ``--root`` if not there yet), set up."""
    datamodule = SequenceDataModule(
        env=args.env, episodes=args.episodes, steps=args.steps, image_size=args.image_size, seq_len=args.seq_len,
        batch_size=args.batch_size, root=args.root, num_workers=args.num_workers, val_fraction=0.05,
    )
    datamodule.prepare_data()
    datamodule.setup("fit")
    return datamodule


def main(argv: list[str] | None = None) -> dict:
    args = parse_args(argv)
    started = time.perf_counter()
    datamodule = prepared_datamodule(args)
    batches = in_memory_batches(datamodule, count=16)
    measured = {"bare": [], "pipeline": [], "loader": []}
    with StealMeter() as steal:
        for _ in range(args.repeats):
            measured["bare"].append(bare_rate(args, batches))
            measured["pipeline"].append(pipeline_rate(args, datamodule))
            measured["loader"].append(loader_rate(args, datamodule))
    best = {name: max(r["wall"] for r in values) for name, values in measured.items()}

    def pair_ratios(clock: str) -> list[float]:
        return [p[clock] / b[clock] for p, b in zip(measured["pipeline"], measured["bare"])]

    summary = {
        "machine": machine(),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "seconds": round(time.perf_counter() - started, 1),
        "steal_share": steal.share,
        "config": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
        "images_per_step": images(args),
        "images_per_s": best,
        "all_images_per_s": measured,
        "pipeline_vs_bare": best["pipeline"] / best["bare"],
        "pipeline_vs_bare_pairs": pair_ratios("wall"),
        "pipeline_vs_bare_median": statistics.median(pair_ratios("wall")),
        "pipeline_vs_bare_cpu_median": statistics.median(pair_ratios("cpu")),
        "loader_vs_bare": best["loader"] / best["bare"],
    }
    write_table(summary, args)
    return summary


def write_table(summary: dict, args: argparse.Namespace) -> None:
    """``training.json`` and the ``training.md`` table under ``args.out``."""
    best = summary["images_per_s"]
    command = (f"python -m benchmarks.training --episodes {args.episodes} --image-size {args.image_size} "
               f"--batch-size {args.batch_size} --seq-len {args.seq_len} --timed-steps {args.timed_steps} "
               f"--num-workers {args.num_workers}")
    lines = [
        f"Measured {summary['date']} on {summary['machine']}, in {summary['seconds'] / 60:.1f} min: `{command}` "
        f"(default NVAE, {args.env}, {args.image_size}×{args.image_size}, B = {args.batch_size}, "
        f"L + 1 = {args.seq_len + 1} frames; {args.repeats} alternating repeats; rates are the best "
        f"repeat); {steal_text(summary['steal_share'])}.",
        "",
        "| training images/s | bare loop | Lightning pipeline | pipeline / bare (best) | "
        "pipeline / bare (median of pairs) | same, CPU time | DataLoader alone | loader / bare |",
        "|---|---|---|---|---|---|---|---|",
        f"| {args.env} | {best['bare']:.0f} | {best['pipeline']:.0f} | {summary['pipeline_vs_bare']:.0%} | "
        f"{summary['pipeline_vs_bare_median']:.0%} | {summary['pipeline_vs_bare_cpu_median']:.0%} | "
        f"{best['loader']:.0f} | {summary['loader_vs_bare']:.1f}× |",
        "",
        "Pipeline / bare of each repeat, in order: "
        + ", ".join(f"{r:.0%}" for r in summary["pipeline_vs_bare_pairs"]) + ".",
    ]
    write_results(args.out, "training", summary, lines)


if __name__ == "__main__":
    main()
