"""Named cameras beyond the MJCF's own: free-camera poses kept in one YAML file per environment.

``--data.camera NAME`` (``python -m data_gen --camera NAME``) renders an environment from ``NAME``:
a camera of its MJCF model, or a pose of ``configs/cameras/ENV.yaml`` (``ENV``: the environment's
name as in file names, ``data_gen.registry.file_name``), a mapping from names to poses

    searched:
      azimuth: 90.0          # degrees, of the view direction about world z, from +x towards +y
      elevation: -60.0       # degrees, of the view direction above the horizontal (-90: straight down)
      distance: 1.2          # metres from the look-at point to the camera
      lookat: [0.45, 0.0, 0.3]   # metres, world coordinates of the point at the image centre
      note: "..."            # optional: where the pose came from

as MuJoCo's free camera (``mjvCamera``) takes them, or a pair of views side by side in one image

    front_and_side:
      views: [front, side_x]  # two cameras: of the MJCF, poses of this file, or poses themselves
      note: "..."

(:class:`CameraViews`): each view is rendered at the full image size and averaged over pairs of
columns, so the H × H image holds view 1 in its left half and view 2 in its right half, each
seen whole at half the horizontal resolution. The model and the dataset format are those of a
single camera; what a second view adds is the coordinates that are depth in the first. The camera sits at
lookat − distance · f with the view direction f = (cos e cos a, cos e sin a, sin e), image up
(−sin e cos a, −sin e sin a, cos e), and sees with the model's free-camera field of view
(``<visual><global fovy>``, 45° in every built-in model, as their own cameras). Poses are written
by ``python -m experiments.camera_search``, which searches them.

Why free-camera poses in a file, not ``<camera>`` elements added to the model (``mujoco.MjSpec``):
the model is compiled once, in ``MujocoEnv.__init__``, and environments change the compiled model
after that (``pointmass_gravity`` sets its gravity there) or cache ids from it, so adding a camera
would mean recompiling inside every constructor, the user's own classes' too. A free camera needs
no change to the model: any environment renders from any pose, chosen after it is built
(:meth:`data_gen.mujoco_env.MujocoEnv.set_camera`), and the pose is exactly what the search varies.
A name of the file never shadows an MJCF camera: a name in both is an error.
"""

from dataclasses import asdict, dataclass
from pathlib import Path

import mujoco
import numpy as np
import yaml

from data_gen.registry import file_name
from nvae.errors import UserError

CAMERA_DIR = Path(__file__).resolve().parents[1] / "configs" / "cameras"
POSE_KEYS = ("azimuth", "elevation", "distance", "lookat")


@dataclass(frozen=True)
class CameraViews:
    """Two cameras rendered side by side in one image (the module docstring): for each half, left
    then right, the name of a camera of the MJCF model or of a pose of the same file, or a pose."""

    views: tuple["str | CameraPose", "str | CameraPose"]

    def as_dict(self) -> dict:
        """The entry as the camera file holds it."""
        return {"views": [view if isinstance(view, str) else view.as_dict() for view in self.views]}

    def label(self) -> str:
        """``A | B``: the views' names, or ``az A el E`` for an unnamed pose."""
        return " | ".join(view if isinstance(view, str) else f"az {view.azimuth:g} el {view.elevation:g}"
                          for view in self.views)


@dataclass(frozen=True)
class CameraPose:
    """A free camera: view direction (``azimuth``, ``elevation``, degrees), ``distance`` (m) from
    the point ``lookat`` (world x, y, z, m) it looks at (the module docstring)."""

    azimuth: float
    elevation: float
    distance: float
    lookat: tuple[float, float, float]

    def mjv(self) -> mujoco.MjvCamera:
        """The pose as a MuJoCo free camera, for ``mujoco.Renderer.update_scene(data, camera=...)``."""
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.azimuth, camera.elevation, camera.distance = self.azimuth, self.elevation, self.distance
        camera.lookat[:] = self.lookat
        return camera

    def frame(self) -> tuple[np.ndarray, np.ndarray]:
        """Position ``(3,)`` and orientation ``(3, 3)`` in world coordinates, as MuJoCo's
        ``cam_xpos`` and ``cam_xmat`` of a fixed camera: the columns are the image's right, its up
        and the backward direction (the camera looks along −z)."""
        a, e = np.radians(self.azimuth), np.radians(self.elevation)
        forward = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
        up = np.array([-np.sin(e) * np.cos(a), -np.sin(e) * np.sin(a), np.cos(e)])
        position = np.asarray(self.lookat, dtype=np.float64) - self.distance * forward
        return position, np.stack([np.cross(forward, up), up, -forward], axis=1)

    def as_dict(self) -> dict:
        """The pose as the camera file holds it (plain floats)."""
        pose = asdict(self)
        return {key: [float(v) for v in pose[key]] if key == "lookat" else float(pose[key]) for key in POSE_KEYS}


