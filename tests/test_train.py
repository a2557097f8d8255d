"""`train.py` end to end on the shrunk default configuration: outputs, every model and config
file, bad input, mixed precision, the step variants, two-process DDP, per-environment settings."""

import json
import shutil
from pathlib import Path

import pytest
import torch
from conftest import (
    ROOT,
    assert_last_good_checkpoint,
    error_line,
    fast_train_args,
    run_python,
    tiny_train_args,
)

from benchmarks.step_variants import TRAINABLE_VARIANTS
from eval.common import load_model_and_env
from eval.control import run_control
from models import decoder_refit, load_checkpoint, transition_refit
from models.precision import default_precision
from models.resume import LAST_FILE
from nvae.errors import UserError
from nvae.networks import RandomFeatureDecoder
from train import main


def test_tiny_run_writes_checkpoints_logs_and_eval(tiny_run, tmp_path):
    """The run keeps a last and a best checkpoint and TensorBoard events, and evaluates the best
    checkpoint: a latent map of the 20 × 20 grid, and P control over 2 episodes of 100 steps with
    the very episodes that eval.control gives that checkpoint."""
    checkpoints = sorted(p.name for p in (tiny_run / "checkpoints").iterdir())
    assert LAST_FILE in checkpoints
    (best,) = [name for name in checkpoints if name.startswith("best-")]
    assert list(tiny_run.glob("events.out.tfevents.*")), "no TensorBoard event file"
    latent_map = json.loads((tiny_run / "eval" / "latent_map" / "metrics.json").read_text())
    assert latent_map["num_states"] == 400 and len(latent_map["pearson"]) == 2
    control = json.loads((tiny_run / "eval" / "control" / "metrics.json").read_text())
    assert (control["episodes"], control["horizon"], "oracle" in control) == (2, 100, False)
    model, env, _ = load_model_and_env(tiny_run / "checkpoints" / best)
    again = run_control(model, env, tmp_path, episodes=2, horizon=100, oracle=False, gif=False)
    assert control["success_rate"] == again["success_rate"]
    final_errors = [e["final_error"] for e in again["per_episode"]]
    assert [e["final_error"] for e in control["per_episode"]] == pytest.approx(final_errors)


def test_the_run_records_the_environment_settings_it_read_first(tiny_run):
    """The tiny run trains the point mass: its config.yaml names configs/envs/pointmass.yaml."""
    import yaml

    assert yaml.safe_load((tiny_run / "config.yaml").read_text())["env_config"] == "configs/envs/pointmass.yaml"


def test_the_evaluated_checkpoint_has_the_refit_decoder_and_the_resumable_one_does_not(tiny_run):
    best = next((tiny_run / "checkpoints").glob("best-*.ckpt"))
    written = torch.load(best, weights_only=True)
    record = written[decoder_refit.RECORD_KEY]
    # the point mass's recipe solves the refit; a tiny run's refit draws better than its decoder
    assert record["method"] == "solve" and record["kept"] == "refit"
    assert isinstance(load_checkpoint(best)[0].decoder, RandomFeatureDecoder)
    transition = written[transition_refit.RECORD_KEY]  # after the decoder's: scored through the refit decoder
    assert transition["steps"] == 20 and transition["kept"] in ("refit", "trained")
    last = torch.load(tiny_run / "checkpoints" / LAST_FILE, weights_only=True)
    assert decoder_refit.RECORD_KEY not in last and last["hyper_parameters"]["decoder_features"] == 0
    assert transition_refit.RECORD_KEY not in last


def test_tensorboard_has_every_loss_term_and_figures(tiny_run):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(tiny_run), size_guidance={"images": 0, "scalars": 0})
    events.Reload()
    scalars = set(events.Tags()["scalars"])
    for name in ("train/reconstruction", "train/kl", "train/loss", "val/neg_elbo", "weight/kl", "val/pearson_min"):
        assert name in scalars, f"{name} not logged; have {sorted(scalars)}"
    images = set(events.Tags()["images"])
    assert {"latent_map", "one_step_predictions"} <= images, images


# ----- every model, posterior and config file, one batch each -----


