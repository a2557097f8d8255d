"""Latent movement primitives from demonstrations, executed from pixels (seed 000).

    python -m demos.primitives CKPT --demos DIR --out OUT [--limit 10] [--kp 8] [--kd 0.5]
        [--tolerance 0.05] [--settle 30] [--amplitude 0.5] [--tempo 0.667] [--seed 0]

For every demonstration of DIR (``demos.record``): its frames are encoded, x_t = E[q(x | I_t)],
and a DMP is fitted to x_t (:mod:`demos.dmp`): a discrete one to a via-point demonstration
(``--kind goals``), a rhythmic one, with its period estimated from the latents, to a closed curve
(``--kind circle|figure8``). The primitive's latent path, unchanged or with a changed parameter,
is then executed from pixels from the demonstration's start by the latent tracking controller
u = Kp (x_ref − x) + Kd (v_ref − v) in latent widths (:class:`controllers.latent.LatentTracker`;
the paper's Kp = 8, Kd = 0.5 by default).

Scores (``metrics.json``), each a normalised MSE (:func:`demos.dmp.normalised_mse`, as seed 000
reports them) in latent space (the executed x_t against the target path), joint space (the
true state) and task space (the end effectors, for a robot that has them):

* ``reproduction``: the unchanged primitive against the demonstration itself; ``fit``: the
  primitive's path against the demonstration's latents, before any execution.
* ``goal`` (discrete): the goal moved to the latent of a new uniform goal state's image; reached
  if the true state ends within ``tolerance`` × the state box's largest side of that state after
  the primitive's duration and ``settle`` steps more.
* ``amplitude``: the learned shape scaled by ``--amplitude``; rhythmic: in joint space against
  the demonstration scaled by the same factor about the curve's centre (the intended change
  where the latent map is affine).
* ``tempo``: the motion ``--tempo`` times as fast; in joint space against the demonstration
  stretched in time (linear interpolation), over the same cycles for a rhythmic one.
* rhythmic ``period``: the estimated period against the recorded one.

Refused with a one-line error, before anything is written: demonstrations of another robot, image
size, Δt or camera than the checkpoint's, and ones too short for the primitive (no more samples
than kernels, or less than one and a half periods).
"""

from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

from controllers.episode import run_episode
from controllers.latent import PAPER_GAINS, LatentTracker
from controllers.laws import PIDController
from data_gen.kinematics import end_effector_positions
from data_gen.mujoco_env import MujocoEnv
from demos.cli import open_demonstrations
from demos.dmp import DiscreteDMP, RhythmicDMP, fit_discrete_dmp, fit_rhythmic_dmp, normalised_mse
from demos.experts import CURVES
from demos.goals import HORIZON_PER_GOAL
from eval.common import (
    base_parser,
    non_negative_float,
    positive_float,
    positive_int,
    save_figure,
    save_gif,
    to_jsonable,
    writable_dir,
    write_json,
)
from nvae.encoding import decode_latent, encode_frames, torch_threads
from nvae.errors import UserError, exit_on_user_error
from nvae.figures import image_rows_figure

TOLERANCE = 0.05  # goal radius, fraction of the state box's largest side
# steps after a changed-goal primitive's duration before its end state is scored: as many as goal identification
# gives each goal, since the tracker then holds the goal as P control does (10 left arms still converging)
SETTLE = HORIZON_PER_GOAL
AMPLITUDE = 0.5
TEMPO = 2 / 3  # 1.5 times the demonstration's duration or period
GAINS = {"kp": PAPER_GAINS["kp"], "kd": PAPER_GAINS["kd"]}
DECODED_FRAMES = 8  # frames of a generated primitive shown decoded


def stretch(path: np.ndarray, steps: int) -> np.ndarray:
    """``path`` ``(T+1, S)`` resampled at ``steps + 1`` evenly spaced times over the same span, by
    linear interpolation: the demonstration at another tempo."""
    path = np.asarray(path, dtype=np.float64)
    times = np.linspace(0, len(path) - 1, steps + 1)
    return np.stack([np.interp(times, np.arange(len(path)), path[:, s]) for s in range(path.shape[1])], 1)


def track(model: nn.Module, env: MujocoEnv, reference: Tensor, width: Tensor, start: np.ndarray,
          kp: float, kd: float) -> dict:
    """Execute the latent path ``reference`` ``(T+1, D)`` from the true state ``start`` at rest for
    T steps with :class:`controllers.latent.LatentTracker`; the episode's dict
    (:func:`controllers.episode.run_episode`)."""
    policy = LatentTracker(PIDController(kp, kd=kd, dt=env.dt), width, reference.float())
    return run_episode(model, env, policy, start, start, len(reference) - 1)


