"""`train.py` end to end on the shrunk default configuration: outputs, bad input, numerical guards,
mixed precision."""

import json
import shutil
import subprocess
import sys

import pytest
import torch
from conftest import ROOT, tiny_train_args

from benchmarks.step_variants import TRAINABLE_VARIANTS
from models import NVAE, decoder_refit, load_checkpoint
from models.guards import CollapseMonitor, NumericalGuard, latent_information
from nvae.errors import UserError
from test_models import MODELS, POSTERIORS
from test_models import _batch as make_batch
from test_models import _model as make_model
from train import main
from models.resume import LAST_FILE


def test_tiny_run_writes_checkpoints_logs_and_eval(tiny_run):
    checkpoints = sorted(p.name for p in (tiny_run / "checkpoints").iterdir())
    assert LAST_FILE in checkpoints
    assert any(name.startswith("best-") for name in checkpoints)
    assert list(tiny_run.glob("events.out.tfevents.*")), "no TensorBoard event file"
    control = json.loads((tiny_run / "eval" / "control" / "metrics.json").read_text())
    assert control["episodes"] == 2 and 0.0 <= control["success_rate"] <= 1.0
    latent_map = json.loads((tiny_run / "eval" / "latent_map" / "metrics.json").read_text())
    assert len(latent_map["pearson"]) == 2


def test_the_evaluated_checkpoint_has_the_refit_decoder_and_the_resumable_one_does_not(tiny_run):
    best = next((tiny_run / "checkpoints").glob("best-*.ckpt"))
    assert torch.load(best, weights_only=True)[decoder_refit.RECORD_KEY]["steps"] == 20
    assert load_checkpoint(best)[0].hparams.decoder_fourier_bands == decoder_refit.FOURIER_BANDS
    last = torch.load(tiny_run / "checkpoints" / LAST_FILE, weights_only=True)
    assert decoder_refit.RECORD_KEY not in last and last["hyper_parameters"]["decoder_fourier_bands"] == 0


def test_checkpoint_is_self_describing(tiny_checkpoint):
    model, data_hparams = load_checkpoint(tiny_checkpoint)
    assert isinstance(model, NVAE)
    assert data_hparams["env"] == "pointmass" and data_hparams["image_size"] == 16
    assert model.hparams.dt == 0.5 and model.hparams.action_dim == 2
    checkpoint = torch.load(tiny_checkpoint, weights_only=True)
    assert checkpoint["global_step"] == 4


def test_tensorboard_has_every_loss_term_and_figures(tiny_run):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(tiny_run), size_guidance={"images": 0, "scalars": 0})
    events.Reload()
    scalars = set(events.Tags()["scalars"])
    for name in ("train/reconstruction", "train/kl", "train/loss", "val/neg_elbo", "weight/kl", "val/pearson_min"):
        assert name in scalars, f"{name} not logged; have {sorted(scalars)}"
    images = set(events.Tags()["images"])
    assert {"latent_map", "one_step_predictions"} <= images, images


# ----- bad input: one line, exit status 2 -----


def one_line_error(capsys, args: list[str]) -> str:
    """The one-line stderr message of ``train.py ARGS``, which must exit with status 2."""
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    assert exit_info.value.code == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("error: ")]
    assert len(lines) == 1, lines
    return lines[0]


@pytest.mark.parametrize(
    "extra, expected",
    [
        (["--data.env", "nope"], ["unknown env 'nope'", "pointmass", "reacher2"]),
        (["--model", "Foo"], ["unknown model 'Foo'", "E2C, NVAE, VAE, VRNN"]),
        (["--model", "models.Foo"], ["unknown model 'models.Foo'", "NVAE"]),
        (["--model.posterior", "bad"], ["--model.posterior: 'bad'", "'diagonal', 'full', 'flow'"]),
        (["--data.image_size", "abc"], ["data.image_size", "abc"]),
        (["--data.image_size", "24"], ["image_size must be a power of two", "24"]),
        (["--trainer.strategy", "nope"], ["invalid arguments", "nope"]),
    ],
)
def test_bad_names_are_one_line_errors(tmp_path, capsys, extra, expected):
    message = one_line_error(capsys, [*tiny_train_args(tmp_path), *extra])
    for part in expected:
        assert part in message, message


