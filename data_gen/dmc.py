"""dm_control suite domains as environments: ``--data.env dmc:DOMAIN``.

The model is the domain's own MJCF with its shared assets (``./common/skybox.xml``,
``visual.xml``, ``materials.xml``), exactly as the dm_control package ships them
(``dm_control.suite.DOMAIN.get_model_and_assets()``), compiled by MuJoCo from the text. Only
those files are taken from dm_control; its Python physics, tasks and rewards are not used, so
data generation, training and control run as for the built-in robots. On top of the shipped
model, each domain here

* renders with the cheap settings of every environment (``data_gen.mujoco_env``: no shadows,
  no multisampling, an offscreen buffer of the image size; the reacher's capsules with the
  arms' coarse tessellation);
* hides the task's target marker (geom ``target``): dm_control's tasks move it to a random goal
  at every episode, here the goal is an image, and left at its default place, the arena's
  centre, it would be a fixed disc over the point mass's centre and the reacher's shoulder;
* gives every joint that the MJCF leaves unlimited the limits of the class, imposed in the
  simulator, so that the state stays in its box (the reacher's shoulder: ±160°, the study's);
* holds each action for ``frame_skip`` physics steps of the MJCF's 0.02 s (dm_control's tasks
  act every 0.02 s; here Δt is that of the corresponding built-in robot).

The state is the domain's joint positions, in the MJCF's joint order; the actions are its
actuators, in their order, each with ``ctrlrange="-1 1"`` as the MJCF ships them (checked).

Camera: ``fixed``, the domains' own, 0.75 m straight above the arena's centre, fovy 45°: it
sees the 0.6 m arena, its walls and a little beyond, x to the right and y up in the image. The
floor is dm_control's ``grid`` texture and its skybox shows at the image's edges, beyond the floor.

Domains (``data_gen.registry.DMC_DOMAINS``):

* ``dmc:point_mass``: state (root_x, root_y) in metres within the MJCF's ±0.29 m; actions
  (t1, t2), the x and y tendon motors; Δt = 0.5 s (25 physics steps).
* ``dmc:reacher``: state (shoulder, wrist) in radians, the shoulder within ±160° (imposed: the
  MJCF leaves it unlimited), the wrist within the MJCF's ±160°; actions (shoulder, wrist)
  torques; Δt = 0.1 s (5 physics steps).

Against the built-in point mass: a ball of radius 1 cm (ours 4 cm), about 2 pixels across at 64 ×
64; mass 0.3 kg, damping 1 N s/m and gear 0.1 N (ours 0.1 kg, the same damping and gear): the
same terminal speed of 0.1 m/s with a velocity time constant of 0.3 s (ours 0.1 s), so a full
action held for 0.5 s moves it 2.6 cm (ours 4 cm); a dark textured floor, walls and a skybox
(ours a plain light square); the camera 0.75 m up (ours 0.9 m). The reacher is far less damped
(joint damping 0.01 N m s, gear 0.05 N m: a full torque drives the shoulder towards 5 rad/s
within about half a second) than the damping-dominated built-in reachers (1 rad/s within a step).

A new domain is a subclass of :class:`DmcEnv` that names it, its joints, actuators, limits and
Δt, registered in ``data_gen.registry.DMC_DOMAINS``. dm_control is an optional dependency
(``pip install "nvae[dmc]"``).
"""

import functools
import importlib

import mujoco
import numpy as np
import torch

from data_gen.mujoco_env import COARSE_TESSELLATION, MujocoEnv, state_joint_addresses
from data_gen.registry import UnknownEnvError


@functools.lru_cache(maxsize=None)
def domain_model(domain: str) -> tuple[str, dict[str, bytes]]:
    """The MJCF text of a dm_control suite domain and the assets it includes, as the installed
    dm_control ships them (``dm_control.suite.<domain>.get_model_and_assets()``).

    Raises:
        UnknownEnvError: dm_control is not installed, or has no such domain.
    """
    try:
        module = importlib.import_module(f"dm_control.suite.{domain}")
    except ModuleNotFoundError as error:
        what = "dm_control is not installed" if error.name in ("dm_control", "dm_control.suite") else str(error)
        raise UnknownEnvError(f"env 'dmc:{domain}': {what}; install it with: pip install \"nvae[dmc]\" "
                              "(dm_control==1.0.52)") from None
    xml, assets = module.get_model_and_assets()
    return xml.decode() if isinstance(xml, bytes) else xml, dict(assets)