def scores(env: MujocoEnv, run: dict, latent_target: Tensor, state_target: np.ndarray | None) -> dict:
    """nMSE of an execution in latent space (against ``latent_target``) and, where a true-space
    target is given, in joint and task space."""
    row = {"latent": normalised_mse(torch.as_tensor(run["latents"]), latent_target)}
    if state_target is not None:
        row["joint"] = normalised_mse(torch.as_tensor(run["states"]), torch.as_tensor(state_target))
        executed, target = end_effector_positions(env, run["states"]), end_effector_positions(env, state_target)
        if executed is not None:
            row["task"] = normalised_mse(torch.as_tensor(executed), torch.as_tensor(target))
    return row


def fit_primitive(latents: Tensor, dt: float, rhythmic: bool) -> DiscreteDMP | RhythmicDMP:
    """The DMP of a demonstration's latents; a ValueError from :mod:`demos.dmp` becomes a UserError."""
    try:
        return fit_rhythmic_dmp(latents, dt) if rhythmic else fit_discrete_dmp(latents, dt)
    except ValueError as error:
        raise UserError(str(error)) from None


def run_discrete(model: nn.Module, env: MujocoEnv, dmp: DiscreteDMP, latents: Tensor, states: np.ndarray,
                 width: Tensor, goal_state: np.ndarray, *, kp: float, kd: float, tolerance_m: float, settle: int,
                 amplitude: float, tempo: float) -> tuple[dict, dict]:
    """One discrete (via-point or arc) demonstration's primitive: reproduced, sent to ``goal_state``, at
    ``amplitude`` and at ``tempo``. Returns ``(row, runs)``: the scores and what the figures draw."""
    start = states[0]
    path, _ = dmp.rollout()
    x_goal = encode_frames(model, env.render_state(goal_state)[None])[0].double()
    goal_path, _ = dmp.rollout(dmp.steps + settle, goal=x_goal)
    amplitude_path, _ = dmp.rollout(amplitude=amplitude)
    tempo_path, _ = dmp.rollout(tempo=tempo)
    runs = {name: track(model, env, reference, width, start, kp, kd)
            for name, reference in (("reproduction", path), ("goal", goal_path), ("amplitude", amplitude_path),
                                    ("tempo", tempo_path))}
    distance = float(np.linalg.norm(runs["goal"]["states"][-1] - goal_state))
    row = {"fit": {"latent": normalised_mse(path, latents)},
           "reproduction": scores(env, runs["reproduction"], latents, states),
           "goal": {**scores(env, runs["goal"], goal_path, None), "goal_state": goal_state,
                    "final_distance": distance, "reached": distance < tolerance_m},
           "amplitude": scores(env, runs["amplitude"], amplitude_path, None),
           "tempo": scores(env, runs["tempo"], tempo_path, stretch(states, len(tempo_path) - 1))}
    paths = {"reproduction": path, "goal": goal_path, "amplitude": amplitude_path, "tempo": tempo_path}
    return row, {"runs": runs, "paths": paths}


def run_rhythmic(model: nn.Module, env: MujocoEnv, dmp: RhythmicDMP, latents: Tensor, states: np.ndarray,
                 width: Tensor, truth: dict, *, kp: float, kd: float, amplitude: float, tempo: float
                 ) -> tuple[dict, dict]:
    """One closed-curve demonstration's primitive: its period, reproduced, at ``amplitude`` and at
    ``tempo``. Returns ``(row, runs)``: the scores and what the figures draw."""
    steps, start = len(latents) - 1, states[0]
    path, _ = dmp.rollout(steps)
    amplitude_path, _ = dmp.rollout(steps, amplitude=amplitude)
    tempo_steps = round(steps / tempo)
    tempo_path, _ = dmp.rollout(tempo_steps, period=dmp.period / tempo)
    runs = {name: track(model, env, reference, width, start, kp, kd)
            for name, reference in (("reproduction", path), ("amplitude", amplitude_path), ("tempo", tempo_path))}
    axes, centre = list(truth["axes"]), np.asarray(truth["centre"])
    scaled = np.array(states, dtype=np.float64)
    scaled[:, axes] = centre + amplitude * (scaled[:, axes] - centre)
    true_period = truth["period"] * env.dt
    row = {"period": {"estimated_s": dmp.period, "recorded_s": true_period,
                      "relative_error": abs(dmp.period - true_period) / true_period},
           "fit": {"latent": normalised_mse(path, latents)},
           "reproduction": scores(env, runs["reproduction"], latents, states),
           "amplitude": scores(env, runs["amplitude"], amplitude_path, scaled),
           "tempo": scores(env, runs["tempo"], tempo_path, stretch(states, tempo_steps))}
    paths = {"reproduction": path, "amplitude": amplitude_path, "tempo": tempo_path}
    return row, {"runs": runs, "paths": paths}


