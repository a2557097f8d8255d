"""benchmarks.machine: the steal meter and the rate with the stolen time given back."""

import pytest

from benchmarks.machine import StealMeter, Timing, cpu_jiffies


def test_steal_meter_reads_a_share_of_cpu_time():
    if cpu_jiffies() is None:
        pytest.skip("no /proc/stat")
    with StealMeter() as steal:
        sum(i * i for i in range(2_000_000))  # long enough for the jiffies to move
    assert steal.share is None or 0.0 <= steal.share <= 1.0
    assert steal.seconds > 0 and (steal.stolen is None or 0.0 <= steal.stolen <= 2 * steal.seconds)


def test_rate_without_steal_gives_back_each_process_its_share():
    timing = Timing(count=100, seconds=10.0, processes=2, stolen=4.0)  # 2 s stolen from each
    assert timing.rate == 10.0 and timing.rate_without_steal == pytest.approx(100 / 8)
    assert Timing(100, 10.0).rate_without_steal is None
