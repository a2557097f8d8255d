"""Before training: can the camera tell the states apart? Coverage, visibility and ambiguity per axis.

    python -m experiments.view_diagnosis [--envs fetch panda_base3 ...] [--states 1500] [--seed 0]
        [--image-size 64] [--episodes 200] [--explain fetch] [--camera NAME] [--out results/view_diagnosis]

Three reasons that a model can lose a state axis, measured on each environment before any training:

* **coverage** (:func:`experiments.state_coverage.coverage`): the shares of the dataset's frames
  within 5% of each face of the state box, the episodes recorded as the dataset records them,
  with the environment's action scheme (``data.actions`` of ``configs/envs/NAME.yaml``);
* **visibility** (:func:`experiments.pixel_visibility.axis_visibility`): the squared pixel error
  V_a of moving axis a from a quarter to three quarters of its range, relative to the most
  visible axis, at the first 20 of the states below; and, at the same states, that of a small
  move of a tenth of the range (:func:`experiments.pixel_visibility.small_move_visibility`),
  relative to the most visible axis's, with each axis's weight in the least visible direction of
  a small move: an axis moving along the optical axis can change many pixels over half its range
  (the robot's apparent size) and few over a small move, where its change also resembles that of
  other axes;
* **ambiguity**: states far apart whose images are nearly the same. States are compared in box
  units, ŝ = (s − low) / (high − low), with the max-norm

      d(s, s') = max_a |ŝ_a − ŝ'_a|,

  so a pair is *far* when d ≥ 0.25: some axis differs by a quarter of its range. Images are
  compared with the likelihood's squared error, in the [0, 1] colour scale (as V_a),

      D(s, s') = Σ_pixels ‖I(s) − I(s')‖² / 255².

  The reference is the image distance of a move of 1% of the box,

      D_ref = median_s D(s, s + δ),   δ = 0.01 (high − low) ⊙ g / ‖g‖_∞,   g ~ N(0, I),

  a random direction whose largest component is 1% of its axis's range (a component that would
  leave the box is reversed), over 200 states. ``--states`` M uniform states are rendered at
  rest and all M (M − 1) / 2 pairs are compared (each is a pair of independent uniform states).
  The report gives the share of far pairs with D < D_ref, the worst far pairs (smallest D, no
  state used twice), drawn side by side, and, per axis a, among the pairs with
  |ŝ_a − ŝ'_a| ≥ 0.25: the share with D < D_ref and the *look-alike ratio*
  median_s min_{s'} D(s, s') / D_ref, how close the nearest state a quarter of a's range away
  looks (low: a is ambiguous; it falls as M grows, so compare axes and environments at one M).
  Random pairs rarely land on a mirror image, so each axis is also *reflected* about the centre of
  the box, ŝ_a → 1 − ŝ_a (on a symmetric range, q_a → −q_a: a mirrored base angle), at the first
  200 states that are at least 0.25 from their reflection: the median D / D_ref between a state
  and its reflection and the share below D_ref.

For the ``--explain`` environments (default: fetch, where it is measured) three more facts, for any environment whose
action a drives state axis a:

* **the servo at the faces** (:func:`servo_at_faces`): each axis pushed by its own full action
  (the others 0) from the centre of the box at rest, for 40 steps: the step of a full action in
  the interior (share of the box), the steps to reach the band within 5% of the face, the share
  of the remaining steps spent in it, the overshoot beyond the face; then pushed back: the steps
  to leave the band;
* **the dataset's pushes** (:func:`commanded_travel`): the share of action components at ±1 and,
  per axis, the median over episodes of the farthest the actions command it,
  max_t |Σ_{t' ≤ t} u_t'| × the interior step, in box widths;
* **the view** (:func:`end_effector_view`) of the end effector (the first site of
  ``end_effectors``, fetch's ``grip``): its image position (u, v) in pixels and its depth along
  the optical axis; per axis, how far a move of 10% of the box carries it across the image and
  how much it changes its apparent size (∝ 1 / depth), with the camera's optical axis in world
  coordinates; and the |r| of each axis with the camera
  coordinate that a one-to-one matching (:func:`nvae.metrics.match_axes`) assigns it: what a
  latent holding exactly the end effector's place in the image would score.

Writes ``OUT/results.json``, ``OUT/results.md`` (with the machine and the time taken) and
``OUT/worst_pairs.png`` (each environment's worst far pairs and its most alike reflection,
image A | image B).
"""

