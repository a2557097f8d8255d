"""The verdicts of the study: the thresholds of its rules (each with the reason for its value), the rule of each
claim over its runs of every seed, the numbers that the tables show, the claims (:data:`CLAIMS`), how a run's
protocol differs from the study's, and the comparisons of named variants (:data:`COMPARISONS`)."""

import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass

from experiments.study.plan import BASE_BIN_COUNT, COMPARISON_VARIANTS, VARIANTS, VARIANTS_FILE, Variant


@dataclass(frozen=True)
class Threshold:
    """A named constant of the verdict rules, and why it has this value."""

    name: str
    value: float
    reason: str


P_CONTROLLABLE = Threshold(
    "P_CONTROLLABLE", 0.9, "P-control success from pixels (random start/goal pairs, tolerance 5% of the state "
    "box's largest side) that makes a latent P-controllable: a controller that misses more than one goal in ten is "
    "not one to rely on, and the point mass clears it with room (100% on every seed, results/pointmass_seeds)")
DISENTANGLED = Threshold(
    "DISENTANGLED", 0.9, "worst-axis |r| (after axis matching) of a disentangled latent: every true axis has its own "
    "latent axis that follows it almost linearly (at most 19% of its variance unexplained); public reproductions "
    "report 0.98-0.99, a lost joint scores about 0.1 (reacher2 at Δt 0.1 s, docs/notes/2026-12-lab-notebook.md)")
SMOOTH = Threshold(
    "SMOOTH", 0.6, "local smoothness (k = 10 nearest neighbours) of a smooth latent map: on average 6 of a state's "
    "10 true neighbours stay its latent neighbours; P-controllable point-mass maps score 0.84-0.91 (ties on the "
    "held-out grid keep even an exact map below 1), reacher2's map that folds the elbow away 0.28-0.34 "
    "(results/pointmass_seeds*, results/reacher2_seeds*)")
PI_REMOVES = Threshold(
    "PI_REMOVES", 0.5, "PI removes P's steady-state error where its own steady-state error (mean error over the "
    "last 10% of the horizon) on the same pairs is at most this share of P's: the integral term must take away "
    "most of the offset, not a difference of noise")
BASE_BINS = Threshold(
    "BASE_BINS", BASE_BIN_COUNT, "bins of the base angle for panda_base3: 36° each over its ±90°, so the middle bin "
    "(|base| < 18°) is near base = 0 and the two outermost (|base| > 54°) are far from it, about 800 of the "
    "4096 held-out states each")
THRESHOLDS = (P_CONTROLLABLE, DISENTANGLED, SMOOTH, PI_REMOVES, BASE_BINS)

REPRODUCED, NOT_REPRODUCED, MIXED, NOT_RUN = "reproduced", "not reproduced", "mixed", "not yet run"


@dataclass(frozen=True)
class Verdict:
    """A claim's verdict (reproduced, not reproduced, mixed, not yet run) and the reason, in words."""

    verdict: str
    reason: str


def p_controllable(run: dict) -> bool:
    """P success from pixels ≥ P_CONTROLLABLE."""
    return run["success_rate"] >= P_CONTROLLABLE.value


def disentangled(run: dict) -> bool:
    """Worst-axis |r| ≥ DISENTANGLED."""
    return min(run["pearson"]) >= DISENTANGLED.value


def smooth(run: dict) -> bool:
    """Local smoothness ≥ SMOOTH."""
    return run["local_smoothness"] >= SMOOTH.value


def pi_removes_offset(run: dict) -> bool:
    """PI's steady-state error ≤ PI_REMOVES × P's, on the same pairs."""
    return run["pi"]["steady_state_error"] <= PI_REMOVES.value * run["steady_state_error"]


def zero_bin(edges: list[float]) -> int | None:
    """The index of the bin of ``edges`` that holds 0 (None if none does)."""
    return next((b for b in range(len(edges) - 1) if edges[b] <= 0 < edges[b + 1]), None)


