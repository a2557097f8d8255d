"""Closed-loop control from pixels: drive the simulated robot to the state shown in a goal image.

    python -m eval.control CKPT --controller p --episodes N --out DIR
        [--kp 1.0] [--ki K] [--kd K] [--horizon 40] [--tolerance 0.05] [--seed 0] [--device cpu] [--no-gif]

Per episode: a uniform random start and goal (reproducible from the seed); the goal image is
rendered and encoded once, x_goal = E[q(x | I_goal)]; then every step the current frame is
encoded, x_t = E[q(x | I_t)], and the action

    u_t = clip(PID(e_t), -1, 1),  e_t = (x_goal - x_t) / σ_x   (elementwise),

is applied for one ``env.dt``. Latent axis i drives action axis i (the NVAE's diagonal C ties
them). σ_x is the per-axis std of the latent means of random states, so gains are in action per
latent std and transfer between models whose latent scales differ. Writes ``metrics.json``,
``trajectories.png``, ``errors.png``, ``trajectories.npz`` and ``rollout.gif`` to DIR.
"""

from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict
from torch import Tensor, nn
from tqdm import tqdm

from data_gen.mujoco_env import MujocoEnv
from eval.common import (
    base_parser,
    decode_latent,
    encode_pixels,
    encode_states,
    load_for_cli,
    non_negative_float,
    positive_float,
    positive_int,
    save_figure,
    save_gif,
    to_jsonable,
    write_json,
)
from nvae.control import PIDController
from nvae.figures import errors_figure, rollout_frame, trajectories_figure

CONTROLLERS = ("p", "pi", "pd", "pid")
DEFAULT_KI, DEFAULT_KD = 0.1, 0.1  # CLI defaults for the I and D terms, action per latent std (·s / /s)
SHOWN_EPISODES = 5


def latent_scale(model: nn.Module, env: MujocoEnv, rng: np.random.Generator, num_states: int = 256) -> Tensor:
    """Per-axis std σ_x of the latent means of random valid states, the unit of the error.

    Arguments:
        model: trained model with ``encode``.
        env: environment that samples and renders the states.
        rng: generator for the states.
        num_states: how many states to encode.

    Returns:
        ``(D,)`` standard deviations (floored at the smallest float, so a collapsed axis
        saturates the action instead of dividing by zero).
    """
    states = np.stack([env.sample_state(rng) for _ in range(num_states)])
    return encode_states(model, env, states).std(0).clamp_min(torch.finfo(torch.float32).tiny)


def run_episode(
    model: nn.Module,
    env: MujocoEnv,
    pid: PIDController,
    start: np.ndarray,
    goal: np.ndarray,
    scale: Tensor,
    horizon: int,
    record_frames: bool = False,
) -> dict:
    """One closed-loop episode from pixels.

    Arguments:
        model: trained model with ``encode`` (and ``decode`` if ``record_frames``).
        env: the simulator.
        pid: controller (reset here).
        start: ``(S,)`` initial state (at rest).
        goal: ``(S,)`` goal state, seen only through its rendered image.
        scale: ``(D,)`` latent std σ_x dividing the error.
        horizon: number of control steps T.
        record_frames: also return the GIF frames (camera | goal | decoded x_t).

    Returns:
        dict of numpy arrays: ``states (T+1, S)``, ``latents (T+1, D)``, ``actions (T, A)``,
        ``latent_goal (D,)``, and ``frames`` (``T+1`` uint8 images) if recorded.
    """
    goal_image = env.render_state(goal)
    x_goal = encode_pixels(model, goal_image)
    pid.reset()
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
        u_t = pid((x_goal - x_t) / scale).float()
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