import argparse
import sys
import time
from pathlib import Path

from data_gen.cameras import image_coordinates  # first: data_gen sets MUJOCO_GL before mujoco is imported

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from benchmarks.machine import machine, write_results  # noqa: E402
from data_gen.mujoco_env import MujocoEnv
from data_gen.policies import sample_actions
from data_gen.registry import NAME_FORMS, UnknownEnvError, env_class, env_settings, make_env
from data_gen.rendering import render_states
from eval.common import save_figure
from eval.tables import markdown_table
from experiments.pixel_visibility import STEP as SMALL_MOVE
from experiments.pixel_visibility import UNSEEABLE, axis_visibility, small_move_visibility
from experiments.state_coverage import EDGE, coverage, scaled_states
from nvae.errors import UserError
from nvae.metrics import correlation_matrix, match_axes

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_ENVS = ["fetch", "panda_base3", "panda", "reacher2", "pointmass", "reacher3"]
FAR = 0.25  # d of a far pair: a quarter of some axis's range
STEP = 0.01  # the reference move, as a share of the box (max-norm)
REFERENCE_STATES = REFLECTED_STATES = 200
VISIBILITY_STATES = 20
WORST = 4  # far pairs drawn per environment
SERVO_STEPS, RELEASE_STEPS = 40, 10
VIEW_MOVE = 0.1  # the move of the view's per-axis figures, as a share of the box
FETCH_SITE = "grip"  # fetch has no end_effectors (its state is that site's position)
CAMERA_COORDINATES = ("u", "v", "depth")


def box_units(env: MujocoEnv, states: np.ndarray) -> np.ndarray:
    """ŝ = (s − low) / (high − low), ``(N, S)``; an axis of zero width is 0."""
    width = env.state_high - env.state_low
    return np.divide(states - env.state_low, width, out=np.zeros(states.shape), where=width > 0)


def image_distances(images: np.ndarray) -> np.ndarray:
    """D (M, M) between all uint8 images ``(M, H, W, 3)`` (see the module docstring), exact:
    the pixel values are integers, so every sum of their products is exact in float64."""
    flat = images.reshape(len(images), -1)
    x = flat[:, (flat != flat[0]).any(0)].astype(np.float64)  # pixels that never change add 0
    squares = (x * x).sum(1)
    return np.maximum(squares[:, None] + squares[None, :] - 2 * (x @ x.T), 0.0) / 255 ** 2


def reference_distance(env: MujocoEnv, states: np.ndarray, images: np.ndarray,
                       rng: np.random.Generator) -> float:
    """D_ref: the median D between each state ``(R, S)`` (its image in ``images``) and the state
    moved by δ of 1% of the box in a random direction (the module docstring)."""
    width = env.state_high - env.state_low
    g = rng.standard_normal(states.shape)
    delta = STEP * width * g / np.abs(g).max(1, keepdims=True)
    outside = (states + delta < env.state_low) | (states + delta > env.state_high)
    moved = states + np.where(outside, -delta, delta)
    difference = images.astype(np.float64) - render_states(env, moved).astype(np.float64)
    return float(np.median((difference ** 2).sum((1, 2, 3)) / 255 ** 2))


