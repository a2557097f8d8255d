"""The benchmarks behind the README's performance tables run, at tiny sizes, and write
consistent results (the ratios are the ratios of the figures they report)."""

import json
import statistics

import pytest

from benchmarks import generation, training
from benchmarks.machine import StealMeter, Timing, cpu_jiffies


def test_steal_meter_reads_a_share_of_cpu_time():
    if cpu_jiffies() is None:
        pytest.skip("no /proc/stat")
    with StealMeter() as steal:
        sum(i * i for i in range(2_000_000))  # long enough for the jiffies to move
    assert steal.share is None or 0.0 <= steal.share <= 1.0
    assert steal.seconds > 0 and (steal.stolen is None or 0.0 <= steal.stolen <= 2 * steal.seconds)


def test_generation_benchmark_smoke(tmp_path):
    rows = generation.main(["--smoke", "--envs", "pointmass", "--repeats", "3", "--out", str(tmp_path)])
    summary = json.loads((tmp_path / "generation.json").read_text())
    (row,) = summary["rows"]
    assert row["env"] == "pointmass" and rows[0]["env"] == "pointmass"
    repeats = row["repeats"]
    assert len(repeats) == 3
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


def test_rate_without_steal_gives_back_each_process_its_share():
    timing = Timing(count=100, seconds=10.0, processes=2, stolen=4.0)  # 2 s stolen from each
    assert timing.rate == 10.0 and timing.rate_without_steal == pytest.approx(100 / 8)
    assert Timing(100, 10.0).rate_without_steal is None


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


def test_tessellation_benchmark_compares_against_the_default(tmp_path):
    from benchmarks import tessellation

    rows = tessellation.main(["--envs", "reacher2", "--frames", "5", "--repeats", "2", "--out", str(tmp_path)])
    assert [(r["slices"], r["stacks"]) for r in rows] == list(tessellation.SETTINGS)
    default = rows[0]
    assert default["speedup"] == 1.0 and default["mean_abs_difference"] == 0.0
    coarsest = rows[-1]
    assert 0.0 < coarsest["mean_abs_difference"] < 5.0  # a different, still faithful image
    assert (tmp_path / "tessellation.json").exists()


def test_step_variants_are_timed_against_the_default_in_each_repeat(tmp_path):
    from benchmarks import step_variants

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
