"""Closed-loop control from pixels: drive the simulated robot to the state shown in a goal image.

    python -m eval.control CKPT --out DIR [--controller p|pi|pd|pid|oracle] [--episodes 50]
        [--horizon 100] [--kp 8] [--ki 2] [--kd 0.5] [--u-max 1] [--tolerance 0.05] [--seed 0]
        [--no-oracle] [--oracle-terms p|pi|pd|pid] [--oracle-space auto|task|joint] [--device cpu]
        [--tensorboard RUN_DIR] [--no-gif]

Per episode: a uniform random start and goal (reproducible from the seed); the goal image is
rendered and encoded once, x_goal = E[q(x | I_goal)]; then every step the current frame is
encoded, x_t = E[q(x | I_t)], and the action

    u_t = clip(Kp e_t + Ki Σ_{j≤t} e_j Δt + Kd (e_t − e_{t−1}) / Δt, −u_max, u_max),
    e_t = (x_goal − x_t) / w_x                                   (elementwise, study eq. 2)

is applied for one ``env.dt``. Latent axis i drives action axis i (the NVAE's diagonal C ties
them).

Gains and their units. Jaques et al. (2021) use Kp = 8, Ki = 2, Kd = 0.5 on raw latents, but
a latent's scale is arbitrary (latent std 0.3-2 between runs of the same model), so raw gains
do not transfer between models. Here the error is measured in *latent workspace widths*:
w_x = 2√3 σ_x, σ_x the per-axis std of the latent means of random valid states; for a latent
that is an affine image of the uniformly sampled state box, w_x is exactly the width of that
image, so e_t ∈ [−1, 1] like the actions. The paper's gains are the defaults, in these units,
and the rescaling for Δt is the discretisation itself: Ki multiplies ∫e dt and Kd de/dt in
seconds, so continuous-time gains keep their meaning at the environment's Δt (0.5 s point
mass, 0.1 s reachers, 0.05 s Panda). On the point mass this is Kp ≈ 2.3 per latent std, in the
range (0.25-2 per std) that worked in feasibility runs; a full action there moves the ball 4 cm
of the 60 cm box per step, so the unsaturated loop removes about half the error each step.

``--controller oracle`` (and, unless ``--no-oracle``, an oracle run beside every model run, on
the same start/goal pairs, under ``"oracle"`` in the JSON) reads the true state instead:

* point mass, fetch (no kinematic chain): the same PID law on the true-state error in widths
  of the state box, e_t = (s_goal − s_t) / (high − low), terms from ``--oracle-terms``;
* arms (reachers, Pandas): task-space resolved motion rate control (Liégeois; study seed 003),
  θ̇ = J⁺ ẋ − α (I − J⁺J) ∂g/∂θ, see :func:`nvae.control.resolved_motion_rate`, with J the
  pytorch-kinematics Jacobian of the end effectors, tracking the end-effector path of the
  joint-space line from start to goal, with g = ½ ‖θ − θ_ref‖² the distance to that line's
  current point and α = 0.5 / Δt (:class:`eval.oracle.ResolvedMotionRateOracle`; regulating straight at the goal, ẋ ∝ x_goal − x,
  pinned reacher2 at its joint limits in 2 of 10 episodes); θ̇ is turned into actions by the
  joints' measured speed per unit action and clipped. With g = distance to mid-range instead,
  redundant arms (reacher3, Panda) reached the goal's end-effector position but not its joint
  angles (reacher3 40%, Panda 0% of 10); ``ee_final_error_*`` reports the end-effector error
  beside the joint-state ``final_error_*``. ``--oracle-space joint`` uses the joint-space PID
  on arms as well.

Success of an episode: ‖s_T − s_goal‖₂ < tolerance × the largest side of the state box (point
mass: 0.05 × 0.6 m = 3 cm). Writes ``metrics.json`` (``success_rate``, ``final_error_mean`` /
``_median`` / ``_p90``, ``steady_state_error`` (mean over episodes of the mean error over the
last 10% of the horizon), ``within_tolerance_pct`` (% of steps 1..T inside the tolerance),
``per_episode``, and for arms the same final-error summary in end-effector space,
``ee_final_error_*``), ``errors.png``, ``trajectories.png``, ``trajectories.npz`` and
``rollout.gif`` (camera | goal image | decoded latent) to DIR.
"""

