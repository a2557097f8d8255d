"""models.callbacks: the training-time control check, the action-axes check and the one-step
predictions, logged at validation."""

import io

import lightning as L
import numpy as np
import pytest
from lightning.pytorch.loggers import TensorBoardLogger
from PIL import Image
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from data_gen import SequenceDataModule
from controllers.axes import Episodes, action_agreement
from controllers.episode import quick_control
from models import NVAE, load_checkpoint
from models.callbacks import ActionAxesLogger, ControlLogger, PredictionLogger, image_grid
from nvae.images import pixels_to_tensor
from nvae.metrics import reconstruction_gain


def validate(checkpoint, callback, **trainer_options) -> tuple[L.Trainer, L.LightningModule]:
    """One validation batch of the checkpoint's model on its own dataset, with ``callback`` (one or
    a list)."""
    model, data_hparams = load_checkpoint(checkpoint)
    trainer = L.Trainer(callbacks=callback if isinstance(callback, list) else [callback], limit_val_batches=1, enable_progress_bar=False,
                        enable_model_summary=False, accelerator="cpu", **{"logger": False, **trainer_options})
    hparams = {k: v for k, v in data_hparams.items() if not k.startswith("_")}
    trainer.validate(model, datamodule=SequenceDataModule(**hparams), verbose=False)
    return trainer, model


def test_control_logger_logs_the_quick_control_of_its_horizon_at_validation(tiny_checkpoint, small_pointmass_env):
    """1.5 simulated seconds are 3 steps of the point mass's Δt = 0.5 s; the callback logs the
    success rate and the median final error of :func:`controllers.episode.quick_control` over them
    (Kp = 8, tolerance 0.05, seed 0)."""
    trainer, model = validate(tiny_checkpoint, ControlLogger(episodes=1, horizon_seconds=1.5))
    expected = quick_control(model, small_pointmass_env, episodes=1, horizon=3, kp=8.0, tolerance=0.05, seed=0)
    assert float(trainer.callback_metrics["val/control_success"]) == expected["success_rate"]
    assert float(trainer.callback_metrics["val/control_final_error"]) == pytest.approx(expected["final_error_median"])


def test_control_logger_on_matched_axes_controls_the_axes_matched_on_the_validation_episodes(
        tiny_checkpoint, small_pointmass_env):
    """With ``axes="matched"`` the callback logs the quick control on the latent axes and signs
    that :func:`eval.control.control_axes` matches on the validation episodes of the dataset."""
    trainer, model = validate(tiny_checkpoint, ControlLogger(episodes=2, horizon_seconds=1.5, axes="matched"))
    episodes = trainer.datamodule.val_episodes()
    validation = Episodes(episodes["pixels"], episodes["state"], episodes["action"], "validation")
    expected = quick_control(model, small_pointmass_env, episodes=2, horizon=3, seed=0, axes="matched",
                             validation=validation)
    assert float(trainer.callback_metrics["val/control_final_error"]) == pytest.approx(expected["final_error_median"])
    with pytest.raises(ValueError, match="unknown axes 'state'"):
        ControlLogger(axes="state")


def test_action_axes_logger_logs_the_evaluations_check_on_the_validation_episodes(tiny_checkpoint):
    """The logged agreement and least own-axis r are those of :func:`controllers.axes.action_agreement`
    of the model on the validation episodes of its dataset."""
    trainer, model = validate(tiny_checkpoint, ActionAxesLogger())
    episodes = trainer.datamodule.val_episodes()
    record = action_agreement(model, ["fx", "fy"], Episodes(episodes["pixels"], episodes["state"], episodes["action"],
                                                            "validation"))
    assert float(trainer.callback_metrics["val/action_agreement"]) == float(record["agrees"])
    assert float(trainer.callback_metrics["val/action_own_r_min"]) == pytest.approx(
        min(e["own_r"] for e in record["per_action"]), abs=1e-6)
    margin = sum(abs(e["r"]) for e in record["per_action"]) - sum(e["own_r"] for e in record["per_action"])
    assert float(trainer.callback_metrics["val/action_axes_margin"]) == pytest.approx(margin, abs=1e-5)
    assert margin >= 0 and (margin > 0) == (not record["agrees"])


