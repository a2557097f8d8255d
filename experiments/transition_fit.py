"""After training: does the latent move as the Newtonian prior says its actions move it? Per axis.

    python -m experiments.transition_fit RUN [RUN ...] [--episodes 32] [--out DIR]

Each RUN is a trained NVAE run's directory (the ``version_N`` folder that ``train.py`` writes, with
``config.yaml`` and its checkpoints). On fresh episodes of the run's own environment, camera and
action scheme (data seed: the run's plus :data:`HELD_OUT_SEED_OFFSET`, so none was trained on),
every frame is encoded, x_t = E[q(x_t | I_t)], v_t = (x_t − x_{t−1}) / Δt, and, per latent axis,

    spread    std of x_t over all frames;
    step      mean |x_{t+1} − x_t|, how far the latent moves per action;
    push      mean |Δt² (C u_t)|, how far the prior's action term alone moves it per action;
    residual  RMS of E[q(x_{t+1} | I_{t+1})] − E[p(x_{t+1} | x_t, u_t; v_t)], the prior's miss;
    KL        mean KL(q(x_{t+1} | I_{t+1}) ‖ p(x_{t+1} | x_t, u_t; v_t)) in nats (diagonal
              posteriors), the term the training weighs by β.

A latent that follows its actions moves by about the push (step / push of order 1) and leaves a
residual well under it. A latent that has shrunk moves far less than the push, its residual is
the push itself, and every axis pays about push² / (2σ²) in KL (σ the prior's std): the prior's
action term, which A, B, C held at their initial values fix, then asks for a latent about
push / step times as large as the one the encoder learned. Writes ``OUT/results.json``,
``OUT/results.md`` (machine, time) and ``OUT/transition_fit.png`` (step and push per axis, a panel
per run).
"""

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
import yaml
from matplotlib.figure import Figure

# data_gen first: it sets MUJOCO_GL, which MuJoCo reads on import
from data_gen import SequenceDataModule

from benchmarks.machine import machine, write_results
from eval.common import save_figure
from eval.tables import markdown_table
from models import NVAE, best_checkpoint, load_checkpoint
from nvae.distributions import latent_mean
from nvae.errors import UserError, exit_on_user_error
from nvae.transition import transition_inputs

HELD_OUT_SEED_OFFSET = 10_000  # data seed of the fresh episodes: the run's plus this
EPISODES = 32
MEASURES = ("spread", "step", "push", "residual", "kl")
PANELS_PER_ROW = 4


def run_label(run: str) -> str:
    """A run directory's short name: ``panda-uniform_actions/seed0`` for ``.../panda-uniform_actions/seed0/version_0``."""
    parts = Path(run).parts
    return "/".join(parts[-3:-1]) if parts[-1].startswith("version") and len(parts) >= 3 else Path(run).name


def run_data(run: Path) -> dict:
    """The ``data`` section of a run's ``config.yaml``.

    Raises:
        UserError: the directory has no config.yaml.
    """
    path = run / "config.yaml"
    if not path.is_file():
        raise UserError(f"{run}: no config.yaml (a run directory of train.py, version_N, is expected)")
    return yaml.safe_load(path.read_text())["data"]


def fresh_episodes(data: dict, episodes: int, root: Path) -> dict[str, torch.Tensor]:
    """``episodes`` new episodes of the run's environment, camera, image size, length and action
    scheme, from data seed ``data["seed"]`` + :data:`HELD_OUT_SEED_OFFSET`: ``pixels`` uint8
    ``(N, T+1, H, W, 3)`` and ``action`` ``(N, T, A)``."""
    datamodule = SequenceDataModule(env=data["env"], episodes=episodes, steps=data["steps"],
                                    seed=int(data["seed"]) + HELD_OUT_SEED_OFFSET, actions=data["actions"],
                                    image_size=data["image_size"], camera=data.get("camera"), val_fraction=0.0,
                                    root=str(root), workers=1)
    datamodule.prepare_data()
    datamodule.setup()
    recorded = datamodule.train_episodes()
    return {"pixels": recorded["pixels"], "action": recorded["action"].float()}


@torch.no_grad()
def transition_fit(model: NVAE, pixels: torch.Tensor, action: torch.Tensor) -> dict[str, list[float]]:
    """The measures of the module docstring, per latent axis, of ``model`` (on the CPU) on episodes
    ``pixels`` uint8 ``(N, T+1, H, W, 3)`` and ``action`` ``(N, T, A)`` (T ≥ 2). ``kl`` is None
    for a posterior without a per-axis closed form (full covariance, flow)."""
    q = model.encode(pixels)
    x = latent_mean(q)  # (N, T+1, D)
    dt, transition = model.dt, model.transition
    x_t, v_t, u_t = transition_inputs(x, action, dt)  # t = 1 … T−1
    p_next, _ = transition(x_t, v_t, u_t)
    C = transition.coefficients(x_t, v_t, u_t).C
    push = dt**2 * ((C @ u_t.unsqueeze(-1)).squeeze(-1) if transition.mode == "full" else C * u_t)
    residual = x[:, 2:] - p_next.mean
    kl = None
    if isinstance(q.base_dist, torch.distributions.Normal):
        q_next = torch.distributions.Normal(q.base_dist.loc[:, 2:], q.base_dist.scale[:, 2:])
        kl = torch.distributions.kl_divergence(q_next, p_next.base_dist).mean((0, 1)).tolist()
    return {"spread": x.flatten(0, 1).std(0).tolist(), "step": (x[:, 1:] - x[:, :-1]).abs().mean((0, 1)).tolist(),
            "push": push.abs().mean((0, 1)).tolist(), "residual": residual.pow(2).mean((0, 1)).sqrt().tolist(),
            "kl": kl}


