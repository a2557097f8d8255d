"""Goal identification from one demonstration, then the identified goals executed from pixels.

    python -m demos.goals CKPT --demos DIR --out OUT [--goals K] [--threshold 0.025] [--hold 3]
        [--patience 5] [--near-goal 0.05] [--kp 8]
        [--horizon-per-goal 30] [--tolerance 0.05] [--seed 0] [--limit N] [--no-oracle]

For every demonstration of DIR (a dataset of ``demos.record``): its frames are encoded,
x_t = E[q(x | I_t)], and the switching P law u_t = clip(K_p (x*_k − x_t)) is fitted to x_t and its
actions u_t (:func:`demos.segmentation.fit_switching_p`: the switching times and latent goals by
dynamic programming over the segments, K_p diagonal and shared, each goal then re-estimated near
the law's fixed point, ε = ``near_goal``, or taken as the latent of the segment's last frame where
its action is at rest there, ‖u‖_∞ < ε, as when the demonstrator held the goal before moving on).
Then, from a new uniform start, the identified sequence runs from pixels
(:class:`SwitchingLatentP`): P control towards x*_1 in
latent workspace widths (Kp = 8 per width, as ``eval.control``), moving on to x*_{k+1} once
‖(x*_k − x_t) / w_x‖₂ < ``threshold`` on the last ``hold`` + 1 steps (the demonstrator's own rule,
in latent widths) or once that error has stopped falling for ``patience`` steps, for
K × ``horizon_per_goal`` steps.

Scores (``metrics.json``): an execution succeeds where its true state visits every demonstrated
goal in order within ``tolerance`` × the largest side of the state box (:func:`visits_in_order`);
the identified switching times against the recorded ones (|τ̂_k − τ_k| in steps); the identified
goals against the latents of the goals' images, in latent widths; the fitted gain per latent
width beside the expert's (per state-box width); and, unless ``--no-oracle``, the expert itself
on the true goals from the same starts (the ceiling: it shows that the horizon suffices). The
true goals and switching times are read from the dataset's sidecar for scoring only. The width
w_x is measured on the checkpoint's validation frames (:func:`controllers.latent.latent_width_of_frames`).

Refused with a one-line error, before anything is written: demonstrations of another robot,
image size, Δt or camera than the checkpoint's, ones shorter than the fit needs, and K larger
than a demonstration's segments can support.
"""

import math
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

from controllers.episode import run_episode
from controllers.latent import PAPER_GAINS
from controllers.laws import PIDController
from controllers.oracle import make_oracle
from data_gen.mujoco_env import MujocoEnv
from demos.cli import open_demonstrations, require_kind
from demos.experts import ViaPointExpert
from demos.record import VIA_POINT_HOLD
from demos.segmentation import SwitchingFit, fit_switching_p
from eval.common import (
    base_parser,
    non_negative_float,
    non_negative_int,
    positive_float,
    positive_int,
    save_figure,
    to_jsonable,
    writable_dir,
    write_json,
)
from nvae.encoding import encode_frames, torch_threads
from nvae.errors import UserError, exit_on_user_error

THRESHOLD = 0.025  # latent error, in latent widths, at which execution moves to the next goal
HOLD = VIA_POINT_HOLD  # further steps below THRESHOLD before execution moves on: the demonstrator's rule
PATIENCE = 5  # steps without a new least latent error after which execution moves on (None: never)
NEAR_GOAL = 0.05  # ε of the goals' re-estimate near the law's fixed point (demos.segmentation), action units
# how demos.segmentation estimates a goal with near_goal set, recorded with the scores (demos.measure
# measures again what an older rule scored)
GOAL_ESTIMATE = "the segment's last frame where its action is at rest, else near the law's fixed point"
HORIZON_PER_GOAL = 30
TOLERANCE = 0.05  # visiting radius, fraction of the state box's largest side
SHOWN_DEMOS = 1


