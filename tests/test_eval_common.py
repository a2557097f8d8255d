"""eval.common, what the evaluation commands share: a missing, unreadable, foreign, unknown or
crafted checkpoint, an unwritable output and an absent device are refused with one line by
every command, and a crafted checkpoint's payload does not run."""

from pathlib import Path

import pytest
import torch
from conftest import exit_stderr

from eval import control, latent_map, observability
from eval.common import env_at_dt, error_text
from nvae.errors import UserError


def test_bad_checkpoints_and_outputs_fail_with_one_line(tiny_checkpoint, tmp_path, capsys):
    text_file = tmp_path / "notes.txt"
    text_file.write_text("not a checkpoint")
    foreign = tmp_path / "foreign.ckpt"
    torch.save({"state_dict": {}}, foreign)
    unknown = tmp_path / "unknown.ckpt"
    torch.save({"model_class": "models:Nope"}, unknown)
    cases = [
        ([str(tmp_path / "missing.ckpt")], "checkpoint not found"),
        ([str(text_file)], "not a readable checkpoint"),
        ([str(foreign)], "not a checkpoint of this project"),
        ([str(unknown)], "unknown model class"),
    ]
    for module in (latent_map, control, observability):
        for argv, message in cases:
            err = exit_stderr(module.main, [*argv, "--out", str(tmp_path / "out")], capsys)
            assert message in err and len(err.strip().splitlines()) == 1, (module, message, err)
    err = exit_stderr(latent_map.main, [str(tiny_checkpoint), "--out", str(text_file / "sub")], capsys)
    assert "cannot write to output directory" in err
    if not torch.cuda.is_available():
        err = exit_stderr(observability.main, [str(tiny_checkpoint), "--out", str(tmp_path), "--device", "cuda"], capsys)
        assert "CUDA is not available" in err


class _Payload:
    """Unpickling this object creates the file ``marker`` (a stand-in for arbitrary code)."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return Path.touch, (self.marker,)


def test_crafted_checkpoint_is_refused_and_its_payload_does_not_run(tiny_checkpoint, tmp_path, capsys):
    checkpoint = torch.load(tiny_checkpoint, weights_only=True)
    marker = tmp_path / "payload-ran"
    crafted = tmp_path / "crafted.ckpt"
    torch.save({**checkpoint, "hyper_parameters": {**checkpoint["hyper_parameters"], "lr": _Payload(marker)}}, crafted)
    for module in (latent_map, control, observability):
        err = exit_stderr(module.main, [str(crafted), "--out", str(tmp_path / "out")], capsys)
        assert "refused to load" in err and len(err.strip().splitlines()) == 1, err
    assert not marker.exists()
    torch.load(crafted, weights_only=False)  # the payload is real: unpickled without the guard, it runs
    assert marker.exists()


def test_env_at_dt_runs_the_environment_at_the_models_step():
    assert env_at_dt("pointmass", 0.5).dt == pytest.approx(0.5)  # its own
    assert env_at_dt("pointmass", 0.2).dt == pytest.approx(0.2)  # 10 physics steps of 0.02 s
    with pytest.raises(UserError, match="no whole number"):
        env_at_dt("pointmass", 0.03)


def test_a_dense_wide_figure_is_saved_small_and_keeps_its_colours(tmp_path):
    """A 25 × 12 inch figure of 40 000 coloured scatter points, the size of a 7-joint latent map:
    at most MAX_FIGURE_SIDE pixels wide, a few hundred KB, and a red point stays red."""
    import numpy as np
    from matplotlib.figure import Figure
    from PIL import Image

    from eval.common import MAX_FIGURE_SIDE, save_figure

    rng = np.random.default_rng(0)
    fig = Figure(figsize=(25, 12))
    for k in range(12):
        ax = fig.add_subplot(2, 6, k + 1)
        ax.scatter(*rng.uniform(size=(2, 3000)), c=rng.uniform(size=(3000, 3)), s=4)
    marker = fig.add_axes((0.0, 0.0, 0.05, 0.05))
    marker.set_facecolor((1.0, 0.0, 0.0))
    path = save_figure(fig, tmp_path / "map.png")
    with Image.open(path) as image:
        assert max(image.size) <= MAX_FIGURE_SIDE and image.mode == "P"
        corner = np.asarray(image.convert("RGB"))[-5, 5]
    assert path.stat().st_size < 300_000
    assert corner[0] > 200 and corner[1] < 60 and corner[2] < 60


def test_errors_are_in_the_state_unit_and_small_ones_are_not_shown_as_zero():
    assert error_text(0.0078, "m") == "7.8 mm"
    assert error_text(0.00003, "m") == "0.03 mm"
    assert error_text(0.0, "m") == "0.0 mm"
    assert error_text(0.0123, "rad") == "0.012 rad"
    assert error_text(0.00012, "rad") == "0.00012 rad"