def ambiguity(env: MujocoEnv, states: np.ndarray, images: np.ndarray, reference: float,
              worst: int = WORST) -> dict:
    """Far pairs among all pairs of ``states`` ``(M, S)`` rendered as ``images``: their share
    below ``reference`` (D_ref), the ``worst`` of them (indices, d, D, D / D_ref and the axis of
    the largest difference) and per axis the share below D_ref and the look-alike ratios of the
    pairs at least :data:`FAR` apart along it (module docstring)."""
    distances = image_distances(images)
    scaled = box_units(env, states)
    gaps = np.abs(scaled[:, None, :] - scaled[None, :, :]).astype(np.float32)  # (M, M, S)
    first, second = np.triu_indices(len(states), 1)
    pair_gaps, pair_distances = gaps[first, second], distances[first, second]
    far = pair_gaps.max(1) >= FAR
    pairs, used = [], set()
    for k in np.flatnonzero(far)[np.argsort(pair_distances[far], kind="stable")]:
        if len(pairs) == worst:
            break
        if first[k] in used or second[k] in used:
            continue
        used.update((first[k], second[k]))
        pairs.append({"a": int(first[k]), "b": int(second[k]), "d": float(pair_gaps[k].max()),
                      "axis": env.state_names[int(pair_gaps[k].argmax())], "D": float(pair_distances[k]),
                      "ratio": float(pair_distances[k] / reference) if reference > 0 else float("inf"),
                      "state_a": states[first[k]].astype(float).round(3).tolist(),
                      "state_b": states[second[k]].astype(float).round(3).tolist()})
    axes = []
    for a, name in enumerate(env.state_names):
        along = pair_gaps[:, a] >= FAR
        nearest = np.where(gaps[:, :, a] >= FAR, distances, np.inf).min(1)
        nearest = nearest[np.isfinite(nearest)] / reference if reference > 0 else np.array([])
        below = int((pair_distances[along] < reference).sum())
        axes.append({"axis": name, "far_pairs": int(along.sum()), "below_reference": below,
                     "share_below_reference": below / max(int(along.sum()), 1),
                     "look_alike_median": float(np.median(nearest)) if len(nearest) else None,
                     "look_alike_min": float(nearest.min()) if len(nearest) else None})
    below = int((pair_distances[far] < reference).sum())
    return {"pairs": len(pair_distances), "far_pairs": int(far.sum()), "below_reference": below,
            "share_below_reference": below / max(int(far.sum()), 1),
            "worst": pairs, "axes": axes}


def reflections(env: MujocoEnv, states: np.ndarray, images: np.ndarray,
                reference: float) -> tuple[list[dict], dict | None, np.ndarray | None]:
    """Per axis a, ``states`` ``(N, S)`` (rendered as ``images``) reflected about the box's centre
    along a, those at least :data:`FAR` from their reflection: their count, the median D / D_ref to
    the reflection and the count below ``reference`` (module docstring); then the most alike of
    all these pairs (d, D, D / D_ref, its axis and states) and its images ``(2, H, W, 3)``."""
    axes, alike, pair_images = [], None, None
    for a, name in enumerate(env.state_names):
        keep = np.abs(2 * box_units(env, states)[:, a] - 1) >= FAR
        reflected = states[keep].copy()
        reflected[:, a] = env.state_low[a] + env.state_high[a] - reflected[:, a]
        rendered = render_states(env, reflected)
        distances = ((images[keep].astype(np.float64) - rendered) ** 2).sum((1, 2, 3)) / 255 ** 2
        ratios = distances / reference if reference > 0 else np.full(len(distances), np.inf)
        axes.append({"axis": name, "states": int(keep.sum()),
                     "below_reference": int((distances < reference).sum()),
                     "median_ratio": float(np.median(ratios)) if keep.any() else None})
        if keep.any() and (alike is None or ratios.min() < alike["ratio"]):
            k = int(ratios.argmin())
            alike = {"axis": name, "d": float(np.abs(2 * box_units(env, states[keep][k:k + 1])[0, a] - 1)),
                     "D": float(distances[k]), "ratio": float(ratios[k]),
                     "state_a": states[keep][k].astype(float).round(3).tolist(),
                     "state_b": reflected[k].astype(float).round(3).tolist()}
            pair_images = np.stack([images[keep][k], rendered[k]])
    return axes, alike, pair_images


