"""experiments.goal_visibility: the tiny run's own control episodes, real renders of its goals."""

import json
import shutil

import numpy as np
import pytest

from experiments import goal_visibility


def test_each_goal_is_measured_and_its_misses_counted_over_the_runs(tiny_run, tmp_path):
    summary = goal_visibility.main([str(tiny_run), str(tiny_run), "--out", str(tmp_path)])
    episodes = json.loads((tiny_run / "eval" / "control" / "metrics.json").read_text())["per_episode"]
    assert summary["misses"] == [2 * (not episode["success"]) for episode in episodes]
    assert np.allclose(summary["goals"], [episode["goal"] for episode in episodes])
    per_goal = summary["per_goal"]
    axes = [per_goal[f"G {name}"] for name in summary["state_names"]]
    # the least eigenvalue of a Gram matrix is at most its least diagonal entry, and a real view moves pixels
    assert all(0 < w <= min(column) + 1e-9 for w, *column in zip(per_goal["W"], *axes))
    assert [row["measure"] for row in summary["measures"]] == ["W", *(f"G {n}" for n in summary["state_names"])]
    for row in summary["halves"]:
        assert sum(row["goals"]) == len(episodes)
    text = (tmp_path / "results.md").read_text()
    assert "| W |" in text and "Where the goals lie" in text
    assert (tmp_path / "goal_visibility.png").stat().st_size > 0


def test_runs_evaluated_on_other_pairs_or_without_an_evaluation_are_refused(tiny_run, tmp_path, capsys):
    other = tmp_path / "other"
    shutil.copytree(tiny_run / "eval" / "control", other / "eval" / "control")
    shutil.copy(tiny_run / "config.yaml", other / "config.yaml")
    metrics_path = other / "eval" / "control" / "metrics.json"
    metrics = json.loads(metrics_path.read_text())
    metrics["per_episode"][0]["goal"] = [value + 0.1 for value in metrics["per_episode"][0]["goal"]]
    metrics_path.write_text(json.dumps(metrics))
    with pytest.raises(SystemExit) as exit_info:
        goal_visibility.main([str(tiny_run), str(other), "--out", str(tmp_path / "out")])
    assert exit_info.value.code == 2 and "different start/goal pairs" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:
        goal_visibility.main([str(tmp_path), "--out", str(tmp_path / "out")])
    assert exit_info.value.code == 2 and "no config.yaml" in capsys.readouterr().err
