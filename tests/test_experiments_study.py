"""experiments.study: the runner on the shrunk default configuration of panda_base3 (it trains,
evaluates PI control and the oracle, bins the map by base angle, writes results
as each run ends, skips finished runs and rebuilds RESULTS.md from the JSON alone), a named
variant of the baselines (run only when named, controlled on matched axes, drawn beside the
others), the observability of the posterior rows, the order of its runs, its one-line errors,
every verdict rule and the headline table (and the README's copy of it) on hand-made results."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import TINY_TRAIN_ARGS, error_line, tiny_train_args

from experiments import seeds as seeds_runner
from experiments import study
from experiments.study import MIXED, NOT_REPRODUCED, NOT_RUN, REPRODUCED
from experiments.study import cli as study_cli
from experiments.study import report as study_report

TINY_STUDY_ARGS = ["--seeds", "0", *TINY_TRAIN_ARGS, "--eval_horizon", "5"]


def test_study_runner_writes_skips_and_rebuilds(tmp_path, monkeypatch, capsys):
    """On panda_base3 (the point mass's claim row: the named variant's test below)."""
    summary = study.main(["--envs", "panda_base3", "--out", str(tmp_path), *TINY_STUDY_ARGS])
    key = "panda_base3/default/seed0"
    assert list(summary["runs"]) == [key]
    assert "[1/1] panda_base3/default/seed0 ..." in capsys.readouterr().out
    run = summary["runs"][key]
    assert run["optimizer_steps"] == 4 and run["episodes"] == 2 and run["evaluation_seconds"] > 0
    assert 0 <= run["pi"]["success_rate"] <= 1 and 0 <= run["oracle"]["success_rate"] <= 1
    assert (tmp_path / run["run_dir"] / "eval" / "control_pi" / "metrics.json").is_file()
    assert all((tmp_path / path).is_file() for path in run["figures"].values())
    assert len(run["figures"]) == 4  # latent map, reconstructions, P and PI trajectories
    assert run["oracle"]["kind"] == "resolved_motion_rate"
    bins = run["base_bins"]
    assert bins["axis"] == "joint1" and len(bins["counts"]) == study.BASE_BINS.value and sum(bins["counts"]) == 4096
    fold = run["base_fold"]
    assert fold["axis"] == "joint1" and 0 <= fold["abs_r"] <= 1 and 0 <= fold["abs_r_magnitude"] <= 1
    report = (tmp_path / "RESULTS.md").read_text()
    assert "| panda_base3 | default | 0 |" in report
    assert "figures/panda_base3-default-seed0_latent_map.png" in report

    def no_training(*args):
        raise AssertionError("a finished run was run again")

    monkeypatch.setattr(study_cli, "run_study_seed", no_training)
    recorded = json.loads((tmp_path / "results.json").read_text())
    del recorded["runs"][key]["base_fold"]  # as a run made before the fold was measured
    precision = recorded["runs"][key].pop("precision")  # or the precision recorded
    (tmp_path / "results.json").write_text(json.dumps(recorded))
    again = study.main(["--envs", "panda_base3", "--out", str(tmp_path), *TINY_STUDY_ARGS])
    assert "[1/1] panda_base3/default/seed0: done, skipped" in capsys.readouterr().out
    assert again["runs"][key]["base_fold"] == fold  # measured again from its run directory
    assert again["runs"][key]["precision"] == precision
    with pytest.raises(SystemExit, match="another --out"):
        study.main(["--envs", "panda_base3", "--out", str(tmp_path), "--seeds", "0", "--trainer.max_steps", "2"])
    (tmp_path / "RESULTS.md").unlink()
    study.main(["--out", str(tmp_path), "--report"])
    assert (tmp_path / "RESULTS.md").read_text() == report
    assert json.loads((tmp_path / "results.json").read_text())["runs"].keys() == summary["runs"].keys()


def test_only_the_first_seed_of_each_split_keeps_every_figure():
    from experiments.study.plan import keeps_every_figure

    assert [keeps_every_figure(seed) for seed in (0, 1, 2, 10, 11, 12)] == [True, False, False, True, False, False]


def test_named_variant_runs_on_matched_axes_and_a_plain_run_leaves_it_out(tmp_path, monkeypatch):
    """The VAE baseline trains and is P- and PI-controlled on the axes matched to the actions (PI
    on validation episodes recorded again, the dataset being gone, with the same matching), and
    P-controlled again on axes matched without the true state (also made for a run recorded
    before that evaluation existed, from its checkpoint); its row, the side-by-side latent maps
    and the observability of its checkpoint are written, and RESULTS.md is rebuilt byte for byte;
    a plain run of the environment makes its claim variant alone."""
    summary = study.main(["--envs", "pointmass", "--variants", "vae", "--out", str(tmp_path), *TINY_STUDY_ARGS])
    assert list(summary["runs"]) == ["pointmass/vae/seed0"]
    run = summary["runs"]["pointmass/vae/seed0"]
    assert run["train_args"][:4] == ["--config", "configs/vae.yaml", "--eval_axes", "matched"]
    axes = run["control_axes"]
    assert axes["mode"] == "matched" and axes["uses_true_state"] and axes["source"].startswith("validation episodes 6..7")
    pi_axes = json.loads((tmp_path / run["run_dir"] / "eval" / "control_pi" / "metrics.json").read_text())["axes"]
    assert pi_axes["source"].endswith("recorded again")
    assert [(a["latent_axis"], a["sign"]) for a in pi_axes["per_action"]] == [
        (a["latent_axis"], a["sign"]) for a in axes["per_action"]]
    assert run["posterior_correlation"] == 0.0 and run["oracle"]["kind"] == "state_pi"
    assert "base_bins" not in run  # panda_base3's alone
    assert run["p_actions"]["axes"]["mode"] == "actions" and not run["p_actions"]["axes"]["uses_true_state"]
    assert 0 <= run["p_actions"]["success_rate"] <= 1
    assert (tmp_path / run["run_dir"] / "eval" / study.P_ACTIONS_EVAL / "metrics.json").is_file()
    results = json.loads((tmp_path / "results.json").read_text())
    del results["runs"]["pointmass/vae/seed0"]["p_actions"]
    (tmp_path / "results.json").write_text(json.dumps(results))
    again = study.main(["--envs", "pointmass", "--variants", "vae", "--out", str(tmp_path), *TINY_STUDY_ARGS])
    redone = again["runs"]["pointmass/vae/seed0"]["p_actions"]
    assert {**redone, "seconds": None} == {**run["p_actions"], "seconds": None}  # only its time may differ
    assert (tmp_path / study.latent_maps_path(study.COMPARISONS[0], "pointmass")).stat().st_size > 0
    report = (tmp_path / "RESULTS.md").read_text()
    row = next(line for line in report.splitlines() if line.startswith("| pointmass | `vae` | VAE |"))
    assert "seed 0: fx ← " in row and "; actions: fx ← " in row
    assert "[pointmass](figures/baselines-pointmass_latent_maps.png)" in report
    observed = study.evaluate_observability(run, tmp_path)
    assert (tmp_path / observed["figures"]["observability/observability.png"]).stat().st_size > 0
    assert 0 <= observed["observability"]["full_rank_fraction"] <= 1
    (tmp_path / "RESULTS.md").unlink()
    study.main(["--out", str(tmp_path), "--report"])
    assert (tmp_path / "RESULTS.md").read_text() == report
    made = []
    monkeypatch.setattr(study_cli, "run_study_seed", lambda env, variant, seed, out, args, *control_seed:
                        made.append((env, variant)) or {**made_run(env, variant, seed), "train_args": args})
    study.main(["--envs", "pointmass", "--out", str(tmp_path), "--seeds", "0"])
    assert made == [("pointmass", "default")]


def test_observability_of_seed_0_of_each_named_posterior_row(tmp_path, monkeypatch):
    """Not for a plain run; for seed 0 of each posterior row named, the claim's shared run
    included, once; not where the run's checkpoints are not there."""
    monkeypatch.setattr(study_cli, "run_study_seed", lambda env, variant, seed, out, args, *control_seed:
                        {**made_run(env, variant, seed), "train_args": args})
    observed = []
    monkeypatch.setattr(study_cli, "evaluate_observability", lambda run, out: observed.append(run["variant"]) or {
        **run, "observability": {"full_rank_fraction": 1.0, "condition_median": 2.0, "rank_histogram": [0, 0, 1]}})
    study.main(["--envs", "reacher3", "--out", str(tmp_path), "--seeds", "0"])
    assert observed == []
    for variant in ("default", "flow"):  # the checkpoints that the observability reads
        (tmp_path / made_run("reacher3", variant)["run_dir"] / "checkpoints").mkdir(parents=True)
    summary = study.main(["--envs", "reacher3", "--variants", "diagonal", "flow", "--out", str(tmp_path),
                          "--seeds", "0", "1"])
    assert list(summary["runs"]) == ["reacher3/default/seed0", "reacher3/default/seed1", "reacher3/flow/seed0",
                                     "reacher3/flow/seed1"]
    assert observed == ["default", "flow"]
    study.main(["--envs", "reacher3", "--variants", "diagonal", "--out", str(tmp_path), "--seeds", "0"])
    assert observed == ["default", "flow"]
    monkeypatch.setattr(study_cli, "OBSERVED_SEED", 1)  # seed 1's run has no checkpoints here: skipped
    summary = study.main(["--envs", "reacher3", "--variants", "full", "--out", str(tmp_path), "--seeds", "1"])
    assert observed == ["default", "flow"] and "observability" not in summary["runs"]["reacher3/full/seed1"]