import math
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict
from torch import Tensor, nn
from tqdm import tqdm

from data_gen.kinematics import end_effector_positions
from data_gen.mujoco_env import MujocoEnv
from eval.common import (
    base_parser,
    decode_latent,
    encode_pixels,
    encode_states,
    load_for_cli,
    log_to_tensorboard,
    non_negative_float,
    positive_float,
    positive_int,
    save_figure,
    save_gif,
    to_jsonable,
    torch_threads,
    writable_dir,
    write_json,
)
from eval.oracle import make_oracle
from nvae.control import PIDController
from nvae.errors import UserError, exit_on_user_error
from nvae.figures import errors_figure, rollout_frame, trajectories_figure

PID_TERMS = ("p", "pi", "pd", "pid")
CONTROLLERS = (*PID_TERMS, "oracle")
PAPER_GAINS = {"kp": 8.0, "ki": 2.0, "kd": 0.5}  # Jaques et al. 2021, here per latent width (module doc)
WIDTH_PER_STD = 2.0 * math.sqrt(3.0)  # width of a uniform distribution in standard deviations
SHOWN_EPISODES = 5
STEADY_STATE_FRACTION = 0.1


def latent_width(model: nn.Module, env: MujocoEnv, rng: np.random.Generator, num_states: int = 256) -> Tensor:
    """Per-axis latent workspace width w_x = 2√3 σ_x, the unit of the latent error.

    σ_x is the std of the latent means of ``num_states`` random valid states (the width of an
    affine image of the uniform state box is exactly 2√3 σ_x).

    Returns:
        ``(D,)`` widths (floored at the smallest float, so a collapsed axis saturates the action
        instead of dividing by zero).
    """
    states = np.stack([env.sample_state(rng) for _ in range(num_states)])
    sigma = encode_states(model, env, states).std(0)
    return (WIDTH_PER_STD * sigma).clamp_min(torch.finfo(torch.float32).tiny)


class LatentPID:
    """The pixel controller: PID on e_t = (x_goal − x_t) / w_x, x from the encoder."""

    def __init__(self, model: nn.Module, pid: PIDController, width: Tensor):
        self.model, self.pid, self.width = model, pid, width
        self.x_goal: Tensor | None = None

    def reset(self, goal: np.ndarray, x_goal: Tensor) -> None:
        self.x_goal = x_goal
        self.pid.reset()

    def __call__(self, state: Tensor, x_t: Tensor) -> Tensor:
        return self.pid((self.x_goal - x_t) / self.width)


def run_episode(
    model: nn.Module,
    env: MujocoEnv,
    policy,
    start: np.ndarray,
    goal: np.ndarray,
    horizon: int,
    record_frames: bool = False,
) -> dict:
    """One closed-loop episode; every frame is encoded (the policy may or may not use it).

    Arguments:
        model: trained model with ``encode`` (and ``decode`` if ``record_frames``).
        env: the simulator.
        policy: ``reset(goal, x_goal)`` then ``policy(state_t, x_t) -> u_t`` (``(A,)``).
        start: ``(S,)`` initial state (at rest).
        goal: ``(S,)`` goal state; the latent controller sees it only through its image.
        horizon: number of control steps T.
        record_frames: also return the GIF frames (camera | goal | decoded x_t).

    Returns:
        dict of numpy arrays: ``states (T+1, S)``, ``latents (T+1, D)``, ``actions (T, A)``,
        ``latent_goal (D,)``, and ``frames`` (``T+1`` uint8 images) if recorded.
    """
    goal_image = env.render_state(goal)
    x_goal = encode_pixels(model, goal_image)
    policy.reset(goal, x_goal)
    td = env.reset(TensorDict({"init_state": torch.as_tensor(start, dtype=torch.float32)}, batch_size=[]))
    states, latents, actions, frames = [], [], [], []
    for t in range(horizon + 1):
        x_t = encode_pixels(model, td["pixels"])
        states.append(td["state"].numpy())
        latents.append(x_t.numpy())
        if record_frames:
            frames.append(rollout_frame(td["pixels"].numpy(), goal_image, decode_latent(model, x_t)))
        if t == horizon:
            break
        u_t = policy(td["state"], x_t).float()
        actions.append(u_t.numpy())
        td["action"] = u_t
        td = env.step(td)["next"]
    out = {
        "states": np.stack(states),
        "latents": np.stack(latents),
        "actions": np.stack(actions).reshape(horizon, -1),
        "latent_goal": x_goal.numpy(),
    }
    if record_frames:
        out["frames"] = frames
    return out