def middle_bin_smoothness(run: dict) -> float | None:
    """Local smoothness of the base-angle bin that holds base = 0 (None if not measured)."""
    bins = run.get("base_bins")
    index = None if bins is None else zero_bin(bins["edges"])
    return None if index is None else bins["smoothness"][index]


def outer_bin_smoothness(run: dict) -> float | None:
    """The higher local smoothness of the two outermost base-angle bins (None if not measured)."""
    bins = run.get("base_bins")
    scored = [] if bins is None else [s for s in (bins["smoothness"][0], bins["smoothness"][-1]) if s is not None]
    return max(scored) if scored else None


def smooth_only_near_zero(run: dict) -> bool:
    """Smoothness ≥ SMOOTH in the bin that holds base = 0 and < SMOOTH in both outermost bins."""
    middle, outer = middle_bin_smoothness(run), outer_bin_smoothness(run)
    return middle is not None and outer is not None and middle >= SMOOTH.value > outer


P_TEXT = f"P success ≥ {P_CONTROLLABLE.value:.0%}"
NOT_P_TEXT = f"P success < {P_CONTROLLABLE.value:.0%}"
SMOOTH_TEXT = f"smoothness ≥ {SMOOTH.value}"
R_TEXT = f"worst |r| ≥ {DISENTANGLED.value}"


def seeds_text(count: int) -> str:
    """``1 seed``, ``3 seeds``."""
    return f"{count} seed" + ("" if count == 1 else "s")


def every_seed(runs: list[dict], test: Callable[[dict], bool], what: str) -> Verdict:
    """Reproduced if ``test`` holds on every seed's run, not reproduced if on none, mixed if on
    some; not yet run without runs. The reason says on how many seeds ``what`` held, and which
    seeds it did not hold on."""
    if not runs:
        return Verdict(NOT_RUN, "no seed has run")
    failed = [str(r["seed"]) for r in runs if not test(r)]
    held = len(runs) - len(failed)
    verdict = REPRODUCED if not failed else NOT_REPRODUCED if held == 0 else MIXED
    reason = f"{what} on {held} of {seeds_text(len(runs))}"
    if failed and held:
        reason += f" (not on seed {', '.join(failed)})"
    return Verdict(verdict, reason)


def pointmass_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if the latent is P-controllable (P_CONTROLLABLE) and smooth (SMOOTH) on every
    seed, not reproduced if on none, mixed otherwise."""
    return every_seed(runs.get("default", []), lambda r: p_controllable(r) and smooth(r), f"{P_TEXT} and {SMOOTH_TEXT}")


def gravity_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if, without acceleration_bias, the latent forms (worst |r| ≥ DISENTANGLED) and
    PI's steady-state error is at most PI_REMOVES × P's on every seed, not reproduced if on none,
    mixed otherwise; the acceleration_bias variant is reported beside it, not judged (the study
    has no latent gravity)."""
    return every_seed(runs.get("default", []), lambda r: disentangled(r) and pi_removes_offset(r),
                      f"{R_TEXT} and PI steady-state error ≤ {PI_REMOVES.value} × P's")


def future_frame_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if reconstruction=future is P-controllable (P_CONTROLLABLE) on every seed, not
    reproduced if on none, mixed otherwise."""
    return every_seed(runs.get("future", []), p_controllable, P_TEXT)


def present_frame_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if reconstruction=present is not P-controllable (separate patches) on every seed,
    not reproduced if it is P-controllable on every seed, mixed otherwise."""
    return every_seed(runs.get("present", []), lambda r: not p_controllable(r), NOT_P_TEXT)


