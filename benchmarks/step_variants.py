"""Cheaper training steps: the default NVAE's step against the cheap wins one might try.

    python -m benchmarks.step_variants [--timed-steps 20] [--repeats 3]

Each variant (:data:`VARIANTS`: the ``step`` block of ``configs/study/variants.yaml``, and the
thread counts of :data:`THREADS`) is the default NVAE in fp32 with one change: a thread setting,
bf16 mixed precision (``torch.autocast``, what ``--trainer.precision bf16-mixed`` runs) or
narrower networks. Each is timed as :func:`benchmarks.training.bare_rate` times the fp32 default
(loss, backward, Adam step on in-memory batches of the default B = 32 windows of 11 frames), and
in each repeat the fp32 default and then every variant run in turn, so that a variant's figure,
the median over repeats of its step time over the fp32 default's in that repeat, compares steps
seconds apart. Whether a variant still learns a controllable latent is the slower question that
``python -m experiments.pointmass_variants`` answers, by training it on seeds. Writes
``results/benchmarks/step_variants.json`` and ``.md``.
"""

import argparse
import statistics
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone

import torch
import yaml

from benchmarks.machine import StealMeter, machine, steal_text, write_results
from benchmarks.training import bare_rate, images, in_memory_batches, parse_args, prepared_datamodule
from eval.tables import markdown_table
from eval.variants import variant_block


@dataclass(frozen=True)
class Variant:
    """One change to the default training step.

    Attributes:
        name: what changes, as the tables print it.
        model: NVAE arguments that differ from the defaults.
        precision: Lightning precision, ``"32-true"`` or ``"bf16-mixed"``.
        threads: torch intra-op threads (None: the process's setting).
    """

    name: str
    model: dict = field(default_factory=dict)
    precision: str = "32-true"
    threads: int | None = None

    @classmethod
    def from_arguments(cls, name: str, arguments: list[str]) -> "Variant":
        """The variant that ``train.py fit`` arguments make: ``--trainer.precision P`` and
        ``--model.KEY VALUE`` pairs (a VALUE in brackets is a list, as YAML reads it).

        Raises:
            ValueError: another argument, which the bare loop cannot apply.
        """
        if len(arguments) % 2:
            raise ValueError(f"step variant {name!r}: {arguments[-1]} has no value")
        model, precision = {}, "32-true"
        for key, value in zip(arguments[::2], arguments[1::2]):
            if key == "--trainer.precision":
                precision = value
            elif key.startswith("--model."):
                parsed = yaml.safe_load(value)
                model[key.removeprefix("--model.")] = tuple(parsed) if isinstance(parsed, list) else parsed
            else:
                raise ValueError(f"step variant {name!r}: the bare loop takes --trainer.precision and --model.* "
                                 f"arguments, not {key}")
        return cls(name, model, precision)

    def train_args(self) -> list[str] | None:
        """The ``python train.py fit`` arguments that train this variant, its precision given
        (``train.py``'s default depends on the machine); None for a thread setting, which
        ``train.py`` does not take."""
        if self.threads is not None:
            return None
        args = [f"--model.{key}=" + (f"[{','.join(map(str, value))}]" if isinstance(value, tuple) else str(value))
                for key, value in self.model.items()]
        return [*args, f"--trainer.precision={self.precision}"]


THREADS = (1,)  # torch intra-op thread counts timed beside the variants of train.py arguments
STEP_VARIANTS = [Variant.from_arguments(name, arguments) for name, arguments in variant_block("step").items()]
VARIANTS = (STEP_VARIANTS[0],
            *(Variant(f"{n} torch thread{'s' if n > 1 else ''}", threads=n) for n in THREADS),
            *STEP_VARIANTS[1:])
# the variants besides the fp32 default that train.py can run (experiments.pointmass_variants)
TRAINABLE_VARIANTS = tuple(v for v in VARIANTS[1:] if v.train_args() is not None)


def variant_rate(args: argparse.Namespace, batches: list, variant: Variant) -> float:
    """Training images/s of the bare loop with ``variant``'s change, in wall time."""
    threads = torch.get_num_threads()
    torch.set_num_threads(variant.threads or threads)
    try:
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=variant.precision == "bf16-mixed"):
            return bare_rate(args, batches, **variant.model)["wall"]
    finally:
        torch.set_num_threads(threads)


def main(argv: list[str] | None = None) -> dict:
    args = parse_args(argv, timed_steps=20, repeats=3)
    started = time.perf_counter()
    batches = in_memory_batches(prepared_datamodule(args), count=16)
    rates: dict[str, list[float]] = {variant.name: [] for variant in VARIANTS}
    with StealMeter() as steal:
        for _ in range(args.repeats):
            for variant in VARIANTS:
                rates[variant.name].append(variant_rate(args, batches, variant))
    default = VARIANTS[0].name
    rows = [{
        "variant": variant.name,
        "train_args": variant.train_args(),
        "images_per_s": rates[variant.name],
        "step_seconds": images(args) / statistics.median(rates[variant.name]),
        "step_time_vs_default": statistics.median(d / r for d, r in zip(rates[default], rates[variant.name])),
    } for variant in VARIANTS]
    summary = {
        "machine": machine(),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "seconds": round(time.perf_counter() - started, 1),
        "steal_share": steal.share,
        "images_per_step": images(args),
        "config": {k: str(v) for k, v in vars(args).items()},
        "rows": rows,
    }
    write_table(summary, args)
    return summary


def train_text(train_args: list[str] | None) -> str:
    """A variant's ``train.py`` arguments as the table gives them, each in backticks."""
    return "not a `train.py` option" if train_args is None else " ".join(f"`{arg}`" for arg in train_args)


def write_table(summary: dict, args: argparse.Namespace) -> None:
    """``step_variants.json`` and the ``step_variants.md`` table under ``args.out``."""
    lines = [
        f"Measured {summary['date']} on {summary['machine']}, in {summary['seconds'] / 60:.1f} min: "
        f"`python -m benchmarks.step_variants --timed-steps {args.timed_steps} --repeats {args.repeats}` "
        f"(bare loop of {args.env}, {args.image_size}×{args.image_size}, B = {args.batch_size}, "
        f"L + 1 = {args.seq_len + 1} frames, {summary['images_per_step']} images a step; step time is the "
        f"median over {args.repeats} repeats; the ratio is taken within each repeat); "
        f"{steal_text(summary['steal_share'])}.",
        "",
        *markdown_table(["variant", "`train.py` arguments", "step time", "step time / fp32 default"],
                        ([row["variant"], train_text(row["train_args"]), f"{row['step_seconds'] * 1000:.0f} ms",
                          f"{row['step_time_vs_default']:.2f}"] for row in summary["rows"])),
    ]
    write_results(args.out, "step_variants", summary, lines)


if __name__ == "__main__":
    main()
