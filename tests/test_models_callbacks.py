"""models.callbacks: the training-time control check logged at validation."""

import lightning as L

from data_gen import SequenceDataModule
from models import load_checkpoint
from models.callbacks import ControlLogger


def test_control_logger_logs_success_at_validation(tiny_checkpoint):
    model, data_hparams = load_checkpoint(tiny_checkpoint)
    trainer = L.Trainer(logger=False, callbacks=[ControlLogger(episodes=1, horizon_seconds=1.5)], limit_val_batches=1,
                        enable_progress_bar=False, enable_model_summary=False, accelerator="cpu")
    hparams = {k: v for k, v in data_hparams.items() if not k.startswith("_")}
    trainer.validate(model, datamodule=SequenceDataModule(**hparams), verbose=False)
    assert 0 <= float(trainer.callback_metrics["val/control_success"]) <= 1
    assert "val/control_final_error" in trainer.callback_metrics
