"""Observability of the learned latent: the decoder Jacobian ∂I/∂x over the true state space.

    python -m eval.observability CKPT --out DIR [--grid 15] [--max-states 1024] [--rtol 1e-3]
        [--seed 0] [--device cpu] [--tensorboard RUN_DIR] [--data.env NAME]

The study's future work (seed 001): treat the decoder as the output map of the latent system,
I = d(x), and its Jacobian C(x) = ∂ vec d(x) / ∂x, a (3·H·W) × D matrix, as the output matrix
of the system linearised at x. For each held-out true state s (the grid or uniform samples of
:func:`eval.latent_map.heldout_states`) the image is rendered and encoded, x = E[q(x | I(s))],
and C(x) is computed by forward-mode autodiff (``torch.func.jvp``, one pass per latent axis
for a whole batch of states, see :func:`decoder_jacobians`). Its singular values σ_1 ≥ … ≥ σ_D say
how strongly each latent direction shows in the image; the numerical rank (σ_i > rtol ·
σ_max over all states, :func:`nvae.metrics.jacobian_spectrum`) below D marks states where
some latent direction is unobservable, and the condition number σ_1 / σ_D where it is nearly so.

Writes ``observability.png`` (heatmaps over the first two true axes of log10 σ_min, log10 σ_max,
the rank and log10 of the condition number) and ``metrics.json`` (``rank_histogram``,
``full_rank_fraction``, ``singular_values_mean`` / ``_min`` / ``_max`` per index,
``condition_median`` / ``_p90``, and per-state ``states``, ``singular_values``, ``rank``).

The decoder's Jacobian is only as informative as the decoder: one that draws only the
background (as after ~1000 training steps on some runs) is flat, σ ≈ 0 and rank 0 everywhere.
"""

from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn
from torch.func import jvp
from tqdm.auto import tqdm

from data_gen.mujoco_env import MujocoEnv
from data_gen.rendering import render_states
from eval.common import (
    add_heldout_state_args,
    base_parser,
    load_for_cli,
    log_to_tensorboard,
    positive_float,
    require_env,
    save_figure,
    to_jsonable,
    writable_dir,
    write_json,
)
from eval.latent_map import heldout_states
from nvae.encoding import encode_frames
from nvae.errors import exit_on_user_error
from nvae.figures import heatmap_figure
from nvae.metrics import jacobian_spectrum


def decoder_jacobians(decoder: nn.Module, latents: Tensor, batch_size: int = 64) -> Tensor:
    """C(x) = ∂ vec d(x) / ∂x for every latent, by forward-mode autodiff (``torch.func.jvp``).

    Each image of a batch depends on its own latent only (no batch statistics in eval mode), so
    one JVP of the batched decoder with the tangent e_d at every latent gives column d of every
    Jacobian at once: D forward passes per batch, no ``vmap`` (which the decoder's
    channels-last layout does not support).

    Arguments:
        decoder: maps ``(B, D)`` latents to ``(B, 3, H, W)`` images.
        latents: ``(N, D)``.
        batch_size: latents per call.

    Returns:
        ``(N, 3·H·W, D)`` Jacobians (on the latents' device).
    """
    def image(x: Tensor) -> Tensor:
        return decoder(x).flatten(1)

    chunks = []
    with torch.no_grad():
        for x in tqdm(latents.split(batch_size), desc="decoder Jacobians", unit="batch", leave=False):
            columns = [jvp(image, (x,), (torch.zeros_like(x).index_fill_(1, torch.tensor([d], device=x.device), 1.0),))[1]
                       for d in range(x.shape[1])]
            chunks.append(torch.stack(columns, dim=-1))
    return torch.cat(chunks)


