"""benchmarks.training at tiny sizes: its ratios are the ratios of the figures it reports."""

import json
import statistics

import pytest

from benchmarks import training


def test_training_benchmark_smoke(tmp_path):
    """Two repeats at tiny sizes: the JSON is the returned summary, the best rates are the repeats'
    best, the ratios and their medians come from each repeat's own pipeline and bare loop, and
    the table is written."""
    summary = training.main([
        "--image-size", "16", "--episodes", "8", "--steps", "6", "--seq-len", "4", "--batch-size", "4",
        "--warmup", "1", "--timed-steps", "2", "--repeats", "2", "--peak-matmul-size", "128",
        "--root", str(tmp_path / "data"), "--out", str(tmp_path),
    ])
    assert summary == json.loads((tmp_path / "training.json").read_text())
    measured, best = summary["all_images_per_s"], summary["images_per_s"]
    assert {name: len(rates) for name, rates in measured.items()} == {"bare": 2, "bare_default": 2, "pipeline": 2, "loader": 2}
    assert best == {name: max(rate["wall"] for rate in rates) for name, rates in measured.items()}
    pairs = summary["pipeline_vs_bare_pairs"]  # each repeat's pipeline against the bare loop of the same repeat
    default = measured["bare_default"]  # the bare loop in the pipeline's precision
    assert pairs == pytest.approx([p["wall"] / b["wall"] for p, b in zip(measured["pipeline"], default)])
    assert summary["pipeline_vs_bare_median"] == pytest.approx(statistics.median(pairs))
    assert summary["pipeline_vs_bare_cpu_median"] == pytest.approx(
        statistics.median(p["cpu"] / b["cpu"] for p, b in zip(measured["pipeline"], default)))
    assert summary["pipeline_vs_bare"] == pytest.approx(best["pipeline"] / best["bare_default"])
    assert summary["default_vs_fp32_pairs"] == pytest.approx([d["wall"] / b["wall"] for d, b in zip(default, measured["bare"])])
    # the achieved rate is images/s × FLOPs per image, and its share is of the peak of its dtype
    dtype = "bf16" if summary["config"]["precision"] == "bf16-mixed" else "fp32"
    per_image = summary["flops_per_step"] / summary["images_per_step"]
    for name in ("bare", "bare_default", "pipeline"):
        assert summary["gflops_per_s"][name] == pytest.approx(best[name] * per_image / 1e9)
        peak = summary["peak_gflops_per_s"]["fp32" if name == "bare" else dtype]
        assert summary["share_of_peak"][name]["conv"] == pytest.approx(summary["gflops_per_s"][name] / peak["conv"])
    assert "median of pairs" in (tmp_path / "training.md").read_text()
