"""Training windows cut from a recorded dataset, as a LightningDataModule.

A window of ``seq_len`` = L transitions holds L+1 frames and the L actions between them:

    pixels uint8   (L+1, H, W, 3)   frames I_s .. I_{s+L}
    state  float32 (L+1, S)         true states at those frames (for evaluation only)
    action float32 (L, A)           action[k] is applied between frames k and k+1

Batches from the loaders add a leading batch dimension B. Every start s in 0..T-L of every
episode is one item. Whole episodes are split: the last ceil(val_fraction * N) episodes are
validation, so no validation frame is ever seen in training.

Items are slices of the dataset's arrays (copied into RAM by ``setup``, or read straight
from the memory-mapped ``.npy`` files with ``in_memory=False``); images are never decoded
per item. A dataset recorded in shards reads as the one dataset it is (``data_gen.dataset``).
"""

import math
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from lightning import LightningDataModule
from tensordict import TensorDict
from torch.utils.data import DataLoader, Dataset

from data_gen.dataset import dataset_name, load_dataset
from data_gen.recording import generate_dataset
from data_gen.registry import env_class, make_env
from nvae.errors import UserError

DEFAULT_ENV = "pointmass"


def dataset_directory(root: str | Path, env: str | None, episodes: int, steps: int, seed: int, image_size: int,
                      actions: str = "random_walk", path: str | Path | None = None, camera: str | None = None) -> Path:
    """The directory of the dataset a :class:`SequenceDataModule` of these arguments reads:
    ``path`` where given, else the cached ``root/dataset_name(...)`` (env default ``pointmass``)."""
    if path is not None:
        return Path(path)
    return Path(root) / dataset_name(env or DEFAULT_ENV, episodes, steps, seed, image_size, actions, camera)


def validation_count(val_fraction: float, episodes: int) -> int:
    """Episodes held out for validation: the last ceil(val_fraction · N) of N."""
    return math.ceil(val_fraction * episodes)


def data_dt(env: str | None, path: str | None = None) -> float:
    """Seconds per action Δt of the data a run trains on: the dataset's at ``path`` where given,
    else the environment's (default ``pointmass``)."""
    if path is not None:
        return float(checked_meta(path)["dt"])
    return env_class(env or DEFAULT_ENV)().dt


def data_action_dim(env: str | None, path: str | None = None) -> int:
    """Action size A of the data a run trains on: the dataset's at ``path`` where given, else the
    environment's (default ``pointmass``)."""
    if path is not None:
        return len(checked_meta(path)["action_names"])
    return len(env_class(env or DEFAULT_ENV).action_names)


def data_image_size(image_size: int, path: str | None) -> int:
    """Image side of the data a run trains on: the dataset's at ``path`` where given, else
    ``image_size``."""
    return int(checked_meta(path)["image_size"]) if path is not None else image_size


def check_cached_dataset(path: str | Path, env: str, camera: str | None = None) -> None:
    """Raise a UserError if the cached dataset at ``path`` was recorded with another Δt, other
    state names or another state box than the environment ``env`` has now (its name holds
    none of them, so a changed environment would otherwise train on stale frames), or from
    another camera than ``camera`` (None: the environment's own) or another pose of it."""
    meta, now = checked_meta(path), env_class(env)
    remedy = "delete that directory to record it again"
    check_camera(meta, env, camera, f"the cached dataset {path}", remedy)
    recorded_dt, dt = float(meta["dt"]), data_dt(env)
    if not math.isclose(recorded_dt, dt, rel_tol=1e-6):
        raise UserError(f"the cached dataset {path} was recorded at dt = {recorded_dt:g} s, but {env} now steps "
                        f"{dt:g} s per action; {remedy}")
    if list(meta["state_names"]) != list(now.state_names):
        raise UserError(f"the cached dataset {path} was recorded with states {meta['state_names']}, but {env} now "
                        f"has {list(now.state_names)}; {remedy}")
    for key in ("state_low", "state_high"):
        if not np.allclose(meta[key], getattr(now, key), rtol=1e-6, atol=1e-9):
            raise UserError(f"the cached dataset {path} was recorded with {key} {meta[key]}, but {env} now has "
                            f"{np.asarray(getattr(now, key)).tolist()}; {remedy}")


def check_camera(meta: dict, env: str, camera: str | None, dataset: str, remedy: str) -> None:
    """Raise a UserError if the frames of ``dataset`` (its ``meta``) were rendered from another
    camera of ``env`` than ``camera`` (None: the environment's own; a dataset that records no
    camera was rendered by it), or from another pose of a free camera (or other views of a pair)
    than its file holds now."""
    own, probe = make_env(env), make_env(env, camera=camera)
    recorded, expected, now = meta.get("camera", own.camera), probe.camera, probe.camera_record
    own.close()
    probe.close()
    if recorded != expected:
        raise UserError(f"{dataset} was rendered from the camera {recorded!r}, this run's is {expected!r}; {remedy}")
    for key, value in now.items():
        if meta.get(key) != value:
            raise UserError(f"{dataset} was rendered from the camera {recorded!r} at {meta.get(key)}, its "
                            f"camera file now holds {value}; {remedy}")


