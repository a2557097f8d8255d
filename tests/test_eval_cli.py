"""The evaluation entry points end to end on a tiny checkpoint, the oracle on real MuJoCo,
the training-time control callback, and one-line errors for bad input."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from tests.conftest import ROOT, untrained_model


def run_main(module, argv, capsys) -> tuple[int, str]:
    """Run an entry point that must fail; returns its exit code and its stderr."""
    with pytest.raises(SystemExit) as exit_info:
        module.main(argv)
    return exit_info.value.code, capsys.readouterr().err


# ----- every command end to end (tiny checkpoint from tests/conftest.py) -------------------


def test_latent_map_cli_end_to_end(tiny_checkpoint, tmp_path):
    from eval import latent_map

    metrics = latent_map.main([str(tiny_checkpoint), "--out", str(tmp_path / "lm"), "--grid", "4",
                               "--kl-sequences", "2", "--kl-steps", "3", "--tensorboard", str(tmp_path / "tb")])
    saved = json.loads((tmp_path / "lm" / "metrics.json").read_text())
    for key in ["correlation_matrix", "axis_matching", "pearson", "r2", "local_smoothness", "transition_prior_kl",
                "heldout_terms"]:
        assert key in saved
    assert np.isfinite(saved["transition_prior_kl"]) and saved["transition_prior_kl_key"] == "kl"
    assert 0 <= metrics["local_smoothness"] <= 1 and metrics["sampling"] == "grid"
    assert list((tmp_path / "tb").glob("events.out.tfevents.*"))


def test_control_cli_end_to_end(tiny_checkpoint, tmp_path):
    from eval import control

    metrics = control.main([str(tiny_checkpoint), "--out", str(tmp_path), "--controller", "pid", "--episodes", "2",
                            "--horizon", "3", "--u-max", "0.5", "--tensorboard", str(tmp_path / "tb")])
    assert metrics["gains"]["kp"] == 8.0 and metrics["gains"]["ki"] == 2.0 and metrics["gains"]["kd"] == 0.5
    assert np.abs(np.load(tmp_path / "trajectories.npz")["actions"]).max() <= 0.5
    for name in ["rollout.gif", "errors.png", "trajectories.png", "oracle_errors.png"]:
        assert (tmp_path / name).stat().st_size > 0
    assert list((tmp_path / "tb").glob("events.out.tfevents.*"))


def test_observability_cli_end_to_end(tiny_checkpoint, tmp_path):
    from eval import observability

    metrics = observability.main([str(tiny_checkpoint), "--out", str(tmp_path), "--grid", "3"])
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["num_states"] == 9 and np.array(saved["singular_values"]).shape == (9, metrics["latent_dim"])
    assert sum(saved["rank_histogram"]) == 9 and (tmp_path / "observability.png").stat().st_size > 0


def test_control_logger_logs_success_at_validation(tiny_checkpoint):
    import lightning as L

    from data_gen import SequenceDataModule
    from models import load_checkpoint
    from models.callbacks import ControlLogger

    model, data_hparams = load_checkpoint(tiny_checkpoint)
    trainer = L.Trainer(logger=False, callbacks=[ControlLogger(episodes=1, horizon_seconds=1.5)], limit_val_batches=1,
                        enable_progress_bar=False, enable_model_summary=False, accelerator="cpu")
    hparams = {k: v for k, v in data_hparams.items() if not k.startswith("_")}
    trainer.validate(model, datamodule=SequenceDataModule(**hparams), verbose=False)
    assert 0 <= float(trainer.callback_metrics["val/control_success"]) <= 1
    assert "val/control_final_error" in trainer.callback_metrics


# ----- the oracle reference controller, real MuJoCo -----------------------------------------


@pytest.mark.parametrize("env_name, kind, horizon", [("pointmass", "state_p", 40),
                                                     ("reacher2", "resolved_motion_rate", 80)])
def test_oracle_reaches_goals(env_name, kind, horizon, tmp_path):
    from data_gen import make_env
    from eval.control import run_control

    env = make_env(env_name, image_size=16)
    metrics = run_control(untrained_model(env), env, tmp_path, controller="oracle", episodes=3, horizon=horizon,
                          seed=1, gif=False)
    assert metrics["oracle_kind"] == kind
    assert metrics["success_rate"] == 1.0 and metrics["final_error_median"] < 0.01
    if env_name == "reacher2":
        assert metrics["ee_final_error_median"] < 1e-3  # metres, the fingertip


# ----- bad input: one line, exit status 2 --------------------------------------------------


@pytest.mark.parametrize("bad, message", [
    (["--episodes", "0"], "must be a positive integer"),
    (["--horizon", "1.5"], "invalid positive_int value"),
    (["--kp", "-1"], "must be a non-negative number"),
    (["--kd", "abc", "--controller", "pid"], "invalid non_negative_float value"),
    (["--controller", "p", "--ki", "0.5"], "has no I term"),
    (["--device", "tpu"], "unknown device"),
])
def test_control_rejects_bad_options(bad, message, tmp_path, capsys):
    from eval import control

    code, err = run_main(control, ["x.ckpt", "--out", str(tmp_path), *bad], capsys)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1


def test_bad_checkpoints_and_outputs_fail_with_one_line(tiny_checkpoint, tmp_path, capsys):
    from eval import control, latent_map, observability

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
            code, err = run_main(module, [*argv, "--out", str(tmp_path / "out")], capsys)
            assert code == 2 and message in err and len(err.strip().splitlines()) == 1, (module, message, err)
    code, err = run_main(latent_map, [str(tiny_checkpoint), "--out", str(text_file / "sub")], capsys)
    assert code == 2 and "cannot write to output directory" in err
    if not torch.cuda.is_available():
        code, err = run_main(observability, [str(tiny_checkpoint), "--out", str(tmp_path), "--device", "cuda"], capsys)
        assert code == 2 and "CUDA is not available" in err


class _Payload:
    """Unpickling this object creates the file ``marker`` (a stand-in for arbitrary code)."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return Path.touch, (self.marker,)