class SwitchingLatentP:
    """A :class:`controllers.episode.Policy`: P control from pixels towards the latent goals x*_k in
    turn, e_t = (x*_k − x_t) / w_x, u_t = clip(Kp e_t), moving on to x*_{k+1} once ‖e_t‖₂ <
    ``threshold`` on the last ``hold`` + 1 steps, or once ‖e_t‖₂ has not come below its least value
    for goal k for ``patience`` steps (the last goal is held); ``switches`` records the steps at
    which it moved on.

    The hold is the demonstrator's rule (``demos.experts.ViaPointExpert``): on the first step within
    the radius in latent widths the robot can still be outside it in its own state (where the latent
    compresses the joints), and holding lets the law close the rest.

    The second rule is for a goal that the P law cannot bring within the threshold: an identified
    goal a little outside the latents that the robot's states reach (near a joint limit, say), where
    the law settles at the nearest reachable latent and waits there for ever; and, with the hold,
    for an error that settles at the threshold itself, in and out of it from frame to frame.
    Converging at Kp = 8 per width, the law closes most of any error within a few steps, so an
    error that stopped falling for ``patience`` steps has settled.

    Arguments:
        pid: the law on the error (P: ``PIDController(kp, dt=...)``); reset at every switch.
        width: ``(D,)`` latent widths w_x.
        goals: ``(K, D)`` latent goals.
        threshold: switching radius in latent widths.
        hold: further steps within the radius before moving on (0: the first step within it).
        patience: steps without a new least error before moving on; None: the threshold alone.
    """

    def __init__(self, pid: PIDController, width: Tensor, goals: Tensor, threshold: float, hold: int = 0,
                 patience: int | None = None):
        self.pid, self.width, self.goals, self.threshold = pid, width, torch.as_tensor(goals).float(), threshold
        self.hold, self.patience = hold, patience
        self.reset()

    def reset(self, goal: np.ndarray | None = None, x_goal: Tensor | None = None) -> None:
        self.k, self.t, self.switches = 0, 0, []
        self._new_goal()
        self.pid.reset()

    def _new_goal(self) -> None:
        self.least, self.since_least, self.inside = math.inf, 0, 0

    def _settled(self, distance: float) -> bool:
        """Whether goal k is done: within the threshold for ``hold`` + 1 steps, or no closer for
        ``patience`` steps."""
        if distance < self.least:
            self.least, self.since_least = distance, 0
        else:
            self.since_least += 1
        self.inside = self.inside + 1 if distance < self.threshold else 0
        return self.inside > self.hold or (self.patience is not None and self.since_least >= self.patience)

    def __call__(self, state: Tensor, x_t: Tensor) -> Tensor:
        error = (self.goals[self.k] - x_t) / self.width
        if self.k < len(self.goals) - 1 and self._settled(float(error.norm())):
            self.k += 1
            self.switches.append(self.t)
            self._new_goal()
            self.pid.reset()
            error = (self.goals[self.k] - x_t) / self.width
        self.t += 1
        return self.pid(error)


def visits_in_order(states: np.ndarray, goals: np.ndarray, radius: float) -> dict:
    """Whether the trajectory ``states`` ``(T+1, S)`` visits ``goals`` ``(K, S)`` in order:
    goal k is visited at the first frame, at or after goal k−1's visit, with ‖s_t − g_k‖₂ < radius;
    once a goal is missed the later ones count as missed.

    Returns:
        ``{"visited": [K bools], "steps": [K frame indices or None], "closest": [K distances]}``,
        ``closest`` the least distance to goal k after goal k−1's visit (None once one is missed).
    """
    visited, steps, closest, start = [], [], [], 0
    for goal in goals:
        if start is not None:
            distance = np.linalg.norm(states[start:] - goal, axis=-1)
            hits = np.flatnonzero(distance < radius)
            closest.append(float(distance.min()))
            start = start + int(hits[0]) if len(hits) else None
        else:
            closest.append(None)
        visited.append(start is not None)
        steps.append(start)
    return {"visited": visited, "steps": steps, "closest": closest}


def demonstration_goals(truth: dict) -> np.ndarray:
    """``(K, S)`` the goals of one demonstration's sidecar entry (for scoring only)."""
    return np.asarray(truth["goals"], dtype=np.float32)


