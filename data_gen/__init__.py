"""MuJoCo environments, the random action scheme and the on-disk sequence datasets.

``make_env`` picks an environment by name (a built-in one of ``ENVS``, ``dmc:DOMAIN`` or
``package.module:Class``, see ``data_gen.registry``); ``generate_dataset``
(``data_gen.recording``) / ``load_dataset`` write and read the format documented in
``data_gen.dataset``; ``SequenceDataModule`` serves training windows from it. Everything but
the registry is imported on first use, so the CLI answers bad arguments at once and rendering
workers never import Lightning.
"""

import importlib
import os
import sys
import warnings

if "mujoco" in sys.modules and "MUJOCO_GL" not in os.environ:
    warnings.warn("mujoco was imported before data_gen without MUJOCO_GL set, so rendering "
                  "will not use EGL; import data_gen first (torchrl.envs imports mujoco) or "
                  "export MUJOCO_GL=egl", stacklevel=2)
os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; must precede `import mujoco`
# Software (Mesa llvmpipe) rendering of 64x64 frames is fastest single-threaded (~2x); one
# process per core is how we parallelise. No effect on hardware GL.
os.environ.setdefault("LP_NUM_THREADS", "0")

from data_gen.registry import ENVS, make_env  # noqa: E402  (cheap: imports nothing heavy)

_LAZY = {
    "MujocoEnv": "data_gen.mujoco_env",
    "SequenceDataModule": "data_gen.datamodule",
    "generate_dataset": "data_gen.recording",
    "load_dataset": "data_gen.dataset",
    "dataset_name": "data_gen.dataset",
}

__all__ = ["ENVS", "make_env", *_LAZY]


def __getattr__(name: str):
    """Import the lazily exported names on first access (PEP 562)."""
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'data_gen' has no attribute {name!r}")