def test_named_variants_share_claim_variants_without_shadowing_them():
    for comparison in study.COMPARISONS:
        for env, variants in comparison.variants.items():
            assert not set(variants) & set(study.VARIANTS[env]), env
            assert all(named in study.VARIANTS[env] for named in variants.values() if isinstance(named, str)), env
            assert set(variants) <= set(comparison.labels), env


def test_claims_follow_the_order_of_the_environments_and_split_a_two_part_claim_by_variant():
    """Every environment has a claim, in the study's order; an environment with two claims (reacher2's
    future and present frames) gives each its own variants."""
    assert list(dict.fromkeys(claim.env for claim in study.CLAIMS)) == list(study.VARIANTS)
    for env in study.VARIANTS:
        variants = [v for claim in study.CLAIMS if claim.env == env for v in claim.variants or study.VARIANTS[env]]
        assert len(variants) == len(set(variants)) and set(variants) <= set(study.VARIANTS[env])


def test_planned_runs_fill_the_table_row_by_row():
    """Environments in the study's order whatever the order given, each one's variants in turn,
    every seed of a variant before the next; an environment without a named variant is left out."""
    plan = study.planned_runs(["reacher2", "pointmass_gravity", "pointmass"], None, [1, 0, 1])
    assert plan[:4] == [("pointmass", "default", 1), ("pointmass", "default", 0),
                        ("pointmass_gravity", "default", 1), ("pointmass_gravity", "default", 0)]
    assert [(env, variant) for env, variant, _ in plan[4:]] == [
        ("pointmass_gravity", "acceleration_bias")] * 2 + [("reacher2", "future")] * 2 + [("reacher2", "present")] * 2
    assert study.planned_runs(["pointmass", "reacher2"], ["present"], [0]) == [("reacher2", "present", 0)]