def run_control(
    model: nn.Module,
    env: MujocoEnv,
    out_dir: Path,
    controller: str = "p",
    episodes: int = 50,
    horizon: int = 40,
    kp: float = 1.0,
    ki: float = 0.0,
    kd: float = 0.0,
    tolerance: float = 0.05,
    seed: int = 0,
    gif: bool = True,
    env_name: str | None = None,
) -> dict:
    """Closed-loop control over random start/goal pairs; writes metrics, figures and a GIF.

    Success of an episode: ‖s_T - s_goal‖₂ < tolerance × workspace width, the width being the
    largest side of the state box (0.6 m for the point mass, so 0.05 → 3 cm).

    Arguments:
        model: trained model in eval mode; needs ``latent_dim == len(env.action_names)``.
        env: environment the model was trained on.
        out_dir: output directory, created if missing.
        controller: one of ``"p"``, ``"pi"``, ``"pd"``, ``"pid"``; the gains of absent terms
            must be 0.
        episodes: number of start/goal pairs.
        horizon: control steps per episode.
        kp: proportional gain, action per latent std.
        ki: integral gain, action per (latent std · s).
        kd: derivative gain, action per (latent std / s).
        tolerance: success radius as a fraction of the workspace width.
        seed: seed of the start/goal pairs and of the states that set the latent scale.
        gif: write ``rollout.gif`` of episode 0.
        env_name: name recorded in the JSON (default: the env's class name).

    Returns:
        The metrics written to ``metrics.json``, as plain Python (lists, floats).
    """
    gains = _check_gains(controller, kp, ki, kd)
    if model.latent_dim != len(env.action_names):
        raise ValueError(f"latent axis i drives action i: need latent_dim {model.latent_dim} == "
                         f"{len(env.action_names)} actions")
    out_dir.mkdir(parents=True, exist_ok=True)
    scale_rng, episode_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
    scale = latent_scale(model, env, scale_rng)
    pairs = [(env.sample_state(episode_rng), env.sample_state(episode_rng)) for _ in range(episodes)]
    pid = PIDController(kp, ki, kd, dt=env.dt, u_max=1.0)
    runs = [run_episode(model, env, pid, start, goal, scale, horizon, record_frames=gif and k == 0)
            for k, (start, goal) in enumerate(tqdm(pairs, desc="control episodes", unit="ep"))]

    starts, goals = np.stack([p[0] for p in pairs]), np.stack([p[1] for p in pairs])
    states, latents = np.stack([r["states"] for r in runs]), np.stack([r["latents"] for r in runs])
    latent_goals = np.stack([r["latent_goal"] for r in runs])
    errors = np.linalg.norm(states - goals[:, None], axis=-1)  # (E, T+1)
    tolerance_m = tolerance * float(np.max(env.state_high - env.state_low))
    final, success = errors[:, -1], errors[:, -1] < tolerance_m
    latent_final = np.linalg.norm((latents[:, -1] - latent_goals) / scale.numpy(), axis=-1)
    files = _write_outputs(out_dir, env, runs, states, latents, latent_goals, goals, errors, tolerance_m)

    metrics = {
        "env": env_name or type(env).__name__,
        "controller": controller,
        "gains": {**gains, "units": "action per latent std", "ki_units": "action per latent std per s",
                  "kd_units": "action per latent std / s"},
        "latent_scale": scale,
        "episodes": episodes,
        "horizon": horizon,
        "dt": env.dt,
        "tolerance": tolerance,
        "tolerance_m": tolerance_m,
        "seed": seed,
        "success_rate": float(success.mean()),
        "final_error_mean": float(final.mean()),
        "final_error_median": float(np.median(final)),
        "final_error_p90": float(np.percentile(final, 90)),
        "final_bias": (states[:, -1] - goals).mean(0),
        "final_latent_error_mean": float(latent_final.mean()),
        "per_episode": [
            {"start": s, "goal": g, "final_state": f, "final_error": float(e), "success": bool(ok)}
            for s, g, f, e, ok in zip(starts, goals, states[:, -1], final, success)
        ],
        "files": files,
    }
    metrics = to_jsonable(metrics)
    write_json(metrics, out_dir / "metrics.json")
    return metrics


def _check_gains(controller: str, kp: float, ki: float, kd: float) -> dict[str, float]:
    """Validate the controller name against its gains; returns the gains."""
    if controller not in CONTROLLERS:
        raise ValueError(f"unknown controller {controller!r}; valid: {', '.join(CONTROLLERS)}")
    gains = {"kp": kp, "ki": ki, "kd": kd}
    for term, gain in gains.items():
        if gain < 0:
            raise ValueError(f"{term} must be non-negative, got {gain}")
        if term[1] not in controller and gain != 0:
            raise ValueError(f"controller {controller!r} has no {term[1].upper()} term, but {term}={gain}")
    return gains


