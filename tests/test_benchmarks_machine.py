"""benchmarks.machine: the steal meter and the rate with the stolen time given back."""

import os

import pytest

from benchmarks import machine
from benchmarks.machine import StealMeter, Timing


def test_steal_meter_reads_a_share_of_cpu_time(monkeypatch):
    """Over a block during which /proc/stat counted 1000 CPU jiffies, 50 of them stolen, the share
    is 5% and the stolen time 50 jiffies in seconds; where /proc/stat is unreadable, both are None."""
    readings = iter([(100, 10_000), (150, 11_000)])  # (steal, total) jiffies before and after
    monkeypatch.setattr(machine, "cpu_jiffies", lambda: next(readings))
    with StealMeter() as steal:
        pass
    assert steal.share == 0.05 and steal.stolen == pytest.approx(50 / os.sysconf("SC_CLK_TCK"))
    monkeypatch.setattr(machine, "cpu_jiffies", lambda: None)
    with StealMeter() as unreadable:
        pass
    assert unreadable.share is None and unreadable.stolen is None


def test_rate_without_steal_gives_back_each_process_its_share():
    timing = Timing(count=100, seconds=10.0, processes=2, stolen=4.0)  # 2 s stolen from each
    assert timing.rate == 10.0 and timing.rate_without_steal == pytest.approx(100 / 8)
    assert Timing(100, 10.0).rate_without_steal is None
