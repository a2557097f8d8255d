"""A fetch-like arm controlled in end-effector coordinates (the study's "fetch").

State (x, y, z, grip): the world position of the site "grip" between the fingertips, in
metres, and the opening between the fingers (0 .. 0.16 m). Actions (x, y, z, grip) in
[-1, 1] command end-effector velocities of up to 0.25 m/s along the world axes and an
opening speed of up to 0.2 m/s; the simulator turns them into joint torques (Cartesian
velocity servos on the site, see ``fetch.xml``), so the inverse kinematics happens in the
simulator as with Gym Fetch's mocap target. dt = 0.1 s (20 physics steps of 0.005 s): a
full action moves the end effector 2.5 cm (4-8% of each side of the workspace) and the
opening 2 cm (12.5% of its range, so that P control with Kp = 8 has a loop gain Kp·δ/R of 1
on the gripper, as on the arms in ``data_gen/reacher.py``). The fingers are long, red and
open up to 16 cm, so that the opening spans several pixels at 64 × 64.

The workspace is the box x 0.3..0.65, y -0.25..0.25, z 0.1..0.4 m above a table, well inside
the arm's reach (0.8 m from the shoulder at (0, 0, 0.5)). Near a face of the box (or of
the opening's range) the action is scaled down so that one step cannot leave it. Initial states are placed at rest by closed-form
inverse kinematics (yaw, then the two-link shoulder-elbow triangle with the elbow up, and
the wrist keeping the gripper vertical).

The state is already in task space, so there is no kinematic chain and no ``ee_pos``.
"""

from pathlib import Path

import mujoco
import numpy as np
import torch

from data_gen.mujoco_env import COARSE_TESSELLATION, MujocoEnv

XML_PATH = Path(__file__).with_name("fetch.xml")
SHOULDER = np.array([0.0, 0.0, 0.5])  # m, world position of the yaw and shoulder joints
LINK = 0.4  # m, upper arm and forearm
HANG = 0.12  # m, from the wrist joint down to the site "grip"
# m/s per unit of action: end-effector speed (gear 4 in fetch.xml), opening speed (2 x gear 10)
SPEED = np.array([0.25, 0.25, 0.25, 0.2])


class FetchEnv(MujocoEnv):
    """End-effector position and gripper opening of a yaw-pitch-pitch arm with a gripper.

    Arguments:
        image_size: side of the square image in pixels.
        frame_skip: physics steps of 0.005 s per action; 20 gives dt = 0.1 s.
        seed: seed of the initial-state generator.
        device: torch device of the returned tensors.
    """

    state_names = ("x", "y", "z", "grip")
    action_names = ("x", "y", "z", "grip")
    tessellation = COARSE_TESSELLATION
    state_low = np.array([0.3, -0.25, 0.1, 0.0])
    state_high = np.array([0.65, 0.25, 0.4, 0.16])
    default_frame_skip = 20

    def __init__(
        self,
        *,
        image_size: int = 64,
        frame_skip: int | None = None,
        seed: int | None = None,
        device: str | torch.device = "cpu",
    ) -> None:
        super().__init__(xml=self._mjcf(), image_size=image_size, camera="front",
                         frame_skip=frame_skip, seed=seed, device=device)
        model = self._model
        self._grip = model.site("grip").id
        joints = ("yaw", "shoulder", "elbow", "wrist", "left_finger", "right_finger")
        self._qpos_adr = {name: model.jnt_qposadr[model.joint(name).id] for name in joints
                          if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) >= 0}

    @classmethod
    def _mjcf(cls) -> str:
        """The MJCF model: ``fetch.xml``."""
        return XML_PATH.read_text()

    def read_state(self, data: mujoco.MjData) -> np.ndarray:
        """Site "grip" position (x, y, z) and finger opening, float64 (4,)."""
        opening = 2.0 * data.qpos[self._qpos_adr["left_finger"]]
        return np.append(data.site_xpos[self._grip], opening)

    def write_state(self, data: mujoco.MjData, state: np.ndarray) -> None:
        """Place the gripper at (x, y, z) pointing down, fingers at the opening, at rest."""
        wrist = np.asarray(state[:3]) + np.array([0.0, 0.0, HANG]) - SHOULDER
        yaw = np.arctan2(wrist[1], wrist[0])
        reach, height = np.hypot(wrist[0], wrist[1]), wrist[2]
        cos_elbow = (reach ** 2 + height ** 2 - 2 * LINK ** 2) / (2 * LINK ** 2)
        elbow = -np.arccos(np.clip(cos_elbow, -1.0, 1.0))  # negative: elbow up
        shoulder = np.arctan2(height, reach) + np.arctan2(-np.sin(elbow), 1 + np.cos(elbow))
        angles = {"yaw": yaw, "shoulder": shoulder, "elbow": elbow, "wrist": -(shoulder + elbow)}
        if len(state) > 3:  # the opening, where the gripper moves
            angles.update(left_finger=state[3] / 2, right_finger=state[3] / 2)
        for name, angle in angles.items():
            data.qpos[self._qpos_adr[name]] = angle
        data.qvel[:] = 0.0

    def advance(self, action: np.ndarray) -> None:
        """Hold ``action``, scaled down near the faces of the state box, for ``frame_skip``
        physics steps (the fingers' soft joint limits alone would let them press 1 cm in)."""
        room = (np.stack([self.state_low, self.state_high]) - self.read_state(self._data))
        room /= SPEED[:len(self.action_names)] * self.dt  # the actions that would reach each face in one step
        self._data.ctrl[:] = np.clip(action, room[0], room[1])  # MuJoCo clamps to [-1, 1]
        mujoco.mj_step(self._model, self._data, nstep=self._frame_skip)


class FetchReachEnv(FetchEnv):
    """fetch with its gripper held closed: state and actions (x, y, z) only, the same arm, camera,
    workspace and servos. The opening is the axis that no camera tried shows at 64 px
    (``results/camera_search``), so this is fetch's reaching task alone: P control on x, y, z."""

    state_names = ("x", "y", "z")
    action_names = ("x", "y", "z")
    state_low = FetchEnv.state_low[:3]
    state_high = FetchEnv.state_high[:3]
    cameras_of = "fetch"  # the same arm, seen by fetch's named cameras

    @classmethod
    def _mjcf(cls) -> str:
        """``fetch.xml`` without the gripper's actuator and with the finger joints welded shut."""
        spec = mujoco.MjSpec.from_file(str(XML_PATH))
        spec.delete(spec.actuator("grip"))
        spec.delete(spec.equality("fingers"))
        for name in ("left_finger", "right_finger"):
            spec.delete(spec.joint(name))
        return spec.to_xml()

    def read_state(self, data: mujoco.MjData) -> np.ndarray:
        """Site "grip" position (x, y, z), float64 (3,)."""
        return data.site_xpos[self._grip].copy()
