"""What a measurement ran on (the machine's description, the host's steal over a block, a
rate with and without it), and how its results are written (:func:`write_results`).

On a virtual machine, *steal* is time the host ran other guests on this guest's CPUs; the guest
kernel reports it in ``/proc/stat``. Throughput figures taken while steal is high are slowed by
work that is not ours, so every benchmark reports the steal share over its run. Here it is
highest when both CPUs are busy (a two-process measurement can lose a third of its CPU time
while one process alone loses almost none), so two-process speed-ups are also given with the
stolen time taken out (:attr:`Timing.rate_without_steal`).
"""

import json
import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path

import torch

from models.precision import cpu_bf16_units


def machine() -> str:
    """A one-line description of this machine: cores, CPU model and its native bf16 arithmetic
    (:func:`models.precision.cpu_bf16_units`), torch version and threads."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (f"{os.cpu_count()} CPU cores ({cpu}, {cpu_bf16_units() or 'no bf16 arithmetic'}), torch {torch.__version__}, "
            f"{torch.get_num_threads()} threads")


def cpu_jiffies() -> tuple[int, int] | None:
    """(steal, total) CPU jiffies since boot from ``/proc/stat``; None where it cannot be read."""
    try:
        fields = [int(v) for v in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    except (OSError, ValueError, IndexError):
        return None
    # user nice system idle iowait irq softirq steal [guest guest_nice]: guest time is already
    # counted in user and nice
    return (fields[7] if len(fields) > 7 else 0), sum(fields[:8])


@dataclass(frozen=True)
class Timing:
    """``count`` units of work done by ``processes`` busy processes in ``seconds`` of wall time,
    while the host stole ``stolen`` CPU-seconds from this machine (None: not readable)."""

    count: float
    seconds: float
    processes: int = 1
    stolen: float | None = None

    @property
    def rate(self) -> float:
        """Units per second of wall time."""
        return self.count / self.seconds

    @property
    def rate_without_steal(self) -> float | None:
        """Units per second had the host stolen nothing: ``count / (seconds - stolen / n)``
        for n processes, each losing its share of the stolen time. Idle time (waiting, start-up
        run by one process alone) still counts against the rate."""
        if self.stolen is None:
            return None
        return self.count / max(self.seconds - self.stolen / self.processes, 1e-9)


class StealMeter:
    """``with StealMeter() as steal: ...``; then ``steal.share`` is the fraction of all CPU time
    over the block that the host stole, ``steal.stolen`` those CPU-seconds (both None where
    ``/proc/stat`` is unreadable) and ``steal.seconds`` the block's wall time."""

    def __enter__(self) -> "StealMeter":
        self.share = self.stolen = None
        self._start, self._wall = cpu_jiffies(), time.perf_counter()
        return self

    def __exit__(self, *exc) -> None:
        self.seconds = time.perf_counter() - self._wall
        end = cpu_jiffies()
        if self._start is not None and end is not None and end[1] > self._start[1]:
            stolen = end[0] - self._start[0]
            self.share = round(stolen / (end[1] - self._start[1]), 4)
            self.stolen = stolen / os.sysconf("SC_CLK_TCK")

    def timing(self, count: float, processes: int = 1) -> Timing:
        """The :class:`Timing` of ``count`` units of work done over the block."""
        return Timing(count, self.seconds, processes, self.stolen)


def steal_text(share: float | None) -> str:
    """The steal share for a results table."""
    if share is None:
        return "steal not readable on this machine"
    return f"steal (CPU time the host gave other virtual machines) {share:.0%} of the run"


def write_results(out: Path, name: str, summary: dict, lines: list[str]) -> Path:
    """Write ``OUT/NAME.json`` (the summary) and ``OUT/NAME.md`` (the table's lines), with OUT
    resolved to an absolute path (a relative one is taken from the working directory), then print
    the table and the two paths; returns the JSON's path."""
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    json_path, table_path = out / f"{name}.json", out / f"{name}.md"
    json_path.write_text(json.dumps(summary, indent=2) + "\n")
    table_path.write_text("\n".join(lines) + "\n")
    print("\n".join(lines), flush=True)
    print(f"wrote {json_path} and {table_path}", flush=True)
    return json_path