def run_primitives(model: nn.Module, env: MujocoEnv, data: dict, truth: dict, width: Tensor, *,
                   kp: float = GAINS["kp"], kd: float = GAINS["kd"], tolerance: float = TOLERANCE,
                   settle: int = SETTLE, amplitude: float = AMPLITUDE, tempo: float = TEMPO, seed: int = 0,
                   limit: int | None = None) -> dict:
    """Fit, change and execute the primitive of every demonstration, and score it (module doc).
    Writes nothing.

    Arguments:
        model: the trained model (its latent axis i drives action i).
        env: the robot, at the model's image size and Δt.
        data: the demonstrations (``pixels``, ``state``; ``load_dataset``'s TensorDict).
        truth: the sidecar (its kind; the curve, for scoring).
        width: ``(D,)`` latent widths w_x.
        kp, kd: tracking gains per latent width.
        tolerance: goal radius, fraction of the state box's largest side.
        settle: steps after a changed-goal primitive's duration before scoring its end state.
        amplitude, tempo: the changed amplitude and tempo.
        seed: seed of the changed goals.
        limit: only the first ``limit`` demonstrations.

    Returns:
        The metrics (plain Python) and, under ``"_runs"``, what the figures draw.

    Raises:
        UserError: latent and action sizes differ, or a demonstration is too short for its primitive.
    """
    if model.latent_dim != len(env.action_names):
        raise UserError(f"latent tracking ties latent axis i to action i: need latent_dim {model.latent_dim} == "
                        f"{len(env.action_names)} actions")
    kind = truth["kind"]
    rhythmic = kind in CURVES
    count = len(truth["per_demo"]) if limit is None else min(limit, len(truth["per_demo"]))
    tolerance_m = tolerance * float(np.max(env.state_high - env.state_low))
    rng = np.random.default_rng(seed)
    goal_states = [env.sample_state(rng) for _ in range(count)]
    encoded, fits = [], []
    for i in range(count):  # every fit first: a demonstration the fit refuses stops the run before any execution
        latents = encode_frames(model, data["pixels"][i].numpy()).double()
        try:
            fits.append(fit_primitive(latents, env.dt, rhythmic))
        except UserError as error:
            raise UserError(f"demonstration {i}: {error}") from None
        encoded.append(latents)
    rows, runs = [], []
    with torch_threads(1):
        for i, (dmp, latents) in enumerate(zip(fits, encoded)):
            states = data["state"][i].numpy().astype(np.float64)
            if rhythmic:
                row, run = run_rhythmic(model, env, dmp, latents, states, width, truth["per_demo"][i], kp=kp, kd=kd,
                                        amplitude=amplitude, tempo=tempo)
            else:
                row, run = run_discrete(model, env, dmp, latents, states, width, goal_states[i], kp=kp, kd=kd,
                                        tolerance_m=tolerance_m, settle=settle, amplitude=amplitude, tempo=tempo)
            rows.append({"demo": i, **row})
            runs.append({**run, "latents": latents.numpy(), "states": states, "pixels": data["pixels"][i].numpy()})
    metrics = {"kind": kind, "primitive": "rhythmic" if rhythmic else "discrete", "demonstrations": count,
               "kp": kp, "kd": kd, "tolerance": tolerance, "tolerance_m": tolerance_m, "settle": settle,
               "amplitude": amplitude, "tempo": tempo, "seed": seed, "latent_width": width,
               "summary": summarise(rows), "per_demo": rows}
    return {**to_jsonable(metrics), "_runs": runs}


def summarise(rows: list[dict]) -> dict:
    """Median and max of every score over the demonstrations, the rate of reached changed goals
    and the period's relative error."""
    summary = {}
    for part in ("fit", "reproduction", "goal", "amplitude", "tempo"):
        if part not in rows[0]:
            continue
        for space in ("latent", "joint", "task"):
            if space in rows[0][part]:
                values = np.array([r[part][space] for r in rows])
                summary.setdefault(part, {})[space] = {"median": float(np.median(values)), "max": float(values.max())}
    if "goal" in rows[0]:
        summary["goal"]["reached_rate"] = float(np.mean([r["goal"]["reached"] for r in rows]))
        summary["goal"]["final_distance_median"] = float(np.median([r["goal"]["final_distance"] for r in rows]))
    if "period" in rows[0]:
        errors = np.array([r["period"]["relative_error"] for r in rows])
        summary["period"] = {"relative_error_mean": float(errors.mean()), "relative_error_max": float(errors.max())}
    return summary


