"""Train a latent model of MuJoCo image sequences.

    python train.py                      # NVAE on the point mass, then a short evaluation
    python train.py fit --model NVAE --data.env pointmass --trainer.max_steps 3000
    python train.py fit --config configs/nvae.yaml   # also vae.yaml, vrnn.yaml, e2c.yaml
    python train.py fit --model VRNN --model.posterior flow
    python train.py fit --help           # every option

LightningCLI conventions: ``--model`` picks a class from ``models`` (NVAE, VAE, VRNN, E2C; each takes
``--model.posterior diagonal|full|flow``), ``--data.*`` configures the
dataset, ``--trainer.*`` the Lightning Trainer. After ``fit`` the best checkpoint is evaluated
(latent map and closed-loop P control from pixels) and the paths of everything are printed.
"""

import sys

from lightning.pytorch.cli import LightningCLI

from data_gen import SequenceDataModule
from data_gen.registry import env_class
from models import LatentModel

TRAINER_DEFAULTS = {
    "max_steps": 1000,
    "max_epochs": -1,
    "val_check_interval": 250,
    "check_val_every_n_epoch": None,
    "limit_val_batches": 8,
    "log_every_n_steps": 10,
}
LOGGER_DEFAULT = {
    "class_path": "lightning.pytorch.loggers.TensorBoardLogger",
    "init_args": {"save_dir": "runs", "name": "nvae"},
}
CALLBACK_DEFAULTS = [
    {  # the best held-out negative ELBO
        "class_path": "lightning.pytorch.callbacks.ModelCheckpoint",
        "init_args": {"monitor": "val/neg_elbo", "mode": "min", "filename": "best-{step}"},
    },
    {  # the latest state, rewritten at every validation (Lightning's save_last follows top-k saves only)
        "class_path": "lightning.pytorch.callbacks.ModelCheckpoint",
        "init_args": {"filename": "last", "enable_version_counter": False},
    },
    {"class_path": "models.callbacks.LatentMapLogger"},
    {"class_path": "models.callbacks.PredictionLogger"},
]


def env_dt(env: str) -> float:
    return env_class(env)().dt


def env_action_dim(env: str) -> int:
    return len(env_class(env).action_names)


class TrainCLI(LightningCLI):
    def add_arguments_to_parser(self, parser) -> None:
        parser.set_defaults(
            {
                "model": {"class_path": "models.NVAE"},
                "trainer.logger": LOGGER_DEFAULT,
                "trainer.callbacks": CALLBACK_DEFAULTS,
            }
        )
        parser.link_arguments("data.image_size", "model.init_args.image_size")
        parser.link_arguments("data.env", "model.init_args.dt", compute_fn=env_dt)
        parser.link_arguments("data.env", "model.init_args.action_dim", compute_fn=env_action_dim)
        parser.add_argument("--eval_episodes", type=int, default=50, help="control episodes evaluated after fit (0: none)")

    def after_fit(self) -> None:
        if self.trainer.fast_dev_run:  # a smoke test writes no checkpoint to evaluate
            return
        from eval.report import report_run

        report_run(self.trainer, self.config_init[self.subcommand].eval_episodes)


def main(args: list[str] | None = None) -> TrainCLI:
    if args is None and len(sys.argv) == 1:
        args = ["fit"]
    return TrainCLI(
        LatentModel,
        SequenceDataModule,
        subclass_mode_model=True,
        seed_everything_default=0,
        trainer_defaults=TRAINER_DEFAULTS,
        save_config_kwargs={"overwrite": True},
        args=args,
    )


if __name__ == "__main__":
    main()
