"""experiments.study: the runner on the shrunk default configuration of two environments (it
trains, evaluates PI control and the oracle, bins panda_base3's map by base angle, writes results
as each run ends, skips finished runs and rebuilds RESULTS.md from the JSON alone), the order of
its runs, its one-line errors, and every verdict rule on hand-made results."""

import json

import pytest
from conftest import TINY_TRAIN_ARGS, error_line

from experiments import seeds as seeds_runner
from experiments import study
from experiments.study import MIXED, NOT_REPRODUCED, NOT_RUN, REPRODUCED

TINY_STUDY_ARGS = ["--seeds", "0", *TINY_TRAIN_ARGS, "--eval_horizon", "5"]


def test_study_runner_writes_skips_and_rebuilds(tmp_path, monkeypatch, capsys):
    summary = study.main(["--envs", "panda_base3", "pointmass", "--out", str(tmp_path), *TINY_STUDY_ARGS])
    assert list(summary["runs"]) == ["pointmass/default/seed0", "panda_base3/default/seed0"]  # the study's order
    printed = capsys.readouterr().out
    assert printed.index("[1/2] pointmass/default/seed0 ...") < printed.index("[2/2] panda_base3/default/seed0 ...")
    for key, run in summary["runs"].items():
        assert run["optimizer_steps"] == 4 and run["episodes"] == 2 and run["evaluation_seconds"] > 0
        assert 0 <= run["pi"]["success_rate"] <= 1 and 0 <= run["oracle"]["success_rate"] <= 1
        assert (tmp_path / run["run_dir"] / "eval" / "control_pi" / "metrics.json").is_file()
        assert all((tmp_path / path).is_file() for path in run["figures"].values()), key
        assert len(run["figures"]) == 6
    assert summary["runs"]["pointmass/default/seed0"]["oracle"]["kind"] == "state_pi"
    bins = summary["runs"]["panda_base3/default/seed0"]["base_bins"]
    assert bins["axis"] == "joint1" and len(bins["counts"]) == study.BASE_BINS.value and sum(bins["counts"]) == 4096
    assert "base_bins" not in summary["runs"]["pointmass/default/seed0"]
    report = (tmp_path / "RESULTS.md").read_text()
    assert "| pointmass | smooth latent" in report and "| panda_base3 | default | 0 |" in report
    assert "figures/panda_base3-default-seed0_latent_map.png" in report

    def no_training(*args):
        raise AssertionError("a finished run was run again")

    monkeypatch.setattr(study, "run_study_seed", no_training)
    study.main(["--envs", "pointmass", "panda_base3", "--out", str(tmp_path), *TINY_STUDY_ARGS])
    assert "[1/2] pointmass/default/seed0: done, skipped" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="another --out"):
        study.main(["--envs", "pointmass", "--out", str(tmp_path), "--seeds", "0", "--trainer.max_steps", "2"])
    (tmp_path / "RESULTS.md").unlink()
    study.main(["--out", str(tmp_path), "--report"])
    assert (tmp_path / "RESULTS.md").read_text() == report
    assert json.loads((tmp_path / "results.json").read_text())["runs"].keys() == summary["runs"].keys()


def test_one_claim_per_environment_in_the_order_of_the_variants():
    assert [claim.env for claim in study.CLAIMS] == list(study.VARIANTS)


def test_planned_runs_fill_the_table_row_by_row():
    """Environments in the study's order whatever the order given, each one's variants in turn,
    every seed of a variant before the next; an environment without a named variant is left out."""
    plan = study.planned_runs(["reacher2", "pointmass_gravity", "pointmass"], None, [1, 0, 1])
    assert plan[:4] == [("pointmass", "default", 1), ("pointmass", "default", 0),
                        ("pointmass_gravity", "default", 1), ("pointmass_gravity", "default", 0)]
    assert [(env, variant) for env, variant, _ in plan[4:]] == [
        ("pointmass_gravity", "acceleration_bias")] * 2 + [("reacher2", "future")] * 2 + [("reacher2", "present")] * 2
    assert study.planned_runs(["pointmass", "reacher2"], ["present"], [0]) == [("reacher2", "present", 0)]


