"""Recording demonstration datasets: a scripted expert drives the robot from its true state and
the frames are rendered.

    python -m demos.record --env pointmass --kind goals --demos 50 --goals 3 --out DIR
    python -m demos.record --env pointmass --kind circle|figure8 --demos 10 --out DIR
    python -m demos.record --env pointmass --kind arc --demos 20 --out DIR

The dataset is the training data's own format (``data_gen.dataset``; written by the chunk writer
of ``data_gen.recording``, so ``load_dataset`` reads it and ``train.py fit --data.path DIR``
trains on it): episode i is demonstration i, its ``pixels``, ``state`` and the expert's ``action``
per step. A learner sees the frames (and the actions, where a method needs them); what the
expert was told to do is kept for scoring only, in ``DIR/demonstrations.json``:

* ``kind``, ``expert`` (the oracle, its gain, the switching rule) and, per demonstration,
  ``start`` (S,) and, for ``goals``, ``goals`` (K, S), ``switch_steps`` (K−1 switching times
  τ_k: the index of the first action towards goal k+1) and ``reached`` (K flags: the state came
  within the switching radius of the goal); for a curve, its ``centre``, ``radii``, ``axes``,
  ``rest``, ``period`` and ``phase`` (:func:`demos.experts.curve_reference` rebuilds r_t); for an
  arc, its ``goal``, ``axes``, ``bulge`` and ``move_steps`` (:func:`demos.experts.arc_reference`).

``meta.json`` holds the usual keys (``actions`` is ``"demonstration"``) and a ``demonstration``
entry: the kind, the number of goals K of a discrete demonstration (what a learner is told) and
the sidecar's name.

Discrete demonstrations (:class:`demos.experts.ViaPointExpert`): start at rest at a uniform
state, K via-points drawn uniformly in the state box (each at least ``min_separation`` of the
box's largest side from the one before it), and towards each in turn a switching P controller on
the true state, u_t = clip(K_p (s*_k − s_t) / (high − low)) on every robot, arms included
(:data:`GOALS_ORACLE_SPACE`): goal identification (``demos.goals``) inverts that law, so its
demonstrator must be one. The arms' default oracle, resolved motion rate control along a
constant-speed joint ramp, is not: its actions follow the ramp, not the distance to the goal, and
a switching P law fitted even to its true states misses the goals. Rhythmic ones
(:class:`demos.experts.CurveTracker`, with the environment's own oracle): a circle or a
figure-eight in two state axes around the middle of the box, radii ``amplitude`` × half the box's
sides, ``period`` steps per cycle, a uniform random phase, the robot starting at rest on the curve.
Shaped reaches (the same tracker on :func:`demos.experts.arc_reference`): a uniform start and
goal at least ``min_separation`` apart, joined by a minimum-jerk arc that bulges ``bulge`` × their
distance to the left and stays in the box, ``move_steps`` steps long, then the goal held.
Demonstration i draws everything from ``SeedSequence([seed, i])``, as a dataset's episode i does.

Nothing partial is written: the dataset is assembled in a hidden directory beside DIR and renamed
to DIR once complete, the sidecar included; bad arguments give a one-line error before anything
is recorded.
"""

import argparse
import json
import math
import os
import shutil
import time
import uuid
from pathlib import Path

import numpy as np
import torch

from controllers.oracle import make_oracle
from data_gen.chunks import open_partial, write_chunk
from data_gen.dataset import CHUNK_EPISODES, CHUNK_KEYS, FORMAT_VERSION, chunk_range, load_dataset
from data_gen.mujoco_env import MujocoEnv
from data_gen.recording import assemble_dataset, episode_rng
from data_gen.registry import env_class, make_env
from demos.experts import CURVES, CurveTracker, ViaPointExpert, curve_reference, sample_arc, sample_via_points
from nvae.errors import OneLineArgumentParser, UserError, exit_on_user_error

KINDS = ("goals", "arc", *CURVES)
MIN_SEPARATION = {"goals": 0.2, "arc": 0.4}  # default, fraction of the state box's largest side
SIDECAR = "demonstrations.json"
GOALS_ORACLE_SPACE = "joint"  # via-points: P on the true state error on every robot (module doc)
ACTIONS = "demonstration"  # meta.json's action scheme
VIA_POINT_HOLD = 3  # further frames the via-point expert stays within its radius before switching


