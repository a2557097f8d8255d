"""benchmarks.generation at tiny sizes: its ratios are the ratios of the figures it reports."""

import json
import statistics

import pytest

from benchmarks import generation
from benchmarks.machine import Timing


def test_generation_benchmark_smoke(tmp_path):
    """Two repeats on the point mass at smoke size: each repeat's ratios are taken from its own
    timings (stolen time only raises a rate), the row's figures are the medians over the repeats,
    and the table is written."""
    rows = generation.main(["--smoke", "--envs", "pointmass", "--repeats", "2", "--out", str(tmp_path)])
    summary = json.loads((tmp_path / "generation.json").read_text())
    (row,) = summary["rows"]
    assert row["env"] == "pointmass" and rows[0]["env"] == "pointmass"
    repeats = row["repeats"]
    assert len(repeats) == 2
    for repeat in repeats:  # each ratio is taken within its repeat
        timings = repeat["timings"]
        assert timings["two_workers"]["processes"] == timings["two_bare"]["processes"] == 2
        assert timings["two_bare"]["count"] == 2 * timings["bare"]["count"]
        assert repeat["two_vs_one"] == pytest.approx(repeat["two_workers_fps"] / repeat["one_worker_fps"])
        two, one = Timing(**timings["two_workers"]), Timing(**timings["one_worker"])
        if two.stolen is not None:  # stolen time only ever slows a measurement down
            assert two.rate_without_steal >= two.rate and one.rate_without_steal >= one.rate
            assert repeat["two_vs_one_without_steal"] == pytest.approx(
                two.rate_without_steal / one.rate_without_steal)
    for key in ("bare_fps", "two_workers_fps", "pipeline_vs_bare", "two_vs_one"):
        assert row[key] == pytest.approx(statistics.median(repeat[key] for repeat in repeats))
    assert "| pointmass |" in (tmp_path / "generation.md").read_text()