def _write_outputs(
    out_dir: Path,
    env: MujocoEnv,
    runs: list[dict],
    states: np.ndarray,
    latents: np.ndarray,
    latent_goals: np.ndarray,
    goals: np.ndarray,
    errors: np.ndarray,
    tolerance_m: float,
) -> dict[str, str]:
    """Save the trajectory arrays, both figures and (if recorded) the GIF; returns file names."""
    shown = slice(0, SHOWN_EPISODES)
    actions = np.stack([r["actions"] for r in runs])
    np.savez_compressed(out_dir / "trajectories.npz", states=states, latents=latents,
                        latent_goals=latent_goals, goals=goals, actions=actions)
    files = {"arrays": "trajectories.npz"}
    fig = trajectories_figure(latents[shown], states[shown], latent_goals[shown], goals[shown],
                              env.state_low, env.state_high, env.state_names)
    files["trajectories"] = save_figure(fig, out_dir / "trajectories.png").name
    files["errors"] = save_figure(errors_figure(errors, env.dt, tolerance_m), out_dir / "errors.png").name
    if "frames" in runs[0]:
        files["gif"] = save_gif(runs[0]["frames"], out_dir / "rollout.gif").name
    return files


def main(argv: list[str] | None = None) -> dict:
    parser = base_parser("python -m eval.control",
                         "Closed-loop latent-space PID control from pixels over random start/goal pairs.")
    add = parser.add_argument
    add("--controller", choices=CONTROLLERS, default="p", help="which PID terms are active (default: p)")
    add("--episodes", type=positive_int, default=50, help="random start/goal pairs (default: 50)")
    add("--horizon", type=positive_int, default=40, help="control steps per episode (default: 40)")
    add("--kp", type=non_negative_float, default=1.0, help="P gain, action per latent std (default: 1)")
    add("--ki", type=non_negative_float, default=None,
        help=f"I gain, action per latent std per s (default: {DEFAULT_KI} if the controller has I)")
    add("--kd", type=non_negative_float, default=None,
        help=f"D gain, action per latent std / s (default: {DEFAULT_KD} if the controller has D)")
    add("--tolerance", type=positive_float, default=0.05,
        help="success radius as a fraction of the workspace width (default: 0.05)")
    add("--seed", type=int, default=0, help="seed of the start/goal pairs (default: 0)")
    add("--no-gif", dest="gif", action="store_false", help="skip rollout.gif")
    args = parser.parse_args(argv)
    ki = _term_gain(parser, args.controller, "i", args.ki, DEFAULT_KI)
    kd = _term_gain(parser, args.controller, "d", args.kd, DEFAULT_KD)
    model, env, data_hparams = load_for_cli(args.checkpoint, args.device)
    metrics = run_control(model, env, args.out, args.controller, args.episodes, args.horizon, args.kp, ki, kd,
                          args.tolerance, args.seed, args.gif, env_name=data_hparams["env"])
    print(f"{args.controller.upper()} control, {args.episodes} episodes x {args.horizon} steps: success "
          f"{metrics['success_rate']:.0%} (< {metrics['tolerance_m']:.3g}); final error "
          f"mean {metrics['final_error_mean']:.4f}, median {metrics['final_error_median']:.4f}, "
          f"p90 {metrics['final_error_p90']:.4f}")
    print("wrote " + ", ".join(str(args.out / name) for name in ["metrics.json", *metrics["files"].values()]))
    return metrics


def _term_gain(parser, controller: str, term: str, given: float | None, default: float) -> float:
    """The gain of one PID term from the CLI: its default if active and not given, 0 if inactive."""
    if term not in controller:
        if given:
            parser.error(f"--k{term} given but controller {controller!r} has no {term.upper()} term")
        return 0.0
    return default if given is None else given


if __name__ == "__main__":
    main()
