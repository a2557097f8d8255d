"""demos.segmentation and demos.goals: the dynamic programme finds the best split (against brute
force); the switching P fit recovers known switching times exactly and the goals and gain of a
known switching law from noisy latents with saturated actions; identification and execution from
pixels, with an encoder that reads the ball's position off the image, visit the demonstrated goals
in order on the real point mass; bad demonstrations and bad K give one line and write nothing."""

import itertools
import json
import shutil

import numpy as np
import pytest
import torch
from conftest import TINY_NETWORKS, error_line
from test_controllers_episode import BallFinder

from controllers.latent import latent_width_of_frames
from data_gen.dataset import load_dataset
from data_gen.registry import make_env
from demos import goals as goals_cli
from demos.goals import SwitchingLatentP, run_goals, visits_in_order
from demos.record import SIDECAR, expert_settings, record_demonstration, record_demonstrations
from demos.segmentation import (
    SATURATED,
    fit_switching_p,
    free_gain_costs,
    near_goal_estimates,
    optimal_segments,
    shared_gain_costs,
)
from models import NVAE
from nvae.errors import UserError


def test_the_dynamic_programme_finds_the_cheapest_split():
    rng = np.random.default_rng(0)
    costs = np.triu(rng.uniform(0, 1, (9, 9)), 1) + np.tril(np.full((9, 9), np.inf))
    bounds, cost = optimal_segments(costs, 3)
    splits = [(0, a, b, 8) for a, b in itertools.combinations(range(1, 8), 2)]
    best = min(splits, key=lambda s: sum(costs[i, j] for i, j in zip(s[:-1], s[1:])))
    assert tuple(bounds) == best and cost == pytest.approx(sum(costs[i, j] for i, j in zip(best[:-1], best[1:])))


def switching_demonstration(seed: int = 0, noise: float = 0.003):
    """A known switching P law on a first-order latent, x_{t+1} = x_t + 0.15 u_t: gain 5 per latent
    unit, goals visited in turn with switches at steps 17 and 41 of 65, the law acting on a noisy
    reading of x_t (noise std ``noise``), and the latents seen with noise of their own; a fifth of
    the actions saturate."""
    rng = np.random.default_rng(seed)
    goals, switches, gain = np.array([[0.6, -0.4], [-0.5, 0.5], [0.3, 0.7]]), [17, 41], 5.0
    x, u = np.zeros((66, 2)), np.zeros((65, 2))
    x[0] = [-0.7, -0.6]
    for t in range(65):
        k = np.searchsorted(switches, t, side="right")
        u[t] = np.clip(gain * (goals[k] - x[t] - rng.normal(0, noise, 2)), -1, 1)
        x[t + 1] = x[t] + 0.15 * u[t]
    return x + rng.normal(0, noise, x.shape), u, goals, switches, gain


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_fit_recovers_switching_times_goals_and_gain_of_a_known_law(seed):
    x, u, goals, switches, gain = switching_demonstration(seed)
    fit = fit_switching_p(x, u, 3)
    assert np.abs(u).max() == 1.0 and 0.1 < fit.saturated < 0.5
    assert fit.switches.tolist() == switches
    np.testing.assert_allclose(fit.goals, goals, atol=0.01)
    np.testing.assert_allclose(fit.gain, gain, rtol=0.05)
    assert fit.rmse < 0.05
    np.testing.assert_allclose(fit.actions(x[:65]), u, atol=0.15)


def test_goals_near_the_fixed_point_are_closer_where_one_gain_cannot_fit_a_warped_latent():
    """The same law seen through a per-axis warp, x = s + s³ (the gain along the path changes by
    up to 2.5×): re-estimated near the law's fixed point, the goals come closer to the warped ones."""
    s, u, goals, switches, _ = switching_demonstration(noise=0.0)
    warp = lambda v: v + v**3  # noqa: E731
    plain, near = (fit_switching_p(warp(s), u, 3, near_goal=eps) for eps in (None, 0.05))
    assert plain.switches.tolist() == near.switches.tolist() == switches
    plain_error, near_error = (np.linalg.norm(fit.goals - warp(goals), axis=-1) for fit in (plain, near))
    assert near_error.max() < 0.5 * plain_error.max() and near_error.max() < 0.02


def test_a_segment_that_ends_at_rest_has_its_last_latent_as_its_goal():
    """A segment whose last action is within ε of rest: its goal is that frame's latent, whatever
    the gain (here off by half, which would move every implied goal); one that ends moving keeps
    the weighted mean of the implied goals x_t + u_t / K_p."""
    x = np.array([[0.0], [0.5], [0.8], [0.9], [0.2], [0.4]])
    u = np.array([[0.9], [0.6], [0.3], [0.01], [0.5], [0.3]])
    valid, gain = np.ones_like(u, dtype=bool), np.array([2.0])
    goals = near_goal_estimates(x, u, valid, gain, np.array([0, 4, 6]), epsilon=0.05)
    assert goals[0, 0] == 0.9  # at rest on its last step
    weights = 1 / (u[4:] + 0.05) ** 2
    assert goals[1, 0] == pytest.approx(float((weights * (x[4:] + u[4:] / gain)).sum() / weights.sum()))


