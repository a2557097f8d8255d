"""Articulated robots in joint space: the state is the angles of limited, damped hinge joints.

Each hinge joint named in ``state_names`` is driven by one torque motor (actions in [-1, 1]
scaled by the motor's gear) and damped strongly enough that motion is damping-dominated:
u = 1 held for one step turns its joint a few degrees and barely moves the others. The
hinge ranges in the MJCF are the state box (checked at construction), so ``sample_state``
draws a valid configuration uniformly and the simulator's joint limits keep it there.

``end_effectors`` names the MJCF sites whose world positions are recorded as ``ee_pos``;
``data_gen.kinematics`` builds a pytorch-kinematics chain from the same MJCF text.
"""

import mujoco
import numpy as np
import torch

from data_gen.mujoco_env import COARSE_TESSELLATION, MujocoEnv, state_joint_addresses


class ArticulatedEnv(MujocoEnv):
    """Base class of the joint-space robots (state in radians).

    Subclasses set ``state_names`` (hinge joint names, in state order), ``action_names``
    (one motor per joint, same order), ``state_low``, ``state_high`` (radians, equal to the
    MJCF hinge ranges) and ``end_effectors`` (MJCF site names).

    Arguments:
        mjcf: the MJCF model as text (kept as ``self.mjcf`` for the kinematic chain).
        image_size: side of the square image in pixels.
        camera: name of the MJCF camera that renders observations.
        frame_skip: physics steps per action (None: the class's ``default_frame_skip``).
        seed: seed of the initial-state generator.
        device: torch device of the returned tensors.

    Raises:
        ValueError: the state box differs from the MJCF hinge ranges, or a joint or site is
        missing.

    Links render with ``COARSE_TESSELLATION`` (see ``data_gen.mujoco_env``).
    """

    end_effectors: tuple[str, ...]
    state_unit = "rad"
    tessellation = COARSE_TESSELLATION

    def __init__(
        self,
        mjcf: str,
        *,
        image_size: int = 64,
        camera: str = "top",
        frame_skip: int | None = None,
        seed: int | None = None,
        device: str | torch.device = "cpu",
    ) -> None:
        super().__init__(xml=mjcf, image_size=image_size, camera=camera, frame_skip=frame_skip,
                         seed=seed, device=device)
        self.mjcf = mjcf
        self._qpos_adr = self._check_joints()
        for site in self.end_effectors:
            self._model.site(site)  # KeyError if missing

    def read_state(self, data: mujoco.MjData) -> np.ndarray:
        """Joint angles in radians, float64 (S,)."""
        return data.qpos[self._qpos_adr].copy()

    def write_state(self, data: mujoco.MjData, state: np.ndarray) -> None:
        """Set the joint angles, every joint at rest."""
        data.qpos[self._qpos_adr] = state
        data.qvel[:] = 0.0

    def _check_joints(self) -> np.ndarray:
        """qpos addresses of the state joints, after checking the state box against the MJCF."""
        if self._model.njnt != len(self.state_names):
            raise ValueError(f"{type(self).__name__}: the MJCF has {self._model.njnt} joints, "
                             f"expected {len(self.state_names)}")
        return state_joint_addresses(self._model, self.state_names, self.state_low, self.state_high,
                                     type(self).__name__)