def test_unknown_environment_or_variant_is_a_one_line_error(capsys):
    line = error_line(study.main, ["--envs", "pointmass", "reacher9", "--report"], capsys)
    assert "unknown environment 'reacher9'" in line and "pointmass_gravity" in line and "panda_base_elbow" in line
    line = error_line(study.main, ["--envs", "reacher2", "--variants", "past", "--report"], capsys)
    assert "unknown variant 'past'" in line and "future, present" in line


# ----- verdict rules on hand-made results ---------------------------------------------------------


def made_run(env: str = "pointmass", variant: str = "default", seed: int = 0, *, p: float = 1.0,
             r: tuple[float, ...] = (0.99, 0.98), smoothness: float = 0.9, p_steady: float = 0.008,
             pi_steady: float = 0.002, bins: list[float] | None = None) -> dict:
    """A run's results as results.json holds them, with the numbers that the rules read given."""
    control = {"success_rate": p, "final_error_median": 0.01, "steady_state_error": p_steady}
    base_bins = {} if bins is None else {"base_bins": {
        "axis": "joint1", "edges": [-1.5708, -0.9425, -0.3142, 0.3142, 0.9425, 1.5708], "counts": [800] * 5,
        "smoothness": bins, "pearson": [[0.9] * len(r)] * 5}}
    figures = {source: f"figures/{env}-{variant}-seed{seed}_{name}"
               for source, name in [*seeds_runner.FIGURES, *study.PI_FIGURES]}
    return {
        "env": env, "variant": variant, "seed": seed, "train_args": [], "state_unit": "m",
        "state_names": [f"s{i}" for i in range(len(r))], "pearson": list(r), "r2": 0.99,
        "local_smoothness": smoothness, "reconstruction_gain": 0.8, **control, "optimizer_steps": 500,
        "pi": {**control, "steady_state_error": pi_steady}, "oracle": {"kind": "state_pi", **control},
        "wall_seconds": 150.0, "evaluation_seconds": 20.0, "finished": f"2026-12-1{seed}T00:00:00+00:00",
        "machine": "2 CPU cores", "figures": figures, **base_bins,
    }


def seeds(*runs: dict) -> list[dict]:
    """The runs, numbered seed 0, 1, ... in order."""
    return [{**run, "seed": k} for k, run in enumerate(runs)]


GOOD, BAD = made_run(), made_run(p=0.4, r=(0.95, 0.1), smoothness=0.3)

VERDICT_CASES = {  # id: (rule, {variant: runs}, expected verdict)
    "pointmass-all": (study.pointmass_verdict, {"default": seeds(GOOD, GOOD, GOOD)}, REPRODUCED),
    "pointmass-one-not-smooth": (study.pointmass_verdict, {"default": seeds(GOOD, made_run(smoothness=0.5), GOOD)},
                                 MIXED),
    "pointmass-none": (study.pointmass_verdict, {"default": seeds(BAD, made_run(p=0.85))}, NOT_REPRODUCED),
    "gravity-pi-removes": (study.gravity_verdict, {"default": seeds(GOOD, GOOD)}, REPRODUCED),
    "gravity-pi-keeps-it": (study.gravity_verdict, {"default": seeds(made_run(pi_steady=0.006))}, NOT_REPRODUCED),
    "gravity-latent-lost": (study.gravity_verdict, {"default": seeds(GOOD, made_run(r=(0.99, 0.4)))}, MIXED),
    "reacher2-future-not-present": (study.reacher2_verdict, {"future": seeds(GOOD, GOOD), "present": seeds(BAD, BAD)},
                                    REPRODUCED),
    "reacher2-both-controllable": (study.reacher2_verdict, {"future": seeds(GOOD), "present": seeds(GOOD)}, MIXED),
    "reacher2-future-fails": (study.reacher2_verdict, {"future": seeds(BAD, BAD), "present": seeds(BAD)},
                              NOT_REPRODUCED),
    "reacher2-no-present": (study.reacher2_verdict, {"future": seeds(GOOD), "present": []}, NOT_RUN),
    "reacher3-fails": (study.reacher3_verdict, {"default": seeds(BAD, BAD, BAD)}, REPRODUCED),
    "reacher3-smooth-but-entangled": (study.reacher3_verdict, {"default": seeds(made_run(r=(0.9, 0.2)))},
                                      NOT_REPRODUCED),
    "double-reacher": (study.smooth_disentangled_verdict, {"default": seeds(GOOD, BAD)}, MIXED),
    "fetch": (study.p_controllable_verdict, {"default": seeds(GOOD, made_run(p=0.9))}, REPRODUCED),
    "fetch-not": (study.p_controllable_verdict, {"default": seeds(made_run(p=0.88))}, NOT_REPRODUCED),
    "panda-fails": (study.fails_verdict, {"default": seeds(BAD, made_run(p=0.2, r=(0.99, 0.99)))}, REPRODUCED),
    "panda-controllable": (study.fails_verdict, {"default": seeds(GOOD)}, NOT_REPRODUCED),
    "base3-only-near-zero": (study.base3_verdict, {"default": seeds(made_run(bins=[0.3, 0.5, 0.8, 0.5, 0.4]))},
                             REPRODUCED),
    "base3-smooth-everywhere": (study.base3_verdict,
                                {"default": seeds(made_run(bins=[0.3, 0.5, 0.8, 0.5, 0.4]),
                                                  made_run(bins=[0.7, 0.7, 0.8, 0.7, 0.7]))}, MIXED),
    "base3-rough-near-zero": (study.base3_verdict, {"default": seeds(made_run(bins=[0.3, 0.3, 0.5, 0.3, None]))},
                              NOT_REPRODUCED),
    "base3-unbinned": (study.base3_verdict, {"default": seeds(made_run())}, NOT_RUN),
    "base45-smooth": (study.smooth_verdict, {"default": seeds(GOOD, made_run(smoothness=0.6))}, REPRODUCED),
    "base45-rough": (study.smooth_verdict, {"default": seeds(made_run(smoothness=0.59))}, NOT_REPRODUCED),
}