def summarise(
    env: MujocoEnv, starts: np.ndarray, goals: np.ndarray, states: np.ndarray, tolerance_m: float
) -> tuple[dict, np.ndarray]:
    """Success rate, final / steady-state error, time inside the tolerance, per episode.

    Arguments:
        starts, goals: ``(E, S)``.
        states: ``(E, T+1, S)`` true trajectories.
        tolerance_m: success radius in state units.

    Returns:
        The summary dict (numpy values) and the distances ``(E, T+1)`` ‖s_t − s_goal‖₂.
    """
    errors = np.linalg.norm(states - goals[:, None], axis=-1)  # (E, T+1)
    horizon = errors.shape[1] - 1
    tail = max(1, math.ceil(STEADY_STATE_FRACTION * horizon))
    final, success = errors[:, -1], errors[:, -1] < tolerance_m
    steady = errors[:, -tail:].mean(1)
    inside = (errors[:, 1:] < tolerance_m).mean(1) if horizon else np.zeros(len(errors))
    summary = {
        "success_rate": float(success.mean()),
        "final_error_mean": float(final.mean()),
        "final_error_median": float(np.median(final)),
        "final_error_p90": float(np.percentile(final, 90)),
        "steady_state_error": float(steady.mean()),
        "steady_state_steps": tail,
        "within_tolerance_pct": float(100 * inside.mean()),
        "final_bias": (states[:, -1] - goals).mean(0),
    }
    ee_goal, ee_final = end_effector_positions(env, goals), end_effector_positions(env, states[:, -1])
    if ee_goal is not None:
        ee_error = np.linalg.norm(ee_final - ee_goal, axis=-1)
        summary.update({"ee_final_error_mean": float(ee_error.mean()), "ee_final_error_median": float(np.median(ee_error)),
                        "ee_final_error_p90": float(np.percentile(ee_error, 90))})
    summary["per_episode"] = [
        {"start": s, "goal": g, "final_state": f, "final_error": float(e), "steady_state_error": float(ss),
         "within_tolerance_pct": float(100 * w), "success": bool(ok)}
        for s, g, f, e, ss, w, ok in zip(starts, goals, states[:, -1], final, steady, inside, success)
    ]
    return summary, errors


def control_task(
    model: nn.Module, env: MujocoEnv, episodes: int, tolerance: float, seed: int, width_states: int = 256
) -> tuple[Tensor, list[tuple[np.ndarray, np.ndarray]], float]:
    """What a control evaluation fixes from its seed: the latent width, the start/goal pairs and
    the success radius.

    Returns:
        ``(w_x (D,), [(start (S,), goal (S,))] * episodes, tolerance × the largest side of the
        state box)``; the widths and the pairs come from independent streams of ``seed``.
    """
    width_rng, episode_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
    width = latent_width(model, env, width_rng, num_states=width_states)
    pairs = [(env.sample_state(episode_rng), env.sample_state(episode_rng)) for _ in range(episodes)]
    return width, pairs, tolerance * float(np.max(env.state_high - env.state_low))


def quick_control(
    model: nn.Module, env: MujocoEnv, episodes: int = 4, horizon: int = 30, kp: float = PAPER_GAINS["kp"],
    tolerance: float = 0.05, seed: int = 0,
) -> dict:
    """P control from pixels over a few random start/goal pairs, no files: the training-time
    check of :class:`models.callbacks.ControlLogger`. Same law, units and success criterion as
    :func:`run_control`.

    Returns:
        ``{"success_rate", "final_error_median", "steady_state_error", ...}`` (see :func:`summarise`).
    """
    width, pairs, tolerance_m = control_task(model, env, episodes, tolerance, seed, width_states=64)
    policy = LatentPID(model, PIDController(kp, dt=env.dt), width)
    with torch_threads(1):
        states = np.stack([run_episode(model, env, policy, start, goal, horizon)["states"] for start, goal in pairs])
    summary, _ = summarise(env, np.stack([p[0] for p in pairs]), np.stack([p[1] for p in pairs]), states, tolerance_m)
    return summary


