"""experiments.pixel_visibility: real renders; an axis the camera cannot see scores 0, and the
fetch gripper's opening moves far fewer pixels than its position."""

import numpy as np
import pytest

from data_gen.registry import make_env
from experiments import pixel_visibility


def test_an_axis_that_moves_nothing_in_the_image_has_no_visibility():
    env = make_env("pointmass", image_size=16)
    try:
        states = np.stack([env.sample_state(np.random.default_rng(k)) for k in range(3)])
        moved = pixel_visibility.axis_visibility(env, states)
        env.state_low, env.state_high = env.state_low.copy(), env.state_high.copy()
        env.state_high[0] = env.state_low[0]  # x pinned: both renders of the x axis are the same pose
        pinned = pixel_visibility.axis_visibility(env, states)
    finally:
        env.close()
    assert all(axis["squared_error"] > 0 and axis["pixels_changed"] > 0 for axis in moved)
    assert pinned[0]["squared_error"] == 0 and pinned[0]["pixels_changed"] == 0 and pinned[0]["relative"] == 0
    assert pinned[1]["relative"] == 1


def test_the_fetch_opening_is_the_least_visible_axis_and_the_report_is_written(tmp_path):
    summary = pixel_visibility.main(["--envs", "fetch", "--states", "3", "--image-size", "32",
                                     "--out", str(tmp_path)])
    axes = {axis["axis"]: axis for axis in summary["runs"][0]["axes"]}
    assert max(axes, key=lambda name: axes[name]["relative"]) != "grip"
    assert axes["grip"]["relative"] < 0.2 * min(axes[name]["relative"] for name in ("x", "y", "z"))
    assert "| fetch | grip |" in (tmp_path / "results.md").read_text()
    assert (tmp_path / "visibility.png").stat().st_size > 0


def test_an_unknown_environment_is_a_usage_error(tmp_path):
    with pytest.raises(SystemExit) as exit_info:
        pixel_visibility.main(["--envs", "nosuchrobot", "--out", str(tmp_path)])
    assert exit_info.value.code == 2


def test_direction_visibility_falls_where_an_axis_moves_along_the_view():
    """The point mass seen from above moves the image differently for x and y; seen level along
    y, a small move in y hardly changes it, so the least visible direction is nearly invisible,
    while x alone still shows; that direction is y's, and y's small move is the less visible."""
    from data_gen.cameras import CameraPose
    from experiments.pixel_visibility import direction_visibility, small_move_visibility

    env = make_env("pointmass", image_size=16)
    try:
        rng = np.random.default_rng(0)
        states = np.stack([env.sample_state(rng) for _ in range(10)])
        above = direction_visibility(env, states, [0, 1])
        worst, low, median = (direction_visibility(env, states, [0, 1], quantile=q) for q in (0.0, 0.1, 0.5))
        env.set_camera(CameraPose(90.0, 0.0, 1.5, (0.0, 0.0, 0.0)))
        along_y = direction_visibility(env, states, [0, 1])
        x_alone = direction_visibility(env, states, [0])
        x, y = small_move_visibility(env, states)
    finally:
        env.close()
    assert above > 5 * along_y and x_alone > 5 * along_y
    assert 0 < worst <= low <= median == above  # the default is the median
    assert (x["axis"], y["axis"]) == ("x", "y") and x["relative"] == 1.0 and y["relative"] < 0.2
    assert y["least_direction_weight"] > 0.9 > 0.5 > x["least_direction_weight"]
    assert direction_visibility(env, states, []) == 0.0
