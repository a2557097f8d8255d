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
