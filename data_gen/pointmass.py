"""The point mass: a ball pushed around a 0.6 m square by two motors, seen from above.

State (x, y) in metres, actions (fx, fy) in [-1, 1], dt = 0.5 s (25 physics steps of
0.02 s). Physics constants are in ``pointmass.xml``: terminal speed 0.1 m/s, velocity time
constant 0.1 s, so a full action held for one step moves the ball about 4 cm.
"""

from pathlib import Path

import mujoco
import numpy as np
import torch

from data_gen.mujoco_env import MujocoEnv

XML_PATH = Path(__file__).with_name("pointmass.xml")


class PointMassEnv(MujocoEnv):
    """Point mass on two slide joints x, y with limits ±0.3 m.

    Arguments:
        image_size: side of the square image in pixels.
        frame_skip: physics steps of 0.02 s per action; 25 gives dt = 0.5 s.
        seed: seed of the initial-state generator.
        device: torch device of the returned tensors.
    """

    state_names = ("x", "y")
    action_names = ("fx", "fy")
    state_low = np.array([-0.3, -0.3])
    state_high = np.array([0.3, 0.3])
    default_frame_skip = 25

    def __init__(
        self,
        *,
        image_size: int = 64,
        frame_skip: int | None = None,
        seed: int | None = None,
        device: str | torch.device = "cpu",
    ) -> None:
        super().__init__(XML_PATH, image_size=image_size, camera="top",
                         frame_skip=frame_skip, seed=seed, device=device)

    def read_state(self, data: mujoco.MjData) -> np.ndarray:
        """Ball position (x, y) in metres, float64 (2,)."""
        return data.qpos[:2].copy()

    def write_state(self, data: mujoco.MjData, state: np.ndarray) -> None:
        """Put the ball at (x, y) at rest."""
        data.qpos[:2] = state
        data.qvel[:2] = 0.0