def _push(env: MujocoEnv, axis: int, sign: float, steps: int) -> np.ndarray:
    """Hold the full action ``sign`` on ``axis`` (the others 0) for ``steps`` steps from the
    current state; the axis's position after each, 0 at the face pushed away from and 1 at the
    face pushed towards."""
    action = np.zeros(len(env.action_names), dtype=np.float32)
    action[axis] = sign
    path = []
    for _ in range(steps):
        env.advance(action)
        path.append(box_units(env, env.current_state()[None])[0, axis])
    path = np.array(path)
    return path if sign > 0 else 1 - path


def servo_at_faces(env: MujocoEnv) -> list[dict] | None:
    """Per axis and face (low, high): the push of :func:`_push` from the box's centre at rest,
    :data:`SERVO_STEPS` steps, then :data:`RELEASE_STEPS` back (module docstring); None for an
    environment whose actions do not match its state axes one to one."""
    if len(env.action_names) != len(env.state_names):
        return None
    axes = []
    for a, name in enumerate(env.state_names):
        faces = {}
        for face, sign in (("low", -1.0), ("high", 1.0)):
            env.place((env.state_low + env.state_high) / 2)
            path = np.concatenate([[0.5], _push(env, a, sign, SERVO_STEPS)])
            inside = path > 1 - EDGE
            reached = int(np.argmax(inside)) if inside.any() else None
            interior = np.abs(np.diff(path))[(path[:-1] > 0.1) & (path[:-1] < 0.9)]
            back = 1 - _push(env, a, -sign, RELEASE_STEPS)  # still 1 at the face pushed first
            left = back <= 1 - EDGE
            faces[face] = {"step": float(np.median(interior)) if len(interior) else 0.0, "steps_to_face": reached,
                           "held": float(inside[reached:].mean()) if reached is not None else 0.0,
                           "overshoot": float(max(path.max() - 1, 0.0)),
                           "steps_to_leave": int(np.argmax(left)) + 1 if left.any() else None}
        axes.append({"axis": name, **{f"{face}_{key}": value for face, facts in faces.items()
                                      for key, value in facts.items()}})
    return axes


def commanded_travel(scheme: str, steps_per_episode: int, episodes: int, seed: int, step: np.ndarray) -> dict:
    """The share of action components at ±1 and, per axis, the median over ``episodes`` of
    max_t |Σ_{t' ≤ t} u_t'| × ``step`` (the interior step of a full action, box widths, (A,)),
    the actions drawn as the dataset's scheme ``scheme`` draws them."""
    rng = np.random.default_rng(seed)
    actions = np.stack([sample_actions(scheme, rng, steps_per_episode, len(step)) for _ in range(episodes)])
    travel = np.abs(np.cumsum(actions, axis=1)).max(1) * step  # (episodes, A)
    return {"saturated": float((np.abs(actions) == 1).mean()), "travel": np.median(travel, 0).tolist()}


def end_effector_site(env: MujocoEnv) -> str | None:
    """The end effector's site: the first of ``end_effectors`` (fetch's ``grip``); None where the
    model has no such site."""
    site = (getattr(env, "end_effectors", ()) or (FETCH_SITE,))[0]
    return site if mujoco.mj_name2id(env._model, mujoco.mjtObj.mjOBJ_SITE, site) >= 0 else None