def test_crafted_checkpoint_is_refused_and_its_payload_does_not_run(tiny_checkpoint, tmp_path, capsys):
    from eval import control, latent_map, observability

    checkpoint = torch.load(tiny_checkpoint, weights_only=True)
    marker = tmp_path / "payload-ran"
    crafted = tmp_path / "crafted.ckpt"
    torch.save({**checkpoint, "hyper_parameters": {**checkpoint["hyper_parameters"], "lr": _Payload(marker)}}, crafted)
    for module in (latent_map, control, observability):
        code, err = run_main(module, [str(crafted), "--out", str(tmp_path / "out")], capsys)
        assert code == 2 and "refused to load" in err and len(err.strip().splitlines()) == 1, err
    assert not marker.exists()
    torch.load(crafted, weights_only=False)  # the payload is real: unpickled without the guard, it runs
    assert marker.exists()


def test_subprocess_error_is_one_line_without_traceback(tmp_path):
    env = {**os.environ, "MUJOCO_GL": "egl"}
    env.pop("NVAE_TRACEBACK", None)
    result = subprocess.run([sys.executable, "-m", "eval.control", str(tmp_path / "none.ckpt"), "--out", str(tmp_path)],
                            cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [f"error: checkpoint not found: {tmp_path / 'none.ckpt'}"]


def test_pi_oracle_reduces_the_gravity_offset_that_p_leaves(tmp_path):
    from data_gen import make_env
    from eval.control import run_control

    env = make_env("pointmass_gravity", image_size=16)
    model = untrained_model(env)
    bias = {}
    for terms, ki in (("p", 0.0), ("pi", 2.0)):
        metrics = run_control(model, env, tmp_path / terms, controller="oracle", oracle_terms=terms, ki=ki, episodes=2,
                              horizon=100, seed=0, gif=False)
        bias[terms] = metrics["final_bias"][1]  # y, the axis gravity pulls along
    assert bias["p"] < -0.005  # P settles below the goal, where Kp e balances gravity
    assert abs(bias["pi"]) < 0.5 * abs(bias["p"])