def expert_settings(kind: str, *, kp: float = 8.0, tolerance: float = 0.02, hold: int = VIA_POINT_HOLD,
                    max_steps: int = 25, min_separation: float | None = None, amplitude: float = 0.5,
                    period: float = 60.0, axes: tuple[int, int] = (0, 1), bulge: float = 0.3,
                    move_steps: int = 40) -> dict:
    """The expert's settings as recorded in the sidecar (fractions are of the state box's largest
    side for distances, of half its sides for ``amplitude``, of the start-goal distance for
    ``bulge``); only those of ``kind``. ``min_separation`` defaults to the kind's
    :data:`MIN_SEPARATION`."""
    common = {"oracle_space": "auto", "oracle_terms": "p", "kp": kp, "kp_units": "action per state-box width"}
    if min_separation is None:
        min_separation = MIN_SEPARATION.get(kind, 0.0)
    if kind == "goals":
        return {**common, "oracle_space": GOALS_ORACLE_SPACE, "tolerance": tolerance, "hold": hold,
                "max_steps": max_steps, "min_separation": min_separation}
    if kind == "arc":
        return {**common, "bulge": bulge, "move_steps": move_steps, "min_separation": min_separation,
                "axes": list(axes)}
    return {**common, "amplitude": amplitude, "period": period, "axes": list(axes)}


def default_steps(kind: str, expert: dict, goals: int = 3) -> int:
    """Actions T of a demonstration when none are given: K × ``max_steps`` for via-points, the arc's
    motion and a quarter of it to settle, two periods of a curve."""
    if kind == "goals":
        return goals * expert["max_steps"]
    if kind == "arc":
        return expert["move_steps"] + expert["move_steps"] // 4
    return round(2 * expert["period"])


def record_demonstration(env: MujocoEnv, kind: str, seed: int, index: int, steps: int, goals: int,
                         expert: dict) -> tuple[dict[str, np.ndarray], dict]:
    """Record demonstration ``index`` of a dataset of seed ``seed``.

    Arguments:
        env: the robot.
        kind: ``"goals"``, ``"circle"`` or ``"figure8"``.
        seed, index: fix the start, the via-points or the phase (``SeedSequence([seed, index])``).
        steps: actions T.
        goals: K via-points (``"goals"`` only).
        expert: :func:`expert_settings`.

    Returns:
        ``(arrays, truth)``: ``pixels`` uint8 (T+1, H, W, 3), ``state`` float32 (T+1, S), ``action``
        float32 (T, A), and the demonstration's entry of the sidecar (module doc).
    """
    rng = episode_rng(seed, index)
    box = np.asarray(env.state_high - env.state_low, dtype=np.float64)
    oracle, _ = make_oracle(env, expert["oracle_space"], expert["oracle_terms"], expert["kp"], 0.0, 0.0)
    if kind == "goals":
        start = env.sample_state(rng)
        via = sample_via_points(env, rng, start, goals, expert["min_separation"] * box.max())
        policy = ViaPointExpert(oracle, via, expert["tolerance"] * box.max(), expert["hold"], expert["max_steps"])
        truth = {"start": start, "goals": via}
    elif kind == "arc":
        start, goal, reference = sample_arc(env, rng, tuple(expert["axes"]), expert["bulge"], expert["move_steps"],
                                            steps, expert["min_separation"] * box.max())
        policy = CurveTracker(oracle, reference)
        truth = {"start": start, "goal": goal, "axes": list(expert["axes"]), "bulge": expert["bulge"],
                 "move_steps": expert["move_steps"]}
    else:
        axes = tuple(expert["axes"])
        rest = env.sample_state(rng)
        centre = (env.state_low[list(axes)] + env.state_high[list(axes)]) / 2
        radii = expert["amplitude"] * box[list(axes)] / 2
        phase = float(rng.uniform(0, 2 * math.pi))
        reference = curve_reference(kind, centre, radii, axes, rest, expert["period"], phase, steps)
        start = reference[0]
        policy = CurveTracker(oracle, reference)
        truth = {"start": start, "centre": centre, "radii": radii, "axes": list(axes), "rest": rest,
                 "period": expert["period"], "phase": phase}
    policy.reset()
    size, actions = env.image_size, np.empty((steps, len(env.action_names)), dtype=np.float32)
    pixels = np.empty((steps + 1, size, size, 3), dtype=np.uint8)
    states = np.empty((steps + 1, len(env.state_names)), dtype=np.float32)
    env.place(start)
    pixels[0], states[0] = env.observe()
    for t in range(steps):
        actions[t] = policy(torch.as_tensor(states[t]), None).numpy()
        env.advance(actions[t])
        pixels[t + 1], states[t + 1] = env.observe()
    if kind == "goals":
        truth.update(switch_steps=list(policy.switches), reached=list(policy.reached))
    return {"pixels": pixels, "state": states, "action": actions}, truth


