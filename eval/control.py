"""Closed-loop control from pixels: drive the simulated robot to the state shown in a goal image.

    python -m eval.control CKPT --out DIR [--controller p|pi|pd|pid|oracle] [--axes model|matched|actions|response]
        [--episodes 50] [--horizon 100] [--kp 8] [--ki 2] [--kd 0.5] [--u-max 1] [--tolerance 0.05]
        [--seed 0] [--no-oracle] [--oracle-terms p|pi|pd|pid] [--oracle-space auto|task|joint]
        [--device cpu] [--tensorboard RUN_DIR] [--no-gif] [--data.env NAME]

Runs ``--episodes`` episodes of :func:`controllers.episode.run_episode` from uniform random
start/goal pairs (reproducible from the seed): PID from pixels on e_t = (x_goal − x_t) / w_x, the
error in latent workspace widths, with the paper's gains in those units
(:mod:`controllers.latent` documents the law and the gains' units).

Which latent axis drives which action (:func:`controllers.axes.control_axes`, recorded as ``axes``
in the JSON): ``--axes model`` (the default) drives action a from latent axis a, as the NVAE's
diagonal C ties them (latent_dim must equal the number of actions). ``--axes matched`` is for
models without a Newtonian latent (VAE, VRNN, E2C): the same law acts on the latent axes matched
to the actions on the true states of the checkpoint's validation episodes, which the record says
(``uses_true_state``). ``--axes actions`` matches without the true state, on the validation
episodes' images and actions alone. ``--axes response`` drives the actions from every latent axis
at once, through the inverse of the latent's measured response to the actions on the same images
and actions, for a latent whose axes are mixtures of the actions' directions.

``--controller oracle`` (and, unless ``--no-oracle``, an oracle run beside every model run, on
the same start/goal pairs, under ``"oracle"`` in the JSON) reads the true state instead
(:mod:`controllers.oracle`): PID on the true-state error for the point mass and fetch, task-space
resolved motion rate control for arms (``--oracle-space joint``: the joint-space PID on arms as
well); ``ee_final_error_*`` reports the end-effector error beside the joint-state
``final_error_*``.

Writes ``metrics.json`` (the summary of :func:`controllers.episode.summarise`: ``success_rate``
(‖s_T − s_goal‖₂ < tolerance × the largest side of the state box), ``final_error_mean`` /
``_median`` / ``_p90``, ``steady_state_error`` (mean over episodes of the mean error over the
last 10% of the horizon), ``within_tolerance_pct`` (% of steps 1..T inside the tolerance),
``per_episode``, and for arms the same final-error summary in end-effector space,
``ee_final_error_*``), ``errors.png``, ``trajectories.png``, ``trajectories.npz`` and
``rollout.gif`` (camera | goal image | decoded latent) to DIR.
"""

from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from controllers.axes import AXES, Episodes, action_agreement, control_axes, dominant_axes
from controllers.episode import control_task, run_episode, summarise
from controllers.latent import PAPER_GAINS, LatentPID
from controllers.laws import PIDController
from controllers.oracle import make_oracle
from data_gen.mujoco_env import MujocoEnv
from eval.common import (
    base_parser,
    load_for_cli,
    log_to_tensorboard,
    non_negative_float,
    positive_float,
    positive_int,
    require_env,
    save_figure,
    save_gif,
    to_jsonable,
    validation_episodes,
    validation_episodes_if_any,
    writable_dir,
    write_json,
)
from nvae.encoding import torch_threads
from nvae.errors import UserError, exit_on_user_error
from nvae.figures import errors_figure, trajectories_figure