def identify(model: nn.Module, pixels: np.ndarray, actions: np.ndarray, goals: int, u_max: float = 1.0,
             near_goal: float | None = NEAR_GOAL) -> tuple[SwitchingFit, np.ndarray]:
    """Encode a demonstration's frames ``(T+1, H, W, 3)`` and fit the switching P law to their
    latents and the actions ``(T, A)`` (:func:`demos.segmentation.fit_switching_p`).

    Returns:
        ``(fit, latents (T+1, D))``.
    """
    latents = encode_frames(model, np.asarray(pixels)).numpy().astype(np.float64)
    return fit_switching_p(latents, np.asarray(actions), goals, u_max, near_goal=near_goal), latents


def execute(model: nn.Module, env: MujocoEnv, goals: np.ndarray, width: Tensor, start: np.ndarray, horizon: int,
            kp: float = PAPER_GAINS["kp"], threshold: float = THRESHOLD, hold: int = HOLD,
            patience: int | None = PATIENCE) -> dict:
    """Run :class:`SwitchingLatentP` towards the latent ``goals`` ``(K, D)`` from the true state
    ``start`` for ``horizon`` steps (:func:`controllers.episode.run_episode`).

    Returns:
        The episode's dict (``states``, ``latents``, ``actions``) and the policy's ``switches``.
    """
    policy = SwitchingLatentP(PIDController(kp, dt=env.dt), width, torch.as_tensor(goals), threshold, hold, patience)
    run = run_episode(model, env, policy, start, start, horizon)
    return {**run, "switches": list(policy.switches)}


def run_goals(model: nn.Module, env: MujocoEnv, data: dict, truth: dict, width: Tensor, *, goals: int | None = None,
              threshold: float = THRESHOLD, hold: int = HOLD, patience: int | None = PATIENCE,
              near_goal: float | None = NEAR_GOAL, kp: float = PAPER_GAINS["kp"],
              horizon_per_goal: int = HORIZON_PER_GOAL, tolerance: float = TOLERANCE, seed: int = 0,
              limit: int | None = None, oracle: bool = True) -> dict:
    """Identify the goals of every demonstration, execute them from new starts, score both
    (module doc). Writes nothing.

    Arguments:
        model: the trained model (its latent axis i drives action i).
        env: the robot, at the model's image size and Δt.
        data: the demonstrations (``pixels``, ``state``, ``action``; ``load_dataset``'s TensorDict).
        truth: the sidecar (true goals and switching times, for scoring only).
        width: ``(D,)`` latent widths w_x.
        goals: K (default: the demonstrations' own number of goals).
        threshold, hold, patience, kp, horizon_per_goal: of the execution (:class:`SwitchingLatentP`).
        near_goal: of the fit (:func:`demos.segmentation.fit_switching_p`).
        tolerance: visiting radius, fraction of the state box's largest side.
        seed: seed of the new starts.
        limit: only the first ``limit`` demonstrations.
        oracle: also run the expert on the true goals from the same starts.

    Returns:
        The metrics (plain Python) and, under ``"_runs"``, what the figure draws.

    Raises:
        UserError: latent and action sizes differ, K is not positive, a demonstration is shorter
            than the fit needs or K larger than its segments can support.
    """
    if model.latent_dim != len(env.action_names):
        raise UserError(f"goal identification ties latent axis i to action i: need latent_dim {model.latent_dim} == "
                        f"{len(env.action_names)} actions")
    per_demo, expert = truth["per_demo"], truth["expert"]
    count = len(per_demo) if limit is None else min(limit, len(per_demo))
    goals = goals or len(per_demo[0]["goals"])
    box = np.asarray(env.state_high - env.state_low, dtype=np.float64)
    radius, horizon = tolerance * float(box.max()), goals * horizon_per_goal
    rng = np.random.default_rng(seed)
    starts = [env.sample_state(rng) for _ in range(count)]
    fits = []
    for i in range(count):  # every fit first: a demonstration the fit refuses stops the run before any execution
        try:
            fits.append(identify(model, data["pixels"][i].numpy(), data["action"][i].numpy(), goals,
                                 near_goal=near_goal))
        except UserError as error:
            raise UserError(f"demonstration {i}: {error}") from None
    rows, runs = [], []
    with torch_threads(1):
        for i, ((fit, latents), start) in enumerate(zip(fits, starts)):
            true_goals = demonstration_goals(per_demo[i])
            goal_latents = encode_frames(model, np.stack([env.render_state(g) for g in true_goals])).numpy()
            run = execute(model, env, fit.goals, width, start, horizon, kp, threshold, hold, patience)
            visits = visits_in_order(run["states"], true_goals, radius)
            row = _score(fit, per_demo[i], goal_latents, width.numpy(), visits, run["switches"],
                         same_k=len(true_goals) == goals)
            if oracle:
                policy, _ = make_oracle(env, expert["oracle_space"], expert["oracle_terms"], expert["kp"], 0.0, 0.0)
                ceiling = ViaPointExpert(policy, true_goals, expert["tolerance"] * box.max(), expert["hold"],
                                         expert["max_steps"])
                expert_run = run_episode(model, env, ceiling, start, start, horizon)
                row["oracle_visited"] = visits_in_order(expert_run["states"], true_goals, radius)["visited"]
            rows.append({"demo": i, "start": start, **row})
            runs.append({"latents": latents, "actions": data["action"][i].numpy(), "fit": fit,
                         "goal_latents": goal_latents, "true_goals": true_goals, "states": run["states"],
                         "true_switches": per_demo[i]["switch_steps"]})
    metrics = {"demonstrations": count, "goals": goals, "horizon": horizon, "threshold": threshold,
               "hold": hold, "patience": patience, "near_goal": near_goal,
               "goal_estimate": GOAL_ESTIMATE if near_goal else "the segments' least-squares goals", "kp": kp,
               "tolerance": tolerance, "tolerance_m": radius, "state_unit": env.state_unit, "seed": seed,
               "latent_width": width,
               "expert": expert, **_summary(rows, goals, width.numpy(), expert, oracle), "per_demo": rows}
    return {**to_jsonable(metrics), "_runs": runs}


