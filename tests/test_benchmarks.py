"""The benchmarks behind the README's performance tables run, at tiny sizes, and write
consistent results (the ratios are the ratios of the figures they report)."""

import json

import pytest

from benchmarks import generation, training
from benchmarks.machine import StealMeter, cpu_jiffies


def test_steal_meter_reads_a_share_of_cpu_time():
    if cpu_jiffies() is None:
        pytest.skip("no /proc/stat")
    with StealMeter() as steal:
        sum(i * i for i in range(2_000_000))  # long enough for the jiffies to move
    assert steal.share is None or 0.0 <= steal.share <= 1.0


def test_generation_benchmark_smoke(tmp_path):
    rows = generation.main(["--smoke", "--envs", "pointmass", "--repeats", "2", "--out", str(tmp_path)])
    summary = json.loads((tmp_path / "generation.json").read_text())
    (row,) = summary["rows"]
    assert row["env"] == "pointmass" and rows[0]["env"] == "pointmass"
    for key in ("bare_fps", "two_bare_fps", "one_worker_fps", "two_workers_fps"):
        assert len(row["repeats"][key]) == 2 and row[key] == max(row["repeats"][key]) > 0
    assert row["two_vs_one"] == pytest.approx(row["two_workers_fps"] / row["one_worker_fps"])
    assert "| pointmass |" in (tmp_path / "generation.md").read_text()


def test_training_benchmark_smoke(tmp_path):
    summary = training.main([
        "--image-size", "16", "--episodes", "8", "--steps", "6", "--seq-len", "4", "--batch-size", "4",
        "--warmup", "1", "--timed-steps", "2", "--repeats", "2",
        "--root", str(tmp_path / "data"), "--out", str(tmp_path),
    ])
    assert summary == json.loads((tmp_path / "training.json").read_text())
    pairs = summary["pipeline_vs_bare_pairs"]
    assert len(pairs) == 2 and all(ratio > 0 for ratio in pairs)
    assert min(pairs) <= summary["pipeline_vs_bare_median"] <= max(pairs)
    best = summary["images_per_s"]
    assert summary["pipeline_vs_bare"] == pytest.approx(best["pipeline"] / best["bare"])
    assert all(rate["cpu"] > 0 for rate in summary["all_images_per_s"]["bare"])
    assert "median of pairs" in (tmp_path / "training.md").read_text()
