"""benchmarks.training at tiny sizes: its ratios are the ratios of the figures it reports."""

import json

import pytest

from benchmarks import training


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
