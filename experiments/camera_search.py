"""Which camera should a robot be trained from? Candidate poses scored by visibility and ambiguity.

    python -m experiments.camera_search [--envs fetch panda_base3 panda] [--states 1500] [--seed 0]
        [--image-size 64] [--azimuths 0 45 ...] [--elevations -90 -60 -30 0] [--distances 0.5 0.7 0.85 1]
        [--lookats robot hand] [--candidates FILE] [--pairs 8] [--pair-every-azimuth] [--max-ambiguity 1e-4]
        [--min-framed 0.99] [--criterion w|mirrors|worst] [--name searched] [--cameras configs/cameras]
        [--out results/camera_search]

**Candidates.** Free-camera poses (``data_gen.cameras``: azimuth, elevation, distance, look-at
point) on a grid around the robot: every ``--azimuths`` a (degrees) at every ``--elevations`` e
(−90: straight down, one azimuth only, since there a turn of the camera only turns the image;
0: side-on, level), looking at each ``--lookats`` point: ``robot``, the centre of the box that
holds the robot's moving geoms over the states below, or ``hand``, the centre of the box of its
end-effector site (:func:`experiments.view_diagnosis.end_effector_site`), from each
``--distances`` k times the distance at which the sphere about that point holding every moving
geom (centre and bounding radius) fills the field of view, R / sin(fovy / 2). The grid (200
candidates by default) includes the top-down and side-on views that give an axis along the
environment's own camera's view an image coordinate of its own. ``--candidates FILE`` scores the
poses of a camera file instead.

**Measures**, at ``--image-size``, with the states, constants and functions of
``experiments.view_diagnosis`` (M = ``--states`` uniform states, rendered at rest; so the
environment's own camera scores as it does there):

* visibility V_a of each state axis a (:func:`experiments.pixel_visibility.axis_visibility`:
  the squared colour error, 0-1 scale, summed over the image, of moving a from a quarter to
  three quarters of its range, median over the first 20 states);
* the ambiguity share A (:func:`experiments.view_diagnosis.ambiguity`): the share of far pairs
  (some axis a quarter of its range apart) whose images are closer than D_ref, the image
  distance of a move of 1% of the box;
* the framed share F: the share of the first 200 states at which the centre of every moving geom
  projects inside the image.

**Criterion.** The score of a view is W, the visibility of the least visible direction of a
small move of the state (:func:`experiments.pixel_visibility.direction_visibility`: the least
eigenvalue of the Gram matrix of the image changes of moving each axis by a tenth of its range,
median over the first 20 states), in absolute terms (squared error per image of a fixed size).
Not the least visibility of a single axis, min_a V_a, which the report also gives: a view can
show every axis on its own and still move the image the same way for two of them (a move along
the optical axis in one and across it in another), and then no decoder can tell those moves
apart locally; W falls there, min_a V_a does not. Not relative measures either: a view in which
everything is equally invisible (far away, or looking past the robot) scores 1 relatively, and
under the Gaussian likelihood the reconstruction loss is the squared error itself. Among the
views with F ≥ ``--min-framed`` (the robot stays in the image) and A ≤ ``--max-ambiguity``
(default 10⁻⁴: at most one far pair in ten thousand looks closer than a 1% move), the one with
the largest W is chosen; the environment's own camera competes as one of them. Lexicographic and
exact: V, W and F are measured for every candidate, A (seconds each) in decreasing order of W
until a view passes (at least the best ``--shown``, at most ``--max-checks``; where none of
those passes, the one with the smallest A is chosen and the report says so).

**The mirror criterion** (``--criterion mirrors``). W is local: it sees whether a small move
shows, not whether two distant states look alike. A turn of a robot's base about the vertical,
seen from the side, moves the arm along the optical axis, and a state and its mirror image about
the base's centre then differ only by perspective; panda_base3's latent, trained from such a view,
folded the base angle onto its magnitude. With this criterion the score of a framed view is R,
its least mirror distance: per seen axis a, the median over ``REFLECTION_STATES`` states of D
between a state and its reflection about the centre of a's range
(``experiments.view_diagnosis.reflections``, states at least a quarter of the range from it), in
absolute terms as W (a ratio to the view's D_ref would favour views that hardly show a small
move); R is the least over the axes. Among the views with F ≥ ``--min-framed`` and
A ≤ ``--max-ambiguity``, the one with the largest R is chosen, A checked in decreasing order of
R; W is reported beside it.

**The worst-state criterion** (``--criterion worst``). W is a median: half the states may be shown
worse. P control from a goal image needs every goal's small moves to show, and a single side view
of a robot whose base turns has a base angle at which the arm points along the optical axis
(panda_base3's P control missed goals in the half of the base's range where its view showed the
elbow's small moves half as strongly: ``experiments.goal_visibility``). With this criterion the
score of a framed view is W₁₀, the ``WORST_QUANTILE`` quantile of W(s) over ``WORST_STATES``
states; a pair of views can keep it high where each view alone has an end-on pose. Chosen as
with W; W and R are reported beside it.

**Axes no view shows.** An axis whose relative V stays below ``UNSEEABLE`` (a tenth of the
view's most visible axis) in every framed candidate is not seen at this image size by any
camera tried; W and min_a V_a then run over the other axes, and the report gives that axis's
best relative V, the number that says so. Without this rule the criterion would maximise the
visibility of an axis that stays invisible anyway (fetch's gripper opening) at the price of the
others.

**Two views.** With ``--pairs N`` (default 8), every pair of the N best framed single views (the
own camera among them where it ranks), and with ``--pair-every-azimuth`` of the best framed view
of each other azimuth (:func:`pair_members`), is scored too, as the image of both side by side
(:class:`data_gen.cameras.CameraViews`: each view at half the horizontal resolution), and
competes under the same criterion; a pair is framed where both of its views frame the robot.
A pair gives an axis that is depth in one view an image coordinate in the other.

The report gives, for the chosen view and the environment's own, W, min_a V_a, min_a V_a / max_a
V_a, A, F, each axis's V_a and relative V, and (where the environment has an end-effector site)
the |r| of each axis with the image coordinate a one-to-one matching assigns it
(:func:`experiments.view_diagnosis.end_effector_view`): whether the axis has an image
coordinate of its own (not part of the criterion; not given for a pair). The chosen pose, or
pair of poses, is written as the camera
``--name`` (default ``searched``) into the environment's camera file (``--cameras``, default
``configs/cameras/ENV.yaml``), unless the environment's own camera is chosen; train from it with
``--data.camera searched``. Writes ``OUT/results.json``, ``OUT/results.md`` (with the machine
and the time taken) and ``OUT/views.png`` (per environment, its own camera and the best views
that were checked, at the centre of the state box).
"""