def end_effector_view(env: MujocoEnv, states: np.ndarray) -> dict | None:
    """The end effector's camera coordinates over ``states`` ``(N, S)`` (module docstring): per
    axis the pixels it crosses and the change of its apparent size (%) for a move of
    :data:`VIEW_MOVE` of the box, and the |r| with the matched camera coordinate; None where the
    environment has no such site or its camera is a pair of views (no single image position)."""
    model = env._model
    site = end_effector_site(env)
    if site is None or env.camera_views:
        return None
    site_id = model.site(site).id
    data = mujoco.MjData(model)

    def coordinates(batch: np.ndarray) -> np.ndarray:  # (N, 3): u, v (pixels), depth (m)
        out = []
        for state in batch:
            env.write_state(data, np.asarray(state, dtype=np.float64))
            mujoco.mj_forward(model, data)
            position, rotation, fovy = env.camera_frame(data)
            out.append(image_coordinates(data.site_xpos[site_id][None], position, rotation, fovy, env.image_size)[0])
        return np.array(out)

    base = coordinates(states)
    width = env.state_high - env.state_low
    axes = []
    for a, name in enumerate(env.state_names):
        half = np.zeros(len(width))
        half[a] = VIEW_MOVE * width[a] / 2
        low, high = (np.clip(states + sign * half, env.state_low, env.state_high) for sign in (-1, 1))
        scale = VIEW_MOVE * width[a] / np.maximum(high[:, a] - low[:, a], 1e-12)  # per move of VIEW_MOVE
        ends = coordinates(low), coordinates(high)
        across = np.hypot(*(ends[1][:, :2] - ends[0][:, :2]).T) * scale
        size = np.abs(1 / ends[1][:, 2] - 1 / ends[0][:, 2]) * base[:, 2] * scale * 100
        axes.append({"axis": name, "pixels_across": float(np.median(across)), "size_change": float(np.median(size))})
    corr = correlation_matrix(torch.from_numpy(base), torch.from_numpy(states.astype(np.float64)))
    match = match_axes(corr)
    for a, (axis, column, r) in enumerate(zip(axes, match.perm.tolist(), match.abs_r.tolist())):
        axis.update(matched=CAMERA_COORDINATES[column] if column >= 0 else None, matched_r=r,
                    r=dict(zip(CAMERA_COORDINATES, corr[:, a].abs().tolist())))
    optical_axis = -env.camera_frame(data)[1][:, 2]  # world direction the camera looks along
    return {"site": site, "optical_axis": optical_axis.round(3).tolist(), "axes": axes}


def dataset_scheme(env_name: str) -> tuple[str, int]:
    """The action scheme and the actions per episode of the environment's dataset: ``data.actions``
    and ``data.steps`` of its ``configs/envs`` file, else the datamodule's defaults."""
    data = (env_settings(env_name) or {}).get("data", {})
    return data.get("actions", "random_walk"), data.get("steps", 30)


def measure(env_name: str, states: int, seed: int, image_size: int, episodes: int,
            explain: bool, camera: str | None = None) -> tuple[dict, np.ndarray]:
    """Everything of the module docstring for the environment ``env_name`` seen by ``camera``
    (:func:`data_gen.registry.make_env`; None: its own); the run and the images of its worst pairs
    and its most alike reflection ``(k, 2, H, W, 3)``."""
    scheme, steps = dataset_scheme(env_name)
    scaled, names = scaled_states(env_name, scheme, episodes, steps, seed)
    env = make_env(env_name, camera=camera, image_size=image_size)
    try:
        rng = np.random.default_rng(seed)
        sampled = np.stack([env.sample_state(rng) for _ in range(states)])
        images = render_states(env, sampled, f"{env_name} states")
        reference_count = min(states, REFERENCE_STATES)
        reference = reference_distance(env, sampled[:reference_count], images[:reference_count], rng)
        found = ambiguity(env, sampled, images, reference)
        visibility = axis_visibility(env, sampled[:VISIBILITY_STATES])
        small_moves = small_move_visibility(env, sampled[:VISIBILITY_STATES],
                                            [a for a, seen in enumerate(visibility) if seen["relative"] >= UNSEEABLE])
        run = {"env": env_name, "camera": camera, "image_size": image_size, "states": states, "reference": reference,
               "actions": scheme, "episodes": episodes, "steps": steps, **found}
        mirrored, run["reflection"], mirror_images = reflections(env, sampled[:REFLECTED_STATES],
                                                                 images[:REFLECTED_STATES], reference)
        for axis, seen, small, covered, mirror in zip(run["axes"], visibility, small_moves, coverage(scaled, names),
                                                      mirrored):
            axis.update(relative_visibility=seen["relative"], pixels_changed=seen["pixels_changed"],
                        small_move_visibility=small["relative"], least_direction_weight=small["least_direction_weight"],
                        at_low=covered["at_low"], at_high=covered["at_high"], reflected_states=mirror["states"],
                        reflection_ratio=mirror["median_ratio"], reflection_below=mirror["below_reference"])
        if explain:
            servo = servo_at_faces(env)
            run["servo"] = servo
            if servo is not None:
                step = np.array([(axis["low_step"] + axis["high_step"]) / 2 for axis in servo])
                run["pushes"] = commanded_travel(scheme, steps, episodes, seed, step)
            run["view"] = end_effector_view(env, sampled)
        pairs = [images[[pair["a"], pair["b"]]] for pair in run["worst"]]
        pairs += [mirror_images] if mirror_images is not None else []
        return run, np.stack(pairs) if pairs else np.zeros((0, 2, image_size, image_size, 3), np.uint8)
    finally:
        env.close()


