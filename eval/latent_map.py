"""Latent map of a trained model: encode a grid of held-out states, draw it, score it.

    python -m eval.latent_map CKPT --out DIR [--grid 20] [--device cpu]

writes ``DIR/latent_map.png`` (true states | latent means, coloured by true state) and
``DIR/metrics.json`` (per-axis |Pearson r| after axis matching, affine R², the full
correlation matrix and the matching).
"""

from pathlib import Path

import numpy as np
from torch import nn

from data_gen.mujoco_env import MujocoEnv
from eval.common import (
    base_parser,
    encode_states,
    load_for_cli,
    positive_int,
    save_figure,
    to_jsonable,
    write_json,
)
from nvae.figures import latent_map_figure
from nvae.metrics import affine_r2, affine_r2_per_axis, correlation_matrix, match_axes


def grid_states(low: np.ndarray, high: np.ndarray, grid: int) -> np.ndarray:
    """Cell centres of a regular grid over the state box: ``grid`` points per axis.

    s_k = low + (k + 1/2) (high - low) / grid, k = 0 .. grid-1, for every axis; the training
    data are continuous uniform samples, so these exact states are held out.

    Arguments:
        low: ``(S,)`` lower state limits.
        high: ``(S,)`` upper state limits.
        grid: points per axis.

    Returns:
        ``(grid**S, S)`` float32 states, axis 0 varying slowest.
    """
    axes = [lo + (np.arange(grid) + 0.5) * (hi - lo) / grid for lo, hi in zip(low, high)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes)).astype(np.float32)


def run_latent_map(
    model: nn.Module, env: MujocoEnv, out_dir: Path, grid: int = 20, env_name: str | None = None
) -> dict:
    """Encode a grid of held-out states, write ``latent_map.png`` and ``metrics.json``.

    Arguments:
        model: trained model in eval mode (``encode``, ``latent_dim``).
        env: environment the model was trained on (renders the states).
        out_dir: output directory, created if missing.
        grid: states per axis (``grid**S`` images in all).
        env_name: name recorded in the JSON (default: the env's class name).

    Returns:
        The metrics written to ``metrics.json``, as plain Python (lists, floats).
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    states = grid_states(env.state_low, env.state_high, grid)
    latents = encode_states(model, env, states)
    states_t = latents.new_tensor(states)
    corr = correlation_matrix(latents, states_t)
    match = match_axes(corr)
    metrics = {
        "env": env_name or type(env).__name__,
        "grid": grid,
        "num_states": len(states),
        "state_names": list(env.state_names),
        "latent_dim": latents.shape[1],
        "pearson": match.abs_r,
        "pearson_mean": float(match.abs_r.mean()),
        "r2": affine_r2(latents, states_t),
        "r2_per_axis": affine_r2_per_axis(latents, states_t),
        "correlation_matrix": corr,
        "axis_matching": {"latent_axis_per_state_axis": match.perm, "signs": match.signs},
        "latent_std": latents.std(0),
    }
    shown = _shown_latent_axes(match.perm, latents.shape[1])
    fig = latent_map_figure(states, latents.numpy(), env.state_low, env.state_high, env.state_names, shown)
    metrics["files"] = {"figure": save_figure(fig, out_dir / "latent_map.png").name}
    metrics = to_jsonable(metrics)
    write_json(metrics, out_dir / "metrics.json")
    return metrics


def _shown_latent_axes(perm, latent_dim: int) -> tuple[int, int]:
    """The latent axes matched to true axes 0 and 1, filled up with unused axes."""
    matched = [int(p) for p in perm[:2] if p >= 0]
    rest = [d for d in range(latent_dim) if d not in matched]
    return tuple((matched + rest)[:2])


def main(argv: list[str] | None = None) -> dict:
    parser = base_parser("python -m eval.latent_map",
                         "Latent map and latent/true-state correlation of a trained model.")
    parser.add_argument("--grid", type=positive_int, default=20,
                        help="held-out states per axis (default: 20)")
    args = parser.parse_args(argv)
    model, env, data_hparams = load_for_cli(args.checkpoint, args.device)
    metrics = run_latent_map(model, env, args.out, args.grid, env_name=data_hparams["env"])
    pearson = ", ".join(f"{name}={r:.3f}" for name, r in zip(metrics["state_names"], metrics["pearson"]))
    print(f"latent map of {metrics['num_states']} held-out states: |r| {pearson}; "
          f"affine R² {metrics['r2']:.3f}")
    print(f"wrote {args.out / metrics['files']['figure']} and {args.out / 'metrics.json'}")
    return metrics


if __name__ == "__main__":
    main()