def test_named_variants_are_planned_only_when_named_and_shared_runs_once():
    assert study.planned_runs(["pointmass"], None, [0]) == [("pointmass", "default", 0)]
    assert study.planned_runs(["reacher2", "pointmass"], ["vae", "nvae", "present"], [0]) == [
        ("pointmass", "default", 0), ("pointmass", "vae", 0), ("reacher2", "present", 0), ("reacher2", "vae", 0)]
    assert study.planned_runs(["reacher3", "panda"], ["flow", "diagonal", "default"], [0]) == [
        ("reacher3", "default", 0), ("reacher3", "flow", 0), ("panda", "default", 0), ("panda", "flow", 0)]


def test_base_angle_fold_tells_a_latent_of_the_angle_from_one_of_its_magnitude(tmp_path):
    """A latent axis that follows |q1| scores |r| ≈ 1 with |q1| and ≈ 0 with q1; one that follows
    q1, the other way round."""
    generator = np.random.default_rng(0)
    states = generator.uniform([-np.pi / 2, -1, -1], [np.pi / 2, 1, 1], size=(4000, 3))
    for latent_of_base, high, low in [(np.abs(states[:, 0]), "abs_r_magnitude", "abs_r"),
                                      (states[:, 0], "abs_r", "abs_r_magnitude")]:
        latents = np.stack([latent_of_base, states[:, 1], generator.normal(size=4000)], 1)
        (tmp_path / "eval" / "latent_map").mkdir(parents=True, exist_ok=True)
        np.savez(tmp_path / "eval" / "latent_map" / "latents.npz", latents=latents, states=states)
        fold = study.base_angle_fold(tmp_path, "panda_base3")
        assert fold["axis"] == "joint1" and fold[high] > 0.99 and fold[low] < 0.1, fold


@pytest.mark.parametrize("env", [env for c in study.COMPARISONS for env, named in c.variants.items()
                                 if "nvae_full" in named])
def test_the_full_nvae_learns_its_a_b_c_on_every_baseline_environment(env, capsys):
    """The Full-NVAE row trains with its full A, B, C released before the run ends, where the
    environment's recipe holds the NVAE's for good: held, they would stay at the diagonal ones'
    initial values, and the row would be the NVAE's."""
    import train

    with pytest.raises(SystemExit):
        train.main(["fit", "--data.env", env, *study.variant_args(env, "nvae_full"), "--print_config"])
    config = yaml.safe_load(capsys.readouterr().out)
    model = config["model"]["init_args"]
    assert model["transition"] == "full" and model["transition_warmup_steps"] < config["trainer"]["max_steps"]


