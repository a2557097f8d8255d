"""demos.record and demos.experts on the real point mass at 16 px: the recorder writes the training
data's format (read back and checked by ``load_dataset``) with the truth in its sidecar, the true
states visit the goals in order before each recorded switch, the same seed gives the same bytes,
the curves are tracked, and bad arguments give one line and write nothing."""

import json

import numpy as np
import pytest
from conftest import error_line

from data_gen.dataset import load_dataset
from demos import record
from demos.experts import arc_reference, curve_reference
from demos.goals import visits_in_order
from demos.record import SIDECAR, record_demonstrations

GOALS = dict(env="pointmass", kind="goals", demos=3, steps=60, seed=5, goals=3, image_size=16)


@pytest.fixture(scope="module")
def goal_demos(tmp_path_factory):
    return record_demonstrations(**GOALS, out=tmp_path_factory.mktemp("demos") / "goals")


def test_the_recorder_writes_the_dataset_format_with_the_truth_beside_it(goal_demos):
    data, meta = load_dataset(goal_demos)  # checksums included
    truth = json.loads((goal_demos / SIDECAR).read_text())
    assert data["pixels"].shape == (3, 61, 16, 16, 3) and data["action"].shape == (3, 60, 2)
    assert meta["actions"] == "demonstration" and meta["demonstration"] == {"kind": "goals", "goals": 3,
                                                                            "truth": SIDECAR}
    assert meta["dt"] == 0.5 and meta["env"] == "pointmass" and meta["seed"] == 5
    assert truth["kind"] == "goals" and len(truth["per_demo"]) == 3 and truth["expert"]["kp"] == 8.0
    assert sorted(p.name for p in goal_demos.parent.iterdir()) == ["goals"]  # no staging directory left


def test_the_true_states_visit_every_goal_in_order_before_each_switch(goal_demos):
    """Every goal is within the switching radius (2% of the 0.6 m box) in order, goal k before the
    recorded switch τ_k; the actions up to τ_k are the oracle's towards goal k, the one at τ_k
    towards goal k+1; consecutive goals are at least 20% of the box apart."""
    data, _ = load_dataset(goal_demos)
    truth = json.loads((goal_demos / SIDECAR).read_text())
    for i, demo in enumerate(truth["per_demo"]):
        states, actions, goals = data["state"][i].numpy(), data["action"][i].numpy(), np.asarray(demo["goals"])
        visits = visits_in_order(states, goals, 0.02 * 0.6 + 1e-6)
        assert all(visits["visited"]) and all(demo["reached"]), (i, visits)
        assert len(demo["switch_steps"]) == 2 and all(v <= s for v, s in zip(visits["steps"], demo["switch_steps"]))
        for k, tau in enumerate(demo["switch_steps"]):
            expected = np.clip(8 * (goals[k + 1] - states[tau]) / 0.6, -1, 1)
            np.testing.assert_allclose(actions[tau], expected, atol=1e-5)
        assert np.linalg.norm(np.diff(goals, axis=0), axis=-1).min() >= 0.2 * 0.6


def test_the_same_seed_records_the_same_bytes(goal_demos, tmp_path):
    again = record_demonstrations(**{**GOALS, "demos": 1}, out=tmp_path / "again")
    data, _ = load_dataset(goal_demos)
    other, _ = load_dataset(again)
    assert np.array_equal(data["pixels"][0].numpy(), other["pixels"][0].numpy())
    assert json.loads((again / SIDECAR).read_text())["per_demo"][0] == json.loads(
        (goal_demos / SIDECAR).read_text())["per_demo"][0]


@pytest.mark.parametrize("kind", ["circle", "figure8"])
def test_a_closed_curve_is_tracked(kind, tmp_path):
    """The reference closes after one period (the default 60 steps), and the true states stay within
    3 mm of the curve."""
    out = record_demonstrations("pointmass", kind, demos=1, steps=64, seed=0, out=tmp_path / kind, image_size=16)
    demo = json.loads((out / SIDECAR).read_text())["per_demo"][0]
    data, meta = load_dataset(out)
    args = (kind, np.asarray(demo["centre"]), np.asarray(demo["radii"]), tuple(demo["axes"]), np.asarray(demo["rest"]))
    reference = curve_reference(*args, demo["period"], demo["phase"], 64)
    np.testing.assert_allclose(reference[0], reference[60], atol=1e-6)
    dense = curve_reference(*args, 1000, 0.0, 1000)
    states = data["state"][0].numpy()
    assert np.linalg.norm(states[:, None] - dense[None], axis=-1).min(1).max() < 0.003
    assert np.ptp(states[:, 0]) > 0.25  # it moves: radii 0.15 m
    assert meta["demonstration"] == {"kind": kind, "truth": SIDECAR}


def test_an_arc_is_tracked_from_its_start_to_its_goal_inside_the_box(tmp_path):
    """Start and goal at least 0.4 of the box apart, the arc inside the box, the true states within
    2 cm of it and at the goal once it is held."""
    out = record_demonstrations("pointmass", "arc", demos=3, steps=50, seed=0, out=tmp_path / "arc", image_size=16)
    data, meta = load_dataset(out)
    for demo, states in zip(json.loads((out / SIDECAR).read_text())["per_demo"], data["state"].numpy()):
        start, goal = np.asarray(demo["start"]), np.asarray(demo["goal"])
        reference = arc_reference(start, goal, (0, 1), demo["bulge"], demo["move_steps"], 50)
        assert np.linalg.norm(goal - start) >= 0.4 * 0.6 - 1e-6
        assert reference.min() >= -0.3 and reference.max() <= 0.3
        assert np.abs(states - reference).max() < 0.02 and np.linalg.norm(states[-1] - goal) < 0.002
        midpoint = reference[demo["move_steps"] // 2] - (start + goal) / 2  # the bulge is to the left of the chord
        chord = goal - start
        assert chord[0] * midpoint[1] - chord[1] * midpoint[0] > 0
    assert meta["demonstration"] == {"kind": "arc", "truth": SIDECAR}


@pytest.mark.parametrize("argv, message", [
    (["--kind", "arc", "--move-steps", "60", "--steps", "50"], "an arc needs min_separation in (0, 1), 2 <= move_steps"),
    (["--kind", "spiral"], "invalid choice: 'spiral'"),
    (["--goals", "3", "--steps", "5"], "--steps 5 is too short for 3 goals"),
    (["--kind", "circle", "--axes", "0", "2"], "pointmass has 2 state axes"),
    (["--env", "nope"], "nope"),
    (["--demos", "0"], "demos must be positive"),
])
def test_bad_arguments_give_one_line_and_write_nothing(argv, message, tmp_path, capsys):
    line = error_line(record.main, [*argv, "--image-size", "16", "--out", str(tmp_path / "out")], capsys)
    assert message in line
    assert list(tmp_path.iterdir()) == []


def test_an_existing_output_is_refused(goal_demos, capsys):
    before = sorted(p.name for p in goal_demos.iterdir())
    assert "already exists" in error_line(record.main, ["--image-size", "16", "--out", str(goal_demos)], capsys)
    assert sorted(p.name for p in goal_demos.iterdir()) == before
