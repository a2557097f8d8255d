"""Planar reachers seen from above: two links, three links, and two two-link arms on one pivot.

All share dt = 0.1 s (10 physics steps of 0.01 s), torque motors with actions in [-1, 1],
damping-dominated joints (terminal speed 1 rad/s, about 5.7 deg per full-torque step), no
gravity and a straight-down camera "top" that keeps the whole arm in view. State: joint
angles in radians. Limits and physics constants are documented in the MJCF files.
"""

from pathlib import Path

import numpy as np
import torch

from data_gen.articulated import ArticulatedEnv

HERE = Path(__file__).parent


class _PlanarReacher(ArticulatedEnv):
    """A reacher MJCF file next to this module, 10 substeps of 0.01 s per action."""

    xml_name: str

    def __init__(
        self,
        *,
        image_size: int = 64,
        frame_skip: int = 10,
        seed: int | None = None,
        device: str | torch.device = "cpu",
    ) -> None:
        super().__init__((HERE / self.xml_name).read_text(), image_size=image_size,
                         camera="top", frame_skip=frame_skip, seed=seed, device=device)


class Reacher2Env(_PlanarReacher):
    """Two-link reacher: shoulder within +-160 deg, elbow bending one way, 0..160 deg.

    Arguments:
        image_size: side of the square image in pixels.
        frame_skip: physics steps of 0.01 s per action; 10 gives dt = 0.1 s.
        seed: seed of the initial-state generator.
        device: torch device of the returned tensors.
    """

    xml_name = "reacher2.xml"
    state_names = ("shoulder", "elbow")
    action_names = ("shoulder", "elbow")
    state_low = np.radians([-160.0, 0.0])
    state_high = np.radians([160.0, 160.0])
    end_effectors = ("fingertip",)


class Reacher3Env(_PlanarReacher):
    """Three identical links: shoulder +-160 deg, elbow and wrist 0..110 deg (never folds).

    Arguments: as :class:`Reacher2Env`.
    """

    xml_name = "reacher3.xml"
    state_names = ("shoulder", "elbow", "wrist")
    action_names = ("shoulder", "elbow", "wrist")
    state_low = np.radians([-160.0, 0.0, 0.0])
    state_high = np.radians([160.0, 110.0, 110.0])
    end_effectors = ("fingertip",)


class DoubleReacherEnv(_PlanarReacher):
    """Two two-link reachers on one pivot, arm a in the upper half of the image, arm b in the
    lower half; each: shoulder 15..105 deg, elbow 0..120 deg in its own frame (b is a turned
    by 180 deg). State (a_shoulder, a_elbow, b_shoulder, b_elbow); ``ee_pos`` holds the two
    fingertips, a then b.

    Arguments: as :class:`Reacher2Env`.
    """

    xml_name = "double_reacher.xml"
    state_names = ("a_shoulder", "a_elbow", "b_shoulder", "b_elbow")
    action_names = ("a_shoulder", "a_elbow", "b_shoulder", "b_elbow")
    state_low = np.radians([15.0, 0.0, 15.0, 0.0])
    state_high = np.radians([105.0, 120.0, 105.0, 120.0])
    end_effectors = ("a_fingertip", "b_fingertip")
