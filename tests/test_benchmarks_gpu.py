"""benchmarks.gpu: the check runs through on the CPU (its numbers then say nothing of a GPU), with
train.py end to end on the tiny config; on a machine with CUDA, the training step is free of
host-device synchronisation and the check's device is named."""

import json

import pytest
import torch
from conftest import TINY_TRAIN_ARGS

from benchmarks import gpu

TINY = ["--episodes", "6", "--steps", "4", "--image-size", "16", "--seq-len", "2", "--batch-size", "2",
        "--num-workers", "0", "--warmup", "1", "--timed-steps", "2", "--cpu-steps", "2", "--sync-steps", "2"]



def test_the_check_runs_on_the_cpu_with_train_py_end_to_end(tmp_path):
    summary = gpu.main(["--device", "cpu", *TINY, "--fit-steps", "2", "--root", str(tmp_path / "data"),
                        "--out", str(tmp_path / "out"), "--fit-args", *TINY_TRAIN_ARGS])
    assert summary["device"] == "cpu" and summary["sync_free"]["passed"] is None
    assert list(summary["images_per_s"]) == ["32-true"] and summary["pipeline_images_per_s"] > 0
    fit = summary["end_to_end"]
    assert fit["returncode"] == 0 and fit["p_control"].startswith("P control") and "TMP" in fit["command"]
    assert json.loads((tmp_path / "out" / "gpu.json").read_text())["device"] == "cpu"
    assert "# The GPU path" in (tmp_path / "out" / "gpu.md").read_text()


def test_cuda_asked_for_without_cuda_is_a_usage_error(tmp_path, capsys):
    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    with pytest.raises(SystemExit) as exit_info:
        gpu.main(["--device", "cuda", "--out", str(tmp_path)])
    assert exit_info.value.code == 2 and "sees no CUDA device" in capsys.readouterr().err


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_the_training_step_on_cuda_never_waits_for_the_device(tmp_path):
    summary = gpu.main(["--device", "cuda", *TINY, "--fit-steps", "0", "--root", str(tmp_path / "data"),
                        "--out", str(tmp_path / "out")])
    assert summary["sync_free"]["passed"], summary["sync_free"]["error"]
    assert summary["device"] != "cpu"