def checked_meta(path: str | Path) -> dict:
    """The ``meta.json`` of the dataset at ``path``, after :func:`data_gen.dataset.load_dataset`'s
    checks but the checksums (a one-line UserError for any problem)."""
    return load_dataset(path, verify=False)[1]


class WindowDataset(Dataset):
    """All windows of ``seq_len`` transitions of a set of in-memory episodes.

    Arguments:
        episodes: TensorDict, batch [N], with pixels (N, T+1, H, W, 3), state (N, T+1, S),
            action (N, T, A).
        seq_len: transitions per window L, 1 <= L <= T.
    """

    def __init__(self, episodes: TensorDict, seq_len: int) -> None:
        steps = episodes["action"].shape[1]
        if not 1 <= seq_len <= steps:
            raise ValueError(f"seq_len must be in 1..{steps} (the episode length), got {seq_len}")
        self.pixels = episodes["pixels"]
        self.state = episodes["state"]
        self.action = episodes["action"]
        self.seq_len = seq_len
        self.starts_per_episode = steps - seq_len + 1

    def __len__(self) -> int:
        return len(self.action) * self.starts_per_episode

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        """Window ``index``: pixels (L+1, H, W, 3), state (L+1, S), action (L, A)."""
        episode, start = divmod(index, self.starts_per_episode)
        frames = slice(start, start + self.seq_len + 1)
        return {
            "pixels": self.pixels[episode, frames],
            "state": self.state[episode, frames],
            "action": self.action[episode, start:start + self.seq_len],
        }

    def __getitems__(self, indices: list[int]) -> dict[str, torch.Tensor]:
        """A whole batch of windows, one gather per array (no per-item stacking):
        pixels (B, L+1, H, W, 3), state (B, L+1, S), action (B, L, A)."""
        index = torch.as_tensor(indices, dtype=torch.long)
        episode, start = index // self.starts_per_episode, index % self.starts_per_episode
        frames = start[:, None] + torch.arange(self.seq_len + 1)
        episode = episode[:, None]
        return {
            "pixels": self.pixels[episode, frames],
            "state": self.state[episode, frames],
            "action": self.action[episode, frames[:, :-1]],
        }