class DmcEnv(MujocoEnv):
    """A dm_control suite domain's own MJCF, seen by its ``fixed`` camera (see the module doc).

    Subclasses set ``domain`` (the suite module's name), ``state_names`` (every joint of the
    MJCF, in state order), ``action_names`` (its actuators, in order), ``state_low`` and
    ``state_high`` (the MJCF's ranges where it limits a joint, else the limits to impose) and
    ``default_frame_skip``.

    Arguments:
        image_size: side of the square image in pixels.
        frame_skip: physics steps of the MJCF's timestep per action (default: the class's).
        seed: seed of the initial-state generator.
        device: torch device of the returned tensors.

    Raises:
        UnknownEnvError: dm_control is missing.
        ValueError: the MJCF's joints, actuators or joint ranges differ from the class's.
    """

    domain: str
    #: geoms made invisible: the task's target marker (see the module doc)
    hidden_geoms: tuple[str, ...] = ("target",)

    def __init__(
        self,
        *,
        image_size: int = 64,
        frame_skip: int | None = None,
        seed: int | None = None,
        device: str | torch.device = "cpu",
    ) -> None:
        xml, assets = domain_model(self.domain)
        super().__init__(xml=xml, assets=assets, image_size=image_size, camera="fixed",
                         frame_skip=frame_skip,
                         seed=seed, device=device)
        model, owner = self._model, f"{type(self).__name__} (dmc:{self.domain})"
        actuators = tuple(model.actuator(i).name for i in range(model.nu))
        if model.njnt != len(self.state_names) or actuators != tuple(self.action_names):
            raise ValueError(f"{owner}: the MJCF has {model.njnt} joints and actuators {actuators}, expected "
                             f"{len(self.state_names)} joints and {tuple(self.action_names)}")
        for name, low, high in zip(self.state_names, self.state_low, self.state_high):
            joint = model.joint(name)
            if not model.jnt_limited[joint.id]:
                model.jnt_limited[joint.id] = 1
                model.jnt_range[joint.id] = (low, high)
        self._qpos_adr = state_joint_addresses(model, self.state_names, self.state_low, self.state_high, owner)
        for name in self.hidden_geoms:
            model.geom_rgba[model.geom(name).id, 3] = 0.0

    def read_state(self, data: mujoco.MjData) -> np.ndarray:
        """The joint positions, float64 (S,)."""
        return data.qpos[self._qpos_adr].copy()

    def write_state(self, data: mujoco.MjData, state: np.ndarray) -> None:
        """Set the joint positions, every joint at rest."""
        data.qpos[self._qpos_adr] = state
        data.qvel[:] = 0.0


class PointMassDmcEnv(DmcEnv):
    """dm_control's ``point_mass``: a 1 cm ball on two slide joints within ±0.29 m, pushed by two
    tendon motors; Δt = 0.5 s (25 steps of 0.02 s), as the built-in point mass.

    Arguments: as :class:`DmcEnv`.
    """

    domain = "point_mass"
    state_names = ("root_x", "root_y")
    action_names = ("t1", "t2")
    state_low = np.array([-0.29, -0.29])
    state_high = np.array([0.29, 0.29])
    default_frame_skip = 25


class ReacherDmcEnv(DmcEnv):
    """dm_control's ``reacher``: two links of 12 cm with torque motors; the shoulder, unlimited in
    the MJCF, limited here to ±160° (the study's), the wrist ±160° as in the MJCF; Δt = 0.1 s (5
    steps of 0.02 s), as the built-in reachers.

    Arguments: as :class:`DmcEnv`.
    """

    domain = "reacher"
    state_names = ("shoulder", "wrist")
    action_names = ("shoulder", "wrist")
    state_low = np.radians([-160.0, -160.0])
    state_high = np.radians([160.0, 160.0])
    state_unit = "rad"
    tessellation = COARSE_TESSELLATION
    default_frame_skip = 5