def _score(fit: SwitchingFit, truth: dict, goal_latents: np.ndarray, width: np.ndarray, visits: dict,
           switches: list[int], same_k: bool) -> dict:
    """One demonstration's row of ``metrics.json``."""
    true_switches = np.asarray(truth["switch_steps"])
    row = {"identified_switches": fit.switches, "true_switches": true_switches, "identified_goals": fit.goals,
           "gain": fit.gain, "gain_per_width": fit.gain * width, "fit_rmse": fit.rmse, "saturated": fit.saturated,
           "demo_reached": truth["reached"], "execution_switches": switches, "visited": visits["visited"],
           "visit_steps": visits["steps"], "closest": visits["closest"], "success": all(visits["visited"])}
    if same_k:
        row["switch_errors"] = np.abs(fit.switches - true_switches)
        row["goal_errors_widths"] = np.linalg.norm((fit.goals - goal_latents) / width, axis=-1)
    return row


def _summary(rows: list[dict], goals: int, width: np.ndarray, expert: dict, oracle: bool) -> dict:
    """The headline numbers over the demonstrations."""
    visited = np.array([r["visited"] for r in rows])
    summary = {"success_rate": float(visited.all(1).mean()), "goal_visit_rate": visited.mean(0),
               "demos_reaching_every_goal": int(sum(all(r["demo_reached"]) for r in rows)),
               "fit_rmse_median": float(np.median([r["fit_rmse"] for r in rows])),
               "gain_per_width_mean": np.mean([r["gain_per_width"] for r in rows], 0),
               "expert_kp_per_box_width": expert["kp"]}
    scored = [r for r in rows if "switch_errors" in r]
    if scored and goals > 1:
        errors = np.concatenate([r["switch_errors"] for r in scored])
        summary["switch_error_steps"] = {"mean": float(errors.mean()), "median": float(np.median(errors)),
                                         "max": int(errors.max()), "exact": float((errors == 0).mean()),
                                         "within_1": float((errors <= 1).mean()), "switches": len(errors)}
    if scored:
        goal_errors = np.concatenate([r["goal_errors_widths"] for r in scored])
        summary["goal_error_widths"] = {"mean": float(goal_errors.mean()), "median": float(np.median(goal_errors)),
                                        "max": float(goal_errors.max())}
    if oracle:
        summary["oracle_success_rate"] = float(np.mean([all(r["oracle_visited"]) for r in rows]))
    return summary


