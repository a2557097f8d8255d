"""A torchrl environment around an MJCF robot, observed by one fixed camera.

Subclasses name their state and actions, give the box of valid states, and say how to read
the true state from ``MjData`` and how to place the robot at a state at rest. This base does
the rest: specs, reset to a given or sampled state, action repeat, and rendering.

Keys (one environment, no batch dimension):
    pixels  uint8   (H, W, 3)  the camera image after the reset or step
    state   float32 (S,)       the true state read from the simulator
    action  float32 (A,)       motor commands in [-1, 1], held for ``dt`` seconds
    reward  float32 (1,)       always 0 (this is data generation, not RL)
    done    bool    (1,)       always False; episodes end by length only
"""

import abc
from collections.abc import Mapping
from pathlib import Path

import mujoco
import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from data_gen.cameras import CameraPose, CameraViews
from nvae.errors import UserError


class MujocoEnv(EnvBase):
    """Base class for MJCF robots seen by a fixed camera.

    Subclasses set the class attributes ``state_names``, ``action_names``, ``state_low``,
    ``state_high`` and implement :meth:`read_state` and :meth:`write_state`. Their constructor
    takes keyword arguments only, each with a default (``image_size``, ``seed`` and ``device``
    at least): the registry builds them by name (``data_gen.registry``; ``docs/own_robot.md``).

    The model is given either as a file (``xml_path``) or as text (``xml``, with any files it
    includes in ``assets``); every actuator must be ``ctrllimited`` with ``ctrlrange="-1 1"``.

    Arguments:
        xml_path: path of the MJCF model.
        xml: the MJCF model as text, instead of ``xml_path``.
        assets: files the text includes or loads (meshes, textures, ``<include>`` files), by
            the name it uses for them, e.g. ``{"./common/materials.xml": b"<mujoco>..."}``.
        image_size: side H = W of the rendered square image, in pixels.
        camera: name of the MJCF camera that renders observations (:meth:`set_camera` picks
            another, or a free camera of ``data_gen.cameras``).
        frame_skip: physics steps per action, ``dt = frame_skip * model.opt.timestep``; None
            takes the class's ``default_frame_skip``.
        seed: seed of the environment's numpy Generator (initial states); None = entropy.
        device: torch device of the returned tensors.
    """

    state_names: tuple[str, ...]
    action_names: tuple[str, ...]
    state_low: np.ndarray
    state_high: np.ndarray
    #: unit of every state component, for reports ("m" for positions, "rad" for joint angles)
    state_unit: str = "m"
    #: (slices, stacks) of capsule/sphere tessellation; None keeps the MJCF's (MuJoCo: 28 × 16)
    tessellation: tuple[int, int] | None = None
    #: physics steps per action when the constructor is given none
    default_frame_skip: int = 1
    #: the environment whose camera file (``configs/cameras/NAME.yaml``) this one's named cameras
    #: come from, where it is a variant of that robot seen the same way; None: its own name's
    cameras_of: str | None = None
    #: the settings file shared by this robot's family, ``configs/envs/base/NAME.yaml``, read before
    #: the environment's own (``data_gen.registry.env_configs``); None: none
    config_base: str | None = None

    def __init__(
        self,
        xml_path: str | Path | None = None,
        *,
        xml: str | None = None,
        assets: dict[str, bytes] | None = None,
        image_size: int = 64,
        camera: str = "top",
        frame_skip: int | None = None,
        seed: int | None = None,
        device: str | torch.device = "cpu",
    ) -> None:
        super().__init__(device=device)
        frame_skip = self.default_frame_skip if frame_skip is None else frame_skip
        if not (isinstance(frame_skip, int) and frame_skip >= 1):
            raise ValueError(f"{type(self).__name__}: frame_skip must be an integer >= 1, got {frame_skip!r}")
        if (xml_path is None) == (xml is None):
            raise ValueError(f"{type(self).__name__}: give the MJCF model as xml_path or as xml, not both or neither")
        source = type(self).__name__ if xml_path is None else str(xml_path)
        self._model = _load_model(xml_path, xml, assets, image_size, self.tessellation)
        self._data = mujoco.MjData(self._model)
        self._scratch = mujoco.MjData(self._model)  # for render_state, leaves the episode alone
        self._renderer: mujoco.Renderer | None = None
        self._image_size = image_size
        self._camera_pose: CameraPose | None = None
        self._views: tuple[str | CameraPose, ...] = ()  # a pair of views (data_gen.cameras.CameraViews)
        self.set_camera(camera)
        self._frame_skip = frame_skip
        self._rng = np.random.default_rng(seed)
        if self._model.nu != len(self.action_names):
            raise ValueError(
                f"{source} has {self._model.nu} actuators, expected {len(self.action_names)}"
            )
        model = self._model  # MuJoCo must clamp every control to [-1, 1] (see advance)
        in_range = np.array_equal(model.actuator_ctrlrange, np.tile([-1.0, 1.0], (model.nu, 1)))
        clamps = not model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL
        if not (model.actuator_ctrllimited.all() and in_range and clamps):
            raise ValueError(f"{source}: every actuator must be ctrllimited with ctrlrange=\"-1 1\"")
        self._make_specs()

    # ----- what a subclass provides -------------------------------------------------------

    @abc.abstractmethod
    def read_state(self, data: mujoco.MjData) -> np.ndarray:
        """The true state of the robot.

        Arguments:
            data: simulator data after ``mj_forward`` or ``mj_step``.

        Returns:
            float64 array (S,) in the order of ``state_names``.
        """

    @abc.abstractmethod
    def write_state(self, data: mujoco.MjData, state: np.ndarray) -> None:
        """Place the robot at ``state`` with zero velocity (``mj_forward`` is called after).

        Arguments:
            data: simulator data to modify in place.
            state: array (S,) in the order of ``state_names``.
        """

    # ----- public API ---------------------------------------------------------------------

    @property
    def dt(self) -> float:
        """Seconds of simulated time per action."""
        return self._frame_skip * self.timestep

    @property
    def timestep(self) -> float:
        """Seconds of one physics step, the MJCF's ``timestep``."""
        return float(self._model.opt.timestep)

    @property
    def image_size(self) -> int:
        """Side of the square image in pixels."""
        return self._image_size

    @property
    def action_low(self) -> np.ndarray:
        """Lower bound of every action component, float32 (A,)."""
        return -np.ones(len(self.action_names), dtype=np.float32)

    @property
    def action_high(self) -> np.ndarray:
        """Upper bound of every action component, float32 (A,)."""
        return np.ones(len(self.action_names), dtype=np.float32)

    @property
    def camera(self) -> str:
        """Name of the camera that renders observations ("" for an unnamed free camera)."""
        return self._camera

    @property
    def camera_pose(self) -> CameraPose | None:
        """The free camera's pose (``data_gen.cameras``); None for a camera of the MJCF or a pair
        of views."""
        return self._camera_pose

    @property
    def camera_views(self) -> tuple[str | CameraPose, ...]:
        """The two views of a pair (each an MJCF camera's name or a free camera's pose), left then
        right; empty for a single camera."""
        return self._views

    @property
    def camera_record(self) -> dict:
        """What a dataset's meta records of the camera beyond its name: ``{"camera_pose": ...}``
        for a free camera, ``{"camera_views": [...]}`` (each an MJCF camera's name or a pose) for
        a pair of views, nothing for a camera of the MJCF."""
        if self._views:
            return {"camera_views": [v.as_dict() if isinstance(v, CameraPose) else v for v in self._views]}
        return {} if self._camera_pose is None else {"camera_pose": self._camera_pose.as_dict()}

    @property
    def model_cameras(self) -> tuple[str, ...]:
        """Names of the MJCF model's cameras."""
        return tuple(self._model.camera(i).name for i in range(self._model.ncam))

    def set_camera(self, camera: str | CameraPose | CameraViews,
                   poses: Mapping[str, CameraPose | CameraViews] | None = None, source: str = "the camera file") -> None:
        """Render observations from ``camera`` from now on.

        Arguments:
            camera: the name of a camera of the MJCF model or of one of ``poses``, or a free
                camera's pose or a pair of views itself (unnamed; a pair's views are names, resolved
                against ``poses``, or poses).
            poses: named free cameras and pairs of views (``data_gen.cameras.load_cameras``),
                none by default.
            source: where ``poses`` come from, for the error message.

        Raises:
            UserError: (one line) ``camera`` names neither an MJCF camera nor one of ``poses``
            (the message lists both), or both; a view of a pair is itself a pair or unknown.
        """
        poses = poses or {}
        if isinstance(camera, CameraPose):
            self._camera, self._camera_pose, self._views = "", camera, ()
            return
        entry = camera if isinstance(camera, CameraViews) else self._named_camera(camera, poses, source)
        if isinstance(entry, CameraViews):
            views = tuple(view if isinstance(view, CameraPose) else self._named_camera(view, poses, source)
                          for view in entry.views)
            if any(isinstance(view, CameraViews) for view in views):
                raise UserError(f"camera {camera!r} of {source}: a view of a pair must be a single camera")
            if self._image_size % 2:
                raise UserError(f"camera {camera!r} is a pair of views, which halves the image: give an even image "
                                f"size, not {self._image_size}")
            self._camera, self._camera_pose, self._views = camera if isinstance(camera, str) else "", None, views
            return
        self._camera, self._camera_pose, self._views = camera, None if isinstance(entry, str) else entry, ()

    def _named_camera(self, camera: str, poses: Mapping[str, CameraPose | CameraViews],
                      source: str) -> str | CameraPose | CameraViews:
        """The MJCF camera's name, or the entry of ``poses``, that ``camera`` names (see
        :meth:`set_camera`)."""
        in_model = camera in self.model_cameras
        if in_model == (camera in poses):
            listed = f"its MJCF cameras: {', '.join(self.model_cameras) or 'none'}; " + (
                f"{source}: {', '.join(poses)}" if poses else f"no named poses in {source}")
            problem = "names both an MJCF camera and a pose of" if in_model else "is no camera of"
            raise UserError(f"camera {camera!r} {problem} {type(self).__name__} ({listed})")
        return camera if in_model else poses[camera]

    def camera_frame(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, float]:
        """The rendering camera at ``data`` (after ``mj_forward``): its position ``(3,)`` and
        orientation ``(3, 3)`` in world coordinates (columns: image right, image up, backward;
        as ``cam_xpos``, ``cam_xmat``) and its vertical field of view in degrees.

        Raises:
            ValueError: the camera is a pair of views (each half has its own frame).
        """
        if self._views:
            raise ValueError(f"camera {self._camera!r} is a pair of views, which has no single camera frame")
        return self._frame_of(self._camera if self._camera_pose is None else self._camera_pose, data)

    def view_frames(self, data: mujoco.MjData) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """:meth:`camera_frame` of each view: one for a single camera, two for a pair of views
        (each of which sees the whole image size before its columns are halved)."""
        return [self._frame_of(view, data) for view in self._views] if self._views else [self.camera_frame(data)]

    def _frame_of(self, view: str | CameraPose, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, float]:
        """Position, orientation and vertical field of view of one camera (an MJCF camera's name
        or a free camera's pose) at ``data``."""
        if isinstance(view, CameraPose):
            return (*view.frame(), float(self._model.vis.global_.fovy))
        camera = self._model.camera(view).id
        return (data.cam_xpos[camera].copy(), data.cam_xmat[camera].reshape(3, 3).copy(),
                float(self._model.cam_fovy[camera]))

    def sample_state(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """A state drawn uniformly from the box [state_low, state_high].

        Arguments:
            rng: generator to draw from; default: the environment's own (see ``set_seed``).

        Returns:
            float32 array (S,).
        """
        rng = self._rng if rng is None else rng
        return rng.uniform(self.state_low, self.state_high).astype(np.float32)

    def render_state(self, state: np.ndarray) -> np.ndarray:
        """Render the robot at rest at an arbitrary state, without touching the episode.

        Arguments:
            state: array (S,).

        Returns:
            uint8 image (H, W, 3).
        """
        self.write_state(self._scratch, np.asarray(state, dtype=np.float64))
        mujoco.mj_forward(self._model, self._scratch)
        return self._render(self._scratch)

    # ----- the simulator core (numpy in and out), wrapped by the torchrl hooks below -------
    # ``reset`` and ``step`` call these; the dataset writer calls them directly, skipping
    # torchrl's per-step bookkeeping, so both run the same simulation.

    def place(self, state: np.ndarray) -> None:
        """Start an episode at rest at ``state``, array (S,)."""
        mujoco.mj_resetData(self._model, self._data)
        self.write_state(self._data, np.asarray(state, dtype=np.float64))
        mujoco.mj_forward(self._model, self._data)

    def advance(self, action: np.ndarray) -> None:
        """Hold ``action``, array (A,), for ``frame_skip`` physics steps. MuJoCo clamps it to
        [-1, 1], every actuator's ctrlrange (checked when the model is loaded); ``np.clip``
        here would cost 20 µs a step, 3-5% of a recorded frame."""
        self._data.ctrl[:] = action
        mujoco.mj_step(self._model, self._data, nstep=self._frame_skip)

    def observe(self) -> tuple[np.ndarray, np.ndarray]:
        """The current frame: pixels uint8 (H, W, 3) and state float32 (S,)."""
        return self._render(self._data), self.current_state()

    def current_state(self) -> np.ndarray:
        """The true state of the current episode, float32 (S,), without rendering."""
        return self.read_state(self._data).astype(np.float32)

    # ----- torchrl hooks ------------------------------------------------------------------

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        """Start an episode at rest at ``tensordict["init_state"]`` or at a uniform sample."""
        if tensordict is not None and "init_state" in tensordict.keys():
            state = tensordict.get("init_state").detach().cpu().numpy()
        else:
            state = self.sample_state()
        self.place(state)
        return self._observation(reward=False)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Hold the action for ``frame_skip`` physics steps (see :meth:`advance`), then observe."""
        self.advance(tensordict.get("action").detach().cpu().numpy())
        return self._observation(reward=True)

    def _set_seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)

    # ----- internals ----------------------------------------------------------------------

    def _observation(self, reward: bool) -> TensorDict:
        """Pixels, state and done (plus a zero reward after a step) of the current data."""
        pixels, state = self.observe()
        out = {
            "pixels": torch.from_numpy(pixels),
            "state": torch.from_numpy(state),
            "done": torch.zeros(1, dtype=torch.bool),
            "terminated": torch.zeros(1, dtype=torch.bool),
        }
        if reward:
            out["reward"] = torch.zeros(1, dtype=torch.float32)
        return TensorDict(out, batch_size=[], device=self.device)

    def _render(self, data: mujoco.MjData) -> np.ndarray:
        """Image of ``data`` from the configured camera, uint8 (H, W, 3); for a pair of views, each
        rendered at (H, W) and averaged over pairs of columns, side by side."""
        if self._views:
            halves = [self._render_view(data, view).astype(np.uint16) for view in self._views]
            return np.concatenate([((h[:, 0::2] + h[:, 1::2] + 1) // 2).astype(np.uint8) for h in halves], axis=1)
        return self._render_view(data, self._camera if self._camera_pose is None else self._camera_pose)

    def _render_view(self, data: mujoco.MjData, camera: str | CameraPose) -> np.ndarray:
        """Image of ``data`` from one camera, uint8 (H, W, 3)."""
        if self._renderer is None:  # lazy: GL contexts cannot cross processes
            try:
                self._renderer = mujoco.Renderer(self._model, self._image_size, self._image_size)
            except mujoco.FatalError as err:
                raise RuntimeError(f"cannot create an OpenGL context ({err}); headless machines "
                                   "need MUJOCO_GL=egl set before mujoco is imported (import "
                                   "data_gen before torchrl.envs)") from err
        self._renderer.update_scene(data, camera=camera.mjv() if isinstance(camera, CameraPose) else camera)
        return self._renderer.render().copy()

    def _make_specs(self) -> None:
        size, n_state, n_action = self._image_size, len(self.state_names), len(self.action_names)
        self.observation_spec = Composite(
            pixels=Bounded(0, 255, shape=(size, size, 3), dtype=torch.uint8, device=self.device),
            state=Unbounded(shape=(n_state,), dtype=torch.float32, device=self.device),
            shape=(),
        )
        self.action_spec = Bounded(-1.0, 1.0, shape=(n_action,), dtype=torch.float32,
                                   device=self.device)
        self.reward_spec = Unbounded(shape=(1,), dtype=torch.float32, device=self.device)
        self.done_spec = Composite(
            done=Categorical(2, shape=(1,), dtype=torch.bool, device=self.device),
            terminated=Categorical(2, shape=(1,), dtype=torch.bool, device=self.device),
            shape=(),
        )

    def __getstate__(self) -> dict:
        state = super().__getstate__()
        state["_renderer"] = None  # rebuilt lazily after unpickling
        return state

    def close(self, *, raise_if_closed: bool = True) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close(raise_if_closed=raise_if_closed)


def state_joint_addresses(model: mujoco.MjModel, names: tuple[str, ...], low: np.ndarray, high: np.ndarray,
                          owner: str) -> np.ndarray:
    """qpos addresses of the joints ``names``, after checking that each is a hinge or a slide
    (one coordinate) limited to exactly [low, high] (radians for hinges, metres for slides).

    Raises:
        ValueError: a joint is missing, of another type, unlimited, or has other limits.
    """
    try:
        ids = [model.joint(name).id for name in names]
    except KeyError as error:
        raise ValueError(f"{owner}: the MJCF has no joint {error}") from None
    one_coordinate = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    if not all(int(model.jnt_type[i]) in one_coordinate for i in ids):
        raise ValueError(f"{owner}: every state joint must be a hinge or a slide")
    ranges = model.jnt_range[ids]
    if not (model.jnt_limited[ids].all() and np.allclose(ranges[:, 0], low) and np.allclose(ranges[:, 1], high)):
        raise ValueError(f"{owner}: joint ranges {ranges.tolist()} (limited: {model.jnt_limited[ids].tolist()}) "
                         f"differ from the state box {np.asarray(low).tolist()} .. {np.asarray(high).tolist()}")
    return model.jnt_qposadr[ids]


# Coarse tessellation for the arms (``tessellation = COARSE_TESSELLATION``). At 64 × 64 a link is
# a few pixels wide, and software rendering of many capsules is bound by vertices: 12 slices ×
# 6 stacks rendered the 15-geom Panda 3.2× and reacher2 2.2× as fast as MuJoCo's 28 × 16, with
# mean differences of 0.24 and 0.08 / 255 per pixel, on silhouette edges (``python -m
# benchmarks.tessellation``). The point masses keep the default: their one sphere is the whole
# signal, and they would gain 1.3×.
COARSE_TESSELLATION = (12, 6)


def _load_model(xml_path: str | Path | None, xml: str | None, assets: dict[str, bytes] | None, image_size: int,
                tessellation: tuple[int, int] | None) -> mujoco.MjModel:
    """Compile the MJCF (the file ``xml_path``, or the text ``xml`` with its ``assets``) with
    cheap software-rendering settings for ``image_size`` images: no shadows, no multisampling,
    an offscreen buffer of the image size, and ``tessellation`` (slices, stacks) where given."""
    if xml is None:
        model = mujoco.MjModel.from_xml_path(str(xml_path))
    else:
        model = mujoco.MjModel.from_xml_string(xml, assets or {})
    model.vis.quality.shadowsize = 0
    model.vis.quality.offsamples = 0
    if tessellation is not None:
        model.vis.quality.numslices, model.vis.quality.numstacks = tessellation
    model.vis.global_.offwidth = image_size
    model.vis.global_.offheight = image_size
    return model
