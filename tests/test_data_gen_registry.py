"""data_gen.registry: every environment of the study is registered; environment names: built-in,
``package.module:Class`` (your own robot, the one-link arm of docs/own_robot.md taken through
generation, training and control) and ``dmc:DOMAIN``; unknown names fail with one line."""

import re
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import ARTICULATED, ROOT, error_line, tiny_train_args
from data_gen import ENVS, make_env
from data_gen.registry import UnknownEnvError, env_class, import_path

STUDY_ENVS = {"pointmass", "pointmass_gravity", "reacher2", "reacher3", "double_reacher",
              "fetch", "panda", "panda_planar2", "panda_base3", "panda_base45",
              "panda_base_elbow"}


def test_every_study_env_is_registered():
    assert STUDY_ENVS <= set(ENVS)
    assert set(ARTICULATED) == STUDY_ENVS - {"pointmass", "pointmass_gravity", "fetch"}


def test_unknown_env_lists_valid_names():
    with pytest.raises(ValueError, match="pointmass"):
        make_env("no-such-robot")
    assert "pointmass" in ENVS


ARM = "my_robots.one_link_arm:OneLinkArmEnv"


@pytest.fixture
def own_robot(tmp_path, monkeypatch) -> str:
    """The guide's one-link arm as the package ``my_robots`` in a temporary directory on sys.path."""
    guide = (ROOT / "docs" / "own_robot.md").read_text()
    (package := tmp_path / "robots" / "my_robots").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    code = re.search(r"```python my_robots/one_link_arm.py\n(.*?)```", guide, re.S).group(1)
    (package / "one_link_arm.py").write_text(code)
    monkeypatch.syspath_prepend(str(tmp_path / "robots"))
    for name in ("my_robots", "my_robots.one_link_arm"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    return ARM


def test_unknown_env_is_one_line_listing_the_names_and_forms(capsys, tmp_path, tiny_checkpoint):
    from data_gen.__main__ import main as data_gen_main
    from eval.latent_map import main as latent_map_main
    from train import main as train_main

    messages = [
        error_line(data_gen_main, capsys=capsys, argv=["--env", "nope", "--episodes", "1", "--steps", "1", "--out", str(tmp_path / "d")]),
        error_line(train_main, capsys=capsys, argv=[*tiny_train_args(tmp_path), "--data.env", "nope"]),
        error_line(latent_map_main, capsys=capsys, argv=[str(tiny_checkpoint), "--out", str(tmp_path / "m"), "--data.env", "nope"]),
    ]
    for message in messages:
        assert "unknown env 'nope'" in message, message
        for part in ("pointmass", "reacher2", "panda_base_elbow", "dmc:DOMAIN", "dmc:point_mass", "package.module:Class"):
            assert part in message, (part, message)


def test_bad_module_class_names_say_what_is_wrong(own_robot):
    assert import_path("pointmass") == "data_gen.pointmass:PointMassEnv"
    assert import_path("dmc:reacher") == "data_gen.dmc:ReacherDmcEnv"
    assert env_class(own_robot).__name__ == "OneLinkArmEnv"
    for name, expected in [
        ("no_such_package.arm:Arm", "cannot import module 'no_such_package.arm'"),
        ("my_robots.one_link_arm:Missing", "has no 'Missing'"),
        ("my_robots.one_link_arm:MJCF", "'MJCF' is not a subclass of data_gen.mujoco_env.MujocoEnv"),
        ("dmc:cheetah", "unknown dm_control domain 'cheetah'"),
        ("my robots:Arm", "unknown env 'my robots:Arm'"),
    ]:
        with pytest.raises(UnknownEnvError, match=re.escape(expected)):
            env_class(name)


def test_own_robot_through_generation_training_and_control(own_robot, tmp_path, capsys):
    """The guide's arm: ``python -m data_gen``, a few training steps, and closed-loop control from
    an environment that the checkpoint alone names."""
    from data_gen import load_dataset
    from data_gen.__main__ import main as data_gen_main
    from controllers.episode import quick_control, run_episode
    from eval.common import load_model_and_env
    from controllers.oracle import make_oracle
    from nvae.encoding import torch_threads
    from train import main as train_main

    out = tmp_path / "arm_dataset"
    data_gen_main(["--env", own_robot, "--episodes", "4", "--steps", "6", "--image-size", "16", "--workers", "1",
                   "--out", str(out)])
    episodes, meta = load_dataset(out)
    assert meta["env"] == own_robot and meta["state_names"] == ["angle"] and meta["dt"] == pytest.approx(0.1)
    assert episodes["pixels"].shape == (4, 7, 16, 16, 3) and episodes["state"][:, 1:].std() > 0

    cli = train_main([*tiny_train_args(tmp_path), "--data.env", own_robot, "--eval_episodes", "1"])
    assert "P control         success" in capsys.readouterr().out
    model, env, data_hparams = load_model_and_env(Path(cli.trainer.log_dir) / "checkpoints" / "last.ckpt")
    assert data_hparams["env"] == own_robot and type(env).__name__ == "OneLinkArmEnv" and model.latent_dim == 1

    summary = quick_control(model, env, episodes=1, horizon=5)  # P control from pixels
    assert set(summary) >= {"success_rate", "final_error_median"}
    start, goal = np.radians([-100.0]), np.radians([60.0])
    policy, _ = make_oracle(env, "auto", "p", kp=8.0, ki=0.0, kd=0.0)
    with torch_threads(1):
        run = run_episode(model, env, policy, start, goal, horizon=40)
    assert run["states"].shape == (41, 1) and run["latents"].shape == (41, 1)
    assert abs(run["states"][-1, 0] - goal[0]) < 0.05 * (env.state_high - env.state_low)[0] < abs(start[0] - goal[0])
