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