import argparse
import copy
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

# data_gen first: it sets MUJOCO_GL, which MuJoCo reads on import
from data_gen.cameras import CAMERA_DIR, CameraPose, CameraViews, image_coordinates, read_cameras, save_camera
from data_gen.mujoco_env import MujocoEnv
from data_gen.registry import NAME_FORMS, UnknownEnvError, camera_source, env_class, make_env
from data_gen.rendering import render_states

import mujoco  # noqa: E402  (after data_gen)
import numpy as np
from matplotlib.figure import Figure

from benchmarks.machine import machine, write_results
from eval.common import save_figure
from eval.tables import markdown_table
from experiments.pixel_visibility import UNSEEABLE, axis_visibility, direction_visibility
from experiments.view_diagnosis import (
    REFERENCE_STATES,
    VISIBILITY_STATES,
    ambiguity,
    end_effector_site,
    end_effector_view,
    reference_distance,
    reflections,
)
from nvae.errors import UserError

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_ENVS = ["fetch", "panda_base3", "panda"]
AZIMUTHS = (0, 45, 90, 135, 180, 225, 270, 315)
ELEVATIONS = (-90, -60, -30, 0)
DISTANCES = (0.5, 0.7, 0.85, 1.0)  # times the distance at which the robot's sphere fills the view
LOOKATS = ("robot", "hand")
TOP_DOWN_AZIMUTH = 90  # at elevation -90: image right +x, image up +y
MAX_AMBIGUITY = 1e-4
MIN_FRAMED = 0.99
PAIRS = 8  # best single views whose pairs (with the best view of each other azimuth) are scored side by side
SHOWN, MAX_CHECKS = 4, 12
ROWS_KEPT = 40  # candidates kept in results.json, in the criterion's order (and the own camera)
OWN = "own camera"  # the label of the environment's own camera among the candidates
CRITERIA = {"w": "w", "mirrors": "mirror", "worst": "w_worst"}  # --criterion: the row key it ranks framed views by
REFLECTION_STATES = 100  # states whose reflections the mirror criterion renders, per axis and view
WORST_STATES, WORST_QUANTILE = 100, 0.1  # the worst-state criterion's W₁₀: the 10% quantile of W(s) over 100 states


def moving_geoms(env: MujocoEnv) -> np.ndarray:
    """Ids of the geoms that move with the state: on a body not welded to the world, drawn (group
    0-2, not transparent)."""
    model = env._model
    moving = model.body_weldid[model.geom_bodyid] != 0
    drawn = (model.geom_group <= 2) & (model.geom_rgba[:, 3] > 0)
    return np.flatnonzero(moving & drawn)


