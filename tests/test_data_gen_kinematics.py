"""data_gen.kinematics: forward kinematics and Jacobians of every arm agree with MuJoCo's."""

import mujoco
import numpy as np
import pytest
import torch
from conftest import ARTICULATED

from data_gen import make_env


@pytest.mark.parametrize("name", ARTICULATED)
def test_kinematics_agree_with_mujoco(name):
    from data_gen.kinematics import forward_kinematics, jacobian

    env = make_env(name, seed=2)
    q = np.stack([env.sample_state() for _ in range(6)]).astype(np.float64)
    ee_pos = forward_kinematics(env, torch.from_numpy(q)).numpy()
    jac = jacobian(env, torch.from_numpy(q)).numpy()
    model, data = env._model, mujoco.MjData(env._model)
    dofs = [model.jnt_dofadr[model.joint(n).id] for n in env.state_names]
    for q_b, ee_b, jac_b in zip(q, ee_pos, jac):
        env.write_state(data, q_b)
        mujoco.mj_forward(model, data)
        sites = [model.site(s).id for s in env.end_effectors]
        np.testing.assert_allclose(ee_b, np.concatenate([data.site_xpos[s] for s in sites]),
                                   atol=1e-5)
        jac_ref = np.zeros((3 * len(sites), model.nv))
        for e, s in enumerate(sites):
            mujoco.mj_jacSite(model, data, jac_ref[3 * e:3 * e + 3], None, s)
        np.testing.assert_allclose(jac_b, jac_ref[:, dofs], atol=1e-5)
    env.close()