@exit_on_user_error
def main(argv: list[str] | None = None) -> dict:
    parser = base_parser("python -m demos.goals", "Identify the goals of switching-P demonstrations from their frames "
                         "and actions, then execute them from pixels from new starts.")
    add = parser.add_argument
    add("--demos", type=Path, required=True, help="demonstration dataset (python -m demos.record --kind goals)")
    add("--goals", type=positive_int, default=None, help="goals K to identify (default: the demonstrations' own)")
    add("--threshold", type=positive_float, default=THRESHOLD,
        help=f"latent error, in latent widths, at which execution moves on (default: {THRESHOLD})")
    add("--hold", type=non_negative_int, default=HOLD,
        help=f"further steps below the threshold before execution moves on; 0: the first step below "
             f"(default: {HOLD})")
    add("--patience", type=non_negative_int, default=PATIENCE or 0,
        help=f"steps without a new least latent error after which execution moves on; 0: never "
             f"(default: {PATIENCE or 0})")
    add("--near-goal", type=non_negative_float, default=NEAR_GOAL or 0.0,
        help="ε of the goals' re-estimate near the law's fixed point, in action units; 0: off (default: "
             f"{NEAR_GOAL or 0:g})")
    add("--kp", type=positive_float, default=PAPER_GAINS["kp"], help="P gain per latent width (default: 8)")
    add("--horizon-per-goal", type=positive_int, default=HORIZON_PER_GOAL,
        help=f"execution steps per goal (default: {HORIZON_PER_GOAL})")
    add("--tolerance", type=positive_float, default=TOLERANCE,
        help=f"visiting radius, fraction of the state box's largest side (default: {TOLERANCE})")
    add("--seed", type=int, default=0, help="seed of the new starts (default: 0)")
    add("--limit", type=positive_int, default=None, help="only the first N demonstrations")
    add("--no-oracle", dest="oracle", action="store_false", help="skip the expert's run on the true goals")
    args = parser.parse_args(argv)
    opened = open_demonstrations(args, "demos.goals", require_kind("goals", "goal identification needs discrete ones"))
    model, env, data, truth, width = opened.model, opened.env, opened.data, opened.truth, opened.width
    metrics = run_goals(model, env, data, truth, width, goals=args.goals, threshold=args.threshold, hold=args.hold,
                        patience=args.patience or None, near_goal=args.near_goal or None, kp=args.kp,
                        horizon_per_goal=args.horizon_per_goal, tolerance=args.tolerance, seed=args.seed,
                        limit=args.limit, oracle=args.oracle)
    runs = metrics.pop("_runs")
    metrics = {"checkpoint": str(args.checkpoint), "demos_path": str(args.demos), **metrics}
    write_outputs(metrics, runs, env, args.out)
    line = (f"{metrics['demonstrations']} demonstrations of {metrics['goals']} goals: every goal visited in order on "
            f"{metrics['success_rate']:.0%} (within {metrics['tolerance_m']:.3g})")
    if "switch_error_steps" in metrics:
        line += (f"; switching times exact on {metrics['switch_error_steps']['exact']:.0%}, mean error "
                 f"{metrics['switch_error_steps']['mean']:.2f} steps")
    if "oracle_success_rate" in metrics:
        line += f"; expert on the true goals {metrics['oracle_success_rate']:.0%}"
    print(line)
    print(f"wrote {args.out / 'metrics.json'} and {args.out / 'goals.png'}")
    return metrics


def write_outputs(metrics: dict, runs: list[dict], env: MujocoEnv, out: Path) -> None:
    """``metrics.json`` and ``goals.png`` (the first demonstration) to ``out``, created here."""
    from demos.figures import goal_identification_figure

    writable_dir(out)
    write_json(metrics, out / "metrics.json")
    figure = goal_identification_figure(runs[:SHOWN_DEMOS], env.state_low, env.state_high, metrics["tolerance_m"],
                                        env.state_names)
    save_figure(figure, out / "goals.png")


if __name__ == "__main__":
    main()
