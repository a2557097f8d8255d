"""data_gen.policies: the random action schemes, their statistics and their unknown names."""

import numpy as np
import pytest

from data_gen.policies import ACTION_SCHEMES, sample_actions


@pytest.mark.parametrize("scheme", ACTION_SCHEMES)
def test_action_schemes(scheme):
    """Each scheme draws float32 actions in [−1, 1], the same from the same seed; uniform actions
    change by 2/3 per step on average, the random walk by less."""
    actions = sample_actions(scheme, np.random.default_rng(0), 500, 2)
    assert actions.shape == (500, 2) and actions.dtype == np.float32
    assert actions.min() >= -1 and actions.max() <= 1
    again = sample_actions(scheme, np.random.default_rng(0), 500, 2)
    assert np.array_equal(actions, again)
    step_change = np.abs(np.diff(actions, axis=0)).mean()
    if scheme == "random_walk":  # persistent pushes: steps of N(0, 0.5²), clipped
        assert step_change < 0.45
    else:  # independent U(-1, 1): E|u - u'| = 2/3
        assert step_change == pytest.approx(2 / 3, abs=0.05)


def test_unknown_action_scheme_lists_valid_names():
    with pytest.raises(ValueError, match="random_walk, uniform"):
        sample_actions("brownian", np.random.default_rng(0), 5, 2)
