"""Environments by name, as lazily imported ``"module:Class"`` strings.

Importing this module is cheap (no MuJoCo, torch or torchrl), so the CLI can check its
arguments before the heavy imports.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from data_gen.mujoco_env import MujocoEnv

ENVS: dict[str, str] = {
    "pointmass": "data_gen.pointmass:PointMassEnv",
    "pointmass_gravity": "data_gen.pointmass_gravity:PointMassGravityEnv",
    "reacher2": "data_gen.reacher:Reacher2Env",
    "reacher3": "data_gen.reacher:Reacher3Env",
    "double_reacher": "data_gen.reacher:DoubleReacherEnv",
    "panda": "data_gen.panda:PandaEnv",
    "panda_planar2": "data_gen.panda:PandaPlanar2Env",
    "panda_base3": "data_gen.panda:PandaBase3Env",
    "panda_base45": "data_gen.panda:PandaBase45Env",
    "panda_base_elbow": "data_gen.panda:PandaBaseElbowEnv",
    "fetch": "data_gen.fetch:FetchEnv",
}


def env_class(name: str) -> type[MujocoEnv]:
    """The environment class registered under ``name``.

    Arguments:
        name: a key of ``ENVS``.

    Returns:
        the class, imported on first use.

    Raises:
        ValueError: ``name`` is not registered (the message lists the valid names).
    """
    if name not in ENVS:
        raise ValueError(f"unknown env {name!r}; valid names: {', '.join(sorted(ENVS))}")
    module, cls = ENVS[name].split(":")
    return getattr(importlib.import_module(module), cls)


def make_env(name: str, **kwargs) -> MujocoEnv:
    """Construct the environment registered under ``name``.

    Arguments:
        name: a key of ``ENVS``.
        **kwargs: constructor arguments (e.g. ``image_size``, ``seed``).

    Returns:
        a new environment.

    Raises:
        ValueError: ``name`` is not registered (the message lists the valid names).
    """
    return env_class(name)(**kwargs)