def batch_as_is(batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """DataLoader ``collate_fn`` for :meth:`WindowDataset.__getitems__`, which already returns a batch."""
    return batch


class SequenceDataModule(LightningDataModule):
    """Generates (once, cached under ``root``) and serves windows of recorded episodes, or
    serves those of an existing dataset directory (``path``).

    With ``path``, nothing is generated: the dataset there (written by ``python -m data_gen``
    or from your own recordings, format in ``data_gen.dataset``) is checked as a generated one
    is, and its ``meta.json`` gives the environment (None where it names none), the image size,
    the episode count and length, the seed, the action scheme and the camera, which replace the
    arguments of those names in this module's hyper-parameters (and so in the checkpoints).

    Arguments:
        env: the environment: a built-in name, ``dmc:DOMAIN`` or ``package.module:Class`` (see
            ``data_gen.registry``); default ``pointmass``, or with ``path`` the dataset's own
            (giving another one is an error).
        episodes: number of recorded episodes N.
        steps: actions per episode T.
        seed: dataset seed.
        actions: random action scheme of the recorded episodes (see ``data_gen.policies``).
        image_size: side of the square images in pixels.
        camera: the camera that renders the frames: a camera of the environment's MJCF or a
            pose of its camera file ``configs/cameras/ENV.yaml`` (``data_gen.cameras``); None:
            the environment's own. Part of the cached dataset's name (a dataset rendered from
            another camera is never reused); with ``path``, the dataset's own.
        seq_len: transitions per training window L (a window has L+1 frames, L actions).
        batch_size: windows per batch B.
        val_fraction: fraction of whole episodes held out for validation (rounded up).
        root: cache directory; the dataset lives in ``root/dataset_name(...)``.
        workers: processes used to generate the dataset.
        num_workers: DataLoader worker processes.
        in_memory: copy the episodes into RAM in ``setup`` (else windows are read from the
            memory-mapped files, for datasets larger than RAM).
        verify: check the dataset's sha256 checksums in ``setup`` (one read of the whole
            dataset); sizes, shapes, dtypes and counts are always checked.
        path: an existing dataset directory to train on instead of generating one.

    Raises:
        UserError: a non-positive count, or a ``path`` that holds no dataset or one of another
        env than ``env``.
    """

    def __init__(
        self,
        env: str | None = None,
        episodes: int = 1000,
        steps: int = 30,
        seed: int = 0,
        actions: Literal["random_walk", "uniform"] = "random_walk",
        image_size: int = 64,
        camera: str | None = None,
        seq_len: int = 10,
        batch_size: int = 32,
        val_fraction: float = 0.05,
        root: str = "data",
        workers: int = 2,
        num_workers: int = 0,
        in_memory: bool = True,
        verify: bool = True,
        path: str | None = None,
    ) -> None:
        super().__init__()
        for name, value in {"episodes": episodes, "steps": steps, "seq_len": seq_len,
                            "batch_size": batch_size, "image_size": image_size, "workers": workers}.items():
            if value < 1:
                raise UserError(f"--data.{name} must be a positive integer, got {value}")
        if num_workers < 0:
            raise UserError(f"--data.num_workers must be >= 0, got {num_workers}")
        if not 0 <= val_fraction < 1:
            raise UserError(f"--data.val_fraction must be in [0, 1), got {val_fraction}")
        if path is None:
            env = env or DEFAULT_ENV
            if camera is not None:
                make_env(env, camera=camera).close()  # an unknown camera fails here, listing the cameras
        else:  # the dataset's own values, recorded below by save_hyperparameters (it reads these locals)
            meta = checked_meta(path)  # setup verifies the checksums too
            if env is not None and env != meta.get("env"):
                raise UserError(f"--data.env {env} differs from the env of the dataset {path} "
                                f"({meta.get('env')}); leave --data.env out with --data.path")
            if camera is not None and camera != meta.get("camera"):
                raise UserError(f"--data.camera {camera} differs from the camera of the dataset {path} "
                                f"({meta.get('camera')}); leave --data.camera out with --data.path")
            env, image_size, episodes, steps = meta.get("env"), meta["image_size"], meta["episodes"], meta["steps"]
            seed, actions, camera = meta.get("seed"), meta.get("actions"), meta.get("camera")
        self.save_hyperparameters()
        self.meta: dict | None = None
        self._train: TensorDict | None = None
        self._val: TensorDict | None = None

    @property
    def path(self) -> Path:
        """Directory of the dataset: ``path`` where given, else the cached one under ``root``."""
        h = self.hparams
        return dataset_directory(h.root, h.env, h.episodes, h.steps, h.seed, h.image_size, h.actions, h.path,
                                 h.camera)

    def prepare_data(self) -> None:
        """Generate the dataset unless it is already cached or given as ``path`` (an interrupted
        generation continues from its finished chunks)."""
        h = self.hparams
        if h.path is not None:
            return
        if self.path.exists():
            check_cached_dataset(self.path, h.env, h.camera)
            print(f"Reusing dataset {self.path}")
            return
        print(f"Generating dataset {self.path} ({h.episodes} episodes x {h.steps} steps)")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        generate_dataset(h.env, h.episodes, h.steps, h.seed, self.path,
                         workers=h.workers, image_size=h.image_size, actions=h.actions, camera=h.camera)

    def setup(self, stage: str | None = None) -> None:
        """Open (and check) the dataset, load it into RAM unless ``in_memory=False``, and
        split off the validation episodes."""
        if self.meta is not None:
            return
        data, meta = load_dataset(self.path, verify=self.hparams.verify)
        if self.hparams.in_memory:
            data = data.to_tensordict()  # copy out of the memory map into RAM
        n_val = validation_count(self.hparams.val_fraction, len(data))
        if n_val >= len(data):
            raise UserError(f"val_fraction={self.hparams.val_fraction} leaves no training "
                            f"episodes out of {len(data)}")
        self._train, self._val = data[: len(data) - n_val], data[len(data) - n_val:]
        self.meta = meta

    @property
    def dt(self) -> float:
        """Seconds per action of the dataset's environment (after ``setup``)."""
        return float(self._require_meta()["dt"])

    @property
    def action_dim(self) -> int:
        """Action dimension A (after ``setup``)."""
        return len(self._require_meta()["action_names"])

    @property
    def state_dim(self) -> int:
        """True-state dimension S (after ``setup``)."""
        return len(self._require_meta()["state_names"])

    def train_episodes(self) -> TensorDict:
        """Whole training episodes, laid out as :meth:`val_episodes`."""
        self._require_meta()
        return self._train

    def val_episodes(self) -> TensorDict:
        """Whole validation episodes: TensorDict, batch [N_val], pixels uint8
        (N_val, T+1, H, W, 3), state float32 (N_val, T+1, S), action float32 (N_val, T, A)."""
        self._require_meta()
        return self._val

    def train_dataloader(self) -> DataLoader:
        """Shuffled training windows, batches of ``batch_size``, incomplete last batch dropped."""
        return self._loader(self._train, shuffle=True)

    def val_dataloader(self) -> DataLoader:
        """Validation windows in order."""
        return self._loader(self._val, shuffle=False)

    def _loader(self, episodes: TensorDict | None, shuffle: bool) -> DataLoader:
        self._require_meta()
        h = self.hparams
        return DataLoader(WindowDataset(episodes, h.seq_len), batch_size=h.batch_size,
                          shuffle=shuffle, drop_last=shuffle, num_workers=h.num_workers, collate_fn=batch_as_is,
                          persistent_workers=h.num_workers > 0)

    def _require_meta(self) -> dict:
        if self.meta is None:
            raise RuntimeError("call prepare_data() and setup() first")
        return self.meta
