"""Planar reachers seen from above: two links, three links, and two two-link arms on one pivot.

All share physics steps of 0.01 s, torque motors with actions in [-1, 1], damping-dominated
joints (terminal speed 1 rad/s, velocity time constant about 0.013 s), no gravity and a
straight-down camera "top" that keeps the whole arm in view. State: joint angles in radians.
Limits and physics constants are documented in the MJCF files.

How Δt is chosen. With the joints' speed proportional to the action, a step moves joint i by
u_i·δ_i, δ_i the full-action step, and P control from pixels with gain Kp per latent width
(about the joint's range R_i) shrinks the error e_i per step by the factor 1 − Kp·δ_i/R_i: it
converges without overshoot for Kp·δ_i/R_i ≤ 1, oscillates while it decays below 2, and not at
all beyond. With the paper's Kp = 8, that bounds a full-action step by an eighth of each joint's
range. From below, the latent needs motion to learn from: the point mass moves 7% of its box per
step, and reacher2 at Δt = 0.1 s moved 1.8% of its shoulder's range (about 1 px at the
fingertip), too little to learn its elbow from (docs/notes/2026-12-lab-notebook.md, "reacher2").
The Newtonian prior's initial velocity decay per step, 1 − Δt·d, is set to 0.5 (the point
mass's and reacher2's) by the damping d of ``configs/envs``.

* reacher2: 0.5 s (50 physics steps): 0.5 rad per full-torque step, 9% of the shoulder's 320°
  and 18% of the elbow's 160° (Kp·δ/R = 1.4 on the elbow: P overshoots, then settles), decay 0.5
  at d = 1/s. What P control from pixels reaches with it: results/reacher2_seeds/results.md.
* reacher3: 0.25 s: 0.25 rad, 13% of the elbow's and the wrist's 110° and 4.5% of the shoulder's
  (at 0.5 s, Kp·δ/R = 2.1 on the elbow and the wrist: P cannot converge there).
* double reacher: 0.2 s: 0.2 rad, 13% of the shoulder's 90° and 10% of the elbow's 120°.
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

    Arguments: as :class:`Reacher2Env`, but the default ``frame_skip`` is 25 (dt = 0.25 s; see the
    module docstring).
    """

    xml_name = "reacher3.xml"
    default_frame_skip = 25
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

    Arguments: as :class:`Reacher2Env`, but the default ``frame_skip`` is 20 (dt = 0.2 s; see the
    module docstring).
    """

    xml_name = "double_reacher.xml"
    default_frame_skip = 20
    state_names = ("a_shoulder", "a_elbow", "b_shoulder", "b_elbow")
    action_names = ("a_shoulder", "a_elbow", "b_shoulder", "b_elbow")
    state_low = np.radians([15.0, 0.0, 15.0, 0.0])
    state_high = np.radians([105.0, 120.0, 105.0, 120.0])
    end_effectors = ("a_fingertip", "b_fingertip")
