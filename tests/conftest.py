"""Shared fixtures and builders: the real configuration, shrunk (tiny images and datasets, few
steps, CPU, small networks), built once where it is expensive and never modified."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

os.environ.setdefault("MUJOCO_GL", "egl")

from data_gen.registry import ENVS, env_class  # noqa: E402 - after MUJOCO_GL, which MuJoCo reads on import
from models import E2C, NVAE, VAE, VRNN  # noqa: E402
from models.resume import LAST_FILE  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

if "PYTEST_XDIST_WORKER_COUNT" in os.environ:  # one process per core (pyproject's -n auto): a thread each, not all
    torch.set_num_threads(max(1, (os.cpu_count() or 1) // int(os.environ["PYTEST_XDIST_WORKER_COUNT"])))

# ----- train.py -----------------------------------------------------------------------------

# The default `train.py` configuration, shrunk: 16 × 16 images, an 8-episode dataset, 4 steps.
TINY_TRAIN_ARGS = [
    "--data.image_size", "16",
    "--data.episodes", "8",
    "--data.steps", "6",
    "--data.seq_len", "4",
    "--data.batch_size", "4",
    "--data.val_fraction", "0.25",
    "--data.workers", "1",
    "--model.encoder_channels", "[8, 16]",
    "--model.decoder_channels", "[16, 8]",
    "--model.feature_dim", "32",
    "--model.kl_begin_step", "1",
    "--model.kl_end_step", "3",
    "--trainer.max_steps", "4",
    "--trainer.val_check_interval", "2",
    "--trainer.limit_val_batches", "1",
    "--trainer.log_every_n_steps", "1",
    "--trainer.enable_progress_bar", "false",
    "--eval_episodes", "2",
    "--decoder_refit_steps", "20",
    "--transition_refit_steps", "20",
]


def tiny_train_args(tmp: Path) -> list[str]:
    """``train.py fit`` arguments for the tiny run, writing under ``tmp``."""
    return ["fit", *TINY_TRAIN_ARGS, "--data.root", str(tmp / "data"), "--trainer.logger.init_args.save_dir", str(tmp / "runs")]


def fast_train_args(tmp: Path, *extra: str) -> list[str]:
    """The tiny run with last.ckpt every 2 steps, no validation and no control episodes, 6 steps
    (with the fixture ``no_evaluation``, no evaluation after fit at all)."""
    return [*tiny_train_args(tmp), "--checkpoint.every_n_train_steps", "2", "--trainer.val_check_interval", "1000",
            "--eval_episodes", "0", "--trainer.max_steps", "6", *extra]


@pytest.fixture
def no_evaluation(monkeypatch) -> None:
    """`train.py fit` skips the evaluation after fit (``eval.report.report_run``, mostly figure
    drawing), for tests of the training alone; the tiny run's tests check the evaluation."""
    import eval.report

    monkeypatch.setattr(eval.report, "report_run", lambda *args, **kwargs: {})


def assert_last_good_checkpoint(tmp: Path, step: int) -> None:
    """The run under ``tmp`` left a last.ckpt of step ``step`` whose weights are all finite."""
    (last,) = (tmp / "runs").glob(f"nvae/version_0/checkpoints/{LAST_FILE}")
    checkpoint = torch.load(last, weights_only=True)
    assert checkpoint["global_step"] == step
    assert all(torch.isfinite(value).all() for value in checkpoint["state_dict"].values())


# ----- entry points that must fail ----------------------------------------------------------


def exit_stderr(main, argv: list[str], capsys) -> str:
    """The stderr of ``main(argv)``, an entry point that must exit with status 2."""
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    return capsys.readouterr().err


def error_line(main, argv: list[str], capsys) -> str:
    """The one line with ``error: `` of the stderr of ``main(argv)``, which must exit with status 2
    (other lines, Lightning's for instance, may surround it; argparse prefixes the program's name)."""
    lines = [line for line in exit_stderr(main, argv, capsys).splitlines() if "error: " in line]
    assert len(lines) == 1, lines
    return lines[0]


def python_env(**extra: str) -> dict[str, str]:
    """The environment of a child ``python``: this checkout first on PYTHONPATH, EGL rendering."""
    path = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    return {**os.environ, "PYTHONPATH": path, "MUJOCO_GL": "egl", **extra}