def _share(count: int, total: int) -> str:
    """``count`` of ``total`` as a percentage, with the count where it rounds to 0.0%."""
    share = count / total if total else 0.0
    return f"{share:.1%}" if share >= 0.0005 or count == 0 else f"{count:,} of {total:,}"


def _weight(axis: dict) -> str:
    """An axis's weight in the least visible direction, "—" for an axis its view does not show."""
    weight = axis["least_direction_weight"]
    return "—" if weight is None else f"{weight:.2f}"


def _pair(pair: dict) -> str:
    return f"D {pair['D']:.3g} ({pair['ratio']:.3g} × D_ref) at d {pair['d']:.2f} along {pair['axis']}"


def env_lines(run: dict) -> list[str]:
    """One environment's section of the report: its ambiguity and its table of axes."""
    seen_by = f" seen by camera `{run['camera']}`" if run.get("camera") else ""
    lines = [f"### {run['env']}{seen_by}", "",
             f"{run['states']} uniform states at {run['image_size']} × {run['image_size']}, {run['pairs']:,} pairs, "
             f"{run['far_pairs']:,} far (d ≥ {FAR}); D_ref = {run['reference']:.3g}. **Far pairs with D < D_ref: "
             f"{_share(run['below_reference'], run['far_pairs'])}.** Worst far pairs: "
             + "; ".join(_pair(pair) for pair in run["worst"]) + ".", ""]

    def row(axis: dict) -> list[str]:
        alike = (["—", "—"] if axis["look_alike_median"] is None
                 else [f"{axis['look_alike_median']:.3g}", f"{axis['look_alike_min']:.3g}"])
        mirror = ["—", "—"] if axis["reflection_ratio"] is None else [
            f"{axis['reflection_ratio']:.3g}", _share(axis["reflection_below"], axis["reflected_states"])]
        return [axis["axis"], f"{axis['relative_visibility']:.3f}", f"{axis['pixels_changed']:.0f}",
                f"{axis['small_move_visibility']:.3f}", _weight(axis),
                f"{axis['at_low']:.1%} / {axis['at_high']:.1%}", _share(axis["below_reference"], axis["far_pairs"]),
                *alike, *mirror]

    lines += markdown_table(["axis", "relative V", "pixels changed", "relative V of a small move",
                             "weight in the least visible direction",
                             f"dataset frames at low / high face ({run['actions']})",
                             "pairs far along it with D < D_ref", "look-alike ratio: median", "min",
                             "reflected: median D / D_ref", "reflections below D_ref"], map(row, run["axes"]))
    names = ", ".join(axis["axis"] for axis in run["axes"])
    lines += ["", f"Worst far pairs and the most alike reflection, states ({names}):", ""]
    lines += [f"- {pair['state_a']} and {pair['state_b']}: {_pair(pair)}" for pair in run["worst"]]
    if run["reflection"] is not None:
        mirror = run["reflection"]
        lines.append(f"- reflected: {mirror['state_a']} and {mirror['state_b']}: {_pair(mirror)}")
    return lines + [""]


def _faces(servo: dict, key: str, form: str) -> str:
    """The low and the high face's ``key`` of one axis of :func:`servo_at_faces`, "low / high"."""
    return " / ".join("—" if servo[f"{face}_{key}"] is None else format(servo[f"{face}_{key}"], form)
                      for face in ("low", "high"))


