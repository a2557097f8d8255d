"""Tests of data_gen: the point-mass environment, the dataset format, the data module, the CLI."""

import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from data_gen import ENVS, SequenceDataModule, make_env  # sets MUJOCO_GL before torchrl.envs
from data_gen.datamodule import WindowDataset
from data_gen.dataset import dataset_name, load_dataset
from data_gen.recording import generate_dataset
from data_gen.policies import ACTION_SCHEMES, sample_actions
from nvae.errors import UserError
from torchrl.envs.utils import check_env_specs  # noqa: I001  (imports mujoco)

REPO = Path(__file__).resolve().parents[1]
LIMIT_SLACK = 0.01  # metres: joint limits are soft constraints, the ball may press a few mm in


@pytest.fixture(scope="module")
def env():
    env = make_env("pointmass", seed=0)
    yield env
    env.close()


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("data") / "tiny"
    return generate_dataset("pointmass", episodes=4, steps=5, seed=3, out=out, workers=2,
                            progress=False)


def test_specs_and_rollout(env):
    check_env_specs(env)
    rollout = env.rollout(3)
    assert rollout["next", "pixels"].shape == (3, 64, 64, 3)
    assert rollout["next", "state"].shape == (3, 2)
    assert env.dt == pytest.approx(0.5)


def test_render_is_a_real_image(env):
    image = env.render_state(np.zeros(2))
    assert image.shape == (64, 64, 3) and image.dtype == np.uint8
    assert image.std() > 10  # floor, border and ball, not a blank frame
    ball_pixels = (image[..., 0].astype(int) - image[..., 1]) > 100  # red ball on grey
    assert 10 < ball_pixels.sum() < 200


def test_state_stays_within_limits(env):
    env.set_seed(1)
    rollout = env.rollout(40)  # uniform random actions push into the walls often
    state = rollout["next", "state"].numpy()
    assert (state >= env.state_low - LIMIT_SLACK).all()
    assert (state <= env.state_high + LIMIT_SLACK).all()


def test_reset_to_given_state(env):
    td = env.reset(TensorDict(init_state=torch.tensor([0.1, -0.2])))
    assert torch.allclose(td["state"], torch.tensor([0.1, -0.2]))


def test_render_state_leaves_episode_alone_and_env_pickles(env):
    td = env.reset(TensorDict(init_state=torch.tensor([0.2, 0.1])))
    env.render_state(np.array([-0.2, -0.2]))
    after = env.step(td.set("action", torch.zeros(2)))["next"]
    assert torch.equal(after["pixels"], td["pixels"])  # at rest, nothing moved
    clone = pickle.loads(pickle.dumps(env))  # the renderer is rebuilt lazily
    assert np.array_equal(clone.render_state(np.zeros(2)), env.render_state(np.zeros(2)))


def test_same_seed_same_episode():
    a, b = make_env("pointmass", seed=5), make_env("pointmass", seed=5)
    actions = torch.rand(4, 2) * 2 - 1
    frames = []
    for e in (a, b):
        td = e.reset()
        states, pixels = [td["state"]], [td["pixels"]]
        for u in actions:
            td = e.step(TensorDict(action=u))["next"]
            states.append(td["state"])
            pixels.append(td["pixels"])
        frames.append((torch.stack(states), torch.stack(pixels)))
    assert torch.equal(frames[0][0], frames[1][0]) and torch.equal(frames[0][1], frames[1][1])


@pytest.mark.parametrize("axis", [0, 1])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_action_moves_state_along_its_axis(env, axis, sign):
    td = env.reset(TensorDict(init_state=torch.zeros(2)))
    action = torch.zeros(2)
    action[axis] = sign
    moved = env.step(td.set("action", action))["next", "state"] - td["state"]
    assert sign * moved[axis] > 0.02  # about 4 cm per full-force step
    assert abs(moved[1 - axis]) < 1e-6


def test_unknown_env_lists_valid_names():
    with pytest.raises(ValueError, match="pointmass"):
        make_env("no-such-robot")
    assert "pointmass" in ENVS


@pytest.mark.parametrize("scheme", ACTION_SCHEMES)
def test_action_schemes(scheme):
    actions = sample_actions(scheme, np.random.default_rng(0), 500, 2)
    assert actions.shape == (500, 2) and actions.dtype == np.float32
    assert actions.min() >= -1 and actions.max() <= 1
    again = sample_actions(scheme, np.random.default_rng(0), 500, 2)
    assert np.array_equal(actions, again)
    step_change = np.abs(np.diff(actions, axis=0)).mean()
    if scheme == "random_walk":  # persistent pushes: steps of N(0, 0.5²), clipped
        assert step_change < 0.45
    else:  # independent U(-1, 1): E|u - u'| = 2/3
        assert step_change == pytest.approx(2 / 3, abs=0.05)


def test_unknown_action_scheme_lists_valid_names():
    with pytest.raises(ValueError, match="random_walk, uniform"):
        sample_actions("brownian", np.random.default_rng(0), 5, 2)


