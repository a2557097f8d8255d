"""data_gen.cameras and ``--data.camera``: real renders at 16 px. A named camera changes the frames
and is recorded in meta.json, in the cache directory's name and in the DataModule's
hyper-parameters (what a checkpoint records), and an evaluation rebuilds the environment from
it; an unknown camera is a one-line error listing the cameras; a camera file round-trips; a free
camera matches the MJCF camera of the same pose pixel for pixel."""

import json

import numpy as np
import pytest
import torch

from conftest import TINY_NETWORKS
from data_gen import SequenceDataModule, cameras, make_env
from data_gen.cameras import CameraPose, load_cameras, save_camera
from data_gen.datamodule import check_cached_dataset
from nvae.errors import UserError

SIDE = CameraPose(azimuth=90.0, elevation=-20.0, distance=1.2, lookat=(0.0, 0.0, 0.0))  # the point mass, at a slant
TINY_DATA = dict(env="pointmass", episodes=2, steps=2, image_size=16, seq_len=2, batch_size=1, workers=1)


@pytest.fixture
def camera_dir(tmp_path, monkeypatch):
    """A camera directory holding the point mass's camera ``side`` (:data:`SIDE`), used by default."""
    directory = tmp_path / "cameras"
    save_camera("pointmass", "side", SIDE, "a test pose", directory)
    monkeypatch.setattr(cameras, "CAMERA_DIR", directory)
    return directory


def test_a_camera_file_round_trips_and_keeps_its_other_cameras(tmp_path):
    other = CameraPose(0.0, -90.0, 0.5, (0.1, -0.2, 0.3))
    save_camera("dmc:point_mass", "top_down", other, directory=tmp_path)
    path = save_camera("dmc:point_mass", "side", SIDE, "from a test", tmp_path)
    assert path == tmp_path / "dmc_point_mass.yaml"
    assert load_cameras("dmc:point_mass", tmp_path) == {"top_down": other, "side": SIDE}
    with pytest.raises(UserError, match="already holds a camera 'side' with another pose"):
        save_camera("dmc:point_mass", "side", other, directory=tmp_path)
    save_camera("dmc:point_mass", "side", SIDE, "the same pose again", tmp_path)  # no change, no refusal
    save_camera("dmc:point_mass", "side", other, directory=tmp_path, replace=True)  # replaced, the other one kept
    assert load_cameras("dmc:point_mass", tmp_path) == {"top_down": other, "side": other}
    assert load_cameras("pointmass", tmp_path) == {}  # no file: no cameras
    (tmp_path / "pointmass.yaml").write_text("side: {azimuth: 1, elevation: 2, distance: 3}\n")
    with pytest.raises(UserError, match="missing \\['lookat'\\]"):
        load_cameras("pointmass", tmp_path)


def test_a_free_camera_renders_what_the_mjcf_camera_of_its_pose_renders():
    """The point mass's MJCF camera "top" (0.9 m above the origin, x right, y up) as a free
    camera: the same frame, the same position and orientation."""
    env = make_env("pointmass", image_size=16)
    try:
        state = np.array([0.1, -0.2], dtype=np.float32)
        own, frame = env.render_state(state), env.camera_frame(env._scratch)
        env.set_camera(CameraPose(90.0, -90.0, 0.9, (0.0, 0.0, 0.0)))
        free = env.render_state(state)
        position, rotation, fovy = env.camera_frame(env._scratch)
    finally:
        env.close()
    assert np.array_equal(own, free)
    np.testing.assert_allclose(position, frame[0], atol=1e-12)
    np.testing.assert_allclose(rotation, frame[1], atol=1e-12)
    assert fovy == frame[2] == 45


def test_an_unknown_camera_is_a_one_line_error_listing_the_cameras(camera_dir):
    with pytest.raises(UserError) as error:
        make_env("pointmass", camera="front")
    message = str(error.value)
    assert "\n" not in message and "'front'" in message and "top" in message and "side" in message
    with pytest.raises(UserError, match="no camera"):
        SequenceDataModule(env="pointmass", camera="front")  # before anything is recorded