def test_coupling_of_a_full_nvae_held_at_its_initial_a_b_c_is_none(tmp_path, no_evaluation):
    """A Full-NVAE trained for fewer steps than its warm-up keeps f_ψ's initial A = 0, B = −d·I,
    C = I: the coupling evaluation of its checkpoint finds no off-diagonal entry and C = I; only
    runs of a full transition are evaluated so."""
    import train

    assert study.full_transition(study.variant_args("pointmass", "nvae_full"))
    assert not study.full_transition(study.variant_args("pointmass", "nvae_fixed"))
    # without the transition refit, which may replace the held A, B, C after fit
    cli = train.main([*tiny_train_args(tmp_path), "--model.transition", "full", "--transition_refit_steps", "0"])
    run_dir = Path(cli.trainer.log_dir)
    (run_dir / "eval" / "latent_map").mkdir(parents=True)
    np.savez(run_dir / "eval" / "latent_map" / "latents.npz", latents=np.random.default_rng(0).normal(size=(64, 2)))
    coupling = study.evaluate_coupling({"run_dir": str(run_dir.relative_to(tmp_path))}, tmp_path)["coupling"]
    assert (coupling["A"], coupling["B"], coupling["C"]) == (0.0, 0.0, 0.0)
    assert coupling["C_matrix"] == [[1.0, 0.0], [0.0, 1.0]]


def test_coupling_of_a_diagonal_transition_is_refused(tiny_run):
    """The coupling is measured on full A, B, C only: a diagonal transition's f_ψ gives vectors."""
    with pytest.raises(ValueError, match="full transition only"):
        study.evaluate_coupling({"run_dir": tiny_run.name}, tiny_run.parent)


def test_unknown_environment_or_variant_is_a_one_line_error(capsys):
    line = error_line(study.main, ["--envs", "pointmass", "reacher9", "--report"], capsys)
    assert "unknown environment 'reacher9'" in line and "pointmass_gravity" in line and "panda_base_elbow" in line
    line = error_line(study.main, ["--envs", "reacher2", "--variants", "past", "--report"], capsys)
    assert "unknown variant 'past'" in line and "future, present" in line


# ----- verdict rules on hand-made results ---------------------------------------------------------


def made_run(env: str = "pointmass", variant: str = "default", seed: int = 0, *, p: float = 1.0,
             r: tuple[float, ...] = (0.99, 0.98), smoothness: float = 0.9, p_steady: float = 0.008,
             pi_steady: float = 0.002, bins: list[float] | None = None, **extra) -> dict:
    """A run's results as results.json holds them, with the numbers that the rules read given (and
    any ``extra`` keys)."""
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
        "machine": "2 CPU cores", "figures": figures, "run_dir": f"runs/{env}-{variant}/seed{seed}/version_0",
        **base_bins, **extra,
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
    "reacher2-future": (study.future_frame_verdict, {"future": seeds(GOOD, GOOD), "present": seeds(BAD)}, REPRODUCED),
    "reacher2-future-fails": (study.future_frame_verdict, {"future": seeds(BAD, BAD)}, NOT_REPRODUCED),
    "reacher2-present-patches": (study.present_frame_verdict, {"present": seeds(BAD, BAD)}, REPRODUCED),
    "reacher2-present-controllable": (study.present_frame_verdict, {"future": seeds(GOOD), "present": seeds(GOOD)},
                                      NOT_REPRODUCED),
    "reacher2-no-present": (study.present_frame_verdict, {"future": seeds(GOOD), "present": []}, NOT_RUN),
    "reacher3-fails": (study.reacher3_verdict, {"default": seeds(BAD, BAD, BAD)}, REPRODUCED),
    "reacher3-smooth-but-entangled": (study.reacher3_verdict, {"default": seeds(made_run(r=(0.9, 0.2), p=0.5))},
                                      f"map: {NOT_REPRODUCED}; control: {REPRODUCED}"),
    "reacher3-smooth-and-controllable": (study.reacher3_verdict, {"default": seeds(GOOD)}, NOT_REPRODUCED),
    "reacher3-map-fails-control-works": (study.reacher3_verdict, {"default": seeds(made_run(r=(0.95, 0.5),
                                                                                            smoothness=0.4))},
                                         f"map: {REPRODUCED}; control: {NOT_REPRODUCED}"),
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
    "baselines-only-nvae": (study.baselines_verdict, {"nvae": seeds(GOOD, GOOD), "nvae_fixed": seeds(GOOD),
                                                      "nvae_full": seeds(BAD), "vae": seeds(BAD, BAD),
                                                      "vrnn": seeds(BAD), "e2c": seeds(BAD)}, REPRODUCED),
    "baselines-fixed-not-judged": (study.baselines_verdict, {"nvae": seeds(GOOD), "nvae_fixed": seeds(BAD),
                                                             **{m: seeds(BAD) for m in study.BASELINE_RIVALS}},
                                   REPRODUCED),
    "baselines-no-warmup-not-judged": (study.baselines_verdict, {"nvae": seeds(GOOD), "nvae_no_warmup": seeds(BAD),
                                                                 "nvae_full_no_warmup": seeds(GOOD),
                                                                 **{m: seeds(BAD) for m in study.BASELINE_RIVALS}},
                                       REPRODUCED),
    "baselines-vae-controllable": (study.baselines_verdict, {"nvae": seeds(GOOD), "vae": seeds(GOOD, GOOD),
                                                             **{m: seeds(BAD) for m in ("nvae_full", "vrnn", "e2c")}},
                                   NOT_REPRODUCED),
    "baselines-e2c-once": (study.baselines_verdict, {"nvae": seeds(GOOD), "e2c": seeds(BAD, GOOD),
                                                     **{m: seeds(BAD) for m in ("nvae_full", "vae", "vrnn")}}, MIXED),
    "baselines-nvae-fails": (study.baselines_verdict, {"nvae": seeds(BAD, BAD),
                                                       **{m: seeds(BAD) for m in study.BASELINE_RIVALS}},
                             NOT_REPRODUCED),
    "baselines-no-e2c": (study.baselines_verdict, {"nvae": seeds(GOOD), "e2c": [],
                                                   **{m: seeds(BAD) for m in ("nvae_full", "vae", "vrnn")}}, NOT_RUN),
}