def check_gains(controller: str, kp: float, ki: float, kd: float) -> dict[str, float]:
    """Validate the PID terms against their gains; returns the gains.

    Raises:
        UserError: an unknown controller, a negative or non-finite gain, or a gain for a term
            the controller does not have.
    """
    if controller not in PID_TERMS:
        raise UserError(f"unknown PID controller {controller!r}; valid: {', '.join(PID_TERMS)}")
    gains = {"kp": kp, "ki": ki, "kd": kd}
    for term, gain in gains.items():
        if not 0 <= gain < float("inf"):
            raise UserError(f"{term} must be a non-negative number, got {gain}")
        if term[1] not in controller and gain != 0:
            raise UserError(f"controller {controller!r} has no {term[1].upper()} term, but {term}={gain}")
    return gains


def run_control(
    model: nn.Module,
    env: MujocoEnv,
    out_dir: Path,
    controller: str = "p",
    episodes: int = 50,
    horizon: int = 100,
    kp: float = PAPER_GAINS["kp"],
    ki: float = 0.0,
    kd: float = 0.0,
    tolerance: float = 0.05,
    seed: int = 0,
    gif: bool = True,
    env_name: str | None = None,
    u_max: float = 1.0,
    oracle: bool = True,
    oracle_terms: str | None = None,
    tensorboard: Path | None = None,
    oracle_space: str = "auto",
) -> dict:
    """Closed-loop control over random start/goal pairs; writes metrics, figures and a GIF.

    Arguments:
        model: trained model in eval mode; needs ``latent_dim == len(env.action_names)`` unless
            ``controller == "oracle"``.
        env: environment the model was trained on.
        out_dir: output directory, created if missing.
        controller: ``"p"``, ``"pi"``, ``"pd"``, ``"pid"`` (from pixels) or ``"oracle"``; the
            gains of absent PID terms must be 0.
        episodes: number of start/goal pairs.
        horizon: control steps per episode.
        kp: proportional gain, action per latent width (oracle: per state-box width).
        ki: integral gain, action per (width · s).
        kd: derivative gain, action per (width / s).
        tolerance: success radius as a fraction of the largest side of the state box.
        seed: seed of the start/goal pairs and of the states that set the latent width.
        gif: write ``rollout.gif`` of episode 0.
        env_name: name recorded in the JSON (default: the env's class name).
        u_max: actions are clipped to [−u_max, u_max].
        oracle: also run the oracle on the same pairs (recorded under ``"oracle"``).
        oracle_terms: PID terms of a state-space oracle (default: those of ``controller``, or
            ``"p"`` for ``controller="oracle"``).
        oracle_space: ``"auto"`` (task space for arms, else state space), ``"task"`` or
            ``"joint"`` (PID on the true state error, arms included).
        tensorboard: TensorBoard log directory to add figures and numbers to, or None.

    Returns:
        The metrics written to ``metrics.json``, as plain Python (lists, floats).
    """
    if controller not in CONTROLLERS:
        raise UserError(f"unknown controller {controller!r}; valid: {', '.join(CONTROLLERS)}")
    if min(episodes, horizon) < 1 or not 0 < u_max < float("inf") or not 0 < tolerance < float("inf"):
        raise UserError(f"episodes and horizon must be >= 1, u_max and tolerance > 0; got {episodes=}, "
                        f"{horizon=}, {u_max=}, {tolerance=}")
    oracle_terms = oracle_terms or (controller if controller in PID_TERMS else "p")
    gains = check_gains(oracle_terms if controller == "oracle" else controller, kp, ki, kd)
    if controller != "oracle" and model.latent_dim != len(env.action_names):
        raise UserError(f"latent axis i drives action i: need latent_dim {model.latent_dim} == "
                        f"{len(env.action_names)} actions (use --controller oracle)")
    writable_dir(out_dir)
    width, pairs, tolerance_m = control_task(model, env, episodes, tolerance, seed)

    def evaluate(policy, name: str, prefix: str, with_gif: bool) -> tuple[dict, dict]:
        with torch_threads(1):
            runs = [run_episode(model, env, policy, start, goal, horizon, record_frames=with_gif and k == 0)
                    for k, (start, goal) in enumerate(tqdm(pairs, desc=f"{name} episodes", unit="ep"))]
        starts, goals = np.stack([p[0] for p in pairs]), np.stack([p[1] for p in pairs])
        states, latents = np.stack([r["states"] for r in runs]), np.stack([r["latents"] for r in runs])
        latent_goals = np.stack([r["latent_goal"] for r in runs])
        summary, errors = summarise(env, starts, goals, states, tolerance_m)
        summary["final_latent_error_mean"] = float(
            np.linalg.norm((latents[:, -1] - latent_goals) / width.numpy(), axis=-1).mean())
        files, figures = _write_outputs(out_dir, prefix, env, runs, states, latents, latent_goals, goals, errors,
                                        tolerance_m)
        summary["files"] = files
        return summary, figures

    if controller == "oracle":
        policy, kind = make_oracle(env, oracle_space, oracle_terms, kp, ki, kd, u_max)
        metrics, figures = evaluate(policy, "oracle", "", gif)
        metrics = {"controller": "oracle", "oracle_kind": kind, **metrics}
    else:
        pid = PIDController(**gains, dt=env.dt, u_max=u_max)
        metrics, figures = evaluate(LatentPID(model, pid, width), controller.upper(), "", gif)
        metrics = {"controller": controller, **metrics}
        if oracle:
            policy, kind = make_oracle(env, oracle_space, oracle_terms, kp, ki, kd, u_max)
            oracle_metrics, _ = evaluate(policy, "oracle", "oracle_", False)
            metrics["oracle"] = {"oracle_kind": kind, **oracle_metrics}
    metrics = {
        "env": env_name or type(env).__name__,
        "model": type(model).__name__,
        **metrics,
        "gains": {**gains, "units": "action per latent width (oracle: per state-box width)",
                  "ki_units": "action per width per s", "kd_units": "action per width / s",
                  "paper_defaults": PAPER_GAINS},
        "u_max": u_max,
        "latent_width": width,
        "episodes": episodes,
        "horizon": horizon,
        "dt": env.dt,
        "tolerance": tolerance,
        "tolerance_m": tolerance_m,
        "seed": seed,
    }
    metrics = to_jsonable(metrics)
    write_json(metrics, out_dir / "metrics.json")
    scalars = {"success_rate": metrics["success_rate"], "final_error_median": metrics["final_error_median"]}
    if "oracle" in metrics:
        scalars["oracle_success_rate"] = metrics["oracle"]["success_rate"]
    log_to_tensorboard(tensorboard, f"eval_control_{controller}", figures, scalars)
    return metrics


