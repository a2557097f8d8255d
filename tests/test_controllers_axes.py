"""controllers.axes: the state axis each action drives, in every environment, and the refusal of
actions that share an axis."""

import numpy as np
import pytest

from controllers.axes import driven_state_axes
from data_gen.registry import DMC_DOMAINS, DMC_PREFIX, ENVS, make_env
from nvae.errors import UserError


@pytest.mark.parametrize("name", [*ENVS, *(DMC_PREFIX + domain for domain in DMC_DOMAINS)])
def test_every_action_drives_its_own_state_axis_forward(name):
    """The claim that matched-axis control rests on: in every environment, action i drives state
    axis i in the positive direction, and moves it at least DRIVEN_DOMINANCE times as far as any
    other axis (else driven_state_axes refuses)."""
    env = make_env(name, image_size=16)
    try:
        axes, directions = driven_state_axes(env)
    finally:
        env.close()
    assert axes.tolist() == list(range(len(env.action_names))) and directions.tolist() == [1.0] * len(axes)


class SharedAxis:
    """A two-action robot whose actions both push state axis 0 (an environment matched-axis
    control must refuse), or, ``swapped``, push axes 1 and 0 (one each, backwards for action 0)."""

    state_names, action_names = ("a", "b"), ("u", "v")
    state_low, state_high = np.zeros(2), np.ones(2)

    def __init__(self, swapped: bool = False):
        self.swapped, self.state = swapped, np.zeros(2)

    def sample_state(self, rng):
        return rng.uniform(0.4, 0.6, 2).astype(np.float32)

    def place(self, state):
        self.state = np.array(state)

    def advance(self, action):
        self.state = self.state + 0.1 * (np.array([action[1], -action[0]]) if self.swapped
                                         else np.array([action.sum(), 0.0]))

    def current_state(self):
        return self.state.astype(np.float32)


def test_driven_state_axes_finds_a_permutation_and_refuses_a_shared_axis():
    axes, directions = driven_state_axes(SharedAxis(swapped=True))
    assert axes.tolist() == [1, 0] and directions.tolist() == [-1.0, 1.0]
    with pytest.raises(UserError, match=r"drive the state axes \['a', 'a'\], not one each"):
        driven_state_axes(SharedAxis())