@pytest.mark.parametrize("rule, runs, expected", VERDICT_CASES.values(), ids=VERDICT_CASES.keys())
def test_verdict_rules(rule, runs, expected):
    assert rule(runs).verdict == expected


def test_verdict_reasons_count_seeds_and_name_the_failing_ones():
    reason = study.pointmass_verdict({"default": seeds(GOOD, BAD, GOOD)}).reason
    assert reason == "P success ≥ 90% and smoothness ≥ 0.6 on 2 of 3 seeds (not on seed 1)"
    assert study.present_frame_verdict({"future": seeds(GOOD), "present": [GOOD, BAD]}).reason == (
        "P success < 90% on 1 of 2 seeds (not on seed 0)")
    both = study.reacher3_verdict({"default": seeds(made_run(r=(0.95, 0.5), smoothness=0.4))}).reason
    assert both == ("map: smoothness < 0.6 and worst |r| < 0.9 on 1 of 1 seed; control: P success < 90% on 0 of 1 seed")


@pytest.mark.parametrize("claim", study.CLAIMS, ids=[f"{c.env}-{'-'.join(c.variants)}" for c in study.CLAIMS])
def test_every_claim_is_not_yet_run_without_runs(claim):
    assert claim.verdict({variant: [] for variant in study.VARIANTS[claim.env]}).verdict == NOT_RUN


def test_baselines_verdict_over_environments():
    """The overall verdict is the environments' where they agree, mixed where they do not, not yet
    run while one of them is; the reason of one names each model's seeds."""
    verdicts = {verdict: study.Verdict(verdict, "") for verdict in (REPRODUCED, NOT_REPRODUCED, MIXED, NOT_RUN)}
    cases = [((REPRODUCED, REPRODUCED), REPRODUCED), ((NOT_REPRODUCED, NOT_REPRODUCED), NOT_REPRODUCED),
             ((REPRODUCED, NOT_REPRODUCED), MIXED), ((REPRODUCED, MIXED), MIXED), ((NOT_RUN, REPRODUCED), NOT_RUN)]
    for (first, second), expected in cases:
        assert study.overall_verdict({"a": verdicts[first], "b": verdicts[second]}).verdict == expected
    reason = study.baselines_verdict(VERDICT_CASES["baselines-e2c-once"][1]).reason
    assert reason.startswith("nvae: P success ≥ 90% on 1 of 1 seed; nvae_full: P success < 90% on 1 of 1 seed")
    assert reason.endswith("e2c: P success < 90% on 1 of 2 seeds (not on seed 1)")