def explain_lines(run: dict) -> list[str]:
    """The servo, the dataset's pushes and the view of one environment (module docstring)."""
    lines = [f"### {run['env']}: the servo at the faces, the dataset's pushes, the view", ""]
    if run.get("servo") is not None:
        pushes = run["pushes"]
        lines += [f"Each axis pushed by its own full action from the centre of the box for {SERVO_STEPS} steps, then back "
                  f"for {RELEASE_STEPS} (low / high face; the band: within {EDGE:.0%} of the face). The dataset's "
                  f"{run['actions']} actions ({run['episodes']} episodes of {run['steps']}): "
                  f"{pushes['saturated']:.1%} of the action components at ±1; the commanded travel is the median "
                  "over episodes of the farthest the actions push the axis, in box widths.", ""]
        lines += markdown_table(
            ["axis", "full-action step (box)", "steps to the face", "share of later steps in the band",
             "overshoot (box)", "steps to leave", "commanded travel (box widths)", "frames at low / high face"],
            ([servo["axis"], _faces(servo, "step", ".1%"), _faces(servo, "steps_to_face", "d"),
              _faces(servo, "held", ".0%"), _faces(servo, "overshoot", ".2%"), _faces(servo, "steps_to_leave", "d"),
              f"{travel:.2f}", f"{axis['at_low']:.1%} / {axis['at_high']:.1%}"]
             for servo, travel, axis in zip(run["servo"], pushes["travel"], run["axes"])))
        lines.append("")
    view = run.get("view")
    if view is not None:
        lines += [f"The site `{view['site']}` seen by the camera (medians over the {run['states']} uniform states): "
                  f"a move of {VIEW_MOVE:.0%} of the box along each axis, and each axis's |r| with the site's image "
                  "position u (right), v (up) and its depth along the optical axis; matched: the coordinate a "
                  f"one-to-one matching assigns it. The camera looks along {tuple(view['optical_axis'])} in world "
                  "coordinates (x, y, z).", ""]

        def seen_row(seen: dict, axis: dict) -> list[str]:
            alike = "—" if axis["look_alike_median"] is None else f"{axis['look_alike_median']:.3g}"
            return [seen["axis"], f"{seen['pixels_across']:.2f}", f"{seen['size_change']:.2f}%",
                    " / ".join(f"{seen['r'][c]:.2f}" for c in CAMERA_COORDINATES),
                    f"{seen['matched'] or '—'} {seen['matched_r']:.2f}", f"{axis['relative_visibility']:.3f}",
                    f"{axis['small_move_visibility']:.3f}", _weight(axis), alike]

        lines += markdown_table(["axis", "pixels across the image", "apparent size change", "\\|r\\| u / v / depth",
                                 "matched", "relative V", "relative V of a small move",
                                 "weight in the least visible direction", "look-alike ratio"],
                                map(seen_row, view["axes"], run["axes"]))
        matched = ", ".join(f"{seen['axis']} {seen['matched_r']:.2f} ({seen['matched']})"
                            for seen in view["axes"] if seen["matched"])
        lines += ["", f"A latent holding exactly the image position and the depth of `{view['site']}` would score "
                  f"|r| {matched}.", ""]
    return lines


def markdown(summary: dict) -> str:
    lines = [f"Measured on {summary['machine']} in {summary['minutes']:.1f} min: `{summary['command']}`.", "",
             f"Ambiguity: M uniform states rendered at rest, all pairs compared. d: the largest per-axis difference "
             f"in shares of the axis's range (far: d ≥ {FAR}); D: the summed squared colour difference (0-1 scale) of "
             f"the two images; D_ref: the median D of a move of {STEP:.0%} of the box in a random direction "
             f"({REFERENCE_STATES} states). Look-alike ratio of an axis: per state, the smallest D / D_ref to a state "
             f"{FAR} of the axis's range away along it; median and minimum over the states. Relative V and pixels "
             f"changed: `experiments.pixel_visibility` ({VISIBILITY_STATES} of the states); of a small move: the same for a "
             f"move of {SMALL_MOVE:.0%} of the axis's range, and the median |weight| of the axis in the least visible "
             f"unit combination of such moves of the axes the view shows (relative V ≥ {UNSEEABLE}; "
             "`experiments.pixel_visibility.small_move_visibility`). Frames at a face: "
             f"`experiments.state_coverage` (within {EDGE:.0%} of it; uniform coverage {EDGE:.0%}), the episodes "
             "recorded with the environment's own action scheme. Figure: `worst_pairs.png`.", ""]
    for run in summary["runs"]:
        lines += env_lines(run)
    for run in summary["runs"]:
        if "servo" in run:
            lines += explain_lines(run)
    return "\n".join(lines).rstrip() + "\n"