def record_demonstrations(env: str, kind: str, demos: int, steps: int, seed: int, out: Path, *, goals: int = 3,
                          image_size: int = 64, camera: str | None = None, expert: dict | None = None,
                          chunk_episodes: int = CHUNK_EPISODES) -> Path:
    """Record ``demos`` demonstrations of ``steps`` actions into the dataset ``out`` (module doc).

    Arguments:
        env: the robot's name (``data_gen.registry``).
        kind: ``"goals"``, ``"circle"`` or ``"figure8"``.
        demos: N demonstrations (episodes).
        steps: T actions each.
        seed: dataset seed.
        out: the dataset directory; must not exist.
        goals: K via-points per demonstration (``"goals"``).
        image_size, camera: as for ``data_gen.recording.generate_dataset``.
        expert: :func:`expert_settings` (default: those of ``kind``).

    Returns:
        ``out``.

    Raises:
        UserError: an unknown robot, kind or camera, a bad count or setting, curve axes the robot
            does not have, too few steps for the switching rule, or ``out`` exists; before anything
            is written.
    """
    out = Path(out)
    expert = expert_settings(kind) if expert is None else expert
    check_arguments(env, kind, demos, steps, goals, out, expert)
    probe = make_env(env, image_size=image_size, camera=camera)
    if kind != "goals" and max(expert["axes"]) >= len(probe.state_names):
        probe.close()
        raise UserError(f"--axes {expert['axes']}: {env} has {len(probe.state_names)} state axes "
                        f"({', '.join(probe.state_names)})")
    started = time.perf_counter()
    stage = out.parent / f".{out.name}.recording-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    plan = {"format_version": FORMAT_VERSION, "env": env, "episodes": demos, "steps": steps, "seed": seed,
            "image_size": image_size, "actions": ACTIONS, "chunk_episodes": chunk_episodes}
    try:
        chunks = open_partial(stage / "partial", plan, out)
        truths = []
        for chunk in range(math.ceil(demos / chunk_episodes)):
            first, count = chunk_range(plan, chunk)
            recorded = [record_demonstration(probe, kind, seed, i, steps, goals, expert)
                        for i in range(first, first + count)]
            write_chunk(chunks, chunk, first, {key: np.stack([r[0][key] for r in recorded]) for key in CHUNK_KEYS})
            truths += [r[1] for r in recorded]
        dataset = assemble_dataset(stage / "dataset", stage / "partial", plan, probe, time.perf_counter() - started)
        sidecar = {"kind": kind, "expert": expert, "state_names": list(probe.state_names), "per_demo": truths}
        (dataset / SIDECAR).write_text(json.dumps(_plain(sidecar), indent=1) + "\n")
        meta = json.loads((dataset / "meta.json").read_text())
        meta["action_scheme"] = f"scripted expert ({kind}, true-state oracle, kp {expert['kp']:g} per box width)"
        meta["demonstration"] = {"kind": kind, **({"goals": goals} if kind == "goals" else {}), "truth": SIDECAR}
        (dataset / "meta.json").write_text(json.dumps(meta, indent=2) + "\n")
        os.rename(dataset, out)
    finally:
        probe.close(raise_if_closed=False)
        shutil.rmtree(stage, ignore_errors=True)
    return out


