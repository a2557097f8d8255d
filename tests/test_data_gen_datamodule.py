"""Training on an existing dataset directory (``--data.path``): the numpy example of
docs/examples/write_dataset.py, trained on and evaluated from its frames and true states."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from conftest import ROOT, tiny_train_args
from nvae.errors import UserError

EXAMPLE = ROOT / "docs" / "examples" / "write_dataset.py"


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    """A dataset written by the numpy example: 8 episodes of 6 actions, 16 px."""
    out = tmp_path_factory.mktemp("recording") / "numpy_dataset"
    subprocess.run([sys.executable, str(EXAMPLE), str(out), "--episodes", "8", "--steps", "6", "--image-size", "16"],
                   check=True, capture_output=True, timeout=120)
    return out


def one_line_error(capsys, main, argv: list[str]) -> str:
    """The one-line ``error:`` message of an entry point that must exit with status 2."""
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if "error: " in line]
    assert len(lines) == 1, lines
    return lines[0]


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

    message = one_line_error(capsys, control.main, [str(checkpoint), "--out", str(tmp_path / "control")])
    assert "eval.control needs an environment" in message and "--data.env" in message
    message = one_line_error(capsys, latent_map.main, [str(checkpoint), "--out", str(tmp_path / "map2")])
    assert "eval.latent_map needs an environment" in message and "--data.path" in message


def test_a_bad_dataset_directory_is_a_one_line_error(recording, tmp_path, capsys):
    import shutil

    from train import main

    broken = tmp_path / "broken"
    shutil.copytree(recording, broken)
    meta = json.loads((broken / "meta.json").read_text())
    (broken / "meta.json").write_text(json.dumps({k: v for k, v in meta.items() if k != "dt"}))
    message = one_line_error(capsys, main, [*tiny_train_args(tmp_path), "--data.path", str(broken)])
    assert "lacks 'dt'" in message and "write it again in the format of data_gen/dataset.py" in message

    (broken / "meta.json").write_text(json.dumps(meta))
    with open(broken / "data" / "state.npy", "r+b") as file:
        file.truncate(file.seek(0, 2) - 4)
    message = one_line_error(capsys, main, [*tiny_train_args(tmp_path), "--data.path", str(broken)])
    assert "state.npy is truncated" in message

    message = one_line_error(capsys, main, [*tiny_train_args(tmp_path), "--data.path", str(tmp_path / "nothing")])
    assert "does not exist" in message


def test_the_dataset_names_the_environment_and_its_settings(recording, tmp_path):
    from data_gen import SequenceDataModule
    from train import ENV_CONFIGS, env_of, with_env_config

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
