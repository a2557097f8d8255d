"""demos.harmonics and demos.synthesis: the harmonics of arcs between different starts and goals
are four (the arc is linear in its ends) and synthesise the arc of a new pair exactly; with an
encoder that reads the ball's position off the image, the synthesised motion executed from pixels
on the real point mass reaches the goal and follows the expert's arc more closely than P control;
demonstrations of another kind and too few of them are refused with one line."""

import json

import numpy as np
import pytest
import torch
from conftest import error_line
from test_demos_goals import untrained_checkpoint  # noqa: F401 (a fixture)
from test_demos_primitives import finder_and_width  # noqa: F401 (a fixture)

from data_gen.dataset import load_dataset
from demos import synthesis as synthesis_cli
from demos.experts import arc_reference
from demos.harmonics import fit_harmonics
from demos.record import SIDECAR, record_demonstrations
from demos.synthesis import dtw, run_synthesis


def arcs(count: int, seed: int) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
    rng = np.random.default_rng(seed)
    pairs = []
    while len(pairs) < count:
        start, goal = rng.uniform(-0.3, 0.3, 2), rng.uniform(-0.3, 0.3, 2)
        if np.linalg.norm(goal - start) > 0.2:
            pairs.append((start, goal))
    return np.stack([arc_reference(s, g, (0, 1), 0.3, 40, 50) for s, g in pairs]), pairs


def test_the_harmonics_of_arcs_synthesise_a_new_arc_exactly():
    demonstrations, _ = arcs(12, seed=0)
    harmonics = fit_harmonics(torch.as_tensor(demonstrations))
    assert len(harmonics.variances) == 4 and harmonics.explained[-1] > 0.999
    flat = harmonics.components.reshape(4, -1)
    torch.testing.assert_close(flat @ flat.T, torch.eye(4, dtype=flat.dtype))
    (_, [(start, goal)]) = arcs(1, seed=1)
    curve = harmonics.synthesise(torch.as_tensor(start), torch.as_tensor(goal))
    np.testing.assert_allclose(curve.numpy(), arc_reference(start, goal, (0, 1), 0.3, 40, 50), atol=1e-6)


def test_too_few_components_meet_the_constraints_in_least_squares():
    demonstrations, _ = arcs(12, seed=0)
    harmonics = fit_harmonics(torch.as_tensor(demonstrations), max_components=1)
    curve = harmonics.synthesise(torch.zeros(2, dtype=torch.float64), torch.ones(2, dtype=torch.float64))
    assert curve.shape == (51, 2) and torch.isfinite(curve).all()
    with pytest.raises(ValueError, match="at least two"):
        fit_harmonics(torch.zeros(1, 5, 2))


def test_dtw_is_zero_on_itself_and_warps_a_delay_away():
    path = np.stack([np.sin(np.linspace(0, 3, 40)), np.cos(np.linspace(0, 3, 40))], 1)
    delayed = np.concatenate([path[:1].repeat(5, 0), path])
    assert dtw(path, path) == 0.0 and dtw(path, delayed) == pytest.approx(0.0, abs=1e-12)
    assert dtw(path, path + 0.1) > 0.1


def test_synthesised_motions_from_pixels_reach_the_goal_along_the_demonstrated_shape(
        finder_and_width, small_pointmass_env, tmp_path):  # noqa: F811
    finder, width = finder_and_width
    demos = record_demonstrations("pointmass", "arc", demos=8, steps=50, seed=1, image_size=16, out=tmp_path / "arc")
    data, _ = load_dataset(demos)
    truth = json.loads((demos / SIDECAR).read_text())
    metrics = run_synthesis(finder, small_pointmass_env, data, truth, width, pairs=3, seed=2)
    s = metrics["summary"]
    assert metrics["harmonics"] == 4
    assert s["harmonics"]["reached_rate"] == 1.0
    assert s["closer_to_expert_rate"] == 1.0
    assert s["harmonics"]["dtw_expert_median"] < 0.5 * s["p_control"]["dtw_expert_median"]


@pytest.mark.parametrize("kind, count, message", [
    ("goals", 3, "holds 'goals' demonstrations; motion harmonics need reaches of one shape"),
    ("arc", 2, "motion harmonics need at least 3 demonstrations, got 2"),
])
def test_other_kinds_and_too_few_demonstrations_are_refused(kind, count, message, untrained_checkpoint,  # noqa: F811
                                                            tmp_path, capsys):
    demos = record_demonstrations("pointmass", kind, demos=count, steps=12 if kind == "goals" else 50, seed=0,
                                  goals=1, image_size=16, out=tmp_path / "demos")
    out = tmp_path / "out"
    line = error_line(synthesis_cli.main, [str(untrained_checkpoint), "--demos", str(demos), "--out", str(out),
                                           "--pairs", "1"], capsys)
    assert message in line
    assert not out.exists()