@pytest.mark.parametrize("rule, runs, expected", VERDICT_CASES.values(), ids=VERDICT_CASES.keys())
def test_verdict_rules(rule, runs, expected):
    assert rule(runs).verdict == expected


def test_verdict_reasons_count_seeds_and_name_the_failing_ones():
    reason = study.pointmass_verdict({"default": seeds(GOOD, BAD, GOOD)}).reason
    assert reason == "P success ≥ 90% and smoothness ≥ 0.6 on 2 of 3 seeds (not on seed 1)"
    assert study.reacher2_verdict({"future": seeds(GOOD), "present": []}).reason == (
        "future: P success ≥ 90% on 1 of 1 seed; present: no seed has run")


@pytest.mark.parametrize("claim", study.CLAIMS, ids=[c.env for c in study.CLAIMS])
def test_every_claim_is_not_yet_run_without_runs(claim):
    assert claim.verdict({variant: [] for variant in study.VARIANTS[claim.env]}).verdict == NOT_RUN


def test_report_of_hand_made_results():
    """One row per claim with each seed's numbers and their mean ± sd; claims without runs are
    not yet run; the same results give the same bytes whatever the order of the runs."""
    runs = [made_run(seed=0), made_run(seed=1, p=0.96), made_run("reacher2", "future", 0, p=0.5),
            made_run("panda_base3", "default", 0, r=(0.9, 0.8, 0.7), bins=[0.3, 0.5, 0.8, 0.5, 0.4])]
    summary = {"runs": {study.run_key(r["env"], r["variant"], r["seed"]): r for r in runs}}
    report = study.markdown(summary)
    claims = report.split("## Runs")[0].splitlines()
    rows = {line.split(" | ")[0][2:]: line for line in claims if line.startswith("| ")}
    assert "P success: 100%, 96% (98% ± 3%)" in rows["pointmass"] and "**reproduced**" in rows["pointmass"]
    assert "**not yet run**" in rows["reacher2"] and "future: P success ≥ 90% on 0 of 1 seed" in rows["reacher2"]
    assert "smoothness, bin holding base 0: 0.800" in rows["panda_base3"] and "**reproduced**" in rows["panda_base3"]
    assert "**not yet run** | no seed has run" in rows["fetch"]
    assert "between 2026-12-10T00:00:00+00:00 and 2026-12-11T00:00:00+00:00" in report
    assert "| -18 to 18 | 800 | 0.800 |" in report
    assert study.markdown({"runs": dict(reversed(summary["runs"].items()))}) == report