@pytest.fixture(scope="module")
def data_root(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("zoo")


def _fast_dev_run(tmp: Path, *extra: str):
    args = tiny_train_args(tmp)
    cli = main([args[0], *extra, *args[1:], "--trainer.fast_dev_run", "1"])
    assert cli.trainer.global_step == 1
    return cli.model


@pytest.mark.parametrize("name", ["NVAE", "VAE", "VRNN", "E2C"])
def test_train_fast_dev_run_every_model(name, data_root):
    """One batch of train.py trains each model class named by --model (a flow or full-covariance
    posterior)."""
    model = _fast_dev_run(data_root, "--model", name, "--model.posterior", "flow" if name == "NVAE" else "full")
    assert type(model).__name__ == name


@pytest.mark.parametrize("name, posterior", [("NVAE", "full"), ("VAE", "full"), ("NVAE", "flow")])
def test_every_posterior_trains_in_bf16_mixed_precision(name, posterior, data_root):
    """torch's triangular solve has no bf16 CPU kernel; the full-covariance head works in fp32."""
    model = _fast_dev_run(data_root, "--model", name, "--model.posterior", posterior, "--trainer.precision", "bf16-mixed")
    assert type(model).__name__ == name


@pytest.mark.parametrize("config", sorted((ROOT / "configs").glob("*.yaml")), ids=lambda p: p.stem)
def test_train_fast_dev_run_every_config(config, data_root):
    """One batch of train.py with each file of configs/ trains the model class the file names."""
    model = _fast_dev_run(data_root, "--config", str(config))
    assert type(model).__module__ == f"models.{config.stem}"


# ----- bad input: one line, exit status 2 -----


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
        (["--decoder_refit_lr", "0"], ["--decoder_refit_lr must be positive", "0"]),
        (["--decoder_refit_batch", "0"], ["--decoder_refit_batch must be >= 1", "0"]),
        (["--decoder_refit_stem_hidden", "-1"], ["--decoder_refit_stem_hidden must be >= 0", "-1"]),
        (["--decoder_refit_frames", "-5"], ["--decoder_refit_frames must be >= 0", "-5"]),
        (["--transition_refit_lr", "-1"], ["--transition_refit_lr must be positive", "-1"]),
    ],
)
def test_bad_names_are_one_line_errors(tmp_path, capsys, extra, expected):
    message = error_line(main, [*tiny_train_args(tmp_path), *extra], capsys)
    for part in expected:
        assert part in message, message


def test_bad_checkpoints_and_directories_are_one_line_errors(tmp_path, capsys, tiny_checkpoint):
    args = tiny_train_args(tmp_path)
    assert "checkpoint not found" in error_line(main, [*args, "--ckpt_path", str(tmp_path / "missing.ckpt")], capsys)
    foreign = tmp_path / "foreign.ckpt"
    torch.save({"state_dict": {}}, foreign)
    assert "not a checkpoint of this project" in error_line(main, [*args, "--ckpt_path", str(foreign)], capsys)
    message = error_line(main, [*args, "--ckpt_path", str(tiny_checkpoint), "--data.image_size", "24"], capsys)
    assert "trained on 16 px images" in message and "24 px" in message
    message = error_line(main, [*args, "--ckpt_path", str(tiny_checkpoint), "--model", "VAE"], capsys)
    assert "checkpoint of NVAE, not VAE" in message
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    message = error_line(main, [*args, "--trainer.logger.init_args.save_dir", str(blocker / "runs")], capsys)
    assert "cannot create the run directory" in message and "--trainer.logger.init_args.save_dir" in message


def test_dataset_image_size_must_match_the_model(tmp_path, capsys, tiny_run):
    (dataset,) = (tiny_run.parents[2] / "data").glob("pointmass-*-16px-*")
    shutil.copytree(dataset, tmp_path / "data" / dataset.name.replace("16px", "32px"))
    widths = ["--model.encoder_channels", "[8, 8, 16]", "--model.decoder_channels", "[16, 8, 8]"]
    message = error_line(main, [*tiny_train_args(tmp_path), "--data.image_size", "32", *widths], capsys)
    assert "has 16 px images but the model takes 32 px" in message


