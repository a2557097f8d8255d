"""benchmarks.step_variants at tiny sizes: every variant timed against the default in each repeat."""

import statistics

import pytest

from benchmarks import step_variants


def test_step_variants_are_timed_against_the_default_in_each_repeat(tmp_path):
    summary = step_variants.main([
        "--image-size", "16", "--episodes", "8", "--steps", "6", "--seq-len", "4", "--batch-size", "4",
        "--warmup", "1", "--timed-steps", "2", "--repeats", "3",
        "--root", str(tmp_path / "data"), "--out", str(tmp_path),
    ])
    rows = {row["variant"]: row for row in summary["rows"]}
    assert list(rows) == [variant.name for variant in step_variants.VARIANTS]
    default = rows[step_variants.VARIANTS[0].name]
    assert default["step_time_vs_default"] == 1.0 and default["train_args"] == ["--trainer.precision=32-true"]
    for row in rows.values():
        assert len(row["images_per_s"]) == 3
        ratios = [d / r for d, r in zip(default["images_per_s"], row["images_per_s"])]
        assert row["step_time_vs_default"] == pytest.approx(statistics.median(ratios))
    assert rows["1 torch thread"]["train_args"] is None  # a thread setting is not a train.py option
    assert "| bf16-mixed | `--trainer.precision=bf16-mixed` |" in (tmp_path / "step_variants.md").read_text()