def test_report_of_hand_made_results():
    """One row per claim with each seed's numbers and their mean ± sd; claims without runs are
    not yet run; the same results give the same bytes whatever the order of the runs."""
    matched = {"mode": "matched", "uses_true_state": True, "per_action": [
        {"action": "fx", "state_axis": "x", "direction": 1.0, "latent_axis": 1, "r": -0.97, "sign": -1.0},
        {"action": "fy", "state_axis": "y", "direction": 1.0, "latent_axis": 0, "r": 0.95, "sign": 1.0}]}
    observability = {"full_rank_fraction": 0.75, "condition_median": 12.5, "rank_histogram": [0, 1, 3]}
    runs = [made_run(seed=0), made_run(seed=1, p=0.96), made_run("reacher2", "future", 0, p=0.5),
            made_run("panda_base3", "default", 0, r=(0.9, 0.8, 0.7), bins=[0.3, 0.5, 0.8, 0.5, 0.4]),
            made_run("pointmass", "vae", 0, p=0.2, control_axes=matched,
                     p_actions={"success_rate": 0.4, "axes": {**matched, "mode": "actions"}}),
            made_run("pointmass", "nvae_fixed", 0,
                     p_actions={"success_rate": 0.9, "axes": {**matched, "mode": "actions"}}),
            made_run("reacher3", "full", 0, r=(0.9, 0.8, 0.7), posterior_correlation=0.31,
                     observability=observability)]
    runs[-1]["figures"]["observability/observability.png"] = "figures/reacher3-full-seed0_observability.png"
    summary = {"runs": {study.run_key(r["env"], r["variant"], r["seed"]): r for r in runs}}
    report = study.markdown(summary)
    baselines = report.split("## Baselines")[1].split("## Posteriors")[0]
    rows = {tuple(line.split(" | ")[:2]): line for line in baselines.splitlines() if line.startswith("| ")}
    assert "the claim's `default` runs" in rows["| pointmass", "`nvae`"]
    assert "| 0, 1 | " in rows["| pointmass", "`nvae`"] and "100%, 96% (98% ± 3%)" in rows["| pointmass", "`nvae`"]
    vae = rows["| pointmass", "`vae`"]
    assert "seed 0: fx ← −x1 (\\|r\\| 0.97), fy ← +x0 (\\|r\\| 0.95); actions: fx ← −x1" in vae
    assert "| 20% | 10.0 mm | 40% | 20% |" in vae  # P, its error, P on the axes matched to the actions, oracle
    assert "(10.0 mm ± 0.0 mm) | n/a | 100%, 96%" in rows["| pointmass", "`nvae`"]  # not measured
    assert "| 10.0 mm | 90% | 100% |" in rows["| pointmass", "`nvae_fixed`"]
    assert "seed 0: model's; actions: fx ← −x1 (\\|r\\| 0.97)" in rows["| pointmass", "`nvae_fixed`"]
    assert "| not yet run | n/a |" in rows["| reacher2", "`e2c`"]
    assert "- pointmass: **not yet run**: nvae: P success ≥ 90% on 2 of 2 seeds; nvae_full: no seed has run" in baselines
    assert "[pointmass](figures/baselines-pointmass_latent_maps.png)" in baselines and "[reacher2](" not in baselines
    posteriors = report.split("## Posteriors")[1].split("## ")[0]
    full = next(line for line in posteriors.splitlines() if line.startswith("| reacher3 | `full` |"))
    assert "| 0.310 | full rank 75%, median condition 12.5 ([figure](figures/reacher3-full-seed0_observability.png))" \
        in full and "control axes" not in posteriors
    claims = report.split("## Runs")[0].splitlines()
    rows = {line.split(" | ")[0][2:]: line for line in claims if line.startswith("| ")}  # an env's last claim
    future = next(line for line in claims if line.startswith("| reacher2 | P-controllable when the frame one step"))
    assert "P success: 100%, 96% (98% ± 3%)" in rows["pointmass"] and "**reproduced**" in rows["pointmass"]
    assert "**not yet run**" in rows["reacher2"] and "**not reproduced** | P success ≥ 90% on 0 of 1 seed" in future
    assert "smoothness, bin holding base 0: 0.800" in rows["panda_base3"] and "**reproduced**" in rows["panda_base3"]
    assert "**not yet run** | no seed has run" in rows["fetch"]
    assert "between 2026-12-10T00:00:00+00:00 and 2026-12-11T00:00:00+00:00" in report
    assert "| -18 to 18 | 800 | 0.800 |" in report
    assert study.markdown({"runs": dict(reversed(summary["runs"].items()))}) == report


