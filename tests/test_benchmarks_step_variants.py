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


def test_step_variants_are_the_step_block_of_the_variants_file_with_their_precision_given():
    """Each entry of ``step`` in configs/study/variants.yaml is a variant, its model arguments
    parsed as the bare loop takes them; train.py gets its precision explicitly, since
    train.py's own default depends on the machine."""
    names = [v.name for v in step_variants.VARIANTS if v.threads is None]
    assert names == list(step_variants.variant_block("step"))
    half = step_variants.Variant.from_arguments("half", ["--model.decoder_channels", "[32, 16, 16, 8]"])
    assert half.model == {"decoder_channels": (32, 16, 16, 8)} and half.precision == "32-true"
    assert half.train_args() == ["--model.decoder_channels=[32,16,16,8]", "--trainer.precision=32-true"]


@pytest.mark.parametrize("arguments, message", [
    (["--data.env", "reacher2"], "not --data.env"), (["--model.decoder_channels"], "has no value")])
def test_a_step_variant_the_bare_loop_cannot_apply_is_refused(arguments, message):
    with pytest.raises(ValueError, match=message):
        step_variants.Variant.from_arguments("bad", arguments)
