"""New motions from motion harmonics of demonstrations, executed from pixels (seed 002).

    python -m demos.synthesis CKPT --demos DIR --out OUT [--pairs 20] [--kp 8] [--kd 0.5]
        [--tolerance 0.05] [--seed 0]

The demonstrations of DIR (``demos.record --kind arc``: reaches between different starts and goals
along arcs of one shape) are encoded, x_t = E[q(x | I_t)], and their functional principal
components fitted (:func:`demos.harmonics.fit_harmonics`). Then, for ``--pairs`` new start/goal
pairs drawn as the demonstrations' were (seed ``--seed``), the curve that starts at the start
image's latent and ends at the goal image's, closest to the demonstrations (the conditional mean
of :meth:`demos.harmonics.MotionHarmonics.synthesise`), is executed from the true start by the
latent tracker u = Kp (x_ref − x) + Kd (v_ref − v) (:class:`controllers.latent.LatentTracker`).
The baseline is P control from pixels to the goal image for as many steps
(:class:`controllers.latent.LatentPID`, Kp as given), the straight path in latent space.

Scores (``metrics.json``), in the true state:

* the constraints: the end state within ``tolerance`` × the state box's largest side of the goal,
  and the synthesised curve's end points against the start and goal latents, in latent widths;
* the shape: the DTW distance (``dtaidistance``, Euclidean in the state) of the executed path to
  the expert's own arc for the new pair (what the demonstrator would have done), and to the
  nearest demonstration, beside the same two distances of the P-control path.

Refused with a one-line error, before anything is written: demonstrations of another robot, image
size, Δt or camera than the checkpoint's, ones not of the ``arc`` kind, and fewer than three.
"""

from pathlib import Path

import numpy as np
import torch
from dtaidistance import dtw_ndim
from torch import Tensor, nn

from controllers.episode import run_episode
from controllers.latent import PAPER_GAINS, LatentPID, LatentTracker
from controllers.laws import PIDController
from controllers.oracle import make_oracle
from data_gen.mujoco_env import MujocoEnv
from demos.cli import open_demonstrations, require_kind
from demos.experts import CurveTracker, sample_arc
from demos.harmonics import MotionHarmonics, fit_harmonics
from eval.common import (
    base_parser,
    non_negative_float,
    positive_float,
    positive_int,
    save_figure,
    to_jsonable,
    writable_dir,
    write_json,
)
from nvae.encoding import encode_frames, torch_threads
from nvae.errors import UserError, exit_on_user_error

PAIRS = 20
TOLERANCE = 0.05  # goal radius, fraction of the state box's largest side
GAINS = {"kp": PAPER_GAINS["kp"], "kd": PAPER_GAINS["kd"]}
NEW_PAIRS_STREAM = 1  # the new pairs' seed sequence is [seed, NEW_PAIRS_STREAM, i]: no demonstration's


def dtw(a: np.ndarray, b: np.ndarray) -> float:
    """The DTW distance of two paths ``(T, S)``, ``(T', S)``: the square root of the least sum of
    squared Euclidean distances over the warping paths."""
    return float(dtw_ndim.distance(np.ascontiguousarray(a, dtype=np.double), np.ascontiguousarray(b, dtype=np.double)))