def kinematics(env: MujocoEnv, states: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """World centres of the moving geoms ``(N, G, 3)`` and the end-effector site ``(N, 3)`` (None
    where there is none) at each state ``(N, S)``."""
    model, data = env._model, mujoco.MjData(env._model)
    geoms, site = moving_geoms(env), end_effector_site(env)
    centres, sites = [], []
    for state in states:
        env.write_state(data, np.asarray(state, dtype=np.float64))
        mujoco.mj_forward(model, data)
        centres.append(data.geom_xpos[geoms].copy())
        if site is not None:
            sites.append(data.site(site).xpos.copy())
    return np.array(centres), (np.array(sites) if site is not None else None)


def box_centre(points: np.ndarray, radii: np.ndarray | float = 0.0) -> np.ndarray:
    """Centre ``(3,)`` of the axis-aligned box holding every point ``(..., 3)`` (each grown by its
    radius)."""
    flat, grown = points.reshape(-1, 3), np.broadcast_to(radii, points.shape[:-1]).reshape(-1, 1)
    return ((flat - grown).min(0) + (flat + grown).max(0)) / 2


def candidate_grid(env: MujocoEnv, centres: np.ndarray, sites: np.ndarray | None, azimuths=AZIMUTHS,
                   elevations=ELEVATIONS, distances=DISTANCES, lookats=LOOKATS) -> list[dict]:
    """The candidate poses of the module docstring, each ``{"label", "lookat", "pose"}``, from the
    moving geoms' centres ``(N, G, 3)`` and the end-effector site's positions ``(N, 3)`` (the
    ``hand`` look-at point is left out where there is none). Distances in mm, look-at points in mm."""
    radii = env._model.geom_rbound[moving_geoms(env)]
    points = {"robot": box_centre(centres, radii)}
    if sites is not None:
        points["hand"] = box_centre(sites)
    half_fov = np.radians(env._model.vis.global_.fovy) / 2
    out = []
    for name in [name for name in lookats if name in points]:
        lookat = np.round(points[name], 3)
        fill = (np.linalg.norm(centres - lookat, axis=-1) + radii).max() / np.sin(half_fov)
        for factor in distances:
            distance = round(float(factor * fill), 3)
            for elevation in elevations:
                for azimuth in [TOP_DOWN_AZIMUTH] if elevation == -90 else azimuths:
                    pose = CameraPose(float(azimuth), float(elevation), distance, tuple(float(v) for v in lookat))
                    out.append({"label": f"az {azimuth:g} el {elevation:g} {factor:g}x {name}", "lookat": name,
                                "pose": pose})
    return out


def framed_share(env: MujocoEnv, centres: np.ndarray) -> float:
    """The share of states whose moving geom centres ``(N, G, 3)`` all project inside the image
    of ``env``'s camera, of both views of a pair (a camera attached to a moving body is taken where
    it is at rest)."""
    data = mujoco.MjData(env._model)
    mujoco.mj_forward(env._model, data)
    framed = np.ones(centres.shape[0], dtype=bool)
    for position, rotation, fovy in env.view_frames(data):  # a pair of views must frame the robot in both
        seen = image_coordinates(centres.reshape(-1, 3), position, rotation, fovy, env.image_size)
        inside = (seen[:, 2] > 0) & (np.abs(seen[:, :2]) <= env.image_size / 2).all(1)
        framed &= inside.reshape(centres.shape[:2]).all(1)
    return float(framed.mean())


def visibility_scores(env: MujocoEnv, states: np.ndarray) -> dict:
    """min_a V_a, min_a V_a / max_a V_a and each axis's V_a and relative V of ``env``'s camera at
    ``states`` (:func:`experiments.pixel_visibility.axis_visibility`); ``min_v`` over every axis
    until :func:`score_seen_axes` leaves out the unseeable ones."""
    axes = axis_visibility(env, states)
    return {"min_v": min(axis["squared_error"] for axis in axes),
            "min_relative_v": min(axis["relative"] for axis in axes),
            "axes": [{"axis": axis["axis"], "v": axis["squared_error"], "relative_v": axis["relative"]}
                     for axis in axes]}


def unseeable_axes(rows: list[dict], min_framed: float, unseeable: float = UNSEEABLE) -> dict[str, float]:
    """The axes that no framed candidate of ``rows`` shows at a relative V of ``unseeable`` or more,
    each with its best relative V over them (the number that says it cannot be seen at this
    image size); none if that would leave no axis."""
    framed = [row for row in rows if row["framed"] >= min_framed] or rows
    best = {axis["axis"]: max(r["axes"][k]["relative_v"] for r in framed) for k, axis in enumerate(rows[0]["axes"])}
    hidden = {name: value for name, value in best.items() if value < unseeable}
    return {} if len(hidden) == len(best) else hidden


def score_seen_axes(rows: list[dict], hidden: dict[str, float]) -> None:
    """Set each row's ``min_v`` to the least V over the axes not in ``hidden`` (``min_v_all`` keeps
    the least over every axis)."""
    for row in rows:
        row["min_v_all"] = min(axis["v"] for axis in row["axes"])
        row["min_v"] = min(axis["v"] for axis in row["axes"] if axis["axis"] not in hidden)


def ambiguity_scores(env: MujocoEnv, states: np.ndarray, rng: np.random.Generator) -> dict:
    """The ambiguity share A of ``env``'s camera over all pairs of ``states`` (M, S), D_ref from the
    first 200 of them with the random moves of ``rng`` (used as given: pass a copy)."""
    images = render_states(env, states)
    count = min(len(states), REFERENCE_STATES)
    reference = reference_distance(env, states[:count], images[:count], rng)
    found = ambiguity(env, states, images, reference)
    return {"ambiguity": found["share_below_reference"], "below_reference": found["below_reference"],
            "far_pairs": found["far_pairs"], "reference": reference}


def mirror_scores(env: MujocoEnv, states: np.ndarray, seen: list[int]) -> dict:
    """R of ``env``'s camera (the module docstring's mirror criterion) at ``states`` ``(N, S)``:
    ``{"mirror": R, "mirror_axes": [{"axis", "distance"}, ...]}`` over the ``seen`` axes (None for
    an axis with no state far enough from its reflection)."""
    axes, _, _ = reflections(env, states, render_states(env, states), reference=1.0)  # D itself
    distances = [{"axis": axes[a]["axis"], "distance": axes[a]["median_ratio"]} for a in seen]
    scored = [axis["distance"] for axis in distances if axis["distance"] is not None]
    return {"mirror": min(scored) if scored else np.inf, "mirror_axes": distances}


def own_image_coordinates(env: MujocoEnv, states: np.ndarray) -> list[dict] | None:
    """Per axis, the image coordinate of the end effector a one-to-one matching assigns it and
    the |r| (:func:`experiments.view_diagnosis.end_effector_view`); None without an end effector
    or for a pair of views."""
    if env.camera_views:  # a pair of views: each half has image coordinates of its own
        return None
    view = end_effector_view(env, states)
    if view is None:
        return None
    return [{"axis": axis["axis"], "matched": axis["matched"], "r": axis["matched_r"]} for axis in view["axes"]]


def use_view(env: MujocoEnv, row: dict, own: str | CameraPose) -> None:
    """Render ``env`` from the candidate ``row``'s pose (a pair of views resolved against the
    ``poses`` of its file), or from ``own`` where the row is the environment's own camera."""
    env.set_camera(own if row["pose"] is None else row["pose"], row.get("poses"))


def passes(row: dict, max_ambiguity: float, min_framed: float) -> bool:
    """Whether a checked candidate meets both constraints of the criterion."""
    return row["framed"] >= min_framed and row.get("ambiguity", np.inf) <= max_ambiguity


def single_pose(row: dict, own: str | CameraPose) -> str | CameraPose | None:
    """The single camera a candidate row is (its pose, or ``own`` for the environment's own
    camera); None for a pair of views."""
    return own if row["pose"] is None else row["pose"] if isinstance(row["pose"], CameraPose) else None


def pair_members(ranked: list[dict], best: int, every_azimuth: bool = False) -> list[dict]:
    """The single views whose pairs are scored: the ``best`` first of ``ranked`` (framed single
    views in the criterion's order) and, with ``every_azimuth``, the first of each other azimuth
    among them, in that order. The best views are often one view at neighbouring distances and
    elevations; a second view helps where it sees side-on what the first sees end-on, so each
    direction around the robot brings its best view."""
    members = ranked[:best]
    for row in ranked if every_azimuth else []:
        pose = row["pose"]
        azimuths = {m["pose"].azimuth for m in members if isinstance(m["pose"], CameraPose)}
        if isinstance(pose, CameraPose) and pose.azimuth not in azimuths:
            members.append(row)
    return members


def search(env: MujocoEnv, candidates: list[dict], states: np.ndarray, rng: np.random.Generator,
           max_ambiguity: float = MAX_AMBIGUITY, min_framed: float = MIN_FRAMED, shown: int = SHOWN,
           max_checks: int = MAX_CHECKS, pairs: int = 0, progress: str | None = None,
           criterion: str = "w", pair_every_azimuth: bool = False) -> dict:
    """Score ``candidates`` (``{"label", "pose", ...}``; a pose of None is ``env``'s own camera)
    by the ``criterion`` of the module docstring (W; ``"mirrors"``: R; ``"worst"``: W₁₀) at ``states`` ``(M, S)``,
    the ambiguity's random moves drawn by copies of ``rng``; with ``pairs``, also every pair of the
    best ``pairs`` framed single views (and, with ``pair_every_azimuth``, of the best view of each
    other azimuth: :func:`pair_members`), as two views side by side; ``env`` is left at its own
    camera.

    Returns:
        ``{"rows": [...], "chosen": index, "chosen_passes": bool, "checked": k, "unseeable": {...}}``:
        each candidate's row (label, pose, framed, w, min_v, min_v_all, min_relative_v, axes, and
        for the checked ones ambiguity; with the mirror and worst-state criteria, mirror and
        mirror_axes for the framed ones, with the worst-state criterion w_worst), in the
        criterion's order (decreasing w, mirror or w_worst of the framed views, then the others),
        and the axes left out of w and min_v (:func:`unseeable_axes`).
    """
    key = CRITERIA[criterion]
    own = (env.camera, env.camera_pose)
    centres, _ = kinematics(env, states[:REFERENCE_STATES])
    rows = []

    def score(candidate: dict, label: str) -> None:
        use_view(env, candidate, own[1] or own[0])
        if progress:
            print(f"\r{progress}: visibility of {label}" + " " * 10, end="", file=sys.stderr)
        rows.append({**candidate, "framed": framed_share(env, centres),
                     **visibility_scores(env, states[:VISIBILITY_STATES])})

    def directions(row: dict, seen: list[int], label: str) -> None:
        use_view(env, row, own[1] or own[0])
        if progress:
            print(f"\r{progress}: directions of {label}" + " " * 10, end="", file=sys.stderr)
        row["w"] = direction_visibility(env, states[:VISIBILITY_STATES], seen)
        if key in ("mirror", "w_worst") and row["framed"] >= min_framed:
            row.update(mirror_scores(env, states[:REFLECTION_STATES], seen))
        if key == "w_worst" and row["framed"] >= min_framed:
            row["w_worst"] = direction_visibility(env, states[:WORST_STATES], seen, quantile=WORST_QUANTILE)

    def rank(row: dict) -> tuple[bool, float]:
        return row["framed"] < min_framed, -row.get(key, -np.inf)

    try:
        for k, candidate in enumerate(candidates):
            score(candidate, f"candidate {k + 1} of {len(candidates)}")
        hidden = unseeable_axes(rows, min_framed)
        seen = [a for a, name in enumerate(env.state_names) if name not in hidden]
        score_seen_axes(rows, hidden)
        for k, row in enumerate(rows):
            directions(row, seen, f"candidate {k + 1} of {len(rows)}")
        if pairs:
            framed = sorted([row for row in rows if row["framed"] >= min_framed and single_pose(row, own[0])],
                            key=rank)
            singles = pair_members(framed, pairs, pair_every_azimuth)
            combos = [(a, b) for i, a in enumerate(singles) for b in singles[i + 1:]]
            for k, (a, b) in enumerate(combos):
                views = CameraViews((single_pose(a, own[1] or own[0]), single_pose(b, own[1] or own[0])))
                score({"label": f"{a['label']} | {b['label']}", "lookat": "pair", "pose": views,
                       "poses": a.get("poses")}, f"pair {k + 1} of {len(combos)}")
                directions(rows[-1], seen, f"pair {k + 1} of {len(combos)}")
            score_seen_axes(rows, hidden)
        rows.sort(key=rank)
        checked = 0
        for row in rows:
            if row["framed"] < min_framed or checked >= max_checks:
                break
            if checked >= shown and any(passes(done, max_ambiguity, min_framed) for done in rows[:checked]):
                break
            if progress:
                print(f"\r{progress}: ambiguity of candidate {checked + 1} ({row['label']})" + " " * 20, end="",
                      file=sys.stderr)
            use_view(env, row, own[1] or own[0])
            row.update(ambiguity_scores(env, states, copy.deepcopy(rng)))
            checked += 1
        if progress:
            print(file=sys.stderr)
        passing = [k for k, row in enumerate(rows[:checked]) if passes(row, max_ambiguity, min_framed)]
        tried = [k for k in range(checked)] or [0]
        chosen = passing[0] if passing else min(tried, key=lambda k: rows[k].get("ambiguity", np.inf))
    finally:
        env.set_camera(own[1] or own[0])
    return {"rows": rows, "chosen": chosen, "chosen_passes": bool(passing), "checked": checked, "unseeable": hidden}


def measure(env_name: str, args: argparse.Namespace) -> tuple[dict, list[np.ndarray]]:
    """The search of the module docstring on the environment ``env_name``; its summary and the
    images, at the centre of the state box, of its own camera and of the best checked views."""
    env = make_env(env_name, image_size=args.image_size)
    try:
        started = time.perf_counter()
        rng = np.random.default_rng(args.seed)
        states = np.stack([env.sample_state(rng) for _ in range(args.states)])  # as view_diagnosis draws them
        centres, sites = kinematics(env, states[:REFERENCE_STATES])
        if args.candidates is not None:
            poses = read_cameras(args.candidates)
            candidates = [{"label": name, "lookat": "file", "pose": pose, "poses": poses}
                          for name, pose in poses.items()]
        else:
            candidates = candidate_grid(env, centres, sites, args.azimuths, args.elevations, args.distances,
                                        args.lookats)
        own_camera = env.camera
        own = {"label": OWN, "lookat": "own", "pose": None}
        found = search(env, [own, *candidates], states, rng, args.max_ambiguity, args.min_framed, args.shown,
                       args.max_checks, args.pairs, progress=env_name, criterion=args.criterion,
                       pair_every_azimuth=args.pair_every_azimuth)
        rows, chosen = found["rows"], found["rows"][found["chosen"]]
        own_row = next(row for row in rows if row["pose"] is None)
        if "ambiguity" not in own_row:  # the reference the chosen view is compared with
            own_row.update(ambiguity_scores(env, states, copy.deepcopy(rng)))
        for row in (own_row, chosen):
            use_view(env, row, own_camera)
            row["image_coordinates"] = own_image_coordinates(env, states)
        centre = (env.state_low + env.state_high) / 2
        views = [own_row] + [row for row in rows[:found["checked"]] if row is not own_row][:args.shown]
        images = []
        for row in views:
            use_view(env, row, own_camera)
            images.append(env.render_state(centre))
        written = None
        if chosen["pose"] is not None and args.name:
            note = (f"python -m experiments.camera_search, {datetime.now(timezone.utc).date()}: W "
                    f"{chosen['w']:.4g} (own camera {own_camera}: {own_row['w']:.4g}), ambiguity "
                    f"{chosen.get('ambiguity', float('nan')):.2g} ({own_row['ambiguity']:.2g})"
                    + (f", least mirror distance {chosen['mirror']:.3g} ({own_row['mirror']:.3g})"
                       if "mirror" in chosen and "mirror" in own_row else "")
                    + (f", W10 {chosen['w_worst']:.4g} ({own_row['w_worst']:.4g})"
                       if "w_worst" in chosen and "w_worst" in own_row else ""))
            written = _path(save_camera(camera_source(env, env_name), args.name, chosen["pose"], note, args.cameras,
                                        args.replace))  # where make_env reads it
        kept = rows[:ROWS_KEPT] + ([own_row] if own_row not in rows[:ROWS_KEPT] else [])  # chosen, shown among them
        run = {"env": env_name, "own_camera": own_camera, "image_size": args.image_size, "states": args.states,
               "candidates": len(candidates), "checked": found["checked"], "chosen_passes": found["chosen_passes"],
               "chosen": found["chosen"], "written": written, "name": args.name, "unseeable": found["unseeable"],
               "seconds": round(time.perf_counter() - started, 1),
               "shown": [kept.index(row) for row in views], "scored": len(rows),
               "rows": [{**{k: v for k, v in row.items() if k != "poses"}, "rank": rows.index(row) + 1,
                         "pose": None if row["pose"] is None else row["pose"].as_dict()} for row in kept]}
        return run, images
    finally:
        env.close()


def _path(path: Path) -> str:
    """``path`` relative to the repository where it lies inside it, else absolute."""
    path = Path(path).resolve()
    return str(path.relative_to(ROOT) if path.is_relative_to(ROOT) else path)


def _pose(row: dict) -> str:
    pose = row["pose"]
    if pose is None:
        return "—"
    if "views" in pose:
        return " \\| ".join(view if isinstance(view, str) else _pose({"pose": view}) for view in pose["views"])
    lookat = ", ".join(f"{v:.3f}" for v in pose["lookat"])
    return f"{pose['azimuth']:g}° / {pose['elevation']:g}° / {pose['distance']:.3f} m / ({lookat})"


def _ambiguity(row: dict) -> str:
    if "ambiguity" not in row:
        return "not checked"
    return f"{row['ambiguity']:.2g} ({row['below_reference']:,} of {row['far_pairs']:,})"


def _cell(label: str) -> str:
    """A view's label as a table cell: the ``|`` between a pair's two views escaped."""
    return label.replace("|", "\\|")


def _mirror(row: dict) -> str:
    return f"{row['mirror']:.3g}" if "mirror" in row else "—"


def _worst(row: dict) -> str:
    return f"{row['w_worst']:.3g}" if "w_worst" in row else "—"


def env_lines(run: dict, max_ambiguity: float, min_framed: float, rows_shown: int,
              criterion: str = "w") -> list[str]:
    """One environment's section: the chosen view against the own camera, then the candidates."""
    rows, chosen = run["rows"], run["rows"][run["chosen"]]
    mirrors, worst = criterion in ("mirrors", "worst"), criterion == "worst"  # R is shown by both
    own = next(row for row in rows if row["pose"] is None)
    compared = (own, chosen) if chosen is not own else (own,)  # the rows of the first three tables
    verdict = ("the environment's own camera stays: no candidate scores higher" if chosen is own else
               f"written as `{run['name']}` to `{run['written']}`" if run["written"] else "not written (no --name)")
    if not run["chosen_passes"]:
        verdict += (f"; no checked view met both constraints, this one has the smallest ambiguity of the "
                    f"{run['checked']}")
    lines = [f"### {run['env']}", "",
             f"{run['candidates']} candidates and the own camera `{run['own_camera']}`, {run['states']} states at "
             f"{run['image_size']} × {run['image_size']}, {run['checked']} checked for ambiguity, "
             f"{run['seconds']:.0f} s. **Chosen: {chosen['label']}** ({_pose(chosen)}); {verdict}.", "",
             *(["Not seen at this image size, so left out of W and min V: " + ", ".join(
                 f"{name} (at best {value:.3f} of its view's most visible axis)"
                 for name, value in run["unseeable"].items()) + ".", ""] if run.get("unseeable") else []),
             *markdown_table(["view", *(["W₁₀"] if worst else []), "W", "W / own camera's", "min V",
                              "min relative V", "ambiguity A", "framed F",
                              *(["least mirror distance R"] if mirrors else [])],
                             ([_cell(row["label"]), *([_worst(row)] if worst else []), f"{row['w']:.3g}",
                               f"{row['w'] / own['w']:.2f}", f"{row['min_v']:.3g}", f"{row['min_relative_v']:.3f}",
                               _ambiguity(row), f"{row['framed']:.0%}", *([_mirror(row)] if mirrors else [])]
                              for row in compared))]
    names = [axis["axis"] for axis in own["axes"]]
    visibilities = ([_cell(row["label"]), *(f"{axis['v']:.3g} ({axis['relative_v']:.3f})" for axis in row["axes"])]
                    for row in compared)
    lines += ["", *markdown_table(["view", *(f"V {name} (relative)" for name in names)], visibilities)]
    if mirrors:
        def ratios(row: dict) -> list[str]:
            by_axis = {a["axis"]: a["distance"] for a in row.get("mirror_axes", [])}
            return ["—" if by_axis.get(name) is None else f"{by_axis[name]:.3g}" for name in names]

        lines += ["", "Each axis's mirror distance: the median D between a state and its reflection about the "
                  "centre of the axis's range (— where the axis is not seen):", "",
                  *markdown_table(["view", *names], ([_cell(row["label"]), *ratios(row)] for row in compared))]
    if own.get("image_coordinates"):
        def coordinates(row: dict) -> list[str]:
            return ([f"{c['matched'] or '—'} {c['r']:.2f}" for c in row["image_coordinates"]]
                    if row.get("image_coordinates") else ["— (two views)"] * len(names))

        lines += ["", "The end effector's image coordinate that a one-to-one matching assigns each axis (u right, v "
                  "up, depth along the optical axis) and its |r| over the states:", "",
                  *markdown_table(["view", *names], ([_cell(row["label"]), *coordinates(row)] for row in compared))]
    scored = run.get("scored", len(rows))
    lines += ["", f"The first {min(rows_shown, len(rows))} of {scored} views in the criterion's order (framed "
              f"F ≥ {min_framed:.0%} first, then by {'W₁₀' if worst else 'R' if mirrors else 'W'}; chosen: the first "
              f"with A ≤ "
              f"{max_ambiguity:g}; the first "
              f"{min(ROWS_KEPT, scored)} and the own camera in results.json). Pose: azimuth / elevation / distance / "
              "look-at point.", ""]
    hidden = run.get("unseeable") or {}

    def ranked(rank: int, label: str, pose: str, row: dict) -> list[object]:
        weakest = min((a for a in row["axes"] if a["axis"] not in hidden), key=lambda axis: axis["v"])["axis"]
        return [rank, label, pose, *([_worst(row)] if worst else []), *([_mirror(row)] if mirrors else []),
                f"{row['w']:.3g}", f"{row['min_v']:.3g}",
                f"{row['min_relative_v']:.3f}", weakest, _ambiguity(row), f"{row['framed']:.0%}"]

    ranks = [ranked(k + 1, _cell(row["label"]) + (" **(chosen)**" if k == run["chosen"] else ""), _pose(row), row)
             for k, row in enumerate(rows[:rows_shown])]
    if own not in rows[:rows_shown]:
        ranks.append(ranked(own.get("rank", rows.index(own) + 1), _cell(own["label"]), "—", own))
    lines += markdown_table(["rank", "view", "pose", *(["W₁₀"] if worst else []), *(["R"] if mirrors else []), "W",
                             "min V", "min relative V",
                             "weakest axis", "A", "F"], ranks)
    return lines + [""]


def markdown(summary: dict) -> str:
    args = summary["arguments"]
    lines = [f"Measured on {summary['machine']} in {summary['minutes']:.1f} min: `{summary['command']}`.", "",
             "The criterion (`experiments/camera_search.py`): among the views whose moving geoms stay in the image at "
             f"{args['min_framed']:.0%} or more of {REFERENCE_STATES} states (framed F) and whose ambiguity share A "
             f"(far pairs closer than a 1% move, `experiments.view_diagnosis`) is at most {args['max_ambiguity']:g}, "
             + (f"the one with the largest least mirror distance R (per axis, the median over {REFLECTION_STATES} "
                "states of D between a state and its reflection about the centre of the axis's range; the least "
                "over the axes; the module docstring says why); W, reported beside it, is "
                if args.get("criterion") == "mirrors" else
                f"the one with the largest W₁₀, the {WORST_QUANTILE:.0%} quantile over {WORST_STATES} states of the "
                "least visibility of a small move W(s) (the states a view shows worst; the module docstring says "
                "why), with R, the least mirror distance, reported beside it; W, the median, is "
                if args.get("criterion") == "worst" else "the one with the largest W, ")
             + "the visibility of the least visible direction of a small move of the state "
             "(least eigenvalue of the Gram matrix of the image changes, squared colour error on a 0-1 scale, of "
             f"moving each axis by a tenth of its range; median over {VISIBILITY_STATES} states, "
             "`experiments.pixel_visibility.direction_visibility`), over the axes that some view shows at "
             f"{UNSEEABLE:g} or more of its most visible axis; the environment's own camera competes, and so do the "
             f"pairs of the {args.get('pairs', 0)} best single views"
             + (" and of the best of each other azimuth" if args.get("pair_every_azimuth") else "")
             + " side by side. V: each axis alone, moved from a "
             "quarter to three quarters of its range (reported, not scored); relative V: V over the view's most "
             "visible axis. Figure: `views.png`.", ""]
    for run in summary["runs"]:
        lines += env_lines(run, args["max_ambiguity"], args["min_framed"], args["rows_shown"],
                           args.get("criterion", "w"))
    return "\n".join(lines).rstrip() + "\n"


def figure(runs: list[dict], images: list[list[np.ndarray]], path: Path) -> None:
    """Per environment a row: its own camera, then the best views checked, at the centre of the box."""
    columns = max(len(views) for views in images)
    fig = Figure(figsize=(1.6 * columns, 1.7 * len(runs)), layout="constrained")
    axes = np.array(fig.subplots(len(runs), columns, squeeze=False))
    for row, run, views in zip(axes, runs, images):
        for ax in row:
            ax.set_axis_off()
        for ax, index, image in zip(row, run["shown"], views):
            shown = run["rows"][index]
            ax.imshow(image)
            mark = "chosen: " if index == run["chosen"] else ""
            label = f"own: {run['own_camera']}" if shown["pose"] is None else shown["label"].replace(" | ", " |\n")
            mirror = f", R {shown['mirror']:.3g}" if "mirror" in shown else ""
            ax.set_title(f"{mark}{label}\nW {shown['w']:.3g}, A {shown.get('ambiguity', float('nan')):.1g}{mirror}",
                         fontsize=5)
        row[0].text(-0.1, 0.5, run["env"], transform=row[0].transAxes, rotation=90, ha="right", va="center",
                    fontsize=7)
    fig.suptitle("own camera and the best views checked, at the centre of the state box", fontsize=7)
    save_figure(fig, path, dpi=110)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", "--env", nargs="+", default=DEFAULT_ENVS, metavar="NAME",
                        help=f"environments: {NAME_FORMS}")
    parser.add_argument("--states", type=int, default=1500, help="uniform states M (all pairs compared)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--image-size", type=int, default=64)
    parser.add_argument("--azimuths", type=float, nargs="+", default=AZIMUTHS, metavar="DEG")
    parser.add_argument("--elevations", type=float, nargs="+", default=ELEVATIONS, metavar="DEG")
    parser.add_argument("--distances", type=float, nargs="+", default=DISTANCES, metavar="K",
                        help="times the distance at which the robot's sphere fills the view")
    parser.add_argument("--lookats", nargs="+", default=LOOKATS, choices=LOOKATS)
    parser.add_argument("--candidates", type=Path, default=None, metavar="FILE",
                        help="score the poses of this camera file instead of the grid")
    parser.add_argument("--max-ambiguity", type=float, default=MAX_AMBIGUITY)
    parser.add_argument("--min-framed", type=float, default=MIN_FRAMED)
    parser.add_argument("--shown", type=int, default=SHOWN, help="best views checked for ambiguity and drawn")
    parser.add_argument("--max-checks", type=int, default=MAX_CHECKS, help="most views checked for ambiguity")
    parser.add_argument("--pairs", type=int, default=PAIRS,
                        help="score every pair of the best N single views as two views side by side "
                             f"(default: {PAIRS}; 0: single views only)")
    parser.add_argument("--pair-every-azimuth", action="store_true",
                        help="pair the best view of each azimuth too, not only the best N")
    parser.add_argument("--criterion", choices=CRITERIA, default="w",
                        help="rank framed views by W, the least visible direction (default), by R, the least "
                             "mirror distance (mirrors), or by W10, W at the states a view shows worst (worst)")
    parser.add_argument("--rows-shown", type=int, default=20, help="candidates listed in results.md")
    parser.add_argument("--name", default="searched", help="name of the camera written ('' writes none)")
    parser.add_argument("--replace", action="store_true",
                        help="replace a camera of that name that holds another pose (runs may have used it)")
    parser.add_argument("--cameras", type=Path, default=CAMERA_DIR, help="directory of the camera files")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "camera_search")
    args = parser.parse_args(argv)
    if args.states < 2 or args.shown < 1 or args.max_checks < 1:
        parser.error("--states must be at least 2, --shown and --max-checks at least 1")
    try:
        for env in args.envs:
            env_class(env)  # every name checked before minutes of work
        if args.candidates is not None and not read_cameras(args.candidates):
            parser.error(f"--candidates {args.candidates}: no camera poses in it")
    except (UnknownEnvError, UserError) as error:
        parser.error(str(error))
    started = time.perf_counter()
    measured = [measure(env, args) for env in args.envs]
    runs = [run for run, _ in measured]
    command = "python -m experiments.camera_search " + " ".join(sys.argv[1:] if argv is None else argv)
    arguments = {key: _path(value) if isinstance(value, Path) else value for key, value in vars(args).items()}
    summary = {"machine": machine(), "command": command.strip(),
               "minutes": round((time.perf_counter() - started) / 60, 1), "arguments": arguments, "runs": runs}
    write_results(args.out, "results", summary, markdown(summary).splitlines())
    figure(runs, [images for _, images in measured], Path(args.out).resolve() / "views.png")
    return summary


if __name__ == "__main__":
    main()