def test_headline_of_hand_made_results():
    """One row per claim with its verdict, the rule's reason and each seed's key numbers (without
    mean ± sd), the baselines' verdict, the machine, and links to RESULTS.md from where the table
    is read; the same results give the same bytes whatever the order of the runs."""
    runs = [made_run(seed=0), made_run(seed=1, p=0.96), made_run("reacher2", "future", 0, p=0.5),
            made_run("panda_base3", "default", 0, r=(0.9, 0.8, 0.7), bins=[0.3, 0.5, 0.8, 0.5, 0.4])]
    summary = {"runs": {study.run_key(r["env"], r["variant"], r["seed"]): r for r in runs}}
    text = study.headline(summary)
    lines = [line for line in text.splitlines() if line.startswith("| ")]
    assert [line.split(" | ")[0][2:] for line in lines] == ["environment", *(claim.env for claim in study.CLAIMS)]
    rows = {line.split(" | ")[0][2:]: line for line in lines}
    future = next(line for line in lines if line.startswith("| reacher2 | P-controllable when the frame one step"))
    assert rows["pointmass"] == ("| pointmass | smooth latent, P-controllable (with KL annealing) | **reproduced** | "
                                 "P success ≥ 90% and smoothness ≥ 0.6 on 2 of 2 seeds | *seeds 0, 1:*<br>worst \\|r\\|: "
                                 "0.980, 0.980<br>affine R²: 0.990, 0.990<br>smoothness: 0.900, 0.900<br>P success: "
                                 "100%, 96% | random-walk actions (study uniform) |")
    assert "*seed 0:*<br>worst \\|r\\|: 0.980<br>smoothness: 0.900<br>P success: 50% |" in future
    assert "smoothness, bin holding base 0: 0.800<br>smoothness, better outermost bin: 0.400<br>worst \\|r\\|: 0.700" \
        in rows["panda_base3"]
    assert rows["fetch"].endswith("| **not yet run** | no seed has run | n/a | n/a |")
    assert "[RESULTS.md](RESULTS.md). 4 runs, finished between 2026-12-10T00:00:00+00:00 and " \
           "2026-12-11T00:00:00+00:00, on 2 CPU cores, precision not recorded." in text
    assert "Baselines ([table](RESULTS.md#baselines)), on the claim that only the NVAE" in text
    assert "**not yet run** (pointmass: not yet run; reacher2: not yet run)." in text
    assert study.headline({"runs": dict(reversed(summary["runs"].items()))}) == text


def test_each_claim_states_how_its_runs_differ_from_the_study_protocol():
    """Read off the runs' records: Δt against the study's Table 1, the data's actions against its
    uniform actuation, A, B, C held for the whole run, the present frame reconstructed; a run of the
    study's own protocol states none."""
    run = {"env": "reacher2", "dt": 0.5, "optimizer_steps": 1000, "train_args": ["--model.reconstruction", "present"],
           "env_settings": {"data": {"actions": "uniform"}, "model": {"transition_warmup_steps": 1000}}}
    assert study.protocol_differences(run) == ["Δt 0.5 s (study 0.1 s)", "A, B, C held at their initial values",
                                               "present frame reconstructed (study future)"]
    study_protocol = {"env": "reacher2", "dt": 0.1, "optimizer_steps": 1000, "train_args": [],
                      "env_settings": {"data": {"actions": "uniform"}}}
    assert study.protocol_differences(study_protocol) == []
    fixed = {**study_protocol, "train_args": ["--model.transition", "fixed", "--data.actions", "random_walk"]}
    assert study.protocol_differences(fixed) == ["random-walk actions (study uniform)", "A, B, C fixed"]


def test_report_writes_the_headline_and_the_readme_copy_of_it(tmp_path, monkeypatch, capsys):
    """``--report`` writes HEADLINE.md beside RESULTS.md, and the README's copy between its markers,
    leaving the rest of it as it was, only for the README's results; a README without the markers
    is a one-line error."""
    readme, ours = tmp_path / "README.md", tmp_path / "results" / "study"
    monkeypatch.setattr(study_report, "README", readme)
    monkeypatch.setattr(study_report, "README_RESULTS", ours)
    monkeypatch.setattr(study_report, "README_REPORT_RESULTS", tmp_path / "results" / "study_report")
    summary = {"runs": {"pointmass/default/seed0": made_run()}}
    for out in (ours, tmp_path / "other"):
        out.mkdir(parents=True)
        (out / "results.json").write_text(json.dumps(summary))
    readme.write_text(f"# title\n\n{study.HEADLINE_BEGIN}\nstale\n{study.HEADLINE_END}\n\nafter\n")
    study.main(["--out", str(tmp_path / "other"), "--report"])
    assert "stale" in readme.read_text() and (tmp_path / "other" / "HEADLINE.md").is_file()
    study.main(["--out", str(ours), "--report"])
    assert (ours / "HEADLINE.md").read_text() == study.headline(summary)
    block = study.readme_headline(summary, None)  # no report run yet
    assert readme.read_text() == f"# title\n\n{study.HEADLINE_BEGIN}\n{block}{study.HEADLINE_END}\n\nafter\n"
    assert study.embedded_block(readme.read_text()) == block == study.readme_block()
    assert "](results/study/RESULTS.md)" in block and "no report run has finished yet" in block
    readme.write_text("# title\n")
    assert "needs one line <!-- headline:begin -->" in error_line(study.main, ["--out", str(ours), "--report"], capsys)


