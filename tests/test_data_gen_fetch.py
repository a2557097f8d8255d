"""data_gen.fetch: real MuJoCo frames. fetch with its gripper held closed (FetchReachEnv) has three
actions and moves the hand as fetch does on x, y, z, its fingers welded shut."""

import numpy as np

from data_gen.fetch import FetchEnv, FetchReachEnv


def test_the_reaching_fetch_moves_its_hand_as_fetch_does_with_the_gripper_shut():
    full, reach = FetchEnv(image_size=16), FetchReachEnv(image_size=16)
    try:
        assert reach.state_names == reach.action_names == ("x", "y", "z") and reach._model.nu == 3
        start = full.sample_state(np.random.default_rng(0))
        full.place(start)
        reach.place(start[:3])
        np.testing.assert_allclose(reach.current_state(), start[:3], atol=1e-6)
        rng = np.random.default_rng(1)
        for _ in range(6):
            action = rng.uniform(-1, 1, 3).astype(np.float32)
            full.advance(np.append(action, 0.0).astype(np.float32))
            reach.advance(action)
        np.testing.assert_allclose(reach.current_state(), full.current_state()[:3], atol=2e-3)
        assert reach.render_state(reach.current_state()).shape == (16, 16, 3)
    finally:
        full.close()
        reach.close()


def test_the_reaching_fetch_is_seen_by_fetchs_named_cameras():
    """make_env resolves a named camera of FetchReachEnv in fetch's camera file (``cameras_of``):
    the chosen pair of views renders the hand where fetch's own chosen pair does."""
    from data_gen.registry import make_env

    full = make_env("fetch", camera="chosen", image_size=16)
    reach = make_env("data_gen.fetch:FetchReachEnv", camera="chosen", image_size=16)
    try:
        start = full.sample_state(np.random.default_rng(2))
        start[3] = full.state_low[3]  # the gripper shut, as the reaching fetch holds it
        seen, seen_reach = full.render_state(start), reach.render_state(start[:3])
        assert seen_reach.shape == (16, 16, 3)
        assert np.abs(seen.astype(int) - seen_reach.astype(int)).mean() < 8  # the same view, fingers aside
        assert np.abs(seen_reach.astype(int) - reach.render_state(reach.state_high).astype(int)).mean() > 1
    finally:
        full.close()
        reach.close()
