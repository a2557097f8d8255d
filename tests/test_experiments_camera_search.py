"""experiments.camera_search: real renders of the point mass at 16 px. The search prefers a view
that sees both axes to one that looks along an axis, and two such views side by side to either
alone; an axis no view shows is left out of the criterion; the CLI writes its report, its figure
and the chosen pose as a named camera that loads back."""

import numpy as np
import pytest

from data_gen import make_env
from data_gen.cameras import CameraPose, load_cameras, save_camera
from experiments import camera_search

TOP = CameraPose(90.0, -90.0, 0.9, (0.0, 0.0, 0.0))  # the MJCF camera "top" as a free camera
EDGE_ON = CameraPose(90.0, 0.0, 0.9, (0.0, 0.0, 0.0))  # level, looking along +y: y moves along the view


def test_the_search_prefers_the_view_that_sees_every_axis():
    env = make_env("pointmass", image_size=16)
    try:
        rng = np.random.default_rng(0)
        states = np.stack([env.sample_state(rng) for _ in range(60)])
        candidates = [{"label": "edge-on", "pose": EDGE_ON}, {"label": "top", "pose": TOP}]
        found = camera_search.search(env, candidates, states, rng, max_ambiguity=1.0, shown=2)
        assert env.camera == "top" and env.camera_pose is None  # left at its own camera
    finally:
        env.close()
    rows = {row["label"]: row for row in found["rows"]}
    assert found["rows"][found["chosen"]]["label"] == "top" and found["chosen_passes"]
    assert min(rows["edge-on"]["axes"], key=lambda axis: axis["v"])["axis"] == "y"
    assert rows["top"]["min_v"] > 2 * rows["edge-on"]["min_v"]
    assert rows["top"]["framed"] == 1.0 and "ambiguity" in rows["top"]


FAR_ALONG_Y = CameraPose(90.0, 0.0, 1.5, (0.0, 0.0, 0.0))  # level and far: y, along the view, hardly shows
FAR_ALONG_X = CameraPose(0.0, 0.0, 1.5, (0.0, 0.0, 0.0))  # the same for x


def test_the_mirror_criterion_ranks_views_by_how_unlike_a_state_and_its_mirror_image_look():
    """Seen level from afar along y, the ball at +y and at −y lie on one line of sight and differ
    only by perspective: the mirror along y looks more alike than the one along x, and R is small;
    from the top a mirror is another place in the image. The views are ranked by R."""
    env = make_env("pointmass", image_size=16)
    try:
        rng = np.random.default_rng(0)
        states = np.stack([env.sample_state(rng) for _ in range(60)])
        candidates = [{"label": "edge-on", "pose": FAR_ALONG_Y}, {"label": "top", "pose": TOP}]
        found = camera_search.search(env, candidates, states, rng, max_ambiguity=1.0, min_framed=0.0, shown=2,
                                     criterion="mirrors")
    finally:
        env.close()
    rows = {row["label"]: row for row in found["rows"]}
    assert [row["mirror"] for row in found["rows"]] == sorted((row["mirror"] for row in found["rows"]), reverse=True)
    edge_on = {axis["axis"]: axis["distance"] for axis in rows["edge-on"]["mirror_axes"]}
    assert rows["edge-on"]["mirror"] == edge_on["y"] < 0.6 * edge_on["x"]
    assert rows["top"]["mirror"] > 4 * rows["edge-on"]["mirror"]
    assert found["rows"][found["chosen"]]["label"] == "top"


def test_two_views_side_by_side_show_each_axis_about_as_well_as_their_better_view():
    env = make_env("pointmass", image_size=16)
    try:
        rng = np.random.default_rng(0)
        states = np.stack([env.sample_state(rng) for _ in range(60)])
        candidates = [{"label": "along y", "pose": FAR_ALONG_Y}, {"label": "along x", "pose": FAR_ALONG_X}]
        found = camera_search.search(env, candidates, states, rng, max_ambiguity=1.0, shown=3, pairs=2)
    finally:
        env.close()
    rows = {row["label"]: row for row in found["rows"]}
    (pair,) = [row for label, row in rows.items() if " | " in label]
    assert len(rows) == 3 and found["unseeable"] == {} and pair["framed"] == 1.0
    for k, axis in enumerate(pair["axes"]):  # each view at half the horizontal resolution
        assert axis["v"] > 0.25 * max(rows[name]["axes"][k]["v"] for name in ("along y", "along x"))
    assert pair["min_v"] > 5 * rows["along y"]["min_v"]  # it sees the y that the view along y hardly shows


def test_an_axis_that_no_view_shows_is_left_out_of_the_criterion():
    def row(v: list[float]) -> dict:
        return {"framed": 1.0, "axes": [{"axis": name, "v": value, "relative_v": value / max(v)}
                                        for name, value in zip(("x", "grip"), v)]}

    rows = [row([100.0, 3.0]), row([50.0, 4.0])]
    hidden = camera_search.unseeable_axes(rows, min_framed=0.99)
    assert hidden == {"grip": 0.08}  # at best 4 / 50 of its view's most visible axis
    camera_search.score_seen_axes(rows, hidden)
    assert [r["min_v"] for r in rows] == [100.0, 50.0] and [r["min_v_all"] for r in rows] == [3.0, 4.0]
    assert camera_search.unseeable_axes([row([0.001, 0.001])], 0.99) == {}  # never every axis