PID_TERMS = ("p", "pi", "pd", "pid")
CONTROLLERS = (*PID_TERMS, "oracle")
WIDTH_SOURCES = ("states", "frames")  # what sets the latent width (run_control's width_from)
SHOWN_EPISODES = 5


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
    *,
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
    axes: str = "model",
    validation: Episodes | None = None,
    width_from: str = "states",
) -> dict:
    """Closed-loop control over random start/goal pairs; writes metrics, figures and a GIF.

    Arguments:
        model: trained model in eval mode; needs ``latent_dim == len(env.action_names)`` with
            ``axes="model"`` and at least that otherwise (unless ``controller == "oracle"``).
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
        axes: which latent axes drive each action, ``"model"``, ``"matched"``, ``"actions"`` or
            ``"response"`` (see :func:`controllers.axes.control_axes`; unused by the oracle).
        validation: the episodes the modes other than ``"model"`` measure on, the checkpoint's
            validation episodes (:func:`eval.common.validation_episodes`); on the model's own axes
            they give the record ``action_agreement``, whether each action moves its own latent
            axis forward (:func:`controllers.axes.action_agreement`).
        width_from: what sets the latent width w: ``"states"``, 256 states the simulator samples
            uniformly in the state box and renders (:func:`controllers.latent.latent_width`), or
            ``"frames"``, the frames of ``validation`` (the training data's distribution, no state
            sampled: :func:`controllers.latent.latent_width_of_frames`).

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
    if width_from not in WIDTH_SOURCES or (width_from == "frames" and validation is None):
        raise UserError(f"width_from must be one of {', '.join(WIDTH_SOURCES)} ('frames' with validation episodes); "
                        f"got {width_from!r}")
    frames = validation.pixels.flatten(0, 1) if width_from == "frames" else None
    width, pairs, tolerance_m = control_task(model, env, episodes, tolerance, seed, width_frames=frames)
    if controller == "oracle":
        mixing, axes_record = torch.eye(model.latent_dim), None
    else:  # a latent or dataset that does not fit the axes fails here, before anything is written
        mixing, axes_record = control_axes(model, env, axes, validation, width)
    writable_dir(out_dir)
    agreement = action_agreement(model, list(env.action_names), validation) \
        if controller != "oracle" and axes == "model" and validation is not None else None
    latent_axes = dominant_axes(mixing)
    order = [*latent_axes.tolist(), *(d for d in range(model.latent_dim) if d not in latent_axes.tolist())][:2]
    shown_axes = (order[0], order[-1])  # the latent panel: the axes of the first two actions

    def evaluate(policy, name: str, prefix: str, with_gif: bool) -> tuple[dict, dict]:
        bar = tqdm(pairs, desc=f"{name} episodes", unit="ep", disable=None)  # None: only on a terminal
        with torch_threads(1):
            runs = [run_episode(model, env, policy, start, goal, horizon, record_frames=with_gif and k == 0)
                    for k, (start, goal) in enumerate(bar)]
        starts, goals = np.stack([p[0] for p in pairs]), np.stack([p[1] for p in pairs])
        states, latents = np.stack([r["states"] for r in runs]), np.stack([r["latents"] for r in runs])
        latent_goals = np.stack([r["latent_goal"] for r in runs])
        summary, errors = summarise(env, starts, goals, states, tolerance_m)
        controlled = latent_axes.numpy()
        summary["final_latent_error_mean"] = float(np.linalg.norm(
            (latents[:, -1, controlled] - latent_goals[:, controlled]) / width.numpy()[controlled], axis=-1).mean())
        files, figures = _write_outputs(out_dir, prefix, env, runs, states, latents, latent_goals, goals, errors,
                                        tolerance_m, shown_axes)
        summary["files"] = files
        return summary, figures

    if controller == "oracle":
        policy, kind = make_oracle(env, oracle_space, oracle_terms, kp, ki, kd, u_max)
        metrics, figures = evaluate(policy, "oracle", "", gif)
        metrics = {"controller": "oracle", "oracle_kind": kind, **metrics}
    else:
        pid = PIDController(**gains, dt=env.dt, u_max=u_max)
        metrics, figures = evaluate(LatentPID(model, pid, width, mixing), controller.upper(), "", gif)
        metrics = {"controller": controller, "axes": axes_record, **metrics}
        if agreement is not None:
            metrics["action_agreement"] = agreement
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
        "latent_width_from": width_from,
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
    latent_axes: tuple[int, int],
) -> tuple[dict[str, str], dict]:
    """Save the trajectory arrays, both figures (the latent panel on ``latent_axes``) and (if
    recorded) the GIF; returns file names and figures."""
    shown = slice(0, SHOWN_EPISODES)
    actions = np.stack([r["actions"] for r in runs])
    np.savez_compressed(out_dir / f"{prefix}trajectories.npz", states=states, latents=latents,
                        latent_goals=latent_goals, goals=goals, actions=actions)
    files = {"arrays": f"{prefix}trajectories.npz"}
    figures = {
        "trajectories": trajectories_figure(latents[shown], states[shown], latent_goals[shown], goals[shown],
                                            env.state_low, env.state_high, env.state_names, latent_axes),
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
    add("--axes", choices=AXES, default="model",
        help="latent axis of each action: the model's own (latent axis i drives action i, the NVAE's), 'matched' "
             "to the actions' state axes on the true states of the validation episodes, matched to the "
             "'actions' on the validation episodes' images and actions alone (VAE, VRNN, E2C), or the inverse of "
             "the latent's 'response' to the actions on those images and actions (default: model)")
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
    add("--width-from", choices=WIDTH_SOURCES, default="states",
        help="what sets the latent width: 256 states the simulator samples and renders, or the frames of the "
             "checkpoint's validation episodes, the training data's distribution (default: states)")
    args = parser.parse_args(argv)
    terms = args.oracle_terms or "p" if args.controller == "oracle" else args.controller
    ki = _term_gain(parser, terms, "i", args.ki)
    kd = _term_gain(parser, terms, "d", args.kd)
    writable_dir(args.out)
    model, env, data_hparams = load_for_cli(args.checkpoint, args.device, args.env)
    env = require_env(env, "eval.control", args.checkpoint, data_hparams)
    validation = None
    if (args.axes != "model" and args.controller != "oracle") or args.width_from == "frames":
        if args.env not in (None, data_hparams["env"]):
            raise UserError(f"--axes {args.axes} and --width-from frames use the validation episodes of the "
                            f"checkpoint's environment, {data_hparams['env']}, not --data.env {args.env}")
        validation = validation_episodes(env, data_hparams)
    elif args.controller != "oracle" and args.env in (None, data_hparams["env"]):
        validation = validation_episodes_if_any(env, data_hparams)  # on the model's axes: the action agreement
    metrics = run_control(model, env, args.out, controller=args.controller, episodes=args.episodes,
                          horizon=args.horizon, kp=args.kp, ki=ki, kd=kd, tolerance=args.tolerance, seed=args.seed,
                          gif=args.gif, env_name=args.env or data_hparams["env"], u_max=args.u_max, oracle=args.oracle,
                          oracle_terms=args.oracle_terms, tensorboard=args.tensorboard, oracle_space=args.oracle_space,
                          axes=args.axes, validation=validation, width_from=args.width_from)
    line = (f"{args.controller.upper()} control, {args.episodes} episodes x {args.horizon} steps: success "
            f"{metrics['success_rate']:.0%} (< {metrics['tolerance_m']:.3g}); final error "
            f"mean {metrics['final_error_mean']:.4f}, median {metrics['final_error_median']:.4f}, "
            f"p90 {metrics['final_error_p90']:.4f}; steady state {metrics['steady_state_error']:.4f}")
    if (metrics.get("axes") or {}).get("mode") == "matched":
        line += "\nmatched axes (true state of {frames} frames of the {source}): ".format(**metrics["axes"]) + ", ".join(
            f"{a['action']} <- {'+' if a['sign'] > 0 else '-'}x{a['latent_axis']} (|r| {abs(a['r']):.3f} with "
            f"{a['state_axis']})" for a in metrics["axes"]["per_action"])
    if (metrics.get("axes") or {}).get("mode") == "actions":
        line += "\naxes matched to the actions ({frames} frames of the {source}): ".format(**metrics["axes"])
        line += ", ".join(f"{a['action']} <- {'+' if a['sign'] > 0 else '-'}x{a['latent_axis']} (|r| {abs(a['r']):.3f} "
                          "with its steps)" for a in metrics["axes"]["per_action"])
    if (metrics.get("axes") or {}).get("mode") == "response":
        line += ("\nthe inverse of the latent's response to the actions ({frames} frames of the {source}, condition "
                 "number {condition:.3g}): ").format(**metrics["axes"])
        line += ", ".join(f"{a['action']} <- " + " ".join(f"{w:+.2f} x{d}" for d, w in enumerate(a["mixing"]))
                          for a in metrics["axes"]["per_action"])
    if "action_agreement" in metrics:
        line += f"\naction axes: {agreement_text(metrics['action_agreement'])}"
    if "oracle" in metrics:
        line += (f"\noracle ({metrics['oracle']['oracle_kind']}): success {metrics['oracle']['success_rate']:.0%}, "
                 f"final error median {metrics['oracle']['final_error_median']:.4f}")
    print(line)
    print(f"wrote {args.out / 'metrics.json'} and figures in {args.out}")
    return metrics


def agreement_text(record: dict) -> str:
    """A line on :func:`controllers.axes.action_agreement`: each action's own latent axis and its
    r, or, where some action moves another axis most or its own backwards, which."""
    own = ", ".join(f"{e['action']} {e['own_r']:.2f}" for e in record["per_action"])
    if record["agrees"]:
        return f"each action moves its own latent axis forward (r with its step: {own})"
    moved = ", ".join(f"{e['action']} moves latent {e['latent_axis']} most (r {e['r']:.2f})"
                      for a, e in enumerate(record["per_action"]) if e["latent_axis"] != a or e["sign"] < 0)
    return (f"NOT the model's: {moved} (r with its own: {own}); P on the model's axes pushes those away, "
            "python -m eval.control CHECKPOINT --axes actions controls on the matched ones")


def _term_gain(parser, controller: str, term: str, given: float | None) -> float:
    """The gain of one PID term from the CLI: the paper's if active and not given, 0 if inactive."""
    if term not in controller:
        if given:
            parser.error(f"--k{term} given but controller {controller!r} has no {term.upper()} term")
        return 0.0
    return PAPER_GAINS[f"k{term}"] if given is None else given


if __name__ == "__main__":
    main()
