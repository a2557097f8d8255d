"""The GPU path, checked: the default NVAE's training step on a CUDA device against the CPU's, no
host-device synchronisation inside the step, a data loader that keeps the device busy, and
``train.py`` run end to end on the device.

    python -m benchmarks.gpu [--device cuda] [--episodes 200] [--timed-steps 100] [--cpu-steps 10]
        [--fit-steps 300] [--out results/benchmarks]

Measured in one run, in this order:

1. **Step rates** (:func:`benchmarks.training.bare_rate`, training images/s of the plain loop on
   in-memory batches moved to the device once): on ``--device`` in fp32 and, where the device
   computes in bf16 (``torch.cuda.is_bf16_supported``), in bf16-mixed; on the CPU in fp32 over
   ``--cpu-steps`` steps, for the ratio.
2. **Synchronisation**: ``--sync-steps`` steps of the same loop under
   ``torch.cuda.set_sync_debug_mode("error")``, which raises at any operation that makes the host
   wait for the device (``.item()``, ``.cpu()``, a data-dependent shape): passed, or the error's
   first line. Only on CUDA.
3. **Loader**: ``Trainer.fit`` on the DataModule with ``--num-workers`` workers on the device, in
   the device's precision (:func:`benchmarks.training.pipeline_rate`), over the plain loop's rate
   in the same precision: near 1, data loading keeps the device busy.
4. **End to end**: ``python train.py fit --trainer.accelerator ACCEL --trainer.precision P
   --trainer.max_steps N`` with ``N = --fit-steps`` (0 skips it) in a subprocess, from an empty
   dataset cache: its wall time and its printed P-control line.

On a machine without CUDA, ``--device cpu`` runs steps 1, 3 and 4 on the CPU (the check of the
script itself; its numbers say nothing of a GPU). Writes ``OUT/gpu.json`` and ``OUT/gpu.md`` with
the device's name.
"""

import argparse
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from itertools import cycle, islice
from pathlib import Path

import torch

from benchmarks.machine import machine, write_results
from benchmarks.training import (
    add_workload_arguments,
    bare_rate,
    build_model,
    images,
    in_memory_batches,
    pipeline_rate,
    prepared_datamodule,
    train_step,
)
from eval.tables import markdown_table

ROOT = Path(__file__).resolve().parents[1]


def device_name(device: str) -> str:
    """The device as the results name it: the CUDA device's name and memory, or ``cpu``."""
    if torch.device(device).type != "cuda":
        return "cpu"
    props = torch.cuda.get_device_properties(device)
    return f"{props.name}, {props.total_memory / 2 ** 30:.0f} GiB, CUDA {torch.version.cuda}"


def device_precisions(device: str) -> list[str]:
    """fp32, and bf16-mixed where the device computes in bf16 (on CUDA only: the CPU's bf16 is
    ``benchmarks.training``'s business)."""
    bf16 = torch.device(device).type == "cuda" and torch.cuda.is_bf16_supported()
    return ["32-true", *(["bf16-mixed"] if bf16 else [])]


def sync_free(args: argparse.Namespace, batches: list[dict[str, torch.Tensor]], precision: str) -> dict:
    """``--sync-steps`` plain-loop steps on CUDA under ``set_sync_debug_mode("error")``:
    ``{"passed": bool, "error": first line or None}``."""
    model = build_model(args).to(args.device).train()
    optimizer = torch.optim.Adam(model.parameters(), lr=model.hparams.lr)
    batches = [{key: value.to(args.device) for key, value in batch.items()} for batch in batches]
    train_step(model, optimizer, batches[0], precision)  # the first step allocates, outside the check
    torch.cuda.synchronize(args.device)
    torch.cuda.set_sync_debug_mode("error")
    try:
        for batch in islice(cycle(batches), args.sync_steps):
            train_step(model, optimizer, batch, precision)
        return {"passed": True, "error": None}
    except RuntimeError as error:
        return {"passed": False, "error": str(error).splitlines()[0]}
    finally:
        torch.cuda.set_sync_debug_mode(0)