def new_pair(env: MujocoEnv, expert: dict, steps: int, seed: int, index: int) -> tuple[np.ndarray, np.ndarray,
                                                                                      np.ndarray]:
    """New pair ``index``: ``(start, goal, the expert's arc reference)`` drawn as the demonstrations'
    are, from a seed sequence no demonstration uses."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, NEW_PAIRS_STREAM, index]))
    box = float(np.max(env.state_high - env.state_low))
    return sample_arc(env, rng, tuple(expert["axes"]), expert["bulge"], expert["move_steps"], steps,
                      expert["min_separation"] * box)


def run_pair(model: nn.Module, env: MujocoEnv, harmonics: MotionHarmonics, demos: np.ndarray, width: Tensor,
             expert: dict, start: np.ndarray, goal: np.ndarray, reference: np.ndarray, *, kp: float, kd: float,
             tolerance_m: float) -> tuple[dict, dict]:
    """Synthesise, execute and score one new pair, beside P control and the expert. Returns
    ``(row, runs)``: the scores and what the figure draws."""
    steps = len(reference) - 1
    x_start, x_goal = encode_frames(model, np.stack([env.render_state(start), env.render_state(goal)])).double()
    curve = harmonics.synthesise(x_start, x_goal)
    synthesised = run_episode(model, env, LatentTracker(PIDController(kp, kd=kd, dt=env.dt), width, curve.float()),
                              start, goal, steps)
    p_control = run_episode(model, env, LatentPID(model, PIDController(kp, dt=env.dt), width), start, goal, steps)
    oracle, _ = make_oracle(env, expert["oracle_space"], expert["oracle_terms"], expert["kp"], 0.0, 0.0)
    demonstrator = run_episode(model, env, CurveTracker(oracle, reference), start, goal, steps)
    row = {"start": start, "goal": goal,
           "constraint_error_widths": {"start": float(((curve[0] - x_start) / width).norm()),
                                       "goal": float(((curve[-1] - x_goal) / width).norm())}}
    for name, run in (("harmonics", synthesised), ("p_control", p_control)):
        distance = float(np.linalg.norm(run["states"][-1] - goal))
        row[name] = {"final_distance": distance, "reached": distance < tolerance_m,
                     "dtw_expert": dtw(run["states"], demonstrator["states"]),
                     "dtw_nearest_demo": min(dtw(run["states"], demo) for demo in demos)}
    return row, {"curve": curve.numpy(), "synthesised": synthesised, "p_control": p_control,
                 "demonstrator": demonstrator, "goal": goal}


def run_synthesis(model: nn.Module, env: MujocoEnv, data: dict, truth: dict, width: Tensor, *, pairs: int = PAIRS,
                  kp: float = GAINS["kp"], kd: float = GAINS["kd"], tolerance: float = TOLERANCE, seed: int = 0
                  ) -> dict:
    """Fit the harmonics of every demonstration, synthesise and execute ``pairs`` new pairs, score
    them (module doc). Writes nothing.

    Returns:
        The metrics (plain Python) and, under ``"_runs"``, what the figure draws.

    Raises:
        UserError: latent and action sizes differ, or fewer than three demonstrations.
    """
    if model.latent_dim != len(env.action_names):
        raise UserError(f"latent tracking ties latent axis i to action i: need latent_dim {model.latent_dim} == "
                        f"{len(env.action_names)} actions")
    count = len(data["pixels"])
    if count < 3:
        raise UserError(f"motion harmonics need at least 3 demonstrations, got {count}")
    latents = torch.stack([encode_frames(model, data["pixels"][i].numpy()) for i in range(count)]).double()
    harmonics = fit_harmonics(latents)
    demos = data["state"].numpy().astype(np.float64)
    steps = demos.shape[1] - 1
    tolerance_m = tolerance * float(np.max(env.state_high - env.state_low))
    rows, runs = [], []
    with torch_threads(1):
        for i in range(pairs):
            start, goal, reference = new_pair(env, truth["expert"], steps, seed, i)
            row, run = run_pair(model, env, harmonics, demos, width, truth["expert"], start, goal, reference, kp=kp,
                                kd=kd, tolerance_m=tolerance_m)
            rows.append({"pair": i, **row})
            runs.append(run)
    metrics = {"demonstrations": count, "steps": steps, "harmonics": len(harmonics.variances),
               "explained": harmonics.explained, "pairs": pairs, "kp": kp, "kd": kd, "tolerance": tolerance,
               "tolerance_m": tolerance_m, "seed": seed, "latent_width": width, "summary": summarise(rows),
               "per_pair": rows}
    return {**to_jsonable(metrics), "_runs": runs, "_harmonics": harmonics, "_latents": latents.numpy()}


def summarise(rows: list[dict]) -> dict:
    """Medians over the pairs, the rates of reached goals, and how often the synthesised path is
    the closer to the expert's."""
    summary = {}
    for name in ("harmonics", "p_control"):
        summary[name] = {"reached_rate": float(np.mean([r[name]["reached"] for r in rows])),
                         "final_distance_median": float(np.median([r[name]["final_distance"] for r in rows])),
                         "dtw_expert_median": float(np.median([r[name]["dtw_expert"] for r in rows])),
                         "dtw_nearest_demo_median": float(np.median([r[name]["dtw_nearest_demo"] for r in rows]))}
    summary["closer_to_expert_rate"] = float(np.mean([r["harmonics"]["dtw_expert"] < r["p_control"]["dtw_expert"]
                                                      for r in rows]))
    summary["constraint_error_widths_max"] = float(max(max(r["constraint_error_widths"].values()) for r in rows))
    return summary


