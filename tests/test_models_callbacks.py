"""models.callbacks: the training-time control check logged at validation."""

import lightning as L
import pytest

from data_gen import SequenceDataModule
from data_gen.rollout import quick_control
from models import load_checkpoint
from models.callbacks import ControlLogger


def test_control_logger_logs_the_quick_control_of_its_horizon_at_validation(tiny_checkpoint, small_pointmass_env):
    """1.5 simulated seconds are 3 steps of the point mass's Δt = 0.5 s; the callback logs the
    success rate and the median final error of :func:`data_gen.rollout.quick_control` over them
    (Kp = 8, tolerance 0.05, seed 0)."""
    model, data_hparams = load_checkpoint(tiny_checkpoint)
    trainer = L.Trainer(logger=False, callbacks=[ControlLogger(episodes=1, horizon_seconds=1.5)], limit_val_batches=1,
                        enable_progress_bar=False, enable_model_summary=False, accelerator="cpu")
    hparams = {k: v for k, v in data_hparams.items() if not k.startswith("_")}
    trainer.validate(model, datamodule=SequenceDataModule(**hparams), verbose=False)
    expected = quick_control(model, small_pointmass_env, episodes=1, horizon=3, kp=8.0, tolerance=0.05, seed=0)
    assert float(trainer.callback_metrics["val/control_success"]) == expected["success_rate"]
    assert float(trainer.callback_metrics["val/control_final_error"]) == pytest.approx(expected["final_error_median"])