def _write_outputs(
    out_dir: Path,
    prefix: str,
    env: MujocoEnv,
    runs: list[dict],
    states: np.ndarray,
    latents: np.ndarray,
    latent_goals: np.ndarray,
    goals: np.ndarray,
    errors: np.ndarray,
    tolerance_m: float,
) -> tuple[dict[str, str], dict]:
    """Save the trajectory arrays, both figures and (if recorded) the GIF; returns file names and figures."""
    shown = slice(0, SHOWN_EPISODES)
    actions = np.stack([r["actions"] for r in runs])
    np.savez_compressed(out_dir / f"{prefix}trajectories.npz", states=states, latents=latents,
                        latent_goals=latent_goals, goals=goals, actions=actions)
    files = {"arrays": f"{prefix}trajectories.npz"}
    figures = {
        "trajectories": trajectories_figure(latents[shown], states[shown], latent_goals[shown], goals[shown],
                                            env.state_low, env.state_high, env.state_names),
        "errors": errors_figure(errors, env.dt, tolerance_m, unit="state units"),
    }
    for name, fig in figures.items():
        files[name] = save_figure(fig, out_dir / f"{prefix}{name}.png").name
    if "frames" in runs[0]:
        files["gif"] = save_gif(runs[0]["frames"], out_dir / f"{prefix}rollout.gif").name
    return files, figures