def test_dataset_round_trip_and_worker_independence(tiny_dataset, tmp_path):
    data, meta = load_dataset(tiny_dataset)
    assert meta["format_version"] == 2 and meta["env"] == "pointmass"
    assert (meta["episodes"], meta["steps"], meta["dt"]) == (4, 5, 0.5)
    assert data["pixels"].shape == (4, 6, 64, 64, 3) and data["pixels"].dtype == torch.uint8
    assert data["state"].shape == (4, 6, 2) and data["state"].dtype == torch.float32
    assert data["action"].shape == (4, 5, 2) and data["action"].dtype == torch.float32
    assert data["action"].abs().max() <= 1.0
    assert not (tiny_dataset.parent / "tiny.partial").exists()

    serial = generate_dataset("pointmass", episodes=4, steps=5, seed=3, out=tmp_path / "serial",
                              workers=1, progress=False)
    serial_data, _ = load_dataset(serial)
    for key in ("pixels", "state", "action"):
        assert torch.equal(serial_data[key], data[key]), key


def test_load_rejects_inconsistent_meta(tiny_dataset, tmp_path):
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "data").symlink_to(tiny_dataset / "data")
    meta = json.loads((tiny_dataset / "meta.json").read_text())
    (broken / "meta.json").write_text(json.dumps({**meta, "episodes": 7}))
    with pytest.raises(UserError, match="python -m data_gen"):
        load_dataset(broken)
    (broken / "meta.json").write_text(json.dumps({**meta, "format_version": 0}))
    with pytest.raises(UserError, match="format_version"):
        load_dataset(broken)


@pytest.mark.parametrize("in_memory", [True, False])
def test_datamodule_batches(tiny_dataset, in_memory):
    dm = SequenceDataModule(episodes=4, steps=5, seed=3, seq_len=3, batch_size=2,
                            val_fraction=0.25, root=str(tiny_dataset.parent), workers=1,
                            in_memory=in_memory)
    if not dm.path.exists():
        dm.path.symlink_to(tiny_dataset)
    dm.prepare_data()  # reuses the symlinked dataset
    dm.setup("fit")
    assert (dm.dt, dm.action_dim, dm.state_dim) == (0.5, 2, 2)
    assert len(dm.train_dataloader().dataset) == 3 * (5 - 3 + 1)  # 3 train episodes x 3 starts
    batch = next(iter(dm.train_dataloader()))
    assert batch["pixels"].shape == (2, 4, 64, 64, 3) and batch["pixels"].dtype == torch.uint8
    assert batch["state"].shape == (2, 4, 2) and batch["state"].dtype == torch.float32
    assert batch["action"].shape == (2, 3, 2) and batch["action"].dtype == torch.float32
    val = dm.val_episodes()
    assert val.batch_size == torch.Size([1]) and val["pixels"].shape == (1, 6, 64, 64, 3)
    first = next(iter(dm.val_dataloader()))  # in order: episode 3, start 0
    assert torch.equal(first["pixels"][0], val["pixels"][0, :4])
    assert torch.equal(first["action"][0], val["action"][0, :3])


def test_batched_windows_equal_stacked_items(tiny_dataset):
    data, _ = load_dataset(tiny_dataset)
    windows = WindowDataset(data, seq_len=3)
    indices = [5, 0, 11, 7]
    batch = windows.__getitems__(indices)
    for key in ("pixels", "state", "action"):
        assert torch.equal(batch[key], torch.stack([windows[i][key] for i in indices]))


@pytest.mark.parametrize("bad", [{"episodes": 0}, {"seq_len": -1}, {"batch_size": 0}, {"val_fraction": 1.0}])
def test_datamodule_rejects_bad_counts(bad):
    name = next(iter(bad))
    with pytest.raises(UserError, match=name):
        SequenceDataModule(**bad)


def test_datamodule_generates_when_missing(tmp_path):
    dm = SequenceDataModule(episodes=2, steps=3, seed=0, seq_len=2, batch_size=1,
                            val_fraction=0.5, root=str(tmp_path), workers=1)
    dm.prepare_data()
    dm.setup()
    assert dm.path == tmp_path / dataset_name("pointmass", 2, 3, 0, 64, dm.hparams.actions)
    assert (dm.path / "meta.json").exists()
    assert len(dm.train_dataloader()) == 2  # 1 train episode x 2 starts, batches of 1


def _cli(*args: str) -> subprocess.CompletedProcess:
    path = os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])
    env = {**os.environ, "PYTHONPATH": path}
    return subprocess.run([sys.executable, "-m", "data_gen", *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=120)


def test_cli(tmp_path):
    out = tmp_path / "cli"
    done = _cli("--env", "pointmass", "--episodes", "2", "--steps", "3", "--seed", "1",
                "--out", str(out), "--workers", "1")
    assert done.returncode == 0, done.stderr
    assert str(out) in done.stdout and "frames/s" in done.stdout
    assert load_dataset(out)[1]["episodes"] == 2

    bad = _cli("--env", "nope", "--episodes", "2", "--steps", "3", "--out", str(tmp_path / "x"))
    assert bad.returncode != 0 and "pointmass" in bad.stderr
    bad = _cli("--env", "pointmass", "--episodes", "0", "--steps", "3", 
               "--out", str(tmp_path / "y"))
    assert bad.returncode != 0 and "episodes" in bad.stderr