def test_bad_checkpoints_and_directories_are_one_line_errors(tmp_path, capsys, tiny_checkpoint):
    args = tiny_train_args(tmp_path)
    assert "checkpoint not found" in one_line_error(capsys, [*args, "--ckpt_path", str(tmp_path / "missing.ckpt")])
    foreign = tmp_path / "foreign.ckpt"
    torch.save({"state_dict": {}}, foreign)
    assert "not a checkpoint of this project" in one_line_error(capsys, [*args, "--ckpt_path", str(foreign)])
    message = one_line_error(capsys, [*args, "--ckpt_path", str(tiny_checkpoint), "--data.image_size", "24"])
    assert "trained on 16 px images" in message and "24 px" in message
    message = one_line_error(capsys, [*args, "--ckpt_path", str(tiny_checkpoint), "--model", "VAE"])
    assert "checkpoint of NVAE, not VAE" in message
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    message = one_line_error(capsys, [*args, "--trainer.logger.init_args.save_dir", str(blocker / "runs")])
    assert "cannot create the run directory" in message and "--trainer.logger.init_args.save_dir" in message


def test_dataset_image_size_must_match_the_model(tmp_path, capsys, tiny_run):
    (dataset,) = (tiny_run.parents[2] / "data").glob("pointmass-*-16px-*")
    shutil.copytree(dataset, tmp_path / "data" / dataset.name.replace("16px", "32px"))
    widths = ["--model.encoder_channels", "[8, 8, 16]", "--model.decoder_channels", "[16, 8, 8]"]
    message = one_line_error(capsys, [*tiny_train_args(tmp_path), "--data.image_size", "32", *widths])
    assert "has 16 px images but the model takes 32 px" in message


def test_traceback_on_request(tmp_path, monkeypatch):
    monkeypatch.setenv("NVAE_TRACEBACK", "1")
    with pytest.raises(UserError, match="unknown env"):
        main([*tiny_train_args(tmp_path), "--data.env", "nope"])