@exit_on_user_error
def main(argv: list[str] | None = None) -> dict:
    parser = base_parser("python -m eval.control",
                         "Closed-loop latent-space PID control from pixels over random start/goal pairs, "
                         "beside a true-state oracle. Gains are the paper's (Kp=8, Ki=2, Kd=0.5) in action per "
                         "latent workspace width (2*sqrt(3) latent std), I and D in seconds of the env's dt.")
    add = parser.add_argument
    add("--controller", choices=CONTROLLERS, default="p",
        help="PID terms from pixels, or 'oracle' (true state) (default: p)")
    add("--episodes", type=positive_int, default=50, help="random start/goal pairs (default: 50)")
    add("--horizon", type=positive_int, default=100, help="control steps per episode (default: 100)")
    add("--kp", type=non_negative_float, default=PAPER_GAINS["kp"],
        help="P gain, action per latent width (default: 8, the paper's)")
    add("--ki", type=non_negative_float, default=None,
        help="I gain, action per latent width per s (default: 2 if the controller has I)")
    add("--kd", type=non_negative_float, default=None,
        help="D gain, action per latent width / s (default: 0.5 if the controller has D)")
    add("--u-max", type=positive_float, default=1.0, help="actions are clipped to [-u_max, u_max] (default: 1)")
    add("--tolerance", type=positive_float, default=0.05,
        help="success radius as a fraction of the largest side of the state box (default: 0.05)")
    add("--seed", type=int, default=0, help="seed of the start/goal pairs (default: 0)")
    add("--no-oracle", dest="oracle", action="store_false", help="skip the oracle run beside the model's")
    add("--oracle-terms", choices=PID_TERMS, default=None,
        help="PID terms of the state-space oracle (point mass, fetch; default: the controller's, or p)")
    add("--oracle-space", choices=("auto", "task", "joint"), default="auto",
        help="oracle in task space (resolved motion rate; default for arms) or joint/state space (PID)")
    add("--no-gif", dest="gif", action="store_false", help="skip rollout.gif")
    args = parser.parse_args(argv)
    terms = args.oracle_terms or "p" if args.controller == "oracle" else args.controller
    ki = _term_gain(parser, terms, "i", args.ki)
    kd = _term_gain(parser, terms, "d", args.kd)
    writable_dir(args.out)
    model, env, data_hparams = load_for_cli(args.checkpoint, args.device)
    metrics = run_control(model, env, args.out, args.controller, args.episodes, args.horizon, args.kp, ki, kd,
                          args.tolerance, args.seed, args.gif, data_hparams["env"], args.u_max, args.oracle,
                          args.oracle_terms, args.tensorboard, args.oracle_space)
    line = (f"{args.controller.upper()} control, {args.episodes} episodes x {args.horizon} steps: success "
            f"{metrics['success_rate']:.0%} (< {metrics['tolerance_m']:.3g}); final error "
            f"mean {metrics['final_error_mean']:.4f}, median {metrics['final_error_median']:.4f}, "
            f"p90 {metrics['final_error_p90']:.4f}; steady state {metrics['steady_state_error']:.4f}")
    if "oracle" in metrics:
        line += (f"\noracle ({metrics['oracle']['oracle_kind']}): success {metrics['oracle']['success_rate']:.0%}, "
                 f"final error median {metrics['oracle']['final_error_median']:.4f}")
    print(line)
    print(f"wrote {args.out / 'metrics.json'} and figures in {args.out}")
    return metrics


def _term_gain(parser, controller: str, term: str, given: float | None) -> float:
    """The gain of one PID term from the CLI: the paper's if active and not given, 0 if inactive."""
    if term not in controller:
        if given:
            parser.error(f"--k{term} given but controller {controller!r} has no {term.upper()} term")
        return 0.0
    return PAPER_GAINS[f"k{term}"] if given is None else given


if __name__ == "__main__":
    main()