def measure_run(run: Path, episodes: int) -> dict:
    """:func:`transition_fit` of a run's evaluated checkpoint on fresh episodes of its data.

    Raises:
        UserError: the run is not an NVAE's.
    """
    data = run_data(run)
    model, _ = load_checkpoint(best_checkpoint(run))
    if not isinstance(model, NVAE):
        raise UserError(f"{run}: a {type(model).__name__}, not an NVAE: it has no Newtonian prior to compare with")
    with tempfile.TemporaryDirectory() as root:
        recorded = fresh_episodes(data, episodes, Path(root))
    found = transition_fit(model, recorded["pixels"], recorded["action"])
    return {"run": str(run), "env": data["env"], "camera": data.get("camera"), "actions": data["actions"],
            "dt": model.dt, "transition_std": model.transition.std, "axes": [f"x{i + 1}" for i in range(model.latent_dim)],
            **found}


def markdown(summary: dict) -> list[str]:
    """The lines of results.md: one row per run and latent axis."""
    def cell(value: float | None, digits: int = 4) -> str:
        return "—" if value is None else f"{value:.{digits}f}"

    rows = []
    for run in summary["runs"]:
        for i, axis in enumerate(run["axes"]):
            step, push = run["step"][i], run["push"][i]
            rows.append([run["run"], axis, cell(run["spread"][i]), cell(step), cell(push),
                         cell(step / push if push else None, 2), cell(run["residual"][i]),
                         cell(run["kl"][i] if run["kl"] else None, 1)])
    return [
        f"Measured on {summary['machine']} in {summary['seconds'] / 60:.1f} min: `{summary['command']}`.", "",
        f"Per latent axis, on {summary['episodes']} fresh episodes of each run's own data (data seed + "
        f"{HELD_OUT_SEED_OFFSET}): the latent's spread (std of E[q(x | I)]), its step per action (mean |Δx|), the "
        "prior's action term per action (push, mean |Δt² C u|), their ratio, the prior's residual (RMS of "
        "E[q(x_{t+1})] − E[p(x_{t+1} | x_t, u_t; v_t)]) and the KL per axis in nats "
        "(`experiments/transition_fit.py` says what each means).", "",
        *markdown_table(["run", "axis", "spread", "step", "push", "step / push", "residual", "KL (nats)"], rows)]


def figure(summary: dict, path: Path) -> None:
    """A panel per run: the latent's step and the prior's push per axis."""
    runs = summary["runs"]
    columns = min(len(runs), PANELS_PER_ROW)
    rows = -(-len(runs) // columns)
    fig = Figure(figsize=(3.2 * columns, 2.4 * rows), layout="constrained")
    axes = fig.subplots(rows, columns, squeeze=False).ravel()
    for ax in axes[len(runs):]:
        ax.set_axis_off()
    for ax, run in zip(axes, runs):
        index = np.arange(len(run["axes"]))
        ax.bar(index - 0.2, run["step"], 0.4, label="latent step")
        ax.bar(index + 0.2, run["push"], 0.4, label="prior's push")
        ax.set_xticks(index, run["axes"], fontsize=7)
        label = run_label(run["run"])
        ax.set_title(label if label.startswith(run["env"]) else f"{run['env']}: {label}", fontsize=8)
    axes[0].set_ylabel("per action (latent units)", fontsize=8)
    axes[0].legend(fontsize=7)
    save_figure(fig, path)


@exit_on_user_error
def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m experiments.transition_fit", description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="NVAE run directories (version_N)")
    parser.add_argument("--episodes", type=int, default=EPISODES, help="fresh episodes per run")
    parser.add_argument("--out", type=Path, default=None,
                        help="output directory (default: the first run's eval/transition_fit)")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        raise UserError(f"--episodes must be positive, got {args.episodes}")
    started = time.perf_counter()
    runs = [measure_run(run, args.episodes) for run in args.runs]
    out = args.out or args.runs[0] / "eval" / "transition_fit"
    out.mkdir(parents=True, exist_ok=True)
    summary = {"machine": machine(), "episodes": args.episodes, "runs": runs,
               "command": "python -m experiments.transition_fit " + " ".join(
                   [str(run) for run in args.runs] + (["--episodes", str(args.episodes)] if args.episodes != EPISODES
                                                      else []) + (["--out", str(args.out)] if args.out else [])),
               "seconds": time.perf_counter() - started}
    figure(summary, out / "transition_fit.png")
    write_results(out, "results", summary, markdown(summary))
    return summary


if __name__ == "__main__":
    main()