def end_to_end(args: argparse.Namespace, precision: str) -> dict:
    """``train.py fit`` for ``--fit-steps`` steps on the device, from an empty cache: wall time,
    exit status and the printed P-control line."""
    accelerator = "gpu" if torch.device(args.device).type == "cuda" else "cpu"
    with tempfile.TemporaryDirectory() as tmp:
        command = [sys.executable, "train.py", "fit", "--trainer.accelerator", accelerator, "--trainer.devices", "1",
                   "--trainer.precision", precision, "--trainer.max_steps", str(args.fit_steps),
                   "--data.root", f"{tmp}/data", "--trainer.logger.init_args.save_dir", f"{tmp}/runs",
                   "--trainer.enable_progress_bar", "false", *args.fit_args]
        started = time.perf_counter()
        done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
        seconds = time.perf_counter() - started
    control = [line.strip() for line in done.stdout.splitlines() if line.startswith("P control")]
    return {"command": " ".join(["python", *command[1:]]).replace(tmp, "TMP"), "returncode": done.returncode,
            "seconds": round(seconds, 1), "p_control": control[-1] if control else None,
            "stderr_tail": done.stderr.strip().splitlines()[-3:] if done.returncode else []}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda", help="cuda, cuda:N, or cpu to check the script itself")
    add_workload_arguments(parser, num_workers=4)
    parser.add_argument("--warmup", type=int, default=10)
    parser.add_argument("--timed-steps", type=int, default=100)
    parser.add_argument("--cpu-steps", type=int, default=10, help="timed steps of the CPU's rate")
    parser.add_argument("--sync-steps", type=int, default=5)
    parser.add_argument("--fit-steps", type=int, default=300, help="train.py fit steps (0: skip it)")
    parser.add_argument("--fit-args", nargs=argparse.REMAINDER, default=[],
                        help="further train.py fit arguments, after everything else")
    parser.add_argument("--root", default="data", help="dataset cache of the step and loader checks")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks")
    args = parser.parse_args(argv)
    cuda = torch.device(args.device).type == "cuda"
    if cuda and not torch.cuda.is_available():
        parser.error(f"--device {args.device}: torch {torch.__version__} sees no CUDA device here "
                     "(a CPU build, or no GPU); --device cpu checks the script itself")
    started = time.perf_counter()
    datamodule = prepared_datamodule(args)
    batches = in_memory_batches(datamodule, count=16)
    precisions = device_precisions(args.device)
    rates = {precision: bare_rate(args, batches, precision, args.device)["wall"] for precision in precisions}
    cpu_args = argparse.Namespace(**{**vars(args), "timed_steps": args.cpu_steps, "warmup": 2})
    cpu = bare_rate(cpu_args, batches, "32-true", "cpu")["wall"]
    best = precisions[-1]
    sync = sync_free(args, batches, best) if cuda else {"passed": None, "error": "not applicable on the CPU"}
    pipeline = pipeline_rate(argparse.Namespace(**{**vars(args), "precision": best}), datamodule,
                             "gpu" if cuda else "cpu")["wall"]
    fit = end_to_end(args, best) if args.fit_steps else None
    summary = {"machine": machine(), "device": device_name(args.device),
               "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
               "seconds": round(time.perf_counter() - started, 1),
               "config": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
               "images_per_step": images(args), "images_per_s": rates, "cpu_fp32_images_per_s": cpu,
               "speedup_over_cpu_fp32": {p: rate / cpu for p, rate in rates.items()},
               "sync_free": sync, "pipeline_images_per_s": pipeline, "pipeline_precision": best,
               "pipeline_vs_bare": pipeline / rates[best], "end_to_end": fit}
    write_results(args.out, "gpu", summary, table(summary))
    return summary


def table(summary: dict) -> list[str]:
    """The lines of ``gpu.md``, from ``summary`` alone."""
    c, fit = summary["config"], summary["end_to_end"]
    speedup = summary["speedup_over_cpu_fp32"]
    rows = [[f"plain loop, {c['device']}", precision, f"{rate:.0f}", f"{speedup[precision]:.1f}×"]
            for precision, rate in summary["images_per_s"].items()]
    rows.append(["plain loop, cpu", "32-true", f"{summary['cpu_fp32_images_per_s']:.0f}", "1.0×"])
    rows.append([f"Trainer.fit with {c['num_workers']} loader workers, {c['device']}", summary["pipeline_precision"],
                 f"{summary['pipeline_images_per_s']:.0f}", f"{summary['pipeline_vs_bare']:.2f} of the plain loop's"])
    lines = ["# The GPU path", "",
             f"Measured {summary['date']} on {summary['device']} (host: {summary['machine']}) in "
             f"{summary['seconds']} s: `python -m benchmarks.gpu --device {c['device']}`. Training images/s of the "
             f"default NVAE on {c['env']} at {c['image_size']} px, batches of {c['batch_size']} windows of "
             f"{c['seq_len']} transitions ({summary['images_per_step']} images a step).", "",
             *markdown_table(["loop", "precision", "images/s", "over the CPU's fp32"], rows)]
    sync = summary["sync_free"]
    verdict = ("passed: no step synchronised the host with the device" if sync["passed"] else
               f"failed: {sync['error']}" if sync["passed"] is False else sync["error"])
    lines += ["", f"Host-device synchronisation in {c['sync_steps']} steps under "
              f"`torch.cuda.set_sync_debug_mode('error')`: {verdict}."]
    if fit:
        lines += ["", f"End to end: `{fit['command']}`: exit {fit['returncode']} in {fit['seconds']} s"
                  + (f"; {fit['p_control']}" if fit["p_control"] else "") + "."]
    return lines


if __name__ == "__main__":
    main()