def check_arguments(env: str, kind: str, demos: int, steps: int, goals: int, out: Path, expert: dict) -> None:
    """Raise a one-line :class:`UserError` naming the first bad argument of :func:`record_demonstrations`."""
    env_class(env)  # an UnknownEnvError (a UserError) names what is wrong with the name
    if kind not in KINDS:
        raise UserError(f"unknown demonstration kind {kind!r}; valid: {', '.join(KINDS)}")
    for name, value in {"demos": demos, "steps": steps, "goals": goals}.items():
        if value < 1:
            raise UserError(f"{name} must be positive, got {value}")
    if kind == "goals":
        if goals * (expert["hold"] + 1) > steps:
            raise UserError(f"--steps {steps} is too short for {goals} goals held {expert['hold']} steps each: "
                            f"give at least {goals * (expert['hold'] + 1)} (better {goals * expert['max_steps']})")
        if not 0 < expert["tolerance"] < 1 or not 0 <= expert["min_separation"] < 1 or expert["max_steps"] < 1:
            raise UserError(f"tolerance must be in (0, 1), min_separation in [0, 1), max_steps >= 1; got "
                            f"{expert['tolerance']}, {expert['min_separation']}, {expert['max_steps']}")
    elif kind == "arc":
        if not 0 < expert["min_separation"] < 1 or expert["move_steps"] < 2 or expert["move_steps"] > steps \
                or len(set(expert["axes"])) != 2 or min(expert["axes"]) < 0:
            raise UserError(f"an arc needs min_separation in (0, 1), 2 <= move_steps <= steps and two distinct state "
                            f"axes; got {expert['min_separation']}, {expert['move_steps']} of {steps}, "
                            f"{expert['axes']}")
    else:
        if not 0 < expert["amplitude"] <= 1 or expert["period"] < 2 or len(set(expert["axes"])) != 2 \
                or min(expert["axes"]) < 0:
            raise UserError(f"a curve needs amplitude in (0, 1], period >= 2 steps and two distinct state axes; "
                            f"got {expert['amplitude']}, {expert['period']}, {expert['axes']}")
    if out.exists():
        raise UserError(f"{out} already exists; remove it or choose another --out")


def check_compatible(meta: dict, model, env: MujocoEnv, data_hparams: dict, path: Path) -> None:
    """Refuse demonstrations that a checkpoint cannot read: another robot, image size, Δt or
    camera than those it was trained on.

    Arguments:
        meta: the demonstrations' ``meta.json``.
        model: the trained model (its ``image_size`` and ``dt``).
        env: the robot the checkpoint's evaluation builds.
        data_hparams: the checkpoint's data settings.
        path: the demonstrations' directory, for the message.

    Raises:
        UserError: one line naming what differs.
    """
    robot = data_hparams.get("env")
    if meta.get("env") != robot:
        raise UserError(f"{path} demonstrates the robot {meta.get('env')!r}, the checkpoint was trained on {robot!r}")
    if meta["image_size"] != model.image_size:
        raise UserError(f"{path} has {meta['image_size']} px images, the checkpoint takes {model.image_size} px")
    if not math.isclose(meta["dt"], model.dt, rel_tol=1e-6):
        raise UserError(f"{path} was recorded at dt = {meta['dt']:g} s, the checkpoint's model steps {model.dt:g} s")
    if meta.get("camera") not in (None, env.camera):
        raise UserError(f"{path} was seen from camera {meta['camera']!r}, the checkpoint from {env.camera!r}")


def cached_demonstrations(env: str, kind: str, demos: int, steps: int, seed: int, out: Path, *, expert: dict,
                          goals: int = 3, image_size: int = 64, camera: str | None = None) -> Path:
    """``out``, the dataset of :func:`record_demonstrations` with these arguments: reused where it
    is complete and was recorded by ``expert``, recorded (again, in place of one by another expert)
    otherwise."""
    out = Path(out)
    if (out / "meta.json").is_file() and json.loads((out / SIDECAR).read_text())["expert"] == expert:
        return out
    shutil.rmtree(out, ignore_errors=True)
    return record_demonstrations(env, kind, demos, steps, seed, out, goals=goals, image_size=image_size, camera=camera,
                                 expert=expert)