def test_prediction_logger_scores_and_draws_one_pass_of_the_model(tiny_checkpoint, tmp_path, monkeypatch):
    """The model predicts once per validation, over the first ``windows`` held-out windows (here
    the whole batch of 4): the logged gain is the reconstruction gain of those predictions, and
    the TensorBoard grid is their first window (targets, predictions, reconstructions)."""
    calls = []
    one_step_predictions = NVAE.one_step_predictions  # the tiny run trains the NVAE

    def recorded(self, batch):
        calls.append((len(batch["pixels"]), one_step_predictions(self, batch)))
        return calls[-1][1]

    monkeypatch.setattr(NVAE, "one_step_predictions", recorded)
    logger = TensorBoardLogger(tmp_path, name="validation")
    trainer, _ = validate(tiny_checkpoint, PredictionLogger(max_steps=8, windows=16), logger=logger)
    ((windows, rows),) = calls
    assert windows == 4
    gain = reconstruction_gain(rows["prediction"].flatten(0, 1), rows["target"].flatten(0, 1))
    assert float(trainer.callback_metrics["val/prediction_gain"]) == pytest.approx(float(gain))
    logger.experiment.flush()
    events = EventAccumulator(logger.log_dir, size_guidance={"images": 0})
    events.Reload()
    (image,) = events.Images("one_step_predictions")
    drawn = np.asarray(Image.open(io.BytesIO(image.encoded_image_string)).convert("RGB"), dtype=float)
    expected = image_grid([rows[name][0, :8] for name in ("target", "prediction", "reconstruction")])
    np.testing.assert_allclose(drawn, expected.transpose(1, 2, 0) * 255, atol=1.0)


def test_a_drawing_decoder_is_scored_and_drawn_beside_the_trained_one(tiny_checkpoint, tmp_path):
    """With a drawing decoder the latent-map callback logs its reconstruction gain on the frames it
    scores the trained decoder's on, and the prediction grid gains a fourth row: its drawing of the
    targets from their latent means."""
    import torch

    from models.callbacks import LatentMapLogger
    from nvae.distributions import latent_mean

    checkpoint = torch.load(tiny_checkpoint, weights_only=True)
    hparams = {**checkpoint["hyper_parameters"], "drawing_frames": 8}
    state = {**NVAE(**{k: v for k, v in hparams.items() if not k.startswith("_")}).state_dict(),
             **checkpoint["state_dict"]}
    path = tmp_path / "drawing.ckpt"
    torch.save({**checkpoint, "hyper_parameters": hparams, "state_dict": state}, path)
    logger = TensorBoardLogger(tmp_path, name="validation")
    trainer, model = validate(path, [LatentMapLogger(), PredictionLogger(max_steps=3)], logger=logger)
    assert model.drawing_decoder is not None
    episodes = trainer.datamodule.val_episodes()
    pixels = episodes["pixels"].flatten(0, 1)
    columns = torch.linspace(0, len(pixels) - 1, min(len(pixels), 500)).long()
    with torch.no_grad():
        latents = latent_mean(model.encode(pixels[columns]))
        gain = reconstruction_gain(model.drawing_decoder(latents), pixels_to_tensor(pixels[columns]))
    assert float(trainer.callback_metrics["val/drawing_reconstruction_gain"]) == pytest.approx(float(gain), abs=1e-5)
    logger.experiment.flush()
    events = EventAccumulator(logger.log_dir, size_guidance={"images": 0})
    events.Reload()
    (image,) = events.Images("one_step_predictions")
    size = model.image_size
    assert (image.height, image.width) == (4 * (size + 1), 3 * (size + 1))