@pytest.mark.parametrize("env_name", ["reacher2", "reacher3"])
def test_an_arms_via_point_expert_is_the_switching_p_law_the_fit_inverts(env_name):
    """On the true joint angles (in box widths) of a recorded arm demonstration, the fit finds the
    expert's goals, switching times and gain: the demonstrator is the law the fit assumes."""
    env = make_env(env_name, image_size=16)
    expert = expert_settings("goals")
    arrays, truth = record_demonstration(env, "goals", 1, 0, 3 * expert["max_steps"], 3, expert)
    box = env.state_high - env.state_low
    fit = fit_switching_p(arrays["state"] / box, arrays["action"], 3)
    assert fit.switches.tolist() == truth["switch_steps"] and all(truth["reached"])
    np.testing.assert_allclose(fit.goals, np.asarray(truth["goals"]) / box, atol=1e-3)
    np.testing.assert_allclose(fit.gain, expert["kp"], rtol=1e-3)


def test_the_saturated_steps_term_pins_a_switch_inside_a_saturated_run():
    """Every switch of the known law starts a run of saturated actions. Fitted on the unsaturated
    steps alone, moving a switch one step into that run costs nothing; with the clipped law's term
    the step costs what the old goal's law misses, so only the true switch is optimal."""
    x, u, _, switches, gain = switching_demonstration(0)
    assert all(np.abs(u[tau]).max() == 1.0 for tau in switches)
    valid = np.abs(u) < SATURATED

    def split_cost(costs, bounds):
        return sum(costs[i, j] for i, j in zip(bounds[:-1], bounds[1:]))

    true, late = (0, *switches, 65), (0, switches[0] + 1, switches[1], 65)
    free = free_gain_costs(x[:65], u, valid)
    assert split_cost(free, late) == pytest.approx(split_cost(free, true), abs=1e-9)
    clipped, _ = shared_gain_costs(x[:65], u, valid, np.full(2, gain), 1.0)
    assert split_cost(clipped, late) > split_cost(clipped, true) + 0.5
    assert fit_switching_p(x, u, 3).switches.tolist() == switches


def test_too_short_a_demonstration_and_too_many_goals_are_refused():
    x, u, *_ = switching_demonstration()
    with pytest.raises(UserError, match="shorter than 40 goals need"):
        fit_switching_p(x, u, 40)
    with pytest.raises(UserError, match="more than the demonstration's 65 actions can support"):
        fit_switching_p(x, u, 25)


def test_visits_in_order_needs_the_order():
    states = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    goals = np.array([[0.0, 1.0], [1.0, 0.0]])
    assert visits_in_order(states, goals, 0.1) == {"visited": [True, True], "steps": [2, 3], "closest": [0.0, 0.0]}
    assert visits_in_order(states[:3], goals, 0.1)["visited"] == [True, False]
    assert visits_in_order(states, goals[::-1], 0.1)["visited"] == [True, True]


def test_the_switching_controller_moves_on_below_its_threshold():
    policy = SwitchingLatentP(goals_cli.PIDController(kp=2.0), torch.ones(2), torch.tensor([[1.0, 0.0], [0.0, 0.0]]),
                              threshold=0.1)
    torch.testing.assert_close(policy(None, torch.zeros(2)), torch.tensor([1.0, 0.0]))
    torch.testing.assert_close(policy(None, torch.tensor([0.95, 0.0])), torch.tensor([-1.0, 0.0]))  # switched
    assert policy.k == 1 and policy.switches == [1]
    policy.reset()
    assert policy.k == 0 and policy.switches == []


def test_the_switching_controller_with_a_hold_waits_for_consecutive_steps_below_its_threshold():
    """``hold`` = 2: a step below the threshold that the next leaves again does not count; the
    third step in a row below it moves on."""
    policy = SwitchingLatentP(goals_cli.PIDController(kp=2.0), torch.ones(2), torch.tensor([[1.0, 0.0], [0.0, 0.0]]),
                              threshold=0.1, hold=2)
    for x in (0.0, 0.95, 0.8, 0.95, 0.97, 0.99):
        policy(None, torch.tensor([x, 0.0]))
    assert policy.switches == [5]


def test_the_switching_controller_moves_on_from_a_goal_its_error_stopped_approaching():
    """A goal the law cannot reach (the robot stuck 0.5 widths short of it): after ``patience``
    steps without a new least error the next goal is taken; without patience it waits for ever."""
    goals = torch.tensor([[1.0, 0.0], [0.0, 0.0]])
    for patience, switches in ((3, [5]), (None, [])):
        policy = SwitchingLatentP(goals_cli.PIDController(kp=2.0), torch.ones(2), goals, threshold=0.1,
                                  patience=patience)
        for x in ([0.0, 0.0], [0.3, 0.0], [0.5, 0.0], [0.5, 0.0], [0.49, 0.0], [0.5, 0.0], [0.5, 0.0]):
            policy(None, torch.tensor(x))
        assert policy.switches == switches


