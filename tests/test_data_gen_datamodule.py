"""data_gen.datamodule: the DataModule's batches and held-out episodes, batched windows, bad
counts, a dataset generated when missing, and training on an existing dataset directory
(``--data.path``: the numpy example of docs/examples/write_dataset.py, trained on and evaluated
from its frames and true states)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from conftest import ROOT, error_line, tiny_train_args
from data_gen import SequenceDataModule
from data_gen.datamodule import WindowDataset
from data_gen.dataset import dataset_name, load_dataset
from nvae.errors import UserError


@pytest.mark.parametrize("in_memory", [True, False])
def test_datamodule_batches(tiny_dataset, in_memory):
    """On the 4-episode dataset (3 train, 1 validation): Δt and sizes from its meta, 3 windows per
    train episode, batches of uint8 pixels and float32 states and actions, and validation windows
    in order from the held-out episode, in memory or memory-mapped."""
    dm = SequenceDataModule(episodes=4, steps=5, seed=3, seq_len=3, batch_size=2,
                            val_fraction=0.25, root=str(tiny_dataset.parent), workers=1,
                            in_memory=in_memory)
    if not dm.path.exists():
        dm.path.symlink_to(tiny_dataset)
    dm.prepare_data()  # reuses the symlinked dataset
    dm.setup("fit")
    assert (dm.dt, dm.action_dim, dm.state_dim) == (0.5, 2, 2)
    assert len(dm.train_dataloader().dataset) == 3 * (5 - 3 + 1)  # 3 train episodes x 3 starts
    batch = next(iter(dm.train_dataloader()))
    assert batch["pixels"].shape == (2, 4, 64, 64, 3) and batch["pixels"].dtype == torch.uint8
    assert batch["state"].shape == (2, 4, 2) and batch["state"].dtype == torch.float32
    assert batch["action"].shape == (2, 3, 2) and batch["action"].dtype == torch.float32
    val = dm.val_episodes()
    assert val.batch_size == torch.Size([1]) and val["pixels"].shape == (1, 6, 64, 64, 3)
    first = next(iter(dm.val_dataloader()))  # in order: episode 3, start 0
    assert torch.equal(first["pixels"][0], val["pixels"][0, :4])
    assert torch.equal(first["action"][0], val["action"][0, :3])


def test_batched_windows_equal_stacked_items(tiny_dataset):
    data, _ = load_dataset(tiny_dataset)
    windows = WindowDataset(data, seq_len=3)
    indices = [5, 0, 11, 7]
    batch = windows.__getitems__(indices)
    for key in ("pixels", "state", "action"):
        assert torch.equal(batch[key], torch.stack([windows[i][key] for i in indices]))


@pytest.mark.parametrize("bad", [{"episodes": 0}, {"seq_len": -1}, {"batch_size": 0}, {"val_fraction": 1.0}])
def test_datamodule_rejects_bad_counts(bad):
    name = next(iter(bad))
    with pytest.raises(UserError, match=name):
        SequenceDataModule(**bad)


def test_datamodule_generates_when_missing(tmp_path):
    dm = SequenceDataModule(episodes=2, steps=3, seed=0, seq_len=2, batch_size=1,
                            val_fraction=0.5, root=str(tmp_path), workers=1)
    dm.prepare_data()
    dm.setup()
    assert dm.path == tmp_path / dataset_name("pointmass", 2, 3, 0, 64, dm.hparams.actions)
    assert (dm.path / "meta.json").exists()
    assert len(dm.train_dataloader()) == 2  # 1 train episode x 2 starts, batches of 1


def test_a_cached_dataset_of_another_dt_is_refused(tmp_path):
    dm = SequenceDataModule(episodes=2, steps=3, seed=0, seq_len=2, batch_size=1,
                            val_fraction=0.5, root=str(tmp_path), workers=1)
    dm.prepare_data()
    dm.prepare_data()  # the same Δt: reused
    meta_file = dm.path / "meta.json"
    meta = json.loads(meta_file.read_text())
    meta_file.write_text(json.dumps({**meta, "dt": meta["dt"] / 5}))  # as recorded before a change of Δt
    with pytest.raises(UserError, match=r"recorded at dt = 0.1 s, but pointmass now steps 0.5 s"):
        dm.prepare_data()


def test_a_cached_dataset_of_another_state_box_is_refused(tmp_path):
    dm = SequenceDataModule(episodes=2, steps=3, seed=0, seq_len=2, batch_size=1,
                            val_fraction=0.5, root=str(tmp_path), workers=1)
    dm.prepare_data()
    meta_file = dm.path / "meta.json"
    meta = json.loads(meta_file.read_text())
    high = [2 * v for v in meta["state_high"]]  # as recorded before the environment's box changed
    meta_file.write_text(json.dumps({**meta, "state_high": high}))
    with pytest.raises(UserError, match=r"recorded with state_high .* but pointmass now has"):
        dm.prepare_data()


EXAMPLE = ROOT / "docs" / "examples" / "write_dataset.py"


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    """A dataset written by the numpy example: 8 episodes of 6 actions, 16 px."""
    out = tmp_path_factory.mktemp("recording") / "numpy_dataset"
    subprocess.run([sys.executable, str(EXAMPLE), str(out), "--episodes", "8", "--steps", "6", "--image-size", "16"],
                   check=True, capture_output=True, timeout=120)
    return out


def test_the_numpy_example_trains_and_is_evaluated_from_its_frames(recording, tmp_path, capsys):
    from eval import control, latent_map
    from models import load_checkpoint
    from train import main

    cli = main([*tiny_train_args(tmp_path), "--data.path", str(recording), "--eval_episodes", "1"])
    assert "P control         none: the dataset names no environment" in capsys.readouterr().out
    checkpoint = Path(cli.trainer.log_dir) / "checkpoints" / "last.ckpt"
    model, data_hparams = load_checkpoint(checkpoint)
    assert data_hparams["env"] is None and data_hparams["path"] == str(recording)
    assert (data_hparams["image_size"], data_hparams["episodes"], model.image_size, model.dt) == (16, 8, 16, 0.5)
    assert not (tmp_path / "data").exists()  # nothing generated

    metrics = latent_map.main([str(checkpoint), "--out", str(tmp_path / "map"), "--data.path", str(recording),
                               "--kl-sequences", "2", "--kl-steps", "3"])
    assert metrics["sampling"] == "dataset" and metrics["num_states"] == 2 * 7  # the 2 validation episodes
    assert metrics["source"].endswith("validation episodes 6..7")
    assert metrics["state_names"] == ["x", "y"] and len(metrics["pearson"]) == 2
    assert metrics["transition_prior_kl"] is not None and (tmp_path / "map" / "latent_map.png").is_file()

    message = error_line(control.main, capsys=capsys, argv=[str(checkpoint), "--out", str(tmp_path / "control")])
    assert "eval.control needs an environment" in message and "--data.env" in message
    message = error_line(latent_map.main, capsys=capsys, argv=[str(checkpoint), "--out", str(tmp_path / "map2")])
    assert "eval.latent_map needs an environment" in message and "--data.path" in message


def test_a_bad_dataset_directory_is_a_one_line_error(recording, tmp_path, capsys):
    import shutil

    from train import main

    broken = tmp_path / "broken"
    shutil.copytree(recording, broken)
    meta = json.loads((broken / "meta.json").read_text())
    (broken / "meta.json").write_text(json.dumps({k: v for k, v in meta.items() if k != "dt"}))
    message = error_line(main, capsys=capsys, argv=[*tiny_train_args(tmp_path), "--data.path", str(broken)])
    assert "lacks 'dt'" in message and "write it again in the format of data_gen/dataset.py" in message

    (broken / "meta.json").write_text(json.dumps(meta))
    with open(broken / "data" / "state.npy", "r+b") as file:
        file.truncate(file.seek(0, 2) - 4)
    message = error_line(main, capsys=capsys, argv=[*tiny_train_args(tmp_path), "--data.path", str(broken)])
    assert "state.npy is truncated" in message

    message = error_line(main, capsys=capsys, argv=[*tiny_train_args(tmp_path), "--data.path", str(tmp_path / "nothing")])
    assert "does not exist" in message


def test_the_dataset_names_the_environment_and_its_settings(recording, tmp_path):
    from data_gen import SequenceDataModule
    from data_gen.registry import ENV_CONFIGS
    from train import env_of, with_env_config

    assert env_of(["--data.path", str(recording)]) is None
    assert with_env_config(["fit", "--data.path", str(recording)]) == ["fit", "--data.path", str(recording)]
    named = tmp_path / "named"
    named.mkdir()
    for item in recording.iterdir():
        (named / item.name).symlink_to(item)
    (named / "meta.json").unlink()
    (named / "meta.json").write_text(json.dumps({**json.loads((recording / "meta.json").read_text()), "env": "reacher2"}))
    assert env_of(["--data.path", str(named)]) == "reacher2"
    assert with_env_config(["fit", "--data.path", str(named)])[:3] == ["fit", "--config", str(ENV_CONFIGS / "reacher2.yaml")]
    assert SequenceDataModule(path=str(named)).hparams.env == "reacher2"
    with pytest.raises(UserError, match="--data.env pointmass differs from the env of the dataset"):
        SequenceDataModule(env="pointmass", path=str(named))


def test_sequence_windows_of_a_given_dataset_are_its_own(recording):
    from data_gen import SequenceDataModule, load_dataset

    datamodule = SequenceDataModule(path=str(recording), seq_len=3, batch_size=2, val_fraction=0.25)
    datamodule.prepare_data()
    datamodule.setup()
    episodes, _ = load_dataset(recording)
    assert torch.equal(datamodule.val_episodes()["pixels"], episodes["pixels"][6:])
    batch = next(iter(datamodule.val_dataloader()))
    assert torch.equal(batch["state"][0], episodes["state"][6, :4])
