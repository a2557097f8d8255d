"""demos.measure and demos.measure_primitives: the measured runs keep one entry per trained run,
labelled with its split of the held-out protocol, and do not redo a measured one (unless its
demonstrations' expert changed)."""

import json
import shutil

from conftest import error_line

from demos import measure, measure_primitives
from demos.record import SIDECAR, expert_settings


def test_goal_identification_is_measured_once_per_run_and_labelled_with_its_split(tiny_run, tmp_path, capsys):
    out = tmp_path / "goals"
    argv = ["--run", str(tiny_run), "--demos", "2", "--goals", "2", "--out", str(out)]
    results = measure.main(argv)
    (name, run), = results["runs"].items()
    assert name == f"{run['training']['env']}-seed{run['training']['seed_everything']}"
    assert run["training"]["split"] == "development"  # seed 0 and evaluation pairs seed 0
    assert (out / name / "goals" / "metrics.json").is_file()
    assert json.loads((out / "results.json").read_text()) == results
    table = (out / "results.md").read_text()
    assert f"| {name} | development | " in table and "- development runs: target met on" in table
    measure.main(argv)
    assert f"{name}: done, skipped" in capsys.readouterr().out
    stale = json.loads((out / "results.json").read_text())  # as if measured on another expert's demonstrations
    stale["runs"][name]["demonstrations"]["expert"]["oracle_space"] = "auto"
    (out / "results.json").write_text(json.dumps(stale))
    (cache,) = out.glob("cache-demos-*")
    sidecar = json.loads((cache / SIDECAR).read_text())
    (cache / SIDECAR).write_text(json.dumps({**sidecar, "expert": stale["runs"][name]["demonstrations"]["expert"]}))
    results = measure.main(argv)
    assert "measuring again" in capsys.readouterr().out
    assert results["runs"][name]["demonstrations"]["expert"] == expert_settings("goals")
    assert json.loads((cache / SIDECAR).read_text())["expert"] == expert_settings("goals")  # recorded again
    other = shutil.copytree(tiny_run, tmp_path / "another" / "version_0")  # the same environment and seed
    line = error_line(measure.main, ["--run", str(other), "--demos", "2", "--goals", "2", "--out", str(out)], capsys)
    assert f"{name} was measured from " in line and "give another --out" in line


def test_the_primitives_table_names_each_runs_split_and_a_primitive_settled_otherwise_is_measured_again(
        tiny_run, tmp_path, capsys):
    out = tmp_path / "primitives"
    argv = ["--run", str(tiny_run), "--kinds", "goals", "--demos", "2", "--arc-demos", "3", "--pairs", "2",
            "--out", str(out)]
    results = measure_primitives.main(argv)
    assert {run["kind"] for run in results["runs"].values()} == {"goals", "harmonics"}
    table = (out / "results.md").read_text()
    assert "| development | goals | 2 |" in table and "- development runs (1 trained, discrete kinds):" in table
    (key,) = [key for key, run in results["runs"].items() if run["kind"] == "goals"]
    assert results["runs"][key]["settle"] == measure_primitives.SETTLE
    stale = json.loads((out / "results.json").read_text())  # as if measured with fewer settling steps
    stale["runs"][key]["settle"] = measure_primitives.SETTLE - 1
    (out / "results.json").write_text(json.dumps(stale))
    results = measure_primitives.main(argv)
    printed = capsys.readouterr().out
    assert f"{key}: measured with other settings" in printed and "harmonics: done, skipped" in printed
    assert results["runs"][key]["settle"] == measure_primitives.SETTLE