def map_and_control(map_verdict: Verdict, control: Verdict) -> Verdict:
    """One verdict where a claim's map rule and its consequence for control agree (or control has
    not run); where they disagree, both: ``map: V1; control: V2``."""
    if control.verdict in (map_verdict.verdict, NOT_RUN) or map_verdict.verdict == NOT_RUN:
        return map_verdict
    return Verdict(f"map: {map_verdict.verdict}; control: {control.verdict}",
                   f"map: {map_verdict.reason}; control: {control.reason}")


def reacher3_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """The map: reproduced if the latent is neither smooth (smoothness < SMOOTH) nor disentangled
    (worst |r| < DISENTANGLED) on every seed, not reproduced if on none, mixed otherwise; and its
    consequence, that P control fails (P success < P_CONTROLLABLE), judged alike: where the two
    disagree the verdict states both (:func:`map_and_control`)."""
    chosen = runs.get("default", [])
    return map_and_control(every_seed(chosen, lambda r: not smooth(r) and not disentangled(r),
                                      f"smoothness < {SMOOTH.value} and worst |r| < {DISENTANGLED.value}"),
                           every_seed(chosen, lambda r: not p_controllable(r), NOT_P_TEXT))


def smooth_disentangled_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if the latent is smooth (SMOOTH) and disentangled (worst |r| ≥ DISENTANGLED) on
    every seed, not reproduced if on none, mixed otherwise."""
    return every_seed(runs.get("default", []), lambda r: smooth(r) and disentangled(r), f"{SMOOTH_TEXT} and {R_TEXT}")


def p_controllable_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if P success reaches P_CONTROLLABLE on every seed, not reproduced if on none,
    mixed otherwise."""
    return every_seed(runs.get("default", []), p_controllable, P_TEXT)


def fails_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if P success stays below P_CONTROLLABLE on every seed (the latent fails at its
    purpose), not reproduced if on none, mixed otherwise."""
    return every_seed(runs.get("default", []), lambda r: not p_controllable(r), NOT_P_TEXT)


def base3_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if, on every seed, the latent map is smooth (SMOOTH) in the base-angle bin that
    holds base = 0 and not in either outermost bin (BASE_BINS bins), not reproduced if on none,
    mixed otherwise; not yet run while a run lacks the binned scores."""
    default = runs.get("default", [])
    if any("base_bins" not in r for r in default):
        return Verdict(NOT_RUN, "smoothness by base angle not yet measured on every seed")
    return every_seed(default, smooth_only_near_zero,
                      f"smoothness ≥ {SMOOTH.value} in the bin holding base = 0 and < {SMOOTH.value} in both "
                      "outermost")