def start_python(*args: str) -> subprocess.Popen:
    """``python ARGS`` started in the repository root, text stdout and stderr piped."""
    return subprocess.Popen([sys.executable, *args], cwd=ROOT, env=python_env(), text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def run_python(*args: str, timeout: float = 120, **env: str) -> subprocess.CompletedProcess:
    """``python ARGS`` run to the end in the repository root with the variables ``env`` set, its
    output captured as text."""
    return subprocess.run([sys.executable, *args], cwd=ROOT, env=python_env(**env), capture_output=True, text=True,
                          timeout=timeout)


# ----- models -------------------------------------------------------------------------------

TINY_NETWORKS = {"encoder_channels": (8, 16), "decoder_channels": (16, 8), "feature_dim": 32}
B, T, SIZE, D = 2, 4, 16, 2  # the tiny batch: sequences, actions per sequence, image side, latent size
TINY_MODEL = {"image_size": SIZE, **TINY_NETWORKS}
POSTERIORS = ["diagonal", "full", "flow"]
MODELS = {  # id: (class, extra options, loss-term keys with a closed-form KL)
    "NVAE": (NVAE, {}, {"reconstruction", "kl"}),
    "NVAE-full-bias": (NVAE, {"transition": "full", "acceleration_bias": True}, {"reconstruction", "kl"}),
    "NVAE-fixed-present": (NVAE, {"transition": "fixed", "reconstruction": "present"}, {"reconstruction", "kl"}),
    "VAE": (VAE, {}, {"reconstruction", "kl"}),
    "VRNN": (VRNN, {"hidden_dim": 16, "prior_hidden": 16}, {"reconstruction", "kl"}),
    "E2C": (E2C, {}, {"reconstruction", "prediction", "kl", "transition_kl"}),
}


def tiny_batch(seed: int = 1) -> dict[str, torch.Tensor]:
    """A random batch of ``B`` sequences of ``T`` actions and ``T + 1`` frames of ``SIZE`` px."""
    g = torch.Generator().manual_seed(seed)
    return {
        "pixels": torch.randint(0, 256, (B, T + 1, SIZE, SIZE, 3), generator=g, dtype=torch.uint8),
        "action": torch.rand(B, T, D, generator=g) * 2 - 1,
        "state": torch.rand(B, T + 1, D, generator=g),
    }


def tiny_model(name: str, posterior: str, seed: int = 0):
    """The model ``MODELS[name]`` with ``posterior``, small networks, initialised from ``seed``."""
    cls, options, _ = MODELS[name]
    torch.manual_seed(seed)
    return cls(posterior=posterior, **TINY_MODEL, **options)


def seeded_loss(model, batch: dict[str, torch.Tensor], seed: int = 2) -> tuple[dict[str, torch.Tensor], torch.Tensor]:
    """The model's loss terms on ``batch`` from the random stream ``seed``, and their weighted sum;
    the terms must have the keys of the weights."""
    torch.manual_seed(seed)
    terms = model.loss_terms(batch)
    weights = model.loss_weights()
    assert terms.keys() == weights.keys()
    return terms, sum(weights[k] * v for k, v in terms.items())


def untrained_model(env):
    """A freshly initialised small NVAE for ``env``'s images and actions, in eval mode."""
    return NVAE(image_size=env.image_size, action_dim=len(env.action_names), **TINY_NETWORKS).eval()


# ----- states, environments and datasets (built once; tests reset an environment before they use it) --


@pytest.fixture
def states() -> torch.Tensor:
    """500 uniform random states of the point mass's box, [−0.3, 0.3]², seed 0."""
    return torch.rand(500, 2, generator=torch.Generator().manual_seed(0)) * 0.6 - 0.3


ARTICULATED = sorted(n for n in ENVS if getattr(env_class(n), "end_effectors", ()))  # the arms


@pytest.fixture(scope="session")
def pointmass_env():
    """The point mass at the default 64 × 64 px, seed 0."""
    from data_gen import make_env

    env = make_env("pointmass", seed=0)
    yield env
    env.close()


@pytest.fixture(scope="session")
def small_pointmass_env():
    """The point mass at 16 × 16 px, the size of the tiny models."""
    from data_gen import make_env

    env = make_env("pointmass", image_size=16)
    yield env
    env.close()


@pytest.fixture(scope="session")
def untrained(small_pointmass_env):
    """``(model, env)``: an untrained small NVAE (:func:`untrained_model`) and the 16 px point mass."""
    return untrained_model(small_pointmass_env), small_pointmass_env


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    """A 64 px point-mass dataset of 4 episodes of 5 steps, seed 3, recorded by two processes."""
    from data_gen.recording import generate_dataset

    out = tmp_path_factory.mktemp("data") / "tiny"
    return generate_dataset("pointmass", episodes=4, steps=5, seed=3, out=out, workers=2, progress=False)


# A 16 px point-mass dataset in chunks of 2 episodes, the reference of the resume and shard tests.
SMALL = dict(env="pointmass", episodes=12, steps=3, seed=7, image_size=16, chunk_episodes=2, progress=False)


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory) -> Path:
    """``SMALL``, recorded in this process without interruption or shards."""
    from data_gen.recording import generate_dataset

    return generate_dataset(**SMALL, out=tmp_path_factory.mktemp("ref") / "ref", workers=1)


def assert_same_data(a: Path, b: Path) -> None:
    """The datasets ``a`` and ``b`` hold the same arrays, file checksums included."""
    from data_gen.dataset import load_dataset

    (data_a, meta_a), (data_b, meta_b) = load_dataset(a), load_dataset(b)
    assert meta_a["arrays"] == meta_b["arrays"]  # shapes, dtypes and sha256 of every file
    assert set(data_a.keys()) == set(data_b.keys())
    for key in data_a.keys():
        assert torch.equal(data_a[key], data_b[key]), key


# ----- a tiny trained run -------------------------------------------------------------------


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    """Run directory of a tiny `train.py fit` (4 steps), with its checkpoints and eval outputs."""
    from train import main

    tmp = tmp_path_factory.mktemp("tiny_run")
    cli = main(tiny_train_args(tmp))
    return Path(cli.trainer.log_dir)


@pytest.fixture(scope="session")
def tiny_checkpoint(tiny_run: Path) -> Path:
    """The last checkpoint of the tiny run."""
    return tiny_run / "checkpoints" / LAST_FILE


@pytest.fixture(scope="session")
def trained(tiny_checkpoint):
    """``(model, env, data_hparams)`` of the tiny checkpoint (:func:`eval.common.load_model_and_env`)."""
    from eval.common import load_model_and_env

    return load_model_and_env(tiny_checkpoint)