def test_traceback_on_request(tmp_path, monkeypatch):
    monkeypatch.setenv("NVAE_TRACEBACK", "1")
    with pytest.raises(UserError, match="unknown env"):
        main([*tiny_train_args(tmp_path), "--data.env", "nope"])


def test_command_line_error_has_no_traceback(tmp_path):
    result = run_python("train.py", *tiny_train_args(tmp_path), "--model", "Foo")
    assert result.returncode == 2
    assert "Traceback" not in result.stderr and "usage:" not in result.stderr
    assert result.stderr.strip().splitlines()[-1].startswith("error: unknown model 'Foo'")


# ----- precision, step variants, processes -----


def test_bf16_mixed_precision_trains_on_cpu(tmp_path, no_evaluation):
    cli = main(fast_train_args(tmp_path, "--trainer.max_steps", "2", "--trainer.precision", "bf16-mixed"))
    assert cli.trainer.global_step == 2
    assert_last_good_checkpoint(tmp_path, 2)


def test_eval_axes_also_sets_the_axes_of_the_training_time_control_check(tmp_path, no_evaluation):
    from models.callbacks import ControlLogger

    for axes in ("matched", "model"):
        cli = main(fast_train_args(tmp_path / axes, "--trainer.max_steps", "1", "--eval_axes", axes))
        (logger,) = [c for c in cli.trainer.callbacks if isinstance(c, ControlLogger)]
        assert logger.axes == axes


@pytest.mark.parametrize("variant", TRAINABLE_VARIANTS, ids=lambda v: v.name)
def test_every_step_variant_trains_through_train_py(tmp_path, variant, no_evaluation):
    """experiments.pointmass_variants trains each variant with these arguments."""
    cli = main(fast_train_args(tmp_path, "--trainer.max_steps", "1", *variant.train_args()))
    assert cli.trainer.global_step == 1
    for key, value in variant.model.items():
        assert tuple(cli.model.hparams[key]) == value
    assert cli.trainer.precision == variant.precision


def test_two_process_ddp_trains_and_checkpoints_every_rank_rng(tmp_path):
    result = run_python("train.py", *tiny_train_args(tmp_path), "--eval_episodes", "0",
                        "--trainer.accelerator", "cpu", "--trainer.devices", "2", "--trainer.strategy", "ddp",
                        "--collapse.every_n_steps", "2", timeout=180)  # the collapse check all-reduces across ranks
    assert result.returncode == 0, result.stderr[-3000:]
    run_dir = tmp_path / "runs" / "nvae" / "version_0"
    assert sorted(p.name for p in run_dir.parent.iterdir()) == ["version_0"], "ranks disagreed on the run directory"
    checkpoint = torch.load(run_dir / "checkpoints" / LAST_FILE, weights_only=True)
    assert checkpoint["global_step"] == 4
    ranks = checkpoint["callbacks"]["RNGState"]["ranks"]
    assert len(ranks) == 2 and not torch.equal(ranks[0]["torch"], ranks[1]["torch"]), "ranks share one random stream"
    assert (run_dir / "eval" / "latent_map" / "metrics.json").is_file(), "rank 0 did not evaluate"


# ----- per-environment settings (configs/envs/NAME.yaml) ----------------------------------


def test_every_environment_has_a_settings_file():
    from data_gen.registry import DMC_DOMAINS, ENV_CONFIGS, ENVS

    names = [*ENVS, *(f"dmc:{domain}" for domain in DMC_DOMAINS)]
    assert sorted(p.stem for p in ENV_CONFIGS.glob("*.yaml")) == sorted(name.replace(":", "_") for name in names)


