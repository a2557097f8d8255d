"""nvae.figures: the state colouring and the figures of every evaluation."""

import numpy as np

from nvae.figures import (
    errors_figure,
    heatmap_figure,
    latent_map_figure,
    rollout_frame,
    state_colors,
    trajectories_figure,
)


def test_state_colors_follow_the_gradient_and_are_distinct():
    """For two axes RGB = (n_0, n_1, 1 − (n_0 + n_1) / 2), n the state scaled to the box: the low
    corner is blue, the high corner yellow, the centre grey; every state of a grid has its own colour."""
    low, high = [-0.3, -0.3], [0.3, 0.3]
    colors = state_colors(np.array([[-0.3, -0.3], [0.3, 0.3], [0.3, -0.3], [0.0, 0.0]]), low, high)
    np.testing.assert_allclose(colors, [[0, 0, 1], [1, 1, 0], [1, 0, 0.5], [0.5, 0.5, 0.5]], atol=1e-12)
    grid = np.stack(np.meshgrid(np.linspace(-0.3, 0.3, 15), np.linspace(-0.3, 0.3, 15)), -1).reshape(-1, 2)
    assert len(np.unique(state_colors(grid, low, high).round(6), axis=0)) == len(grid)


def test_figures_build(states):
    """The latent map, trajectory and error figures have one panel per state axis (or one in all),
    and a rollout frame puts three images side by side at the given scale."""
    latents = states.numpy() * 3
    low, high = [-0.3, -0.3], [0.3, 0.3]
    assert len(latent_map_figure(states, latents, low, high, ["x", "y"]).axes) == 2
    trajs = [np.cumsum(np.ones((6, 2)), 0) * 0.01 * k for k in range(3)]
    goals = np.ones((3, 2)) * 0.1
    assert len(trajectories_figure(trajs, trajs, goals, goals, low, high, ["x", "y"]).axes) == 2
    assert len(errors_figure(np.random.rand(4, 6) + 0.01, dt=0.5, tolerance=0.03).axes) == 1
    image = np.zeros((8, 8, 3), np.uint8)
    assert rollout_frame(image, image, image, scale=4).shape == (32, 96, 3)


def test_pairwise_latent_map_and_heatmap_for_more_dimensions():
    states = np.random.default_rng(0).uniform(0, 1, (50, 4))
    planar = np.concatenate([states[:, :2], np.full((len(states), 1), 0.02)], axis=1)  # constant height
    titles = [ax.get_title() for ax in latent_map_figure(states, states[:, :2], [0] * 4, [1] * 4, list("abcd"),
                                                          ee_pos=planar).axes]
    assert [t for t in titles if t.startswith("end effector")] == ["end effector (ee x, ee y)"]
    fig = latent_map_figure(states, states[:, :3], [0] * 4, [1] * 4, list("abcd"), [2, 0, 1], ee_pos=states[:, :3])
    assert len([ax for ax in fig.axes if ax.axison]) == 6 + 3 + 3  # 6 state pairs, 3 ee pairs, 3 latent pairs
    np.testing.assert_allclose(state_colors(states, [0] * 4, [1] * 4),  # (n_0, n_1, mean(n_2, n_3)) beyond 3 axes
                               np.stack([states[:, 0], states[:, 1], states[:, 2:].mean(1)], axis=1))
    assert len(heatmap_figure(states, {"v": states[:, 0], "w": states[:, 1]}, [0] * 4, [1] * 4, list("abcd")).axes) == 4
