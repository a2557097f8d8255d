"""experiments.goal_demonstrator on real recorded demonstrations: the switching P fit on the true
states finds a switching P demonstrator's goals exactly, and not those of reacher2's ramp tracker."""

import json

from experiments import goal_demonstrator


def test_the_fit_on_true_states_tells_the_two_demonstrators_apart(tmp_path):
    summary = goal_demonstrator.main(["--envs", "reacher2", "--demos", "4", "--out", str(tmp_path)])
    rows = {row["expert"]: row for row in summary["rows"]}
    assert rows["joint"]["goal_error_box_widths"]["max"] < 1e-3 and rows["joint"]["switches_exact"] == 1.0
    assert rows["auto"]["goal_error_box_widths"]["median"] > 0.02  # the ramp's actions follow no P law
    assert json.loads((tmp_path / "results.json").read_text())["rows"] == summary["rows"]
    table = (tmp_path / "results.md").read_text()
    assert "| reacher2 | joint | 100% |" in table and "| reacher2 | auto |" in table