def test_command_line_error_has_no_traceback(tmp_path):
    result = subprocess.run([sys.executable, "train.py", *tiny_train_args(tmp_path), "--model", "Foo"],
                            cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr and "usage:" not in result.stderr
    assert result.stderr.strip().splitlines()[-1].startswith("error: unknown model 'Foo'")


# ----- numerical guards -----
def fast_args(tmp_path, *extra: str) -> list[str]:
    """The tiny run with last.ckpt every 2 steps, no validation and no evaluation."""
    return [*tiny_train_args(tmp_path), "--checkpoint.every_n_train_steps", "2", "--trainer.val_check_interval", "1000",
            "--eval_episodes", "0", "--trainer.max_steps", "6", *extra]


def poison_from_step_3(monkeypatch, poison) -> None:
    original = NVAE.loss_terms

    def loss_terms(self, batch):
        terms = original(self, batch)
        return poison(self, terms) if self.training and self.global_step >= 3 else terms

    monkeypatch.setattr(NVAE, "loss_terms", loss_terms)


def assert_last_good_checkpoint(tmp_path, step: int) -> None:
    (last,) = (tmp_path / "runs").glob("nvae/version_0/checkpoints/last.ckpt")
    checkpoint = torch.load(last, weights_only=True)
    assert checkpoint["global_step"] == step
    assert all(torch.isfinite(value).all() for value in checkpoint["state_dict"].values())


def test_nan_loss_stops_training_and_keeps_the_last_good_checkpoint(tmp_path, capsys, monkeypatch):
    poison_from_step_3(monkeypatch, lambda model, terms: {**terms, "kl": terms["kl"] * float("nan")})
    message = one_line_error(capsys, fast_args(tmp_path))
    assert "non-finite train loss at step 3" in message and "loss term 'kl'" in message, message
    assert_last_good_checkpoint(tmp_path, 2)


def test_nan_gradient_stops_training_before_the_update(tmp_path, capsys, monkeypatch):
    def poison(model, terms):  # finite loss, NaN gradient: d sqrt(0 · w) / dw = 0 · ∞
        weight = next(model.encoder.parameters())
        return {**terms, "reconstruction": terms["reconstruction"] + (weight * 0).sqrt().sum()}

    poison_from_step_3(monkeypatch, poison)
    message = one_line_error(capsys, fast_args(tmp_path))
    assert "non-finite gradient at step 3" in message and "encoder." in message, message
    assert_last_good_checkpoint(tmp_path, 2)


def test_no_checkpoint_of_non_finite_parameters():
    model = NVAE(image_size=16, encoder_channels=(8, 8), decoder_channels=(8, 8), feature_dim=8)
    with torch.no_grad():
        next(model.decoder.parameters()).fill_(float("inf"))
    with pytest.raises(UserError, match="refusing to write a checkpoint"):
        NumericalGuard().on_save_checkpoint(type("T", (), {"global_step": 7})(), model, {})


def test_latent_information_is_zero_for_a_collapsed_dimension():
    generator = torch.Generator().manual_seed(0)
    means = torch.stack([torch.randn(256, generator=generator), torch.zeros(256)], dim=-1)  # dim 1 ignores the image
    samples = means + 0.1 * torch.randn(16, 256, 2, generator=generator)
    information = latent_information(samples)
    assert information[0] > 2.0 and information[1] < 0.01


@pytest.mark.parametrize("posterior", POSTERIORS)
@pytest.mark.parametrize("name", list(MODELS))
def test_collapse_information_of_every_model(name, posterior):
    model = make_model(name, posterior)
    information = CollapseMonitor().information(model, make_batch()["pixels"])
    assert information.shape == (model.latent_dim,) and torch.isfinite(information).all()


def test_posterior_collapse_is_warned_in_console_and_tensorboard(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    args = fast_args(tmp_path, "--trainer.max_steps", "3", "--collapse.every_n_steps", "1",
                     "--collapse.patience_steps", "1", "--collapse.threshold", "1e9")
    with pytest.warns(UserWarning, match="posterior collapse"):
        cli = main(args)
    assert any(isinstance(c, CollapseMonitor) and c.warned for c in cli.trainer.callbacks)
    events = EventAccumulator(cli.trainer.log_dir, size_guidance={"tensors": 0, "scalars": 0})
    events.Reload()
    assert "collapse/min_information" in events.Tags()["scalars"]
    assert any("posterior_collapse" in tag for tag in events.Tags()["tensors"]), events.Tags()


def test_bf16_mixed_precision_trains_on_cpu(tmp_path):
    cli = main(fast_args(tmp_path, "--trainer.max_steps", "2", "--trainer.precision", "bf16-mixed"))
    assert cli.trainer.global_step == 2
    assert_last_good_checkpoint(tmp_path, 2)


@pytest.mark.parametrize("variant", TRAINABLE_VARIANTS, ids=lambda v: v.name)
def test_every_step_variant_trains_through_train_py(tmp_path, variant):
    """experiments.pointmass_variants trains each variant with these arguments."""
    cli = main(fast_args(tmp_path, "--trainer.max_steps", "1", *variant.train_args()))
    assert cli.trainer.global_step == 1
    for key, value in variant.model.items():
        assert tuple(cli.model.hparams[key]) == value
    assert cli.trainer.precision == variant.precision


# ----- per-environment settings (configs/envs/NAME.yaml) ----------------------------------


def test_every_environment_has_a_settings_file():
    from data_gen.registry import DMC_DOMAINS, ENVS
    from train import ENV_CONFIGS

    names = [*ENVS, *(f"dmc:{domain}" for domain in DMC_DOMAINS)]
    assert sorted(p.stem for p in ENV_CONFIGS.glob("*.yaml")) == sorted(name.replace(":", "_") for name in names)


def test_the_environment_is_found_on_the_command_line_or_in_a_config(tmp_path):
    from train import env_of, with_env_config

    config = tmp_path / "mine.yaml"
    config.write_text("data:\n  env: fetch\n")
    assert env_of([]) == "pointmass"
    assert env_of(["--data.env", "reacher2"]) == env_of(["--data.env=reacher2"]) == "reacher2"
    assert env_of(["--config", str(config)]) == "fetch"
    assert env_of(["--config", str(config), "--data.env", "panda"]) == "panda"
    assert with_env_config(["fit", "--data.env", "reacher2"])[:3] == ["fit", "--config", str(ROOT / "configs/envs/reacher2.yaml")]
    assert with_env_config(["validate", "--data.env", "reacher2"]) == ["validate", "--data.env", "reacher2"]


def test_environment_settings_apply_and_the_command_line_overrides_them(tmp_path, capsys, monkeypatch):
    import yaml

    import train

    (tmp_path / "reacher2.yaml").write_text("data:\n  env: reacher2\n  steps: 17\ntrainer:\n  max_steps: 77\n")
    monkeypatch.setattr(train, "ENV_CONFIGS", tmp_path)
    for extra, steps in (([], 77), (["--trainer.max_steps", "5"], 5)):
        with pytest.raises(SystemExit):
            main(["fit", "--data.env", "reacher2", *extra, "--print_config"])
        config = yaml.safe_load(capsys.readouterr().out)
        assert config["data"]["steps"] == 17 and config["trainer"]["max_steps"] == steps
