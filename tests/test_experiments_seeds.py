"""experiments.seeds on the shrunk default configuration: it trains, writes results as each run
ends, skips finished runs and rebuilds its table from the JSON alone."""

import json

import pytest
from conftest import TINY_TRAIN_ARGS, error_line

from experiments import seeds
from models.precision import default_precision


def test_controllable_from_is_the_step_after_which_success_stays_high():
    curve = [(99, 0.2), (199, 0.95), (299, 0.5), (399, 0.9), (499, 1.0)]
    assert seeds.first_step_at_least(curve, 0.9) == 199
    assert seeds.controllable_from(curve, 0.9) == 399
    assert seeds.controllable_from(curve[:3], 0.9) is None


def test_wall_times_are_marked_with_their_machine_only_where_runs_used_more_than_one():
    runs = [{"machine": "B", "finished": "2026-02"}, {"machine": "A", "finished": "2026-01"},
            {"machine": "A", "finished": "2026-03"}]
    unknown = {"A": "A, precision not recorded", "B": "B, precision not recorded"}
    assert seeds.machine_marks(runs[1:]) == (unknown["A"], {unknown["A"]: ""})
    words, marks = seeds.machine_marks(runs)
    assert marks == {unknown["A"]: " [1]", unknown["B"]: " [2]"}
    assert words.startswith(f"[1] {unknown['A']}; [2] {unknown['B']}")
    runs.append({"machine": "A", "precision": "bf16-mixed", "finished": "2026-04"})
    assert seeds.machine_marks(runs)[1] == {unknown["A"]: " [1]", unknown["B"]: " [2]",
                                            "A, bf16-mixed precision": " [3]"}


def test_seed_runner_writes_skips_and_rebuilds(tmp_path, monkeypatch, capsys):
    """On a report seed (the study's runner trains development seeds through the same run_seed):
    its control is evaluated on the pairs of the report split's control seed, its table says under
    which protocol it was measured, a report seed is refused outside the report split, and a
    development run is refused in the report split's results."""
    from eval.protocol import split

    report = split("report")
    seed = report.seeds[0]
    key = f"default/seed{seed}"
    summary = seeds.main(["--env", "pointmass", "--split", "report", "--seeds", str(seed), "--out", str(tmp_path),
                          *TINY_TRAIN_ARGS])
    run = summary["runs"][key]
    assert run["optimizer_steps"] == 4 and run["frames_per_step"] == 4 * 5 and run["episodes"] == 2
    assert len(run["pearson"]) == 2 and run["curves"]["val/control_success"]
    assert run["env_settings"] == seeds.env_settings("pointmass") and run["env_settings"]["data"]["env"] == "pointmass"
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == sorted(
        f"default-seed{seed}_{name}" for _, name in seeds.MAP_FIGURE)
    assert run["figures"]["latent_map/latent_map.png"] == f"figures/default-seed{seed}_latent_map.png"
    assert run["steady_state_error"] >= 0 and len(run["final_bias"]) == 2
    assert not (tmp_path / f"cache-default-{seed}").exists()
    table = (tmp_path / "results.md").read_text()
    assert run["precision"] == default_precision()
    assert run["control_seed"] == report.control_seed and summary["protocol"]["split"] == "report"
    assert len(run["final_errors"]) == run["episodes"]
    assert set(run["success_by_tolerance"]) == {"0.025", "0.05", "0.1"}
    refit = run["decoder_refit"]
    assert refit["kept"] in ("refit", "trained") and "val_reconstruction_gain_refit" in refit
    assert f"pairs drawn from seed {report.control_seed}" in table
    assert f"| default | {seed} |" in table and f"Measured on {run['machine']}, {run['precision']} precision, runs" in table
    assert f"[map](figures/default-seed{seed}_latent_map.png) |" in table

    def no_training(*args):
        raise AssertionError("a finished run was run again")

    monkeypatch.setattr(seeds, "run_seed", no_training)
    seeds.main(["--env", "pointmass", "--split", "report", "--seeds", str(seed), "--out", str(tmp_path),
                *TINY_TRAIN_ARGS])
    with pytest.raises(SystemExit, match="another --variant"):
        seeds.main(["--env", "pointmass", "--split", "report", "--seeds", str(seed), "--out", str(tmp_path),
                    "--trainer.max_steps", "2"])
    with pytest.raises(SystemExit):
        seeds.main(["--env", "pointmass", "--seeds", str(seed), "--out", str(tmp_path), *TINY_TRAIN_ARGS])
    capsys.readouterr()
    assert "give this split its own --out" in error_line(
        seeds.main, ["--env", "pointmass", "--seeds", "0", "--out", str(tmp_path), *TINY_TRAIN_ARGS], capsys)
    (tmp_path / "results.md").unlink()
    seeds.main(["--env", "pointmass", "--split", "report", "--out", str(tmp_path), "--report"])
    assert (tmp_path / "results.md").read_text() == table
    assert json.loads((tmp_path / "results.json").read_text())["runs"].keys() == {key}


