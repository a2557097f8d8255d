"""demos.primitives: with an encoder that reads the ball's position off the image, discrete
primitives of via-point demonstrations on the real point mass are reproduced from pixels, reach a
changed goal and keep their path at a slower tempo; rhythmic ones of a circle find its period and
are reproduced; the CLI writes its metrics, figures and GIF, and bad demonstrations give one line
and write nothing."""

import json

import numpy as np
import pytest
import torch
from conftest import error_line
from test_controllers_episode import BallFinder
from test_demos_goals import other_dt, untrained_checkpoint  # noqa: F401 (a fixture)

from controllers.latent import LatentTracker, latent_width_of_frames
from controllers.laws import PIDController
from data_gen.dataset import load_dataset
from demos import primitives as primitives_cli
from demos.primitives import run_primitives, stretch
from demos.record import SIDECAR, record_demonstrations


def test_the_tracker_aims_one_step_ahead_and_holds_the_last_sample():
    reference = torch.tensor([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    tracker = LatentTracker(PIDController(kp=0.5), torch.full((2,), 4.0), reference)
    torch.testing.assert_close(tracker(None, torch.zeros(2)), torch.tensor([0.125, 0.0]))  # 0.5 × (1 − 0) / 4
    tracker(None, torch.zeros(2))
    torch.testing.assert_close(tracker(None, torch.zeros(2)), torch.tensor([0.25, 0.0]))  # held at x_ref[2]
    tracker.reset()
    assert tracker.t == 0


def test_stretch_keeps_the_ends_and_interpolates_between():
    path = np.array([[0.0], [1.0], [4.0]])
    np.testing.assert_allclose(stretch(path, 4)[:, 0], [0.0, 0.5, 1.0, 2.5, 4.0])


def recorded(kind: str, demos: int, steps: int, out):
    data, _ = load_dataset(record_demonstrations("pointmass", kind, demos=demos, steps=steps, seed=1, goals=3,
                                                 image_size=16, out=out))
    return data, json.loads((out / SIDECAR).read_text())


@pytest.fixture(scope="module")
def finder_and_width(small_pointmass_env):
    finder = BallFinder(small_pointmass_env)
    rng = np.random.default_rng(0)
    frames = np.stack([small_pointmass_env.render_state(small_pointmass_env.sample_state(rng)) for _ in range(64)])
    return finder, latent_width_of_frames(finder, frames)


def test_discrete_primitives_are_reproduced_sent_to_new_goals_and_slowed_from_pixels(
        finder_and_width, small_pointmass_env, tmp_path):
    finder, width = finder_and_width
    data, truth = recorded("goals", 2, 75, tmp_path / "goals")
    metrics = run_primitives(finder, small_pointmass_env, data, truth, width, seed=3)
    s = metrics["summary"]
    assert metrics["primitive"] == "discrete" and metrics["demonstrations"] == 2
    assert s["fit"]["latent"]["max"] < 0.01  # the path of the fitted primitive is the demonstration's
    assert s["reproduction"]["joint"]["max"] < 0.05  # the bound, executed from 16 px images
    assert s["goal"]["reached_rate"] == 1.0
    assert s["tempo"]["joint"]["max"] < 0.05
    assert "task" not in s["reproduction"]  # the point mass has no kinematic chain


def test_rhythmic_primitives_find_the_period_and_are_reproduced_from_pixels(
        finder_and_width, small_pointmass_env, tmp_path):
    finder, width = finder_and_width
    data, truth = recorded("circle", 1, 120, tmp_path / "circle")
    metrics = run_primitives(finder, small_pointmass_env, data, truth, width)
    s = metrics["summary"]
    assert metrics["primitive"] == "rhythmic"
    assert s["period"]["relative_error_max"] < 0.02
    assert s["reproduction"]["joint"]["max"] < 0.05
    assert s["amplitude"]["joint"]["max"] < 0.1 and s["tempo"]["joint"]["max"] < 0.05


def test_the_cli_writes_metrics_figures_and_a_gif(untrained_checkpoint, tmp_path, capsys):  # noqa: F811
    demos = record_demonstrations("pointmass", "goals", demos=1, steps=40, seed=1, goals=2, image_size=16,
                                  out=tmp_path / "demos")
    out = tmp_path / "out"
    metrics = primitives_cli.main([str(untrained_checkpoint), "--demos", str(demos), "--out", str(out)])
    assert sorted(p.name for p in out.iterdir()) == ["decoded.png", "metrics.json", "paths.png", "reproduction.gif"]
    assert json.loads((out / "metrics.json").read_text())["demonstrations"] == metrics["demonstrations"] == 1
    assert "1 discrete primitives" in capsys.readouterr().out


@pytest.mark.parametrize("case, message", [
    ("robot", "demonstrates the robot 'reacher2', the checkpoint was trained on 'pointmass'"),
    ("dt", "was recorded at dt = 0.25 s, the checkpoint's model steps 0.5 s"),
    ("short", "demonstration 0: a discrete DMP of 30 kernels needs a (T+1, D) trajectory of more than 30 samples"),
])
def test_bad_demonstrations_give_one_line_and_write_nothing(case, message, untrained_checkpoint, tmp_path,  # noqa: F811
                                                            capsys):
    if case == "robot":
        demos = record_demonstrations("reacher2", "goals", demos=1, steps=4, seed=0, goals=1, image_size=16,
                                      out=tmp_path / "reacher")
    elif case == "dt":
        demos = other_dt(record_demonstrations("pointmass", "goals", demos=1, steps=40, seed=0, goals=1,
                                               image_size=16, out=tmp_path / "d"), tmp_path / "dt")
    else:
        demos = record_demonstrations("pointmass", "goals", demos=1, steps=20, seed=0, goals=1, image_size=16,
                                      out=tmp_path / "short")
    out = tmp_path / "out"
    line = error_line(primitives_cli.main, [str(untrained_checkpoint), "--demos", str(demos), "--out", str(out)],
                      capsys)
    assert message in line
    assert not out.exists()
