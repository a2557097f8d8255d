"""demos.dmp: a discrete DMP reproduces smooth and cornered paths, reaches a changed goal, scales its
learned deviation linearly with the amplitude and slows down with the tempo; a rhythmic DMP finds
the period of a noisy figure-eight, reproduces it, scales it exactly with the amplitude and
stretches it with the period; too short or non-oscillating trajectories are refused."""

import math

import pytest
import torch

from demos.dmp import estimate_period, fit_discrete_dmp, fit_rhythmic_dmp, normalised_mse

DT = 0.5


def reach(steps: int = 75) -> torch.Tensor:
    """A minimum-jerk reach in axis 0 with a sin² detour in axis 1, at rest at both ends, ``(steps+1, 2)``."""
    u = torch.linspace(0, 1, steps + 1, dtype=torch.float64)
    reach_x = 0.2 + 0.5 * (10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5)
    return torch.stack([reach_x, 0.1 + 0.3 * torch.sin(math.pi * u) ** 2], 1)


def corners() -> torch.Tensor:
    """Three straight legs at constant speed with two right-angle corners, ``(76, 2)``."""
    leg = torch.linspace(0, 1, 26, dtype=torch.float64)[1:, None]
    return torch.cat([torch.zeros(1, 2, dtype=torch.float64), leg * torch.tensor([1.0, 0.0]),
                      torch.tensor([1.0, 0.0]) + leg * torch.tensor([0.0, 1.0]),
                      torch.tensor([1.0, 1.0]) + leg * torch.tensor([-1.0, 0.0])]).double()


def figure8(steps: int, period_steps: float, phase: float = 0.7) -> torch.Tensor:
    t = torch.arange(steps + 1, dtype=torch.float64)
    phi = phase + 2 * math.pi * t / period_steps
    return torch.stack([0.5 + 0.2 * torch.sin(phi), 0.1 + 0.15 * torch.sin(2 * phi)], 1)


@pytest.mark.parametrize("path, bound", [(reach(), 1e-4), (corners(), 1e-3)])
def test_a_discrete_dmp_reproduces_its_demonstration(path, bound):
    dmp = fit_discrete_dmp(path, DT)
    positions, velocities = dmp.rollout()
    assert positions.shape == path.shape and normalised_mse(positions, path) < bound
    torch.testing.assert_close(positions[0], path[0])
    assert velocities[0].abs().max() == 0  # it starts at rest


def test_a_changed_goal_is_reached_and_the_start_is_kept():
    dmp = fit_discrete_dmp(reach(), DT)
    goal = torch.tensor([-0.4, 0.9], dtype=torch.float64)
    positions, _ = dmp.rollout(dmp.steps + 40, goal=goal)
    torch.testing.assert_close(positions[0], dmp.start)
    assert (positions[-1] - goal).norm() < 0.01 * (goal - dmp.start).norm()  # s has decayed to 1e-3 by then


def test_the_learned_deviation_scales_linearly_with_the_amplitude():
    dmp = fit_discrete_dmp(reach(), DT)
    straight, _ = dmp.rollout(amplitude=0.0)
    learned, _ = dmp.rollout()
    half, _ = dmp.rollout(amplitude=0.5)
    torch.testing.assert_close(half - straight, 0.5 * (learned - straight))
    assert (learned - straight).abs().max() > 0.1  # the detour is learned, not the spring's straight path


def test_a_slower_tempo_runs_the_same_path_over_more_steps():
    dmp = fit_discrete_dmp(reach(), DT)
    slow, _ = dmp.rollout(tempo=0.5)
    assert len(slow) == 2 * dmp.steps + 1
    assert normalised_mse(slow[::2], reach()) < 1e-3


def test_the_period_of_a_noisy_figure_eight_is_found():
    generator = torch.Generator().manual_seed(0)
    path = figure8(120, 37.0) + 0.01 * torch.randn(121, 2, generator=generator, dtype=torch.float64)
    assert estimate_period(path, DT) == pytest.approx(37.0 * DT, rel=0.01)


def test_a_rhythmic_dmp_reproduces_scales_and_stretches_its_demonstration():
    path = figure8(120, 40.0)
    dmp = fit_rhythmic_dmp(path, DT)
    positions, _ = dmp.rollout(120)
    assert normalised_mse(positions, path) < 1e-3
    scaled, _ = dmp.rollout(120, amplitude=0.5)
    torch.testing.assert_close(scaled - dmp.baseline, 0.5 * (positions - dmp.baseline))
    stretched, _ = dmp.rollout(180, period=dmp.period * 1.5)
    assert normalised_mse(stretched, figure8(180, 60.0)) < 1e-2


def test_too_short_or_still_trajectories_are_refused():
    with pytest.raises(ValueError, match="needs a \\(T\\+1, D\\) trajectory of more than 30 samples"):
        fit_discrete_dmp(reach(10), DT)
    with pytest.raises(ValueError, match="no oscillation"):
        estimate_period(torch.linspace(0, 1, 50, dtype=torch.float64)[:, None] ** 0 * 0.3, DT)
    for cycles in (0.5, 1.3):  # the period must be seen one and a half times
        with pytest.raises(ValueError, match="no period found"):
            estimate_period(figure8(round(40 * cycles), 40.0), DT)
    assert estimate_period(figure8(62, 40.0), DT) == pytest.approx(20.0, rel=0.02)
    with pytest.raises(ValueError, match="needs more than one period"):
        fit_rhythmic_dmp(figure8(30, 40.0), DT, period=20.0)