def write_outputs(metrics: dict, runs: list[dict], latents: np.ndarray, harmonics: MotionHarmonics, env: MujocoEnv,
                  out: Path) -> dict[str, str]:
    """``metrics.json`` and ``synthesis.png`` to ``out``, created here; returns the files' names."""
    from demos.figures import synthesis_figure

    writable_dir(out)
    write_json(metrics, out / "metrics.json")
    save_figure(synthesis_figure(runs[:3], latents, harmonics, env.state_low, env.state_high, env.state_names,
                                 metrics["tolerance_m"]), out / "synthesis.png")
    return {"metrics": "metrics.json", "figure": "synthesis.png"}


def summary_line(metrics: dict) -> str:
    """One line of the headline scores."""
    s = metrics["summary"]
    h, p = s["harmonics"], s["p_control"]
    return (f"{metrics['pairs']} new pairs from {metrics['harmonics']} harmonics of {metrics['demonstrations']} "
            f"demonstrations: goal reached {h['reached_rate']:.0%} (P control {p['reached_rate']:.0%}); DTW to the "
            f"expert's arc, median {h['dtw_expert_median']:.3g} (P control {p['dtw_expert_median']:.3g}), closer "
            f"on {s['closer_to_expert_rate']:.0%}")


@exit_on_user_error
def main(argv: list[str] | None = None) -> dict:
    parser = base_parser("python -m demos.synthesis", "Fit motion harmonics to arc demonstrations, synthesise new "
                         "start/goal motions closest to them, and execute them from pixels beside P control.")
    add = parser.add_argument
    add("--demos", type=Path, required=True, help="arc demonstrations (python -m demos.record --kind arc)")
    add("--pairs", type=positive_int, default=PAIRS, help=f"new start/goal pairs (default: {PAIRS})")
    add("--kp", type=positive_float, default=GAINS["kp"], help=f"P gain per latent width (default: {GAINS['kp']:g})")
    add("--kd", type=non_negative_float, default=GAINS["kd"],
        help=f"D gain of the tracker per latent width and second (default: {GAINS['kd']:g})")
    add("--tolerance", type=positive_float, default=TOLERANCE,
        help=f"goal radius, fraction of the state box's largest side (default: {TOLERANCE})")
    add("--seed", type=int, default=0, help="seed of the new pairs (default: 0)")
    args = parser.parse_args(argv)
    opened = open_demonstrations(args, "demos.synthesis", require_kind(
        "arc", "motion harmonics need reaches of one shape between different starts and goals"))
    model, env, data, truth, width = opened.model, opened.env, opened.data, opened.truth, opened.width
    metrics = run_synthesis(model, env, data, truth, width, pairs=args.pairs, kp=args.kp, kd=args.kd,
                            tolerance=args.tolerance, seed=args.seed)
    runs, harmonics, latents = metrics.pop("_runs"), metrics.pop("_harmonics"), metrics.pop("_latents")
    metrics = {"checkpoint": str(args.checkpoint), "demos_path": str(args.demos), **metrics}
    files = write_outputs(metrics, runs, latents, harmonics, env, args.out)
    print(summary_line(metrics))
    print(f"wrote {', '.join(str(args.out / name) for name in files.values())}")
    return metrics


if __name__ == "__main__":
    main()
