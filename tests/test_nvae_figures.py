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


def test_state_colors_are_distinct_and_in_range():
    grid = np.stack(np.meshgrid(np.linspace(-0.3, 0.3, 15), np.linspace(-0.3, 0.3, 15)), -1).reshape(-1, 2)
    colors = state_colors(grid, [-0.3, -0.3], [0.3, 0.3])
    assert colors.shape == (225, 3) and colors.min() >= 0 and colors.max() <= 1
    assert len(np.unique(colors.round(6), axis=0)) == len(grid)


def test_figures_build(states):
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
    assert state_colors(states, [0] * 4, [1] * 4).shape == (50, 3)
    assert len(heatmap_figure(states, {"v": states[:, 0], "w": states[:, 1]}, [0] * 4, [1] * 4, list("abcd")).axes) == 4
