"""experiments.flange_marker and data_gen.panda.PandaMarkerEnv: real renders at 16 px. A marker
beside the flange makes joint 7 move the image, more the larger it is; bad markers are usage
errors."""

import numpy as np
import pytest

from experiments import flange_marker


def test_a_larger_marker_shows_joint7_more(tmp_path):
    summary = flange_marker.main(["--markers", "0.04,0.12", "0.1,0.3", "--image-sizes", "16", "--states", "4",
                                  "--out", str(tmp_path)])
    joint7 = [row["joint7_relative_v"] for row in summary["rows"]]
    assert [row["marker_size"] for row in summary["rows"]] == [None, 0.04, 0.1]
    assert joint7[0] < joint7[1] < joint7[2]
    assert "| none | 16 px |" in (tmp_path / "results.md").read_text()


def test_the_marker_is_drawn_and_turns_with_joint7():
    env = flange_marker.marker_env(0.1, 0.3, 32)
    try:
        state = (env.state_low + env.state_high) / 2
        turned = state.copy()
        turned[6] += 1.5
        first, second = env.render_state(state), env.render_state(turned)
        red = lambda image: ((image[..., 0].astype(int) - image[..., 1]) > 100).sum()  # noqa: E731
        assert red(first) > 0 and not np.array_equal(first, second)
    finally:
        env.close()


@pytest.mark.parametrize("markers", [["0.1"], ["a,b"], ["0,0.3"]])
def test_bad_markers_are_usage_errors(markers, tmp_path):
    with pytest.raises(SystemExit) as exit_info:
        flange_marker.main(["--markers", *markers, "--out", str(tmp_path)])
    assert exit_info.value.code == 2