@pytest.mark.parametrize("path", sorted((ROOT / "configs" / "envs").glob("*.yaml")), ids=lambda p: p.stem)
def test_every_environment_settings_file_parses_through_the_cli(path, capsys):
    """``--print_config`` of each file's environment: every key of the file and of its shared base
    is an option (a misspelt one fails the parse), and the parsed config holds their merged values."""
    import yaml

    from data_gen.registry import env_configs, env_settings

    env = yaml.safe_load(path.read_text())["data"]["env"]
    settings = env_settings(env)
    with pytest.raises(SystemExit) as exit_info:
        main(["fit", "--data.env", env, "--print_config"])
    assert exit_info.value.code in (0, None)
    parsed = yaml.safe_load(capsys.readouterr().out)
    assert parsed["env_config"] == ", ".join(str(p.relative_to(ROOT)) for p in env_configs(env))
    assert env_configs(env)[-1] == path

    def found(expected: dict, config: dict, where: str) -> None:
        for key, value in expected.items():
            here = config["init_args"] if "init_args" in config and key not in config else config
            if isinstance(value, dict):
                found(value, here[key], f"{where}{key}.")
            else:
                assert here[key] == value, f"{path.name}: {where}{key}"

    found(settings, parsed, "")


def test_the_environment_is_found_on_the_command_line_or_in_a_config(tmp_path):
    from train import env_of, with_env_config

    config = tmp_path / "mine.yaml"
    config.write_text("data:\n  env: fetch\n")
    assert env_of([]) == "pointmass"
    assert env_of(["--data.env", "reacher2"]) == env_of(["--data.env=reacher2"]) == "reacher2"
    assert env_of(["--config", str(config)]) == "fetch"
    assert env_of(["--config", str(config), "--data.env", "panda"]) == "panda"
    applied = ["fit", "--config", str(ROOT / "configs/envs/reacher2.yaml"), "--env_config", "configs/envs/reacher2.yaml"]
    assert with_env_config(["fit", "--data.env", "reacher2"])[:5] == applied
    assert with_env_config(["validate", "--data.env", "reacher2"]) == ["validate", "--data.env", "reacher2"]
    base, own = ROOT / "configs/envs/base/panda.yaml", ROOT / "configs/envs/panda_base3.yaml"
    assert with_env_config(["fit", "--data.env", "panda_base3"])[:7] == [
        "fit", "--config", str(base), "--config", str(own), "--env_config",
        "configs/envs/base/panda.yaml, configs/envs/panda_base3.yaml"]
    assert with_env_config(["fit", "--data.env", "data_gen.panda:PandaMarkerEnv"])[:3] == ["fit", "--config", str(base)]


def test_every_shared_base_is_some_environments_and_its_settings_are_merged_under_the_environments():
    """Each file of configs/envs/base is the ``config_base`` of a built-in environment, and an
    environment's own file overrides its base key by key."""
    from data_gen.registry import ENVS, env_class, env_settings, merged

    bases = {p.stem for p in (ROOT / "configs" / "envs" / "base").glob("*.yaml")}
    assert bases and bases <= {env_class(name).config_base for name in ENVS}
    assert env_settings("panda_base3")["model"]["transition_warmup_steps"] == 1000  # from the base
    assert env_settings("panda_base3")["data"]["env"] == "panda_base3"
    assert merged({"model": {"a": 1, "b": 2}, "c": 3}, {"model": {"b": 4}}) == {"model": {"a": 1, "b": 4}, "c": 3}


def test_environment_settings_apply_and_the_command_line_overrides_them(tmp_path, capsys, monkeypatch):
    import yaml

    from data_gen import registry

    (tmp_path / "reacher2.yaml").write_text("data:\n  env: reacher2\n  steps: 17\ntrainer:\n  max_steps: 77\n")
    monkeypatch.setattr(registry, "ENV_CONFIGS", tmp_path)
    for extra, steps in (([], 77), (["--trainer.max_steps", "5"], 5)):
        with pytest.raises(SystemExit):
            main(["fit", "--data.env", "reacher2", *extra, "--print_config"])
        config = yaml.safe_load(capsys.readouterr().out)
        assert config["data"]["steps"] == 17 and config["trainer"]["max_steps"] == steps


@pytest.mark.parametrize("amx, avx512_bf16, expected", [(True, False, "bf16-mixed"), (False, True, "bf16-mixed"),
                                                        (False, False, "32-true")])
def test_training_runs_in_bf16_only_where_the_cpu_computes_bf16(monkeypatch, amx, avx512_bf16, expected):
    """On a machine without CUDA the default precision is bf16 mixed exactly where the CPU has AMX
    tiles or AVX-512 BF16."""
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: amx, raising=False)
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: avx512_bf16, raising=False)
    assert default_precision() == expected
