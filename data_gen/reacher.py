"""Planar reachers seen from above: two links, three links, and two two-link arms on one pivot.

All share physics steps of 0.01 s, torque motors with actions in [-1, 1], damping-dominated
joints (terminal speed 1 rad/s, velocity time constant about 0.013 s), no gravity and a
straight-down camera "top" that keeps the whole arm in view. State: joint angles in radians.
Limits and physics constants are documented in the MJCF files.

Δt is 0.5 s (50 physics steps) for the two- and three-link reachers and 0.4 s for the double
reacher. At 0.5 s the reachers are in the regime in which the point mass learns on every seed:
a full-torque step turns a joint by 0.5 rad, 9% of the shoulder's 320° (the ball: 4 cm of its
60 cm), and the Newtonian prior's initial velocity decay per step, 1 − Δt·d = 0.5 with the
default damping d = 1/s, is the point mass's. At 0.1 s a step turns a joint by 0.1 rad (the
fingertip moves about 1 px) and that decay is 0.9, a velocity that lingers ten steps while the
joint's follows the torque within one; there the elbow was lost on every seed tried
(docs/results.md, "reacher2"). The double reacher's joints have a quarter of the range, so a
0.5 s step would turn its shoulder by a third of its 90°; 0.4 s keeps a full-torque step within
a quarter of every joint's range (0.4 rad: 25% of the shoulder's, 19% of the elbow's; reacher2's
elbow: 18%), with a decay of 0.6.
"""

from pathlib import Path

import numpy as np
import torch

from data_gen.articulated import ArticulatedEnv

HERE = Path(__file__).parent


class _PlanarReacher(ArticulatedEnv):
    """A reacher MJCF file next to this module, ``frame_skip`` physics steps of 0.01 s per
    action (the class's ``default_frame_skip`` unless given)."""

    xml_name: str

    def __init__(
        self,
        *,
        image_size: int = 64,
        frame_skip: int | None = None,
        seed: int | None = None,
        device: str | torch.device = "cpu",
    ) -> None:
        super().__init__((HERE / self.xml_name).read_text(), image_size=image_size,
                         camera="top", frame_skip=frame_skip, seed=seed, device=device)


class Reacher2Env(_PlanarReacher):
    """Two-link reacher: shoulder within +-160 deg, elbow bending one way, 0..160 deg.

    Arguments:
        image_size: side of the square image in pixels.
        frame_skip: physics steps of 0.01 s per action; the default 50 gives dt = 0.5 s.
        seed: seed of the initial-state generator.
        device: torch device of the returned tensors.
    """

    xml_name = "reacher2.xml"
    default_frame_skip = 50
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
    default_frame_skip = 50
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

    Arguments: as :class:`Reacher2Env`, but the default ``frame_skip`` is 40 (dt = 0.4 s; see the
    module docstring).
    """

    xml_name = "double_reacher.xml"
    default_frame_skip = 40
    state_names = ("a_shoulder", "a_elbow", "b_shoulder", "b_elbow")
    action_names = ("a_shoulder", "a_elbow", "b_shoulder", "b_elbow")
    state_low = np.radians([15.0, 0.0, 15.0, 0.0])
    state_high = np.radians([105.0, 120.0, 105.0, 120.0])
    end_effectors = ("a_fingertip", "b_fingertip")
