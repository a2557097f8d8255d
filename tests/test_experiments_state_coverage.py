"""experiments.state_coverage: real recorded episodes; a known answer for the binning, and the
random walk pushing reacher2 against its limits more than independent actions do."""

import numpy as np

from experiments import state_coverage


def test_coverage_of_known_values():
    scaled = np.array([[0.01], [0.02], [0.5], [0.99]])
    (axis,) = state_coverage.coverage(scaled, ["q"])
    assert axis["at_low"] == 0.5 and axis["at_high"] == 0.25
    assert axis["fullest_bin"] == 0.5 and axis["emptiest_bin"] == 0.0 and sum(axis["histogram"]) == 1


def test_the_random_walk_piles_reacher2_against_its_limits(tmp_path):
    summary = state_coverage.main(["--envs", "reacher2", "--episodes", "40", "--out", str(tmp_path)])
    at_limits = {run["actions"]: [axis["at_low"] + axis["at_high"] for axis in run["axes"]] for run in summary["runs"]}
    assert all(walk > uniform for walk, uniform in zip(at_limits["random_walk"], at_limits["uniform"]))
    assert "| reacher2 | uniform | elbow |" in (tmp_path / "results.md").read_text()
    assert (tmp_path / "coverage.png").stat().st_size > 0