def run_observability(
    model: nn.Module,
    env: MujocoEnv,
    out_dir: Path,
    *,
    grid: int = 15,
    max_states: int = 1024,
    rtol: float = 1e-3,
    seed: int = 0,
    env_name: str | None = None,
    tensorboard: Path | None = None,
) -> dict:
    """Decoder-Jacobian spectrum over held-out states; writes ``observability.png`` and
    ``metrics.json`` (see the module doc) and returns the metrics."""
    writable_dir(out_dir)
    states, sampling = heldout_states(env, grid, max_states, seed)
    pixels = render_states(env, states, progress="rendering held-out states")
    latents = encode_frames(model, pixels, progress="encoding held-out states").to(model.device)
    spectrum = jacobian_spectrum(decoder_jacobians(model.decoder, latents).cpu(), rtol)
    sv, rank, cond = spectrum.singular_values.numpy(), spectrum.rank.numpy(), spectrum.condition.numpy()
    latent_dim = sv.shape[1]
    tiny = np.finfo(np.float64).tiny
    values = {
        "log10 sigma_min": np.log10(sv[:, -1] + tiny),
        "log10 sigma_max": np.log10(sv[:, 0] + tiny),
        f"numerical rank (rtol {rtol:g})": rank.astype(float),
        "log10 condition": np.log10(np.where(np.isfinite(cond), cond, np.nan)),
    }
    fig = heatmap_figure(states, values, env.state_low, env.state_high, env.state_names,
                         bins=grid if sampling == "grid" else 15,
                         limits={f"numerical rank (rtol {rtol:g})": (0, latent_dim)})
    finite = cond[np.isfinite(cond)]
    metrics = {
        "env": env_name or type(env).__name__,
        "model": type(model).__name__,
        "sampling": sampling,
        "num_states": len(states),
        "latent_dim": latent_dim,
        "output_dim": int(np.prod(model.decode(latents[:1]).shape[1:])),
        "rtol": rtol,
        "sigma_reference": float(sv.max()),
        "rank_histogram": np.bincount(rank, minlength=latent_dim + 1),
        "full_rank_fraction": float((rank == latent_dim).mean()),
        "singular_values_mean": sv.mean(0),
        "singular_values_min": sv.min(0),
        "singular_values_max": sv.max(0),
        "condition_median": float(np.median(finite)) if len(finite) else None,
        "condition_p90": float(np.percentile(finite, 90)) if len(finite) else None,
        "infinite_condition_fraction": float(1 - len(finite) / len(cond)),
        "state_names": list(env.state_names),
        "states": states,
        "singular_values": sv,
        "rank": rank,
        "files": {"figure": save_figure(fig, out_dir / "observability.png").name},
    }
    metrics = to_jsonable(metrics)
    write_json(metrics, out_dir / "metrics.json")
    log_to_tensorboard(tensorboard, "eval_observability", {"observability": fig},
                       {"full_rank_fraction": metrics["full_rank_fraction"]})
    return metrics


@exit_on_user_error
def main(argv: list[str] | None = None) -> dict:
    parser = base_parser("python -m eval.observability",
                         "Decoder-Jacobian singular values, numerical rank and condition number over the true space.")
    add = parser.add_argument
    add_heldout_state_args(parser, grid=15, max_states=1024)
    add("--rtol", type=positive_float, default=1e-3, help="rank threshold relative to the largest σ (default: 1e-3)")
    args = parser.parse_args(argv)
    writable_dir(args.out)
    model, env, data_hparams = load_for_cli(args.checkpoint, args.device, args.env)
    env = require_env(env, "eval.observability", args.checkpoint, data_hparams)
    metrics = run_observability(model, env, args.out, grid=args.grid, max_states=args.max_states, rtol=args.rtol,
                                seed=args.seed, env_name=args.env or data_hparams["env"], tensorboard=args.tensorboard)
    print(f"decoder Jacobian at {metrics['num_states']} held-out states: full rank {metrics['full_rank_fraction']:.0%} "
          f"(rank histogram {metrics['rank_histogram']}), mean singular values "
          f"{[round(v, 4) for v in metrics['singular_values_mean']]}, median condition {metrics['condition_median']}")
    print(f"wrote {args.out / metrics['files']['figure']} and {args.out / 'metrics.json'}")
    return metrics


if __name__ == "__main__":
    main()