def test_the_camera_changes_the_frames_and_is_recorded(camera_dir, tmp_path):
    """Recorded from ``side``, the frames differ from the own camera's; meta.json records the
    camera and its pose, the DataModule's hyper-parameters (a checkpoint's
    ``datamodule_hyper_parameters``) the camera, and the cache of one camera is not the other's."""
    own = SequenceDataModule(**TINY_DATA, root=str(tmp_path))
    side = SequenceDataModule(**TINY_DATA, root=str(tmp_path), camera="side")
    assert own.hparams.camera is None and side.hparams.camera == "side"
    assert own.path.name == "pointmass-e2-t2-s0-16px-random_walk"  # the name of the caches before cameras
    assert side.path.name == own.path.name + "-camera_side"
    for datamodule in (own, side):
        datamodule.prepare_data()
        datamodule.setup()
    assert json.loads((own.path / "meta.json").read_text())["camera"] == "top"
    meta = json.loads((side.path / "meta.json").read_text())
    assert meta["camera"] == "side" and meta["camera_pose"] == SIDE.as_dict()
    own_pixels, side_pixels = own.train_episodes()["pixels"], side.train_episodes()["pixels"]
    assert torch.equal(own.train_episodes()["state"], side.train_episodes()["state"])  # the same episodes
    assert (own_pixels.float() - side_pixels.float()).abs().mean() > 5  # seen from elsewhere
    assert SequenceDataModule(path=str(side.path)).hparams.camera == "side"  # a dataset's own camera
    with pytest.raises(UserError, match="rendered from the camera 'top'"):
        check_cached_dataset(own.path, "pointmass", "side")
    save_camera("pointmass", "side", CameraPose(90.0, -30.0, 1.2, (0.0, 0.0, 0.0)), directory=camera_dir, replace=True)
    with pytest.raises(UserError, match="camera file now holds"):
        side.prepare_data()  # the cached frames are of the old pose


def test_an_evaluation_renders_from_the_checkpoints_camera(camera_dir, tmp_path):
    """``load_model_and_env`` gives the environment of the checkpoint's ``camera`` (an untrained
    model's checkpoint, with the hyper-parameters a DataModule of that camera records)."""
    from eval.common import load_model_and_env
    from models import NVAE

    model = NVAE(image_size=16, action_dim=2, **TINY_NETWORKS)
    data_hparams = dict(SequenceDataModule(**TINY_DATA, root=str(tmp_path), camera="side").hparams)
    path = tmp_path / "side.ckpt"
    torch.save({"model_class": "models.nvae:NVAE", "hyper_parameters": dict(model.hparams),
                "state_dict": model.state_dict(), "datamodule_hyper_parameters": data_hparams}, path)
    _, env, recorded = load_model_and_env(path)
    try:
        assert recorded["camera"] == "side" and env.camera == "side" and env.camera_pose == SIDE
    finally:
        env.close()


def test_a_pair_of_views_renders_both_halved_side_by_side_and_is_recorded(tmp_path):
    """The left half is the own camera's frame averaged over column pairs, the right half the other
    view's; meta records both views; an odd image size and a pair inside a pair are refused."""
    env = make_env("pointmass", image_size=16)
    try:
        state = np.array([0.1, -0.2], dtype=np.float32)
        top = env.render_state(state).astype(np.uint16)
        env.set_camera(SIDE)
        side = env.render_state(state).astype(np.uint16)
        poses = {"side": SIDE, "both": cameras.CameraViews(("top", "side"))}
        env.set_camera("both", poses)
        pair = env.render_state(state)
        assert pair.shape == (16, 16, 3)
        np.testing.assert_array_equal(pair[:, :8], (top[:, 0::2] + top[:, 1::2] + 1) // 2)
        np.testing.assert_array_equal(pair[:, 8:], (side[:, 0::2] + side[:, 1::2] + 1) // 2)
        assert env.camera == "both" and env.camera_record == {"camera_views": ["top", SIDE.as_dict()]}
        assert len(env.view_frames(env._scratch)) == 2
        with pytest.raises(ValueError, match="pair of views"):
            env.camera_frame(env._scratch)
        with pytest.raises(UserError, match="a view of a pair must be a single camera"):
            env.set_camera("nested", {**poses, "nested": cameras.CameraViews(("both", "top"))})
    finally:
        env.close()
    odd = make_env("pointmass", image_size=15)
    try:
        with pytest.raises(UserError, match="give an even image size, not 15"):
            odd.set_camera(cameras.CameraViews(("top", "top")))
    finally:
        odd.close()


def test_a_pair_in_a_camera_file_round_trips_with_a_pose_inside(tmp_path):
    pair = cameras.CameraViews(("top", SIDE))
    save_camera("pointmass", "top_and_side", pair, "a test pair", tmp_path)
    assert load_cameras("pointmass", tmp_path) == {"top_and_side": pair}
    (tmp_path / "pointmass.yaml").write_text("bad: {views: [top]}\n")
    with pytest.raises(UserError, match="a pair of views is"):
        load_cameras("pointmass", tmp_path)
