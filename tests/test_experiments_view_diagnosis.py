"""experiments.view_diagnosis: real renders; mirrored states that render alike are found as the
worst pairs while the point mass seen from above has none, fetch's servo holds the hand at a
face, its x has no camera coordinate of its own, and the CLI writes its report."""

import json

import numpy as np
import pytest

from data_gen.pointmass import PointMassEnv
from data_gen.registry import make_env
from experiments import view_diagnosis


class MirroredPointMass(PointMassEnv):
    """The point mass drawn at (|x|, y): the states (x, y) and (-x, y) render identically."""

    def write_state(self, data, state):
        super().write_state(data, np.array([abs(state[0]), state[1]]))


def ambiguity_of(env, states):
    images = view_diagnosis.render_states(env, states)
    reference = view_diagnosis.reference_distance(env, states, images, np.random.default_rng(1))
    found = view_diagnosis.ambiguity(env, states, images, reference, worst=3)
    found["reflected"], _, _ = view_diagnosis.reflections(env, states, images, reference)
    return reference, found


def test_mirrored_states_that_render_alike_are_ambiguous_and_the_point_mass_has_none():
    rng = np.random.default_rng(0)
    states = rng.uniform([0.1, -0.3], [0.3, 0.3], size=(12, 2))  # |x| >= 0.1: a mirrored pair is far
    states = np.concatenate([states, states * [-1, 1]])  # and each state's mirror image
    plain, mirrored = PointMassEnv(image_size=32), MirroredPointMass(image_size=32)
    try:
        (plain_reference, clear), (reference, found) = ambiguity_of(plain, states), ambiguity_of(mirrored, states)
    finally:
        plain.close()
        mirrored.close()
    assert plain_reference > 0 and reference > 0
    assert clear["share_below_reference"] == 0 and clear["worst"][0]["ratio"] > 2
    assert found["share_below_reference"] >= 12 / found["far_pairs"]  # at least every mirrored pair
    for pair in found["worst"]:  # the worst pairs are mirror images, drawn identically
        assert pair["D"] == 0 and pair["axis"] == "x" and pair["b"] - pair["a"] == 12
    x = next(axis for axis in found["axes"] if axis["axis"] == "x")
    assert x["look_alike_min"] == 0 and x["below_reference"] >= 12
    reflected_x, reflected_y = found["reflected"]  # x -> -x: every reflection is the same image
    assert reflected_x["states"] == 24 and reflected_x["below_reference"] == 24 and reflected_x["median_ratio"] == 0
    assert reflected_y["median_ratio"] > 2 and reflected_y["below_reference"] == 0
    assert all(axis["below_reference"] == 0 and axis["median_ratio"] > 2 for axis in clear["reflected"])


def test_fetch_servo_holds_the_hand_at_a_face_and_its_x_has_no_camera_coordinate_of_its_own():
    env = make_env("fetch", image_size=16)
    try:
        servo = {axis["axis"]: axis for axis in view_diagnosis.servo_at_faces(env)}
        rng = np.random.default_rng(0)
        view = view_diagnosis.end_effector_view(env, np.stack([env.sample_state(rng) for _ in range(400)]))
    finally:
        env.close()
    for name in ("x", "y", "z"):  # pushed beyond a face, the hand stays at it and leaves at once
        for face in ("low", "high"):
            assert servo[name][f"{face}_held"] == 1 and servo[name][f"{face}_overshoot"] < 0.02
            assert servo[name][f"{face}_steps_to_leave"] <= 2
    assert servo["x"]["high_step"] == pytest.approx(0.025 / 0.35, rel=0.1)  # 2.5 cm of a 35 cm side
    best = {axis["axis"]: max(axis["r"].values()) for axis in view["axes"]}
    assert best["x"] < min(best["y"], best["z"]) - 0.1
    assert view["site"] == "grip" and view["axes"][3]["pixels_across"] < 0.01  # the opening moves no site


def test_fetch_x_seen_along_the_view_moves_the_image_least_for_a_small_move_and_makes_its_least_visible_direction():
    """The first searched camera looks along −x: a small move of x changes the image far less than
    one of y, and the least visible direction of the axes it shows is x's; no such direction runs
    over an axis not shown (the opening), and a pair of views has no single image position."""
    from experiments.pixel_visibility import small_move_visibility

    env = make_env("fetch", camera="searched", image_size=16)
    pair = make_env("fetch", camera="chosen", image_size=16)
    try:
        rng = np.random.default_rng(0)
        states = np.stack([env.sample_state(rng) for _ in range(8)])
        x, y, z, grip = small_move_visibility(env, states, [0, 1, 2])
        assert pair.camera_views and view_diagnosis.end_effector_view(pair, states) is None
    finally:
        env.close()
        pair.close()
    assert y["relative"] == 1.0 and x["relative"] < 0.2 and grip["least_direction_weight"] is None
    assert x["least_direction_weight"] > 0.8 > max(y["least_direction_weight"], z["least_direction_weight"])


def test_the_report_is_written_and_an_unknown_environment_is_a_one_line_usage_error(tmp_path, capsys):
    summary = view_diagnosis.main(["--envs", "pointmass", "--states", "24", "--episodes", "2", "--image-size",
                                   "16", "--explain", "pointmass", "--out", str(tmp_path)])
    run = summary["runs"][0]
    assert run["env"] == "pointmass" and run["pairs"] == 24 * 23 // 2 and run["view"] is None
    assert [axis["axis"] for axis in run["servo"]] == ["x", "y"]
    assert json.loads((tmp_path / "results.json").read_text())["runs"][0]["far_pairs"] == run["far_pairs"]
    report = (tmp_path / "results.md").read_text()
    assert "### pointmass" in report and "Far pairs with D < D_ref" in report and "full-action step" in report
    assert 0 < (tmp_path / "worst_pairs.png").stat().st_size < 300_000
    capsys.readouterr()
    for argv, message in ((["--envs", "nosuchrobot"], "error: unknown env 'nosuchrobot'; valid names:"),
                          (["--envs", "pointmass", "--explain", "fetch"], "error: --explain names environments not in"),
                          (["--envs", "pointmass", "--camera", "nosuch"], "error: camera 'nosuch' is no camera of")):
        with pytest.raises(SystemExit) as exit_info:
            view_diagnosis.main([*argv, "--out", str(tmp_path / "bad")])
        assert exit_info.value.code == 2
        assert message in capsys.readouterr().err.strip().splitlines()[-1]  # the usage, then one line
    assert not (tmp_path / "bad").exists()