@pytest.fixture(scope="module")
def demos_16px(tmp_path_factory):
    """Three 3-goal demonstrations of the 16 px point mass, seed 1."""
    return record_demonstrations("pointmass", "goals", demos=3, steps=75, seed=1, goals=3, image_size=16,
                                 out=tmp_path_factory.mktemp("demos") / "goals")


def test_identified_goals_executed_from_pixels_visit_the_demonstrated_goals_in_order(demos_16px, small_pointmass_env):
    """With an encoder that reads the ball's position off the image, the identified switching times
    are the recorded ones (within a step), the goals those of the goal images, the gain per latent
    width near the expert's 8 per box width, and the execution from new starts visits every goal in
    order within 5% of the box, as does the expert itself."""
    env = small_pointmass_env
    finder = BallFinder(env)
    data, _ = load_dataset(demos_16px)
    truth = json.loads((demos_16px / SIDECAR).read_text())
    rng = np.random.default_rng(0)
    width = latent_width_of_frames(finder, np.stack([env.render_state(env.sample_state(rng)) for _ in range(64)]))
    metrics = run_goals(finder, env, data, truth, width, seed=3)
    assert metrics["success_rate"] == 1.0 and metrics["oracle_success_rate"] == 1.0
    assert metrics["switch_error_steps"]["max"] <= 1 and metrics["switch_error_steps"]["switches"] == 6
    assert metrics["goal_error_widths"]["max"] < 0.03
    assert all(5 < g < 11 for g in metrics["gain_per_width_mean"])
    assert [len(r["execution_switches"]) for r in metrics["per_demo"]] == [2, 2, 2]


@pytest.fixture(scope="module")
def untrained_checkpoint(tmp_path_factory):
    """A checkpoint of an untrained 16 px point-mass NVAE (its validation episodes recorded again)."""
    tmp = tmp_path_factory.mktemp("ckpt")
    model = NVAE(image_size=16, action_dim=2, **TINY_NETWORKS)
    data = {"env": "pointmass", "episodes": 4, "steps": 3, "seed": 0, "image_size": 16, "val_fraction": 0.25,
            "root": str(tmp / "no-data")}
    path = tmp / "untrained.ckpt"
    torch.save({"model_class": "models.nvae:NVAE", "hyper_parameters": dict(model.hparams),
                "state_dict": model.state_dict(), "datamodule_hyper_parameters": data}, path)
    return path


def other_dt(demos, out):
    """The demonstrations with a meta.json that says they were recorded at Δt = 0.25 s."""
    shutil.copytree(demos, out)
    meta = json.loads((out / "meta.json").read_text())
    (out / "meta.json").write_text(json.dumps({**meta, "dt": 0.25}))
    return out


@pytest.mark.parametrize("case, message", [
    ("robot", "demonstrates the robot 'reacher2', the checkpoint was trained on 'pointmass'"),
    ("image size", "has 32 px images, the checkpoint takes 16 px"),
    ("dt", "was recorded at dt = 0.25 s, the checkpoint's model steps 0.5 s"),
    ("short", "demonstration 0: the demonstration has 4 actions, shorter than 3 goals need"),
    ("K", ": 36 goals are more than the demonstration's 75 actions can support"),
    ("kind", "holds 'circle' demonstrations; goal identification needs discrete ones (python -m demos.record "
             "--kind goals)"),
])
def test_bad_demonstrations_and_k_give_one_line_and_write_nothing(case, message, demos_16px, untrained_checkpoint,
                                                                  tmp_path, capsys):
    demos, extra = demos_16px, []
    if case == "robot":
        demos = record_demonstrations("reacher2", "goals", demos=1, steps=4, seed=0, goals=1, image_size=16,
                                      out=tmp_path / "reacher")
    elif case == "image size":
        demos = record_demonstrations("pointmass", "goals", demos=1, steps=4, seed=0, goals=1, image_size=32,
                                      out=tmp_path / "big")
    elif case == "dt":
        demos = other_dt(demos_16px, tmp_path / "dt")
    elif case == "kind":
        demos = record_demonstrations("pointmass", "circle", demos=1, steps=8, seed=0, image_size=16,
                                      out=tmp_path / "circle")
    elif case == "short":
        demos = record_demonstrations("pointmass", "goals", demos=1, steps=4, seed=0, goals=1, image_size=16,
                                      out=tmp_path / "short")
        extra = ["--goals", "3"]
    else:
        extra = ["--goals", "36"]
    out = tmp_path / "out"
    line = error_line(goals_cli.main, [str(untrained_checkpoint), "--demos", str(demos), "--out", str(out), *extra],
                      capsys)
    assert message in line
    assert not out.exists()
