"""data_gen.rendering: the images of given states, with a progress bar when asked for one."""

import numpy as np

from data_gen.rendering import render_states


def test_render_states_renders_each_state_at_rest_and_shows_a_bar_when_labelled(pointmass_env, capsys):
    """Each image is the environment's own rendering of its state; with a label, a bar counts the
    states on stderr; without one, nothing is written."""
    states = np.array([[0.0, 0.0], [0.2, -0.1], [-0.25, 0.25]], dtype=np.float32)
    images = render_states(pointmass_env, states)
    assert images.shape == (3, 64, 64, 3)
    assert all(np.array_equal(image, pointmass_env.render_state(state)) for image, state in zip(images, states))
    assert not np.array_equal(images[0], images[1])
    assert capsys.readouterr().err == ""
    assert np.array_equal(render_states(pointmass_env, states, progress="rendering test states"), images)
    err = capsys.readouterr().err
    assert "rendering test states" in err and "/3 [" in err
