"""data_gen.dataset: loading rejects inconsistent, truncated, corrupted, outdated, empty or missing
data, each with the command that regenerates it."""

import json
import os
import shutil
from pathlib import Path

import pytest
from conftest import SMALL

from data_gen.dataset import load_dataset
from data_gen.recording import generate_dataset
from nvae.errors import UserError


def test_load_rejects_inconsistent_meta(tiny_dataset, tmp_path):
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "data").symlink_to(tiny_dataset / "data")
    meta = json.loads((tiny_dataset / "meta.json").read_text())
    (broken / "meta.json").write_text(json.dumps({**meta, "episodes": 7}))
    with pytest.raises(UserError, match="python -m data_gen"):
        load_dataset(broken)
    (broken / "meta.json").write_text(json.dumps({**meta, "format_version": 0}))
    with pytest.raises(UserError, match="format_version"):
        load_dataset(broken)


@pytest.fixture
def copy(small_dataset, tmp_path) -> Path:
    target = tmp_path / "copy"
    shutil.copytree(small_dataset, target)
    return target


def _edit_meta(path: Path, **changes) -> None:
    meta = json.loads((path / "meta.json").read_text())
    (path / "meta.json").write_text(json.dumps({**meta, **changes}))


def test_load_rejects_truncated(copy):
    pixels = copy / "data" / "pixels.npy"
    os.truncate(pixels, pixels.stat().st_size - 100)
    with pytest.raises(UserError, match=r"pixels.npy is truncated.*rm -rf .*python -m data_gen "
                                        r"--env pointmass --episodes 12 --steps 3 --seed 7"):
        load_dataset(copy, verify=False)  # caught by the cheap size check alone


def test_load_rejects_corrupted(copy):
    with open(copy / "data" / "state.npy", "r+b") as f:
        f.seek(-3, os.SEEK_END)
        f.write(b"\xff")
    load_dataset(copy, verify=False)  # same size, shape and dtype: only the checksum sees it
    with pytest.raises(UserError, match="state.npy is corrupted.*python -m data_gen"):
        load_dataset(copy)


def test_load_rejects_other_format_version_and_inconsistent_meta(copy):
    _edit_meta(copy, format_version=1)
    with pytest.raises(UserError, match="format_version 1, expected 2; regenerate with"):
        load_dataset(copy)
    _edit_meta(copy, format_version=2, steps=4)
    with pytest.raises(UserError, match=r"pixels.npy is uint8 \(12, 4, 16, 16, 3\), meta.json "
                                        r"says uint8 \(12, 5, 16, 16, 3\)"):
        load_dataset(copy)


def test_empty_and_missing_datasets_fail_clearly(copy, tmp_path):
    _edit_meta(copy, episodes=0)
    with pytest.raises(UserError, match="empty"):
        load_dataset(copy)
    with pytest.raises(UserError, match="episodes must be positive"):
        generate_dataset(**{**SMALL, "episodes": 0}, out=tmp_path / "none")
    with pytest.raises(UserError, match="does not exist; generate it with: python -m data_gen"):
        load_dataset(tmp_path / "nowhere")
