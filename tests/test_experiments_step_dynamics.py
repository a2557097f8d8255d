"""experiments.step_dynamics: the fit recovers a known retention, and real simulated episodes
of the point mass give the damping that matches their step."""

import numpy as np
import pytest

from experiments import step_dynamics


def test_the_step_fit_recovers_each_axis_retention_and_action_gain():
    """States built by Δs_{t+1} = ρ Δs_t + g u_t with ρ = (0.6, 0.1) are fitted exactly, and
    the steps within 5% of a limit are left out."""
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (20, 30, 2))
    retention, gain = np.array([0.6, 0.1]), np.array([0.02, 0.05])
    states = np.zeros((20, 31, 2))
    step = np.zeros((20, 2))
    for t in range(30):
        step = retention * step + gain * actions[:, t]
        states[:, t + 1] = states[:, t] + step
    fits = step_dynamics.step_fit(states, actions, np.full(2, -10.0), np.full(2, 10.0))
    assert [fit["retention"] for fit in fits] == pytest.approx([0.6, 0.1], abs=1e-9)
    assert fits[0]["action_gains"] == pytest.approx([0.02, 0.0], abs=1e-5) and fits[1]["r2"] == pytest.approx(1.0)
    assert fits[0]["steps"] == 20 * 29
    narrow = step_dynamics.step_fit(states, actions, np.full(2, -0.05), np.full(2, 0.05))
    assert narrow[0]["steps"] < fits[0]["steps"]
    assert step_dynamics.damping(0.6, 0.1) == pytest.approx(4.0) and step_dynamics.damping(1.2, 0.1) == pytest.approx(0.5)


def test_the_point_mass_keeps_a_fifth_of_its_step(tmp_path):
    """The point mass's velocity follows its action within a fraction of its 0.5 s step (time
    constant 0.1 s, pointmass.xml): the share of its last step that it keeps is small, far below
    the default prior's half, on both axes alike."""
    summary = step_dynamics.main(["--envs", "pointmass", "--episodes", "20", "--out", str(tmp_path)])
    (run,) = summary["runs"]
    assert run["actions"] == "random_walk" and run["dt"] == 0.5
    for axis in run["axes"]:
        assert 0.0 < axis["retention"] < 0.4 and axis["r2"] > 0.95
        assert axis["damping"] == pytest.approx((1 - axis["retention"]) / 0.5)
    assert "| pointmass | random_walk | 0.5 s | x |" in (tmp_path / "results.md").read_text()
