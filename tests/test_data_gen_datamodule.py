"""data_gen.datamodule: the DataModule's batches and held-out episodes, batched windows, bad
counts, and a dataset generated when missing."""

import pytest
import torch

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