def figure(runs: list[dict], images: list[np.ndarray], path: Path) -> None:
    """Each environment's worst far pairs and its most alike reflection (image A | image B), a row
    per environment."""
    columns = 2 * max(1, max(len(pairs) for pairs in images))
    fig = Figure(figsize=(0.95 * columns, 1.2 * len(runs)), layout="constrained")
    axes = np.array(fig.subplots(len(runs), columns, squeeze=False))
    for row, run, pairs in zip(axes, runs, images):
        for ax in row:
            ax.set_axis_off()
        shown = run["worst"] + ([run["reflection"]] if run["reflection"] is not None else [])
        for k, (pair, (first, second)) in enumerate(zip(shown, pairs)):
            row[2 * k].imshow(first)
            row[2 * k + 1].imshow(second)
            mirrored = "mirror " if pair is run["reflection"] else ""
            row[2 * k].set_title(f"{mirrored}d {pair['d']:.2f} {pair['axis']}", fontsize=6)
            row[2 * k + 1].set_title(f"D {pair['D']:.3g} ({pair['ratio']:.2g}×)", fontsize=6)
        row[0].text(-0.1, 0.5, run["env"], transform=row[0].transAxes, rotation=90, ha="right", va="center",
                    fontsize=7)
    fig.suptitle("far pairs (d ≥ 0.25) that look most alike, then the most alike reflection: A | B, D (× D_ref)",
                 fontsize=8)
    save_figure(fig, path, dpi=100)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=DEFAULT_ENVS, metavar="NAME", help=f"environments: {NAME_FORMS}")
    parser.add_argument("--states", type=int, default=1500,
                        help="uniform states rendered per environment (all pairs compared)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--image-size", type=int, default=64)
    parser.add_argument("--episodes", type=int, default=200,
                        help="recorded episodes per environment for the coverage")
    parser.add_argument("--explain", nargs="*", default=None, metavar="NAME",
                        help="environments of --envs to explain: servo at the faces, the dataset's pushes, the view "
                             "(default: fetch where it is in --envs)")
    parser.add_argument("--camera", default=None, metavar="NAME",
                        help="the camera of every environment: one of its MJCF model or of its camera file "
                             "(configs/cameras/ENV.yaml; default: its own)")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "view_diagnosis")
    args = parser.parse_args(argv)
    if args.states < 2 or args.episodes < 1:
        parser.error("--states must be at least 2 and --episodes at least 1")
    if args.explain is None:
        args.explain = [env for env in args.envs if env == "fetch"]
    if not set(args.explain) <= set(args.envs):
        parser.error(f"--explain names environments not in --envs: "
                     f"{', '.join(sorted(set(args.explain) - set(args.envs)))}")
    try:
        for env in args.envs:
            env_class(env)  # every name checked before minutes of work
            if args.camera is not None:
                make_env(env, camera=args.camera, image_size=args.image_size).close()
    except (UnknownEnvError, UserError) as error:
        parser.error(str(error))
    started = time.perf_counter()
    measured = [measure(env, args.states, args.seed, args.image_size, args.episodes, env in args.explain, args.camera)
                for env in args.envs]
    runs = [run for run, _ in measured]
    command = "python -m experiments.view_diagnosis " + " ".join(sys.argv[1:] if argv is None else argv)
    summary = {"machine": machine(), "command": command.strip(), "minutes": round((time.perf_counter() - started) / 60, 1),
               "runs": runs}
    write_results(args.out, "results", summary, markdown(summary).splitlines())
    figure(runs, [images for _, images in measured], Path(args.out).resolve() / "worst_pairs.png")
    return summary


if __name__ == "__main__":
    main()