def test_observability_of_a_decoder_that_does_not_draw_says_it_cannot_support_a_conclusion():
    observed = {"observability": {"full_rank_fraction": 1.0, "condition_median": 3.0}}
    drawing = made_run("reacher3", "full", 0, **observed)
    assert study.observability_text([drawing]) == "full rank 100%, median condition 3"
    blind = {**drawing, "reconstruction_gain": 0.36}
    assert study.observability_text([blind]).endswith(
        "the decoder's held-out reconstruction gain, 0.360, is under 0.5: it cannot support a conclusion on observability")


def test_report_draws_the_final_error_distribution_of_rows_that_record_it(tmp_path):
    """Only runs with every episode's final error (and their oracle's) get the section and the figure."""
    errors = {"final_errors": [0.001, 0.02, 0.3]}
    oracle = {"kind": "state_pi", "success_rate": 1.0, "final_error_median": 0.0002, "steady_state_error": 0.0001,
              "final_errors": [0.0001, 0.0002, 0.01]}
    recorded = [made_run(seed=k, tolerance=0.03, **errors, oracle=oracle) for k in (10, 11)]
    summary = {"runs": {f"pointmass/default/seed{r['seed']}": r for r in recorded}
               | {"reacher2/future/seed0": made_run("reacher2", "future")}}
    assert list(study_report.final_error_groups(summary["runs"])) == [("pointmass", "default")]
    text = study_report.markdown(summary)
    assert "- pointmass `default`, seeds 10, 11 (6 episodes of P): [distribution](figures/pointmass-default_" in text
    study_report.write_reports(summary, tmp_path)
    figure = tmp_path / study_report.final_errors_path("pointmass", "default")
    assert 0 < figure.stat().st_size < 300_000
    assert not (tmp_path / study_report.final_errors_path("reacher2", "future")).exists()


def test_the_readme_headlines_the_report_seeds_above_the_development_seeds():
    """Each claim's verdict and numbers on the report split come first, the development split's
    below them; a split without runs says so, and the comparisons give both verdicts."""
    development = {"runs": {study.run_key("pointmass", "default", s): made_run(seed=s) for s in (0, 1, 2)}}
    report = {"runs": {study.run_key("pointmass", "default", 10): made_run(seed=10, p=0.5)}}
    block = study.readme_headline(development, report)
    row = next(line for line in block.splitlines() if line.startswith("| pointmass | smooth latent"))
    assert "report: **not reproduced**<br>development: **reproduced**" in row
    assert row.index("**report** *seed 10:*") < row.index("**development** *seeds 0, 1, 2:*")
    assert "P success: 50%" in row and "no report run has finished yet" not in block
    reacher2 = next(line for line in block.splitlines() if line.startswith("| reacher2 | P-controllable"))
    assert "report: **not yet run**" in reacher2 and "**report** n/a" in reacher2
    assert "; development seeds **" in block and "report seeds **not yet run**" in block
    assert "no report run has finished yet" in study.readme_headline(development, None)


def test_the_readme_gives_each_chosen_remedy_and_on_how_many_seeds_it_meets_the_target():
    """The chosen remedy row of each failing robot, with its target counted per split: a seed whose
    worst |r| or P falls short is named; a robot whose row has not run on a split says so."""
    fetch = study_report.CHOSEN_REMEDIES["fetch"]
    development = {"runs": {study.run_key("fetch", fetch, s): made_run("fetch", fetch, s, r=r, p=p)
                            for s, r, p in [(0, (0.95, 0.93), 0.98), (1, (0.95, 0.85), 0.98), (2, (0.99, 0.99), 0.5)]}}
    report = {"runs": {study.run_key("fetch", fetch, s): made_run("fetch", fetch, s) for s in (10, 11, 12)}}
    block = study.readme_headline(development, report)
    row = next(line for line in block.splitlines() if line.startswith("| fetch | `reach_only"))
    assert row.index("**met on 3 of 3 seeds**") < row.index("**met on 1 of 3 seeds (not on 1, 2)**")
    assert "worst \\|r\\|: 0.930, 0.850, 0.990" in row and "P success: 98%, 98%, 50%" in row
    assert "](results/study/figures/remedies-fetch_latent_maps.png)" in row
    panda = next(line for line in block.splitlines() if line.startswith("| panda | "))
    assert panda.count("**not yet run**") == 2
    assert "Target: worst |r| ≥ 0.9 and P success ≥ 90% on every seed." in block