def smooth_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if the latent is smooth (SMOOTH) on every seed, not reproduced if on none,
    mixed otherwise."""
    return every_seed(runs.get("default", []), smooth, SMOOTH_TEXT)


BASELINE_RIVALS = ("nvae_full", "vae", "vrnn", "e2c")  # the models that the paper finds not P-controllable


def baselines_verdict(runs: dict[str, list[dict]]) -> Verdict:
    """Reproduced if the NVAE (diagonal A, B, C) reaches P_CONTROLLABLE on every seed and the
    Full-NVAE, VAE, VRNN and E2C on none; not reproduced if the NVAE reaches it on no seed or one
    of the others on every seed; mixed otherwise; not yet run until each of the five has a seed.
    The NVAE with fixed A, B, C and the two NVAEs without the transition's warm-up are reported
    beside them, not judged (the paper's claim does not name the first; the others test this
    recipe's warm-up, not the claim)."""
    judged = {"nvae": every_seed(runs.get("nvae", []), p_controllable, P_TEXT),
              **{name: every_seed(runs.get(name, []), lambda r: not p_controllable(r), NOT_P_TEXT)
                 for name in BASELINE_RIVALS}}
    reason = "; ".join(f"{name}: {verdict.reason}" for name, verdict in judged.items())
    verdicts = [verdict.verdict for verdict in judged.values()]
    for decisive in (NOT_RUN, NOT_REPRODUCED):
        if decisive in verdicts:
            return Verdict(decisive, reason)
    return Verdict(REPRODUCED if set(verdicts) == {REPRODUCED} else MIXED, reason)


def overall_verdict(verdicts: dict[str, Verdict]) -> Verdict:
    """The verdict over environments: not yet run if it is on one of them, else the common
    verdict where all agree, else mixed."""
    reason = "; ".join(f"{env}: {verdict.verdict}" for env, verdict in verdicts.items())
    kinds = {verdict.verdict for verdict in verdicts.values()}
    return Verdict(NOT_RUN if NOT_RUN in kinds else kinds.pop() if len(kinds) == 1 else MIXED, reason)


# ----- the claims and their numbers -----------------------------------------------------------


@dataclass(frozen=True)
class Number:
    """A number of a run shown in the claims table: its label, how it is read from a run's
    results, and its format (``"ratio"``, ``"percent"`` or ``"error"``, in the state's unit);
    ``per_axis`` numbers are lists, one value per true axis."""

    label: str
    value: Callable[[dict], float | list[float] | None]
    kind: str = "ratio"
    per_axis: bool = False


NUMBERS = {
    "|r|": Number("|r|", lambda r: r["pearson"], per_axis=True),
    "worst |r|": Number("worst |r|", lambda r: min(r["pearson"])),
    "R²": Number("affine R²", lambda r: r["r2"]),
    "smoothness": Number("smoothness", lambda r: r["local_smoothness"]),
    "P": Number("P success", lambda r: r["success_rate"], "percent"),
    "P steady": Number("P steady-state error", lambda r: r["steady_state_error"], "error"),
    "PI": Number("PI success", lambda r: r["pi"]["success_rate"], "percent"),
    "PI steady": Number("PI steady-state error", lambda r: r["pi"]["steady_state_error"], "error"),
    "middle bin": Number("smoothness, bin holding base 0", middle_bin_smoothness),
    "outer bins": Number("smoothness, better outermost bin", outer_bin_smoothness),
    "reconstruction gain": Number("reconstruction gain", lambda r: r["reconstruction_gain"]),
    "P error": Number("P median final error", lambda r: r["final_error_median"], "error"),
    "oracle": Number("oracle success", lambda r: r["oracle"]["success_rate"], "percent"),
    "oracle error": Number("oracle median final error", lambda r: r["oracle"]["final_error_median"], "error"),
    "P actions": Number("P success, axes matched to the actions",
                        lambda r: (r.get("p_actions") or {}).get("success_rate"), "percent"),
    "posterior correlation": Number("posterior correlation", lambda r: r.get("posterior_correlation")),
    "C coupling": Number("off-diagonal share of the learned C", lambda r: (r.get("coupling") or {}).get("C")),
}


@dataclass(frozen=True)
class Claim:
    """One claim of the study: its environment, the claim in words, the keys of :data:`NUMBERS`
    that test it, its verdict rule (a function of ``{variant: [run of each seed]}``) and the
    variants of :data:`VARIANTS` whose runs test it (all of the environment's where empty). A
    claim of two parts is two claims, one row each."""

    env: str
    claim: str
    numbers: tuple[str, ...]
    verdict: Callable[[dict[str, list[dict]]], Verdict]
    variants: tuple[str, ...] = ()


# The study's protocol, against which each claim's runs state their differences (protocol_differences): its
# sampling period per environment (its Table 1; the constrained Pandas are its Panda's), its data (uniformly
# sampled random actuations, its Appendix 7.1.1), A, B, C learned throughout, and the frame one step ahead
# reconstructed (its Section 4, as the NVAE's authors advised).
STUDY_DT = {"pointmass": 0.5, "pointmass_gravity": 0.5, "reacher2": 0.1, "reacher3": 0.1, "double_reacher": 0.1,
            "fetch": 0.1, "panda": 0.01, "panda_planar2": 0.01, "panda_base3": 0.01, "panda_base45": 0.01,
            "panda_base_elbow": 0.01}
STUDY_ACTIONS, STUDY_RECONSTRUCTION = "uniform", "future"


def run_setting(run: dict, key: str) -> object:
    """The value of the ``train.py fit`` option ``key`` (``"data.actions"``, ``"model.reconstruction"``, ...) that
    a run trained with: the last one its ``train_args`` give, else its ``configs/envs`` settings', else the
    default of the NVAE or the DataModule."""
    from data_gen import SequenceDataModule
    from models import NVAE

    args = run.get("train_args") or []
    given = [args[i + 1] for i, arg in enumerate(args[:-1]) if arg == f"--{key}"]
    if given:
        return given[-1]
    section, name = key.split(".", 1)
    value = ((run.get("env_settings") or {}).get(section) or {}).get(name)
    if value is not None:
        return value
    owner = SequenceDataModule if section == "data" else NVAE
    return inspect.signature(owner.__init__).parameters[name].default


def protocol_differences(run: dict) -> list[str]:
    """How a run's protocol differs from the study's, read off its record: its Δt, its data's action
    scheme, A, B, C held for the whole run or fixed, and the frame it reconstructs (a record without
    its Δt or its step count says nothing of them)."""
    differences = []
    if run.get("dt") is not None and not math.isclose(run["dt"], STUDY_DT[run["env"]]):
        differences.append(f"Δt {run['dt']:g} s (study {STUDY_DT[run['env']]:g} s)")
    actions = run_setting(run, "data.actions")
    if actions != STUDY_ACTIONS:
        differences.append(f"{str(actions).replace('_', '-')} actions (study {STUDY_ACTIONS})")
    if run_setting(run, "model.transition") == "fixed":
        differences.append("A, B, C fixed")
    elif int(run_setting(run, "model.transition_warmup_steps")) >= run.get("optimizer_steps", float("inf")):
        differences.append("A, B, C held at their initial values")
    reconstruction = run_setting(run, "model.reconstruction")
    if reconstruction != STUDY_RECONSTRUCTION:
        differences.append(f"{reconstruction} frame reconstructed (study {STUDY_RECONSTRUCTION})")
    return differences


CLAIMS = (
    Claim("pointmass", "smooth latent, P-controllable (with KL annealing)", ("worst |r|", "R²", "smoothness", "P"),
          pointmass_verdict),
    Claim("pointmass_gravity", "the latent forms despite gravity; P leaves a steady-state error, PI removes it",
          ("worst |r|", "P", "P steady", "PI", "PI steady"), gravity_verdict),
    Claim("reacher2", "P-controllable when the frame one step ahead is reconstructed", ("|r|", "smoothness", "P"),
          future_frame_verdict, ("future",)),
    Claim("reacher2", "reconstructing the present frame instead gives separate locally smooth patches, not "
          "P-controllable", ("|r|", "smoothness", "P"), present_frame_verdict, ("present",)),
    Claim("reacher3", "fails: little local smoothness, no disentanglement", ("|r|", "smoothness", "P"),
          reacher3_verdict),
    Claim("double_reacher", "smooth and disentangled (two arms, 4 joints)", ("|r|", "smoothness", "P"),
          smooth_disentangled_verdict),
    Claim("fetch", "P-controllable (end-effector coordinates)", ("|r|", "P"), p_controllable_verdict),
    Claim("panda", "fails (7 joints)", ("|r|", "P"), fails_verdict),
    Claim("panda_planar2", "P-controllable (shoulder and elbow, orthogonal camera)", ("|r|", "P"),
          p_controllable_verdict),
    Claim("panda_base3", "smooth only near base = 0", ("middle bin", "outer bins", "worst |r|"), base3_verdict),
    Claim("panda_base45", "smooth (static perspective is fine)", ("|r|", "smoothness", "P"), smooth_verdict),
    Claim("panda_base_elbow", "smooth (dynamic perspective is fine)", ("|r|", "smoothness", "P"), smooth_verdict),
)


@dataclass(frozen=True)
class Comparison:
    """Named variants compared on the same data, training budget and evaluation, in a table of
    their own. They run only when ``--variants`` names them; a plain run makes the claims'
    variants alone.

    Attributes:
        title: the table's heading.
        about: what the table compares and how, a paragraph of RESULTS.md.
        variants: ``{env: {variant: arguments}}`` in the table's order, a comparison's of
            ``configs/study/variants.yaml``: ``train.py fit`` arguments as in :data:`VARIANTS`, or the
            name of the claim variant whose runs the row shares (the claim's run is the row's, and is
            not run twice).
        labels: each variant in words.
        numbers: keys of :data:`NUMBERS`, the table's columns.
        claim: the claim its runs test, in words, or None.
        verdict: the claim's rule, a function of ``{variant: [runs in seed order]}`` of one
            environment, or None.
        observability: also run ``eval.observability`` on each row's checkpoint of seed
            :data:`experiments.study.plan.OBSERVED_SEED`.
    """

    title: str
    about: str
    variants: dict[str, dict[str, Variant]]
    labels: dict[str, str]
    numbers: tuple[str, ...]
    claim: str | None = None
    verdict: Callable[[dict[str, list[dict]]], Verdict] | None = None
    observability: bool = False


COMPARED = ("worst |r|", "R²", "smoothness", "reconstruction gain", "P", "P error", "oracle", "oracle error")
COMPARISONS = (
    Comparison(
        "Baselines",
        "The NVAE against the paper's baselines, on the same data, training budget and evaluation "
        "(`configs/envs/ENV.yaml`). P control of the VAE, VRNN and E2C, whose latent axes no action is tied to, "
        "acts on the latent axes matched to the actions (`--eval_axes matched`, `eval.control --axes matched`): "
        "each action drives one state axis (measured in the simulator, `controllers.axes.driven_state_axes`), and "
        "latent axes are assigned to those state axes by Hungarian matching of |r| between the latent means and the "
        "true states of the run's validation episodes (`nvae.metrics.match_axes`), with the sign of the matched "
        "correlation. This matching uses the true state, which the NVAE's P control does not: the NVAE rows use "
        "the model's own axes (latent axis i drives action i). Without the true state (P success, axes matched "
        "to the actions; `eval.control --axes actions`): the same P law on the same pairs, on latent axes assigned "
        "to the actions by Hungarian matching of |r| between each action and the step of the latent means it is "
        "taken in, mu(I_t+1) - mu(I_t), on the same validation episodes, with the sign of that r. The NVAE rows "
        "are measured so too, to check that matching against the model's own axes (n/a where the run's "
        "checkpoint was made on another machine and is not kept). Off-diagonal share of the learned C (the "
        "Full-NVAE rows): sum |C_ij| over i != j over sum |C_ii| of f_psi's C averaged over the held-out latent "
        "means at rest (v = 0, u = 0), 0 where C is diagonal (`evaluate_coupling`).",
        COMPARISON_VARIANTS["baselines"],
        {"nvae": "NVAE (diagonal A, B, C)", "nvae_fixed": "NVAE, fixed A = 0, B = 0, C = 1",
         "nvae_full": "Full-NVAE (full A, B, C)", "vae": "VAE", "vrnn": "VRNN", "e2c": "E2C",
         "nvae_no_warmup": "NVAE, A, B, C learned from step 0",
         "nvae_full_no_warmup": "Full-NVAE, A, B, C learned from step 0"},
        (*COMPARED[:6], "P actions", *COMPARED[6:], "C coupling"),
        "only the NVAE gives a latent space that is P-controllable from pixels (Jaques et al. 2021)",
        baselines_verdict),
    Comparison(
        "Posteriors",
        "The NVAE with richer posteriors where its diagonal one fails. Posterior correlation: the mean "
        "|off-diagonal correlation| of Cov q(x | I) over held-out frames of the latent map "
        "(`eval.latent_map.posterior_correlation`): exact for the Gaussians (0 for the diagonal one), from 1024 "
        "samples per frame for the flow (whose floor for uncoupled axes is about 0.025), to show whether the "
        "posterior used its extra freedom. Observability: `eval.observability` of the checkpoint of seed 0, the "
        "share of held-out states where the decoder Jacobian has full rank and its median condition number.",
        COMPARISON_VARIANTS["posteriors"],
        {"diagonal": "diagonal Gaussian", "full": "full-covariance Gaussian",
         "flow": "normalising flow (2 MAF transforms)"},
        (*COMPARED, "posterior correlation"), observability=True),
    Comparison(
        "Remedies for the robots that fail",
        "One factor changed per row against the claim's run (the study's camera, this project's random-walk "
        "actions), on the robots whose P control fails: uniform random actions in the data (`--data.actions "
        "uniform`, the study's own scheme, its Appendix 7.1.1, and the change that made reacher3 P-controllable), "
        "and the camera chosen before training by `python -m experiments.camera_search`: first by the least "
        "visibility of any single axis (`--data.camera searched`), which an axis that no camera shows at 64 px "
        "decided, then by its criterion today, the least visible direction of the axes that some view shows, over "
        "single views and pairs of views side by side (`--data.camera chosen`); the poses are in "
        "`configs/cameras/ENV.yaml`, their scores in `results/camera_search/results.md`; and, on the Panda, a "
        "red ball on an arm beside its flange, large enough to show joint 7 (`results/flange_marker/results.md`), "
        "and on fetch its gripper held closed, which leaves the reaching task on the axes a camera shows; on "
        "panda_base3, against its uniform-action row, the camera that the search's mirror criterion chooses "
        "(`--criterion mirrors`: the largest least distance between the image of a state and that of its mirror "
        "image along an axis; `--data.camera mirrors_apart`, `results/camera_search_mirrors/results.md`), since "
        "the side views put the base's turn along the optical axis, where a turn and its mirror image differ by "
        "perspective alone; against a row's best, three times the steps (A, B, C held throughout), which raised "
        "panda_base3's least |r| on every seed (its 2000- and 3000-step rows); and on the Panda, where no single factor moved it, every remedy "
        "at once, with the pair of views that the search's worst-state criterion chooses on the marker arm "
        "(`--criterion worst`, `results/camera_search_marker_worst/results.md`); and on fetch, against its "
        "3000-step row with its training unchanged, P control that drives the actions through the inverse of the "
        "latent's response to them, measured by least squares on the validation episodes' images and actions "
        "alone (`--eval_axes response`, `controllers.axes.control_axes`). "
        "The diagnosis behind them, measured before any training: `results/view_diagnosis/results.md`.",
        COMPARISON_VARIANTS["remedies"],
        {"random_walk": "the study's camera, random-walk actions (the claim's run)",
         "uniform_actions": "the study's camera, uniform random actions",
         "searched_camera": "the first searched camera, random-walk actions",
         "chosen_camera": "the chosen camera (least visible direction), random-walk actions",
         "flange_marker": "a red ball beside the flange (it changes the robot's look), the study's camera",
         "uniform_actions_transition_learned": "uniform random actions, A, B, C learned after a 200-step warm-up",
         "reach_only": "the gripper held closed: x, y, z only, the study's camera",
         "reach_only_chosen_camera": "the gripper held closed: x, y, z only, the chosen pair of views",
         "reach_only_chosen_camera_uniform_actions": "the gripper held closed, the chosen pair of views, uniform "
                                                     "random actions",
         "reach_only_chosen_camera_uniform_actions_3000_steps": "the gripper held closed, the chosen pair of views, "
                                                                "uniform random actions, 3000 steps (A, B, C held "
                                                                "throughout)",
         "reach_only_chosen_camera_uniform_actions_3000_steps_aligned_axes": "the gripper held closed, the chosen "
                                                                             "pair of views, uniform random actions, "
                                                                             "3000 steps (A, B, C held throughout), "
                                                                             "the latent's axes renamed at step 400 "
                                                                             "where the actions move other axes",
         "reach_only_chosen_camera_uniform_actions_3000_steps_response_mixing": "the gripper held closed, the chosen "
                                                                                "pair of views, uniform random "
                                                                                "actions, 3000 steps (A, B, C held "
                                                                                "throughout), P driving the actions "
                                                                                "through the inverse of the latent's "
                                                                                "response to them",
         "all_remedies_3000_steps": "every remedy at once: uniform actions, the flange marker, the pair of views of "
                                    "the worst-state criterion, 3000 steps (A, B, C held throughout)",
         "uniform_actions_mirrors_apart": "the camera of the mirror criterion, uniform random actions",
         "uniform_actions_mirrors_apart_2000_steps": "the camera of the mirror criterion, uniform random actions, "
                                                     "2000 steps (A, B, C held throughout)",
         "uniform_actions_mirrors_apart_3000_steps": "the camera of the mirror criterion, uniform random actions, "
                                                     "3000 steps (A, B, C held throughout)",
         "uniform_actions_worst_states_3000_steps": "the pair of views of the worst-state criterion, uniform random "
                                                    "actions, 3000 steps (A, B, C held throughout)"},
        COMPARED),
)
if [c.variants for c in COMPARISONS] != list(COMPARISON_VARIANTS.values()):
    raise ValueError(f"{VARIANTS_FILE}: its comparisons are not those of COMPARISONS, in their order")

REMEDIES = next(c for c in COMPARISONS if c.title == "Remedies for the robots that fail")
# Each failing robot's remedy row chosen on the development seeds, the one that the report seeds run (fetch's: the
# row whose P met its target on every development seed; the lab notebook says what was seen before it was chosen).
CHOSEN_REMEDIES = {"fetch": "reach_only_chosen_camera_uniform_actions_3000_steps_aligned_axes",
                   "panda_base3": "uniform_actions_worst_states_3000_steps", "panda": "all_remedies_3000_steps"}
if any(variant not in REMEDIES.variants.get(env, {}) for env, variant in CHOSEN_REMEDIES.items()):
    raise ValueError("CHOSEN_REMEDIES names a row that the remedies comparison does not have")
REMEDY_TARGET_TEXT = f"{R_TEXT} and {P_TEXT}"


def remedy_target(run: dict) -> bool:
    """The target of a remedy: every axis disentangled (worst |r| ≥ DISENTANGLED) and
    P-controllable (P success ≥ P_CONTROLLABLE)."""
    return disentangled(run) and p_controllable(run)


def target_text(runs: list[dict]) -> str:
    """``met on 3 of 3 seeds``, ``met on 2 of 3 seeds (not on 1)``, or ``not yet run``: on how many
    seeds' runs :func:`remedy_target` holds."""
    if not runs:
        return NOT_RUN
    missed = [str(r["seed"]) for r in runs if not remedy_target(r)]
    text = f"met on {len(runs) - len(missed)} of {seeds_text(len(runs))}"
    return text + (f" (not on {', '.join(missed)})" if missed and len(missed) < len(runs) else "")


def claim_runs(claim: Claim, runs: dict[str, dict]) -> dict[str, list[dict]]:
    """The finished runs of a claim: ``{variant: [runs in seed order]}`` for each of its variants
    (an empty list where none has run)."""
    return {variant: sorted((r for r in runs.values() if r["env"] == claim.env and r["variant"] == variant),
                            key=lambda r: r["seed"]) for variant in claim.variants or VARIANTS[claim.env]}
