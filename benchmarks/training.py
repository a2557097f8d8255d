"""Training speed of the default NVAE: the Lightning pipeline against a bare PyTorch loop.

    python -m benchmarks.training [--episodes 200] [--timed-steps 100] [--repeats 5]

Measured side by side in one run, in this process, alternating ``--repeats`` times:

* ``bare``: a plain loop over the same network, batch and loss on in-memory tensors: windows cut
  once from the episodes in RAM, then ``loss_terms`` → weighted sum → ``backward`` → Adam step,
  in fp32;
* ``bare_default``: the same loop in ``--precision`` (default: ``train.py``'s, see
  :func:`models.precision.default_precision`; bf16-mixed runs it under ``torch.autocast``), the floor the
  pipeline can reach;
* ``pipeline``: ``Trainer.fit`` of the same model on the :class:`data_gen.SequenceDataModule`
  (shuffled ``DataLoader`` with ``--num-workers`` workers, data loading included) in
  ``--precision``, with the callbacks ``train.py`` always adds (numerical guard, RNG state,
  collapse monitor, ``last.ckpt`` every 100 steps), no logger and no validation;
* ``loader``: the ``DataLoader`` alone, iterated as training would, to show whether data loading
  can keep up.

Each rate is training images/s, frames of the windows (B · (L+1) per step), over
``--timed-steps`` steps after ``--warmup`` untimed ones. Two figures of pipeline / bare are
reported: the ratio of the best rates, and the median of the ratios of each repeat's pair, which
ran next to each other (a burst of other work on the machine slows one pair, not the median).
Beside wall time, each rate is also taken in this process's CPU time, which time taken by other
virtual machines on the host (steal) does not count; its ratio says how much more work the
pipeline does. The host's steal share over the run is reported too.

How close a step is to the hardware (:mod:`benchmarks.peak`): the FLOPs of one step, counted,
times the rate in steps/s, against this machine's measured fp32 and bf16 peaks, from a matrix
product and from the network's own convolutions. Writes ``results/benchmarks/training.json`` and
``.md``.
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
from benchmarks.peak import peak_rates, step_flops
from eval.tables import markdown_table
from models import NVAE
from models.guards import CollapseMonitor, NumericalGuard
from models.precision import default_precision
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


def now(device: str | torch.device = "cpu") -> tuple[float, float]:
    """(wall time, this process's CPU time over all its threads), in seconds, after the work
    queued on a CUDA ``device`` has finished."""
    if torch.device(device).type == "cuda":
        torch.cuda.synchronize(device)
    return time.perf_counter(), time.process_time()


def rates(args: argparse.Namespace, start: tuple[float, float], end: tuple[float, float]) -> dict[str, float]:
    """Images/s of ``--timed-steps`` steps between two :func:`now` readings, in wall and CPU time."""
    frames = images(args) * args.timed_steps
    return {"wall": frames / (end[0] - start[0]), "cpu": frames / (end[1] - start[1])}


def bare_rate(args: argparse.Namespace, batches: list[dict[str, torch.Tensor]], precision: str = "32-true",
              device: str = "cpu", **overrides) -> dict[str, float]:
    """Images/s of the plain loop: loss, backward, Adam step on in-memory batches (of the
    default NVAE, or with the NVAE arguments ``overrides``) on ``device``, the batches moved there
    first, in Lightning's ``precision`` (``"32-true"`` or ``"bf16-mixed"``: the loss under
    ``torch.autocast``)."""
    model = build_model(args, **overrides).to(device).train()
    batches = [{key: value.to(device) for key, value in batch.items()} for batch in batches]
    optimizer = torch.optim.Adam(model.parameters(), lr=model.hparams.lr)
    start = None
    for step, batch in enumerate(islice(cycle(batches), args.warmup + args.timed_steps)):
        if step == args.warmup:
            start = now(device)
        train_step(model, optimizer, batch, precision)
    return rates(args, start, now(device))


def train_step(model: NVAE, optimizer: torch.optim.Optimizer, batch: dict[str, torch.Tensor], precision: str) -> None:
    """One step of the plain loop: the weighted loss terms (under ``torch.autocast`` on the
    model's device for ``"bf16-mixed"``), backward, Adam."""
    device_type = next(model.parameters()).device.type
    with torch.autocast(device_type, dtype=torch.bfloat16, enabled=precision == "bf16-mixed"):
        terms, weights = model.loss_terms(batch), model.loss_weights()
        loss = sum(weights[name] * value for name, value in terms.items())
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    optimizer.step()


class StepTimer(L.Callback):
    """:func:`now` at the end of step ``warmup`` and at the end of the last step (after the
    device's queued work)."""

    def __init__(self, warmup: int):
        self.warmup = warmup
        self.start = self.end = (0.0, 0.0)

    def on_train_batch_end(self, trainer: L.Trainer, *args) -> None:
        self.end = now(trainer.strategy.root_device)
        if trainer.global_step == self.warmup:
            self.start = self.end


def pipeline_rate(args: argparse.Namespace, datamodule: SequenceDataModule, accelerator: str = "cpu"
                  ) -> dict[str, float]:
    """Images/s of ``Trainer.fit`` on the DataModule, with train.py's permanent callbacks, on
    ``accelerator`` (``"cpu"`` or ``"gpu"``)."""
    timer = StepTimer(args.warmup)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = L.Trainer(
            max_steps=args.warmup + args.timed_steps, limit_val_batches=0, logger=False, default_root_dir=tmp,
            callbacks=[NumericalGuard(), RNGState(), CollapseMonitor(), LastCheckpoint(), timer],
            enable_progress_bar=False, enable_model_summary=False, accelerator=accelerator, devices=1,
            precision=args.precision,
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


def add_workload_arguments(parser: argparse.ArgumentParser, num_workers: int = 0) -> None:
    """The options of what a timed step trains on: the dataset (``--env``, ``--episodes``,
    ``--steps``, ``--image-size``) and the batch (``--seq-len``, ``--batch-size``, ``--num-workers``),
    shared by the training benchmarks and :mod:`benchmarks.gpu`."""
    parser.add_argument("--env", default="pointmass")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--steps", type=int, default=30, help="actions per recorded episode")
    parser.add_argument("--image-size", type=int, default=64)
    parser.add_argument("--seq-len", type=int, default=10)
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--num-workers", type=int, default=num_workers, help="DataLoader workers of the pipeline")


def parse_args(argv: list[str] | None, timed_steps: int = 100, repeats: int = 5) -> argparse.Namespace:
    """The benchmark's options (shared by :mod:`benchmarks.step_variants`, with its own defaults
    of ``--timed-steps`` and ``--repeats``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_workload_arguments(parser)
    parser.add_argument("--precision", choices=["32-true", "bf16-mixed"], default=default_precision(),
                        help="Lightning precision of the default loop and the pipeline (default: train.py's)")
    parser.add_argument("--warmup", type=int, default=10)
    parser.add_argument("--timed-steps", type=int, default=timed_steps)
    parser.add_argument("--repeats", type=int, default=repeats)
    parser.add_argument("--peak-matmul-size", type=int, default=2048,
                        help="side of the matrix product that measures the peak rate (default: 2048)")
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
    measured = {"bare": [], "bare_default": [], "pipeline": [], "loader": []}
    with StealMeter() as steal:
        for _ in range(args.repeats):
            measured["bare"].append(bare_rate(args, batches))
            measured["bare_default"].append(bare_rate(args, batches, args.precision))
            measured["pipeline"].append(pipeline_rate(args, datamodule))
            measured["loader"].append(loader_rate(args, datamodule))
    best = {name: max(r["wall"] for r in values) for name, values in measured.items()}

    def pair_ratios(clock: str, over: str = "bare_default") -> list[float]:
        return [p[clock] / b[clock] for p, b in zip(measured["pipeline"], measured[over])]

    flops = step_flops(build_model(args).train(), batches[0])
    peaks = peak_rates(build_model(args), batches[0], matmul_size=args.peak_matmul_size)
    dtype = "bf16" if args.precision == "bf16-mixed" else "fp32"
    achieved = {name: best[name] / images(args) * flops / 1e9 for name in ("bare", "bare_default", "pipeline")}

    summary = {
        "machine": machine(),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "seconds": round(time.perf_counter() - started, 1),
        "steal_share": steal.share,
        "config": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
        "images_per_step": images(args),
        "images_per_s": best,
        "all_images_per_s": measured,
        "pipeline_vs_bare": best["pipeline"] / best["bare_default"],
        "pipeline_vs_bare_pairs": pair_ratios("wall"),
        "pipeline_vs_bare_median": statistics.median(pair_ratios("wall")),
        "pipeline_vs_bare_cpu_median": statistics.median(pair_ratios("cpu")),
        "default_vs_fp32_pairs": [d["wall"] / b["wall"] for d, b in zip(measured["bare_default"], measured["bare"])],
        "pipeline_vs_fp32_median": statistics.median(pair_ratios("wall", over="bare")),
        "loader_vs_bare": best["loader"] / best["bare_default"],
        "flops_per_step": flops,
        "gflops_per_s": achieved,
        "peak_gflops_per_s": peaks,
        "share_of_peak": {
            "bare": {kind: achieved["bare"] / peaks["fp32"][kind] for kind in ("matmul", "conv")},
            "bare_default": {kind: achieved["bare_default"] / peaks[dtype][kind] for kind in ("matmul", "conv")},
            "pipeline": {kind: achieved["pipeline"] / peaks[dtype][kind] for kind in ("matmul", "conv")},
        },
    }
    write_table(summary, args)
    return summary


def write_table(summary: dict, args: argparse.Namespace) -> None:
    """``training.json`` and the ``training.md`` tables under ``args.out``."""
    best, gflops, peaks, share = (summary[k] for k in ("images_per_s", "gflops_per_s", "peak_gflops_per_s", "share_of_peak"))
    dtype = "bf16" if args.precision == "bf16-mixed" else "fp32"
    command = (f"python -m benchmarks.training --episodes {args.episodes} --image-size {args.image_size} "
               f"--batch-size {args.batch_size} --seq-len {args.seq_len} --timed-steps {args.timed_steps} "
               f"--num-workers {args.num_workers} --precision {args.precision}")
    ratios = summary["default_vs_fp32_pairs"]
    peak_rows = [[f"peak, {kind}", f"matmul {peaks[kind]['matmul']:.0f}, conv {peaks[kind]['conv']:.0f}", "", ""]
                 for kind in ("fp32", "bf16")]
    loop_rows = [[label, f"{gflops[name]:.0f}", f"{share[name]['matmul']:.0%}", f"{share[name]['conv']:.0%}"]
                 for label, name in (("bare loop, fp32", "bare"), (f"bare loop, {args.precision}", "bare_default"),
                                     (f"pipeline, {args.precision}", "pipeline"))]
    lines = [
        f"Measured {summary['date']} on {summary['machine']}, in {summary['seconds'] / 60:.1f} min: `{command}` "
        f"(default NVAE, {args.env}, {args.image_size}×{args.image_size}, B = {args.batch_size}, "
        f"L + 1 = {args.seq_len + 1} frames; {args.repeats} alternating repeats; rates are the best "
        f"repeat); {steal_text(summary['steal_share'])}.",
        "",
        *markdown_table(
            ["training images/s", "bare loop, fp32", f"bare loop, {args.precision}",
             f"Lightning pipeline, {args.precision}", "pipeline / bare (best)", "pipeline / bare (median of pairs)",
             "same, CPU time", "DataLoader alone", "loader / bare"],
            [[args.env, f"{best['bare']:.0f}", f"{best['bare_default']:.0f}", f"{best['pipeline']:.0f}",
              *(f"{summary[key]:.0%}" for key in ("pipeline_vs_bare", "pipeline_vs_bare_median",
                                                  "pipeline_vs_bare_cpu_median")),
              f"{best['loader']:.0f}", f"{summary['loader_vs_bare']:.1f}×"]]),
        "",
        f"Bare loop in {args.precision} / fp32, each repeat: " + ", ".join(f"{r:.2f}×" for r in ratios)
        + f" (median {statistics.median(ratios):.2f}×); the pipeline over the fp32 bare loop, median of pairs: "
        f"{summary['pipeline_vs_fp32_median']:.2f}×. Pipeline / bare of each repeat, in order: "
        + ", ".join(f"{r:.0%}" for r in summary["pipeline_vs_bare_pairs"]) + ".",
        "",
        f"A step is {summary['flops_per_step'] / 1e9:.1f} GFLOP (forward and backward, counted by "
        f"`torch.utils.flop_counter`), {summary['flops_per_step'] / summary['images_per_step'] / 1e6:.0f} MFLOP per "
        "image. Peaks measured in the same run: a 2048² matrix product, and the network's own convolutions "
        "at a step's shapes (forward, each timed alone).",
        "",
        *markdown_table(["", "GFLOP/s", "share of the matmul peak", "share of the conv peak"], peak_rows + loop_rows),
        "",
        f"Shares are of the {dtype} peak for the {args.precision} rows, of the fp32 peak for the fp32 row.",
    ]
    write_results(args.out, "training", summary, lines)


if __name__ == "__main__":
    main()
