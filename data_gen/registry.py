"""Environments by name: the built-in robots, dm_control suite domains and your own classes.

``--data.env`` (``python -m data_gen --env``) takes three forms of name:

* a built-in name, a key of ``ENVS`` (``pointmass``, ``reacher2``, ...);
* ``dmc:DOMAIN``, a dm_control suite domain of ``DMC_DOMAINS`` (``dmc:point_mass``,
  ``dmc:reacher``), built from the domain's own MJCF (``data_gen.dmc``);
* ``package.module:Class``, any subclass of ``data_gen.mujoco_env.MujocoEnv`` that Python can
  import (its directory on ``sys.path``, e.g. through ``PYTHONPATH``), see ``docs/own_robot.md``.

Every name stands for a ``"module:Class"`` string that is imported on first use, so importing
this module is cheap (no MuJoCo, torch or torchrl) and the CLI can check its arguments before
the heavy imports. The name itself is what datasets (``meta.json``'s ``env``) and checkpoints
(the DataModule's ``env`` hyper-parameter) record, so an evaluation rebuilds the environment
from the checkpoint alone (a user's module must be importable there too).
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import TYPE_CHECKING

from nvae.errors import UserError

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

DMC_PREFIX = "dmc:"
ENV_CONFIGS = Path(__file__).resolve().parents[1] / "configs" / "envs"  # per-environment settings
DMC_DOMAINS: dict[str, str] = {
    "point_mass": "data_gen.dmc:PointMassDmcEnv",
    "reacher": "data_gen.dmc:ReacherDmcEnv",
}

NAME_FORMS = (f"a built-in name ({', '.join(sorted(ENVS))}), "
              f"{DMC_PREFIX}DOMAIN for a dm_control suite domain "
              f"({', '.join(DMC_PREFIX + domain for domain in sorted(DMC_DOMAINS))}), "
              "or package.module:Class for your own MujocoEnv subclass")


class UnknownEnvError(UserError, ValueError):
    """An environment name that names no environment (a :class:`nvae.errors.UserError`, so
    entry points report it on one line)."""


def import_path(name: str) -> str:
    """The ``"module:Class"`` string that the environment name ``name`` stands for.

    Checks the form of the name only; nothing is imported.

    Raises:
        UnknownEnvError: ``name`` is none of the three forms (the message lists them), or an
        unknown dm_control domain.
    """
    if name in ENVS:
        return ENVS[name]
    if name.startswith(DMC_PREFIX):
        domain = name[len(DMC_PREFIX):]
        if domain not in DMC_DOMAINS:
            raise UnknownEnvError(f"unknown dm_control domain {domain!r} in env {name!r}; available: "
                                  f"{', '.join(DMC_PREFIX + d for d in sorted(DMC_DOMAINS))} "
                                  "(a new domain is a subclass of data_gen.dmc.DmcEnv)")
        return DMC_DOMAINS[domain]
    module, colon, cls = name.partition(":")
    if colon and all(part.isidentifier() for part in module.split(".")) and cls.isidentifier():
        return name
    raise UnknownEnvError(f"unknown env {name!r}; valid names: {NAME_FORMS}")


def env_class(name: str) -> type[MujocoEnv]:
    """The environment class that ``name`` names (see the module docstring).

    Arguments:
        name: a built-in name, ``dmc:DOMAIN`` or ``package.module:Class``.

    Returns:
        the class, imported on first use.

    Raises:
        UnknownEnvError: ``name`` names no environment: an unknown name, a module that cannot
        be imported, a class that is missing or not a ``MujocoEnv`` subclass.
    """
    module_name, _, class_name = import_path(name).partition(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as error:
        if error.name is None or not (module_name + ".").startswith(error.name + "."):
            raise  # the module exists but imports something missing: its own traceback says what
        raise UnknownEnvError(f"env {name!r}: cannot import module {module_name!r} ({error}); "
                              "is its directory on PYTHONPATH?") from None
    cls = getattr(module, class_name, None)
    if cls is None:
        raise UnknownEnvError(f"env {name!r}: module {module_name!r} has no {class_name!r}")
    from data_gen.mujoco_env import MujocoEnv  # heavy (torchrl): only once a class is found

    if not (isinstance(cls, type) and issubclass(cls, MujocoEnv)):
        raise UnknownEnvError(f"env {name!r}: {class_name!r} is not a subclass of data_gen.mujoco_env.MujocoEnv")
    return cls


def camera_source(env: MujocoEnv, name: str) -> str:
    """The environment whose camera file (``data_gen.cameras.camera_file``) holds the named
    cameras of ``env``, built from ``name``: the one its class's ``cameras_of`` names (the same
    arm seen by another robot's cameras), else ``name`` itself."""
    return env.cameras_of or name


