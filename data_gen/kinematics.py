"""Batched forward kinematics and Jacobians of the articulated environments.

A pytorch-kinematics chain is built from the environment's own MJCF text (``env.mjcf``), one
serial chain per end-effector site (``env.end_effectors``), so task-space positions come from
the same model the simulator runs. Joint angles are the environment's state, in its order;
a chain uses the state joints on its path from the world to its site (the double reacher's
two chains use two angles each, the other three columns of its Jacobian are zero).

The point mass has no chain (its ball sits on two slide joints of one body, which
pytorch-kinematics refuses) and neither does fetch (its state already is the end effector).
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING

import numpy as np
import pytorch_kinematics as pk
import pytorch_kinematics.mjcf as pk_mjcf
import torch

if TYPE_CHECKING:
    from data_gen.articulated import ArticulatedEnv

# pytorch-kinematics 0.10 keys its joint-type map by mujoco.mjtJoint members, but under
# mujoco 4.x ``joint.type[0]`` is an np.int32 that does not hash like them (KeyError:
# np.int32(3)). Keyed by int, the lookup works for both.
pk_mjcf.JOINT_TYPE_MAP = {int(k): v for k, v in pk_mjcf.JOINT_TYPE_MAP.items()}

DTYPE = torch.float64  # float32 chains drift by ~1e-6 m over seven links


def kinematic_chains(env: ArticulatedEnv) -> tuple[pk.SerialChain, ...]:
    """One serial chain per end effector of ``env``, world to site, in float64.

    Arguments:
        env: an articulated environment (with ``mjcf`` and ``end_effectors``).

    Returns:
        chains in the order of ``env.end_effectors`` (cached per MJCF text).
    """
    return _chains(env.mjcf, tuple(env.end_effectors))


def forward_kinematics(env: ArticulatedEnv, q: torch.Tensor) -> torch.Tensor:
    """World positions of the end effectors at joint angles ``q``.

    Arguments:
        env: an articulated environment.
        q: joint angles (B, S) in the order of ``env.state_names``.

    Returns:
        (B, 3 E) in ``q``'s dtype: x, y, z of each of the E end-effector sites in turn.
    """
    q64 = q.to(DTYPE)
    positions = [chain.forward_kinematics(q64[:, cols]).get_matrix()[:, :3, 3]
                 for chain, cols in _chains_and_columns(env)]
    return torch.cat(positions, dim=-1).to(q.dtype)


def end_effector_positions(env, states: np.ndarray) -> np.ndarray | None:
    """World positions of the end effectors at joint states, by :func:`forward_kinematics`.

    Arguments:
        env: any environment.
        states: (..., S) joint angles in the order of ``env.state_names``.

    Returns:
        (..., 3 E) float64, or None for an environment without a kinematic chain (point mass,
        fetch: no ``end_effectors``).
    """
    if not getattr(env, "end_effectors", ()):
        return None
    states = np.asarray(states)
    q = torch.as_tensor(states.reshape(-1, states.shape[-1]), dtype=DTYPE)
    return forward_kinematics(env, q).numpy().reshape(*states.shape[:-1], -1)


def jacobian(env: ArticulatedEnv, q: torch.Tensor) -> torch.Tensor:
    """Positional Jacobian d ee_pos / d q of the end effectors at joint angles ``q``.

    Arguments:
        env: an articulated environment.
        q: joint angles (B, S) in the order of ``env.state_names``.

    Returns:
        (B, 3 E, S) in ``q``'s dtype; rows as in :func:`forward_kinematics`.
    """
    q64 = q.to(DTYPE)
    out = q64.new_zeros(q.shape[0], 3 * len(env.end_effectors), q.shape[1])
    for e, (chain, cols) in enumerate(_chains_and_columns(env)):
        out[:, 3 * e:3 * e + 3, cols] = chain.jacobian(q64[:, cols])[:, :3]
    return out.to(q.dtype)


@functools.lru_cache(maxsize=32)
def _chains(mjcf: str, sites: tuple[str, ...]) -> tuple[pk.SerialChain, ...]:
    full = pk.build_chain_from_mjcf(mjcf)
    return tuple(pk.SerialChain(full, site).to(dtype=DTYPE) for site in sites)


def _chains_and_columns(env: ArticulatedEnv) -> list[tuple[pk.SerialChain, list[int]]]:
    """Each chain with the state columns of its joints, in the chain's joint order."""
    index = {name: i for i, name in enumerate(env.state_names)}
    return [(chain, [index[name] for name in chain.get_joint_parameter_names()])
            for chain in kinematic_chains(env)]