def test_the_cli_writes_the_report_the_figure_and_the_chosen_camera(tmp_path):
    closer = CameraPose(90.0, -90.0, 0.75, (0.0, 0.0, 0.0))  # the own camera's view, nearer: larger V
    save_camera("pointmass", "closer", closer, directory=tmp_path / "candidates")
    save_camera("pointmass", "edge_on", EDGE_ON, directory=tmp_path / "candidates")
    out, cameras = tmp_path / "out", tmp_path / "cameras"
    summary = camera_search.main(["--env", "pointmass", "--states", "40", "--image-size", "16", "--candidates",
                                  str(tmp_path / "candidates" / "pointmass.yaml"), "--min-framed", "0",
                                  "--cameras", str(cameras), "--out", str(out)])
    run = summary["runs"][0]
    assert run["rows"][run["chosen"]]["label"] == "closer" and run["candidates"] == 2
    assert load_cameras("pointmass", cameras) == {"searched": closer}
    report = (out / "results.md").read_text()
    assert "**Chosen: closer**" in report and "| own camera |" in report and "mirror" not in report
    assert 0 < (out / "views.png").stat().st_size < 300_000 and (out / "results.json").is_file()


def test_the_cli_with_the_mirror_criterion_reports_each_axis_s_mirror_distance(tmp_path):
    save_camera("pointmass", "far_along_y", FAR_ALONG_Y, directory=tmp_path / "candidates")
    out = tmp_path / "out"
    summary = camera_search.main(["--env", "pointmass", "--states", "40", "--image-size", "16", "--candidates",
                                  str(tmp_path / "candidates" / "pointmass.yaml"), "--min-framed", "0",
                                  "--criterion", "mirrors", "--name", "", "--out", str(out)])
    run = summary["runs"][0]
    assert run["rows"][run["chosen"]]["label"] == camera_search.OWN and run["written"] is None  # the top camera
    report = (out / "results.md").read_text()
    assert "least mirror distance R" in report and "Each axis's mirror distance" in report


def test_an_unknown_environment_is_a_usage_error(tmp_path):
    with pytest.raises(SystemExit) as exit_info:
        camera_search.main(["--envs", "nosuchrobot", "--out", str(tmp_path)])
    assert exit_info.value.code == 2


def test_pairs_are_formed_from_the_best_views_and_with_every_azimuth_from_each_direction_s_best():
    ranked = [{"label": f"{a}-{k}", "pose": CameraPose(float(a), -30.0, 1.0, (0.0, 0.0, 0.0))}
              for k, a in enumerate([135, 135, 135, 45, 90, 45])]
    assert [row["label"] for row in camera_search.pair_members(ranked, 2)] == ["135-0", "135-1"]
    assert ([row["label"] for row in camera_search.pair_members(ranked, 2, every_azimuth=True)]
            == ["135-0", "135-1", "45-3", "90-4"])


def test_the_worst_state_criterion_ranks_views_by_the_low_quantile_of_w():
    env = make_env("pointmass", image_size=16)
    try:
        rng = np.random.default_rng(0)
        states = np.stack([env.sample_state(rng) for _ in range(camera_search.WORST_STATES)])
        candidates = [{"label": "edge-on", "pose": EDGE_ON}, {"label": "top", "pose": TOP}]
        found = camera_search.search(env, candidates, states, rng, max_ambiguity=1.0, min_framed=0.0, shown=2,
                                     criterion="worst")
        chosen = found["rows"][found["chosen"]]
        env.set_camera(chosen["pose"] or "top")
        recomputed = camera_search.direction_visibility(env, states, [0, 1], quantile=camera_search.WORST_QUANTILE)
    finally:
        env.close()
    scores = [row["w_worst"] for row in found["rows"]]
    assert scores == sorted(scores, reverse=True) and chosen["label"] == "top"
    assert chosen["w_worst"] == pytest.approx(recomputed) and "mirror" in chosen


def test_the_cli_with_the_worst_state_criterion_reports_w10_and_pairs_views_of_every_azimuth(tmp_path):
    save_camera("pointmass", "far_along_y", FAR_ALONG_Y, directory=tmp_path / "candidates")
    save_camera("pointmass", "far_along_x", FAR_ALONG_X, directory=tmp_path / "candidates")
    out = tmp_path / "out"
    summary = camera_search.main(["--env", "pointmass", "--states", "40", "--image-size", "16", "--candidates",
                                  str(tmp_path / "candidates" / "pointmass.yaml"), "--min-framed", "0", "--pairs", "1",
                                  "--pair-every-azimuth", "--criterion", "worst", "--name", "", "--out", str(out)])
    labels = [row["label"] for row in summary["runs"][0]["rows"]]
    assert any(" | " in label for label in labels)  # the best view paired with the best of the other azimuth
    report = (out / "results.md").read_text()
    assert "| W₁₀ |" in report and "least mirror distance R" in report and "each other azimuth" in report


def test_the_cli_writes_the_camera_where_the_environment_reads_its_named_cameras(tmp_path):
    """A class that shares another environment's cameras (``cameras_of``: the reaching fetch, fetch's)
    has the chosen pose written to that environment's camera file, where make_env looks it up."""
    pose = CameraPose(180.0, -60.0, 0.9, (0.4, 0.0, 0.3))  # near the hand: a larger W than fetch's own
    save_camera("fetch", "side", pose, directory=tmp_path / "candidates")
    cameras = tmp_path / "cameras"
    camera_search.main(["--env", "data_gen.fetch:FetchReachEnv", "--states", "20", "--image-size", "16",
                        "--candidates", str(tmp_path / "candidates" / "fetch.yaml"), "--min-framed", "0",
                        "--name", "reach_view", "--cameras", str(cameras), "--out", str(tmp_path / "out")])
    assert load_cameras("fetch", cameras) == {"reach_view": pose}
    assert sorted(path.name for path in cameras.iterdir()) == ["fetch.yaml"]