def write_outputs(metrics: dict, runs: list[dict], model: nn.Module, env: MujocoEnv, out: Path) -> dict[str, str]:
    """``metrics.json``, ``paths.png`` and ``decoded.png`` (the first demonstration's primitive
    and its decoded frames) and ``reproduction.gif`` (the demonstration beside its execution) to
    ``out``, created here; returns the files' names."""
    from demos.figures import primitive_paths_figure

    writable_dir(out)
    write_json(metrics, out / "metrics.json")
    first = runs[0]
    save_figure(primitive_paths_figure(first, env.state_low, env.state_high, env.state_names, metrics),
                out / "paths.png")
    changed = "goal" if "goal" in first["paths"] else "amplitude"
    path = first["paths"][changed]
    times = np.linspace(0, len(path) - 1, DECODED_FRAMES).round().astype(int)
    with torch.no_grad():
        decoded = np.stack([decode_latent(model, path[t].float()) for t in times])
    camera = np.stack([env.render_state(first["runs"][changed]["states"][t]) for t in times])
    save_figure(image_rows_figure({f"{changed} primitive, decoded": decoded, "executed, camera": camera},
                                 f"the {changed}-changed primitive at steps {', '.join(map(str, times))}"),
                out / "decoded.png")
    executed = first["runs"]["reproduction"]["states"]
    frames = [np.concatenate([shown, env.render_state(state)], 1)
              for shown, state in zip(first["pixels"], executed)]
    save_gif(frames, out / "reproduction.gif")
    return {"metrics": "metrics.json", "paths": "paths.png", "decoded": "decoded.png", "gif": "reproduction.gif"}


def summary_line(metrics: dict) -> str:
    """One line of the headline scores."""
    s = metrics["summary"]
    line = (f"{metrics['demonstrations']} {metrics['primitive']} primitives: fit latent nMSE median "
            f"{s['fit']['latent']['median']:.3g}; reproduced from pixels, joint nMSE median "
            f"{s['reproduction']['joint']['median']:.3g} (max {s['reproduction']['joint']['max']:.3g})")
    if "goal" in s:
        line += f"; changed goal reached {s['goal']['reached_rate']:.0%} (within {metrics['tolerance_m']:.3g})"
    if "period" in s:
        line += f"; period error mean {s['period']['relative_error_mean']:.1%}"
    return line


@exit_on_user_error
def main(argv: list[str] | None = None) -> dict:
    parser = base_parser("python -m demos.primitives", "Fit latent movement primitives (DMPs) to demonstrations, "
                         "change their goal, amplitude and tempo, and execute them from pixels.")
    add = parser.add_argument
    add("--demos", type=Path, required=True, help="demonstration dataset (python -m demos.record)")
    add("--limit", type=positive_int, default=None, help="only the first N demonstrations")
    add("--kp", type=positive_float, default=GAINS["kp"], help=f"P gain per latent width (default: {GAINS['kp']:g})")
    add("--kd", type=non_negative_float, default=GAINS["kd"],
        help=f"D gain per latent width and second (default: {GAINS['kd']:g})")
    add("--tolerance", type=positive_float, default=TOLERANCE,
        help=f"changed-goal radius, fraction of the state box's largest side (default: {TOLERANCE})")
    add("--settle", type=int, default=SETTLE, help=f"steps after a changed goal's primitive (default: {SETTLE})")
    add("--amplitude", type=positive_float, default=AMPLITUDE, help=f"changed amplitude (default: {AMPLITUDE})")
    add("--tempo", type=positive_float, default=TEMPO, help=f"changed tempo (default: {TEMPO:.3g})")
    add("--seed", type=int, default=0, help="seed of the changed goals (default: 0)")
    args = parser.parse_args(argv)
    if args.settle < 0:
        raise UserError(f"--settle must be non-negative, got {args.settle}")
    opened = open_demonstrations(args, "demos.primitives")
    model, env, data, truth, width = opened.model, opened.env, opened.data, opened.truth, opened.width
    metrics = run_primitives(model, env, data, truth, width, kp=args.kp, kd=args.kd, tolerance=args.tolerance,
                             settle=args.settle, amplitude=args.amplitude, tempo=args.tempo, seed=args.seed,
                             limit=args.limit)
    runs = metrics.pop("_runs")
    metrics = {"checkpoint": str(args.checkpoint), "demos_path": str(args.demos), **metrics}
    files = write_outputs(metrics, runs, model, env, args.out)
    print(summary_line(metrics))
    print(f"wrote {', '.join(str(args.out / name) for name in files.values())}")
    return metrics


if __name__ == "__main__":
    main()