def make_env(name: str, camera: str | None = None, **kwargs) -> MujocoEnv:
    """Construct the environment that ``name`` names.

    Arguments:
        name: a built-in name, ``dmc:DOMAIN`` or ``package.module:Class``.
        camera: the camera that renders observations: a camera of the environment's MJCF or a
            pose of its camera file (``data_gen.cameras``; that of the environment its class's
            ``cameras_of`` names, where it names one); None: the environment's own.
        **kwargs: constructor arguments (e.g. ``image_size``, ``seed``).

    Returns:
        a new environment.

    Raises:
        UnknownEnvError: ``name`` names no environment (see :func:`env_class`).
        UserError: ``camera`` names no camera of the environment (the message lists them).
    """
    env = env_class(name)(**kwargs)
    if camera is not None:
        from data_gen.cameras import camera_file, load_cameras

        cameras = camera_source(env, name)
        try:
            env.set_camera(camera, load_cameras(cameras), str(camera_file(cameras)))
        except Exception:
            env.close()
            raise
    return env


def file_name(name: str) -> str:
    """``name`` as part of a file or directory name: ``dmc:point_mass`` -> ``dmc_point_mass``,
    ``my_robots.arm:ArmEnv`` -> ``my_robots.arm_ArmEnv``; built-in names are unchanged."""
    return name.replace(":", "_")


def env_configs(env: str | None) -> list[Path]:
    """The settings files of an environment, in the order they are read: the shared base its
    class names (``config_base``: ``configs/envs/base/NAME.yaml``, e.g. one file for every
    Panda), then its own, ``configs/envs/NAME.yaml`` for a built-in name or
    ``configs/envs/dmc_DOMAIN.yaml`` for ``dmc:DOMAIN``. A ``package.module:Class`` has no file of
    its own (pass yours with ``--config``); an environment that cannot be resolved has none (the
    CLI reports it), and a file that does not exist is left out."""
    if env is None:
        return []
    base = None
    if not env.startswith(DMC_PREFIX):  # dm_control's tasks share no base (and need not import here)
        try:
            base = env_class(env).config_base
        except Exception:  # an unknown or unimportable name: the CLI's own error says why
            return []
    paths = [ENV_CONFIGS / "base" / f"{base}.yaml"] if base else []
    if env in ENVS or env.startswith(DMC_PREFIX):
        paths.append(ENV_CONFIGS / f"{file_name(env)}.yaml")
    return [path for path in paths if path.is_file()]


def merged(base: dict, override: dict) -> dict:
    """``base`` with ``override``'s values in its place, nested mappings merged key by key (as a
    later ``--config`` file overrides an earlier one)."""
    out = dict(base)
    for key, value in override.items():
        out[key] = merged(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def env_settings(env: str | None) -> dict | None:
    """The settings of the environment's files (:func:`env_configs`), parsed and merged in their
    order, so that editing a comment changes nothing; None where it has none."""
    import yaml

    paths = env_configs(env)
    if not paths:
        return None
    settings: dict = {}
    for path in paths:
        settings = merged(settings, yaml.safe_load(path.read_text()) or {})
    return settings