def read_demonstrations(path: Path) -> tuple[dict, dict, dict]:
    """``(data, meta, truth)`` of a demonstration dataset: the dataset (``load_dataset``) and its
    sidecar (what the expert was told, for scoring).

    Raises:
        UserError: not a dataset, or one without the sidecar this module writes.
    """
    data, meta = load_dataset(path, verify=False)
    try:
        truth = json.loads((Path(path) / SIDECAR).read_text())
    except (OSError, ValueError):
        raise UserError(f"{path} has no readable {SIDECAR}: record demonstrations with "
                        "python -m demos.record") from None
    return data, meta, truth


def _plain(value):
    """numpy values (also nested) as plain Python for JSON."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (np.ndarray, np.generic)):
        return value.tolist()
    return value


@exit_on_user_error
def main(argv: list[str] | None = None) -> Path:
    parser = OneLineArgumentParser(prog="python -m demos.record", description=__doc__.splitlines()[0])
    add = parser.add_argument
    add("--env", default="pointmass", help="the robot (a built-in name, dmc:DOMAIN or package.module:Class)")
    add("--kind", choices=KINDS, default="goals",
        help="via-points (goals), a reach along an arc, or a closed curve (default: goals)")
    add("--demos", type=int, default=10, help="demonstrations N (default: 10)")
    add("--goals", type=int, default=3, help="via-points K per demonstration, --kind goals (default: 3)")
    add("--steps", type=int, default=None,
        help="actions T per demonstration (default: K x max-steps for goals, two periods for a curve)")
    add("--seed", type=int, default=0, help="dataset seed (default: 0)")
    add("--image-size", type=int, default=64, help="image side in pixels (default: 64)")
    add("--camera", default=None, help="camera (default: the robot's own)")
    add("--kp", type=float, default=8.0, help="the oracle's P gain per state-box width (default: 8)")
    add("--tolerance", type=float, default=0.02,
        help="switching radius, fraction of the box's largest side (default: 0.02)")
    add("--hold", type=int, default=VIA_POINT_HOLD,
        help=f"further frames within the radius before switching (default: {VIA_POINT_HOLD})")
    add("--max-steps", type=int, default=25, help="actions towards one goal before switching regardless (default: 25)")
    add("--min-separation", type=float, default=None,
        help="least distance between consecutive goals (an arc's start and goal), fraction of the box's largest side "
             "(default: 0.2 for goals, 0.4 for an arc)")
    add("--amplitude", type=float, default=0.5, help="curve radii, fraction of half the box's sides (default: 0.5)")
    add("--period", type=float, default=60.0, help="curve period in steps (default: 60)")
    add("--axes", type=int, nargs=2, default=(0, 1), help="the two state axes of a curve or an arc (default: 0 1)")
    add("--bulge", type=float, default=0.3, help="arc height, fraction of the start-goal distance (default: 0.3)")
    add("--move-steps", type=int, default=40, help="steps of an arc's motion; it then holds the goal (default: 40)")
    add("--out", type=Path, required=True, help="dataset directory to create")
    args = parser.parse_args(argv)
    expert = expert_settings(args.kind, kp=args.kp, tolerance=args.tolerance, hold=args.hold, max_steps=args.max_steps,
                             min_separation=args.min_separation, amplitude=args.amplitude, period=args.period,
                             axes=tuple(args.axes), bulge=args.bulge, move_steps=args.move_steps)
    steps = args.steps or default_steps(args.kind, expert, args.goals)
    out = record_demonstrations(args.env, args.kind, args.demos, steps, args.seed, args.out, goals=args.goals,
                                image_size=args.image_size, camera=args.camera, expert=expert)
    print(f"wrote {args.demos} {args.kind} demonstrations of {steps} steps to {out} "
          f"(truth for scoring: {out / SIDECAR})")
    return out


if __name__ == "__main__":
    main()
