"""What a measurement ran on (the machine's description, the host's steal over a block), and
how its results are written (:func:`write_results`).

On a virtual machine, *steal* is time the host ran other guests on this guest's CPUs; the guest
kernel reports it in ``/proc/stat``. Throughput figures taken while steal is high are slowed by
work that is not ours, so every benchmark reports the steal share over its run.
"""

import json
import os
import platform
from pathlib import Path

import torch


def machine() -> str:
    """A one-line description of this machine."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{os.cpu_count()} CPU cores ({cpu}), torch {torch.__version__}, {torch.get_num_threads()} threads"


def cpu_jiffies() -> tuple[int, int] | None:
    """(steal, total) CPU jiffies since boot from ``/proc/stat``; None where it cannot be read."""
    try:
        fields = [int(v) for v in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    except (OSError, ValueError, IndexError):
        return None
    # user nice system idle iowait irq softirq steal [guest guest_nice]: guest time is already
    # counted in user and nice
    return (fields[7] if len(fields) > 7 else 0), sum(fields[:8])


class StealMeter:
    """``with StealMeter() as steal: ...``; then ``steal.share`` is the fraction of all CPU time
    over the block that the host stole (None where ``/proc/stat`` is unreadable)."""

    def __enter__(self) -> "StealMeter":
        self.share = None
        self._start = cpu_jiffies()
        return self

    def __exit__(self, *exc) -> None:
        end = cpu_jiffies()
        if self._start is not None and end is not None and end[1] > self._start[1]:
            self.share = round((end[0] - self._start[0]) / (end[1] - self._start[1]), 4)


def steal_text(share: float | None) -> str:
    """The steal share for a results table."""
    if share is None:
        return "steal not readable on this machine"
    return f"steal (CPU time the host gave other virtual machines) {share:.0%} of the run"


def write_results(out: Path, name: str, summary: dict, lines: list[str]) -> None:
    """Write ``OUT/NAME.json`` (the summary) and ``OUT/NAME.md`` (the table's lines), then print
    the table."""
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / f"{name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines), flush=True)
