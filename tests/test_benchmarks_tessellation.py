"""benchmarks.tessellation at tiny sizes: every render setting against the default."""

from benchmarks import tessellation


def test_tessellation_benchmark_compares_against_the_default(tmp_path):
    rows = tessellation.main(["--envs", "reacher2", "--frames", "5", "--repeats", "2", "--out", str(tmp_path)])
    assert [(r["slices"], r["stacks"]) for r in rows] == list(tessellation.SETTINGS)
    default = rows[0]
    assert default["speedup"] == 1.0 and default["mean_abs_difference"] == 0.0
    coarsest = rows[-1]
    assert 0.0 < coarsest["mean_abs_difference"] < 5.0  # a different, still faithful image
    assert (tmp_path / "tessellation.json").exists()
