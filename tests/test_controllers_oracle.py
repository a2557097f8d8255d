"""controllers.oracle, the true-state controllers, on real MuJoCo: they reach the goals, and PI removes
the gravity offset that P leaves."""

import pytest
from conftest import untrained_model

from data_gen import make_env
from eval.control import run_control


@pytest.mark.parametrize("env_name, kind, horizon", [("pointmass", "state_p", 40),
                                                     ("reacher2", "resolved_motion_rate", 80)])
def test_oracle_reaches_goals(env_name, kind, horizon, tmp_path):
    env = make_env(env_name, image_size=16)
    metrics = run_control(untrained_model(env), env, tmp_path, controller="oracle", episodes=3, horizon=horizon,
                          seed=1, gif=False)
    assert metrics["oracle_kind"] == kind
    assert metrics["success_rate"] == 1.0 and metrics["final_error_median"] < 0.01
    if env_name == "reacher2":
        assert metrics["ee_final_error_median"] < 1e-3  # metres, the fingertip


def test_pi_oracle_reduces_the_gravity_offset_that_p_leaves(tmp_path):
    env = make_env("pointmass_gravity", image_size=16)
    model = untrained_model(env)
    bias = {}
    for terms, ki in (("p", 0.0), ("pi", 2.0)):
        metrics = run_control(model, env, tmp_path / terms, controller="oracle", oracle_terms=terms, ki=ki, episodes=2,
                              horizon=100, seed=0, gif=False)
        bias[terms] = metrics["final_bias"][1]  # y, the axis gravity pulls along
    assert bias["p"] < -0.005  # P settles below the goal, where Kp e balances gravity
    assert abs(bias["pi"]) < 0.5 * abs(bias["p"])