def test_a_named_variant_runs_its_arguments_of_the_variants_file_before_the_command_lines(tmp_path, monkeypatch):
    class Ran(Exception):
        pass

    def ran(env, seed, out, name, train_args, control_seed, figures):
        raise Ran(name, train_args)

    monkeypatch.setattr(seeds, "run_seed", ran)
    named = seeds.seeds_variants("pointmass")["600-steps"]
    assert named[:2] == ["--trainer.max_steps", "600"]
    with pytest.raises(Ran) as run:
        seeds.main(["--env", "pointmass", "--seeds", "0", "--variant", "600-steps", "--out", str(tmp_path),
                    "--trainer.max_steps", "3"])
    assert run.value.args == ("600-steps", [*named, "--trainer.max_steps", "3"])  # the command line's last wins
    with pytest.raises(Ran) as run:
        seeds.main(["--env", "pointmass", "--seeds", "0", "--variant", "a-trial", "--out", str(tmp_path), "--x", "1"])
    assert run.value.args == ("a-trial", ["--x", "1"])  # an unnamed label: the command line's arguments alone
    (tmp_path / "variants.yaml").write_text("seeds:\n  pointmass:\n    bad: [--trainer.max_steps, 600]\n")
    with pytest.raises(ValueError, match="not a list of strings"):
        seeds.seeds_variants("pointmass", tmp_path / "variants.yaml")


def test_a_run_recorded_at_another_dt_is_not_finished(tmp_path):
    runs = {"default/seed0": {"train_args": [], "dt": 0.5}, "old/seed0": {"train_args": []}}
    path = tmp_path / "results.json"
    assert seeds.finished_run(runs, "default/seed0", [], path, dt=0.5) is runs["default/seed0"]
    assert seeds.finished_run(runs, "default/seed0", [], path, dt=0.25) is None
    assert seeds.finished_run(runs, "old/seed0", [], path, dt=0.25) is runs["old/seed0"]  # recorded before Δt was
    assert seeds.finished_run(runs, "missing/seed0", [], path, dt=0.5) is None


def test_a_run_made_with_other_environment_settings_is_not_finished(tmp_path):
    now = seeds.env_settings("reacher2")
    assert now["data"]["env"] == "reacher2"  # the parsed configs/envs/reacher2.yaml
    before = {**now, "data": {**now["data"], "actions": "something else"}}
    runs = {"same/seed0": {"train_args": [], "env_settings": now},
            "changed/seed0": {"train_args": [], "env_settings": before}, "old/seed0": {"train_args": []}}
    path = tmp_path / "results.json"
    assert seeds.finished_run(runs, "same/seed0", [], path, settings=now) is runs["same/seed0"]
    assert seeds.finished_run(runs, "changed/seed0", [], path, settings=now) is None
    assert seeds.finished_run(runs, "old/seed0", [], path, settings=now) is runs["old/seed0"]  # recorded before settings were
    assert seeds.env_settings("my_robots.arm:ArmEnv") is None  # no configs/envs file


def test_refit_stages_name_each_stage_its_gains_and_what_it_kept():
    from experiments.seeds import refit_stages

    drawing = {"kept": "trained", "val_reconstruction_gain_trained": -0.027, "val_reconstruction_gain_drawing": -0.168,
               "val_reconstruction_gain_after": -0.027}
    refit = {"kept": "refit", "val_reconstruction_gain_before": -0.027, "val_reconstruction_gain_refit": 0.849,
             "val_reconstruction_gain_after": 0.849}
    transition = {"kept": "refit", "val_prediction_gain_before": -0.15, "val_prediction_gain_refit": 0.62,
                  "seconds": 41.4}
    assert refit_stages({"drawing_decoder": drawing, "decoder_refit": refit, "transition_refit": transition}) == (
        "drawing -0.168 vs trained -0.027: trained kept; refit 0.849 vs trained -0.027: refit kept; "
        "transition refit 0.620 vs trained -0.150: refit kept (41 s)")
    before_kept = {"val_reconstruction_gain_before": 0.01, "val_reconstruction_gain_after": 0.8}  # kept the refit
    assert refit_stages({"decoder_refit": before_kept}) == "refit 0.800 vs trained 0.010: refit kept"
    assert refit_stages({"decoder_refit": None}) == "none recorded"