def image_coordinates(points: np.ndarray, position: np.ndarray, rotation: np.ndarray, fovy: float,
                      image_size: int) -> np.ndarray:
    """Pinhole projection of world ``points`` ``(N, 3)`` into a square image of ``image_size``
    pixels seen from a camera at ``position`` ``(3,)`` with orientation ``rotation`` ``(3, 3)``
    (:meth:`CameraPose.frame`) and vertical field of view ``fovy`` (degrees).

    Returns:
        ``(N, 3)``: u (right) and v (up) in pixels from the image centre, and the depth along
        the optical axis in metres (≤ 0: behind the camera).
    """
    focal = image_size / 2 / np.tan(np.radians(fovy) / 2)  # pixels
    local = (np.asarray(points, dtype=np.float64) - position) @ rotation  # camera coordinates
    depth = -local[:, 2]
    return np.stack([focal * local[:, 0] / depth, focal * local[:, 1] / depth, depth], axis=1)


def camera_file(env: str, directory: Path | None = None) -> Path:
    """The camera file of the environment ``env``: ``directory/ENV.yaml`` (default
    ``configs/cameras``)."""
    return Path(directory or CAMERA_DIR) / f"{file_name(env)}.yaml"


def pose_from_dict(entry: dict, where: str) -> CameraPose | CameraViews:
    """A :class:`CameraPose` from a camera file's entry (its keys and an optional ``note``), or
    :class:`CameraViews` from one with ``views``.

    Raises:
        UserError: a key is missing or unknown, or a value is not a number (``lookat``: three);
            ``views`` is not two names.
    """
    if not isinstance(entry, dict):
        raise UserError(f"{where}: expected a mapping with {', '.join(POSE_KEYS)}, got {entry!r}")
    if "views" in entry:
        views = entry["views"]
        if set(entry) - {"views", "note"} or not isinstance(views, list) or len(views) != 2:
            raise UserError(f"{where}: a pair of views is {{views: [VIEW, VIEW]}} (and an optional note), a view a "
                            f"camera's name or a pose; got {entry!r}")
        resolved = tuple(view if isinstance(view, str) else pose_from_dict(view, f"{where}, view {k + 1}")
                         for k, view in enumerate(views))
        if any(isinstance(view, CameraViews) for view in resolved):
            raise UserError(f"{where}: a view of a pair must be a single camera")
        return CameraViews(resolved)
    missing, unknown = set(POSE_KEYS) - set(entry), set(entry) - set(POSE_KEYS) - {"note"}
    if missing or unknown:
        raise UserError(f"{where}: missing {sorted(missing)}, unknown {sorted(unknown)}; a pose has "
                        f"{', '.join(POSE_KEYS)} (and an optional note)")
    try:
        lookat = tuple(float(v) for v in entry["lookat"])
        pose = CameraPose(float(entry["azimuth"]), float(entry["elevation"]), float(entry["distance"]), lookat)
    except (TypeError, ValueError):
        raise UserError(f"{where}: azimuth, elevation and distance must be numbers, lookat three numbers") from None
    if len(lookat) != 3 or not pose.distance > 0:
        raise UserError(f"{where}: lookat must be three numbers and distance positive")
    return pose


def load_cameras(env: str, directory: Path | None = None) -> dict[str, CameraPose | CameraViews]:
    """The named poses of the environment ``env``'s camera file (:func:`camera_file`); none where
    it has no file.

    Raises:
        UserError: the file is not a mapping of names to poses (:func:`pose_from_dict`).
    """
    return read_cameras(camera_file(env, directory))


def read_cameras(path: Path) -> dict[str, CameraPose | CameraViews]:
    """The named poses of the camera file ``path`` (the module docstring); none where it does not
    exist."""
    if not path.is_file():
        return {}
    try:
        entries = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as error:
        raise UserError(f"{path}: not YAML ({' '.join(str(error).split())})") from None
    if not isinstance(entries, dict):
        raise UserError(f"{path}: expected a mapping from camera names to poses")
    return {str(name): pose_from_dict(entry, f"{path}: camera {name!r}") for name, entry in entries.items()}


def save_camera(env: str, name: str, pose: CameraPose | CameraViews, note: str = "", directory: Path | None = None,
                replace: bool = False) -> Path:
    """Write ``pose`` as the camera ``name`` into the environment ``env``'s camera file, keeping
    its other cameras; returns the file. A camera of that name with another pose is replaced only
    with ``replace``: datasets and checkpoints record a camera by its name, so a pose changed under
    them would render their evaluation from another view.

    Raises:
        UserError: the name holds another pose and ``replace`` is False.
    """
    path = camera_file(env, directory)
    entries = (yaml.safe_load(path.read_text()) or {}) if path.is_file() else {}
    if name in entries and not replace and pose_from_dict(entries[name], f"{path}: camera {name!r}") != pose:
        raise UserError(f"{path} already holds a camera {name!r} with another pose, which runs may have used: "
                        "write this one under another name (--name), or replace it (--replace)")
    entries[name] = {**pose.as_dict(), **({"note": note} if note else {})}
    path.parent.mkdir(parents=True, exist_ok=True)
    header = (f"# Named free cameras of {env} (data_gen.cameras): azimuth and elevation in degrees, distance\n"
              "# and lookat in metres. Use one with --data.camera NAME.\n")
    path.write_text(header + yaml.safe_dump(entries, sort_keys=False, default_flow_style=None, width=100))
    return path
