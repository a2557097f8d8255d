"""Before training: how does each state axis move from one step to the next? The prior's damping per axis.

    python -m experiments.step_dynamics [--envs dmc:reacher reacher2 ...] [--actions uniform]
        [--episodes 200] [--steps 30] [--seed 0] [--out results/step_dynamics]

The NVAE's transition, with A = 0 (as it starts, and as the arms' recipes hold it), moves each
latent axis by

    Δx_{t+1} = (1 − Δt d) Δx_t + Δt² C u_t,        Δx_t = x_t − x_{t−1},

so Δt d sets how much of its last step an axis keeps (ρ = 1 − Δt d; the default d = 0.5/Δt keeps
half). A robot whose joints keep different shares of their velocity over a step has, with one
d, one axis whose latent cannot follow the prior: its steps would be predicted with a momentum
they do not have, or without one they have.

For each state axis a, the episodes are simulated as the datasets record them (a uniformly drawn
state at rest, then ``--steps`` actions of the scheme; states only, nothing is rendered), and
the axis's step is fitted by least squares,

    Δs_{t+1,a} = ρ_a Δs_{t,a} + Σ_b g_ab u_{t,b} + c_a,

over the steps whose three states all lie at least 5% of the axis's range inside its limits (a
joint pressed against a limit keeps nothing). The prior's damping that gives axis a its own
retention is d_a = (1 − ρ_a) / Δt, floored at 0.05/Δt (d must be positive; ρ ≥ 0.95 is a
nearly undamped axis). The report gives ρ_a, d_a, R² of the fit and the default d beside them.
Writes ``OUT/results.json`` and ``OUT/results.md`` with the machine and the time taken.
"""

import argparse
import time
from pathlib import Path

import numpy as np

from benchmarks.machine import write_results
from data_gen.policies import ACTION_SCHEMES
from data_gen.recording import episode_start
from data_gen.registry import NAME_FORMS, UnknownEnvError, make_env
from eval.tables import markdown_table
from experiments.state_coverage import episode_arguments, episodes_summary
from experiments.view_diagnosis import dataset_scheme
from nvae.transition import DAMPING_PER_STEP

ROOT = Path(__file__).resolve().parents[1]
INSIDE = 0.05  # the share of an axis's range at each limit whose steps are left out of its fit
LEAST_DAMPING_PER_STEP = 0.05  # Δt·d at the least: the prior's damping stays positive
ENVS = ("pointmass", "reacher2", "reacher3", "double_reacher", "fetch", "panda_base3", "panda", "dmc:reacher")


def simulated_states(env, actions: str, episodes: int, steps: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """States ``(episodes, steps + 1, S)`` and actions ``(episodes, steps, A)`` of episodes
    simulated as :func:`data_gen.recording.record_episode` records them (their
    :func:`data_gen.recording.episode_start`), without rendering."""
    states = np.empty((episodes, steps + 1, len(env.state_names)))
    taken = np.empty((episodes, steps, len(env.action_names)))
    for episode in range(episodes):
        start, taken[episode] = episode_start(env, seed, episode, steps, actions)
        env.place(start)
        states[episode, 0] = env.current_state()
        for t, action in enumerate(taken[episode], start=1):
            env.advance(action)
            states[episode, t] = env.current_state()
    return states, taken


def step_fit(states: np.ndarray, actions: np.ndarray, low: np.ndarray, high: np.ndarray) -> list[dict]:
    """Per state axis: the least-squares fit of Δs_{t+1,a} on Δs_{t,a}, u_t and a constant (module
    docstring) over the steps inside its limits: ``retention`` ρ_a, ``action_gains`` g_a, ``r2``
    and the number of ``steps`` fitted."""
    inside_low, inside_high = low + INSIDE * (high - low), high - INSIDE * (high - low)
    fits = []
    for a in range(states.shape[-1]):
        s = states[..., a]
        window = np.stack([s[:, :-2], s[:, 1:-1], s[:, 2:]], axis=-1)
        kept = ((window > inside_low[a]) & (window < inside_high[a])).all(-1).reshape(-1)
        last, step = (s[:, 1:-1] - s[:, :-2]).reshape(-1), (s[:, 2:] - s[:, 1:-1]).reshape(-1)
        u = actions[:, 1:].reshape(-1, actions.shape[-1])
        design = np.column_stack([last, u, np.ones_like(last)])[kept]
        target = step[kept]
        coefficients, *_ = np.linalg.lstsq(design, target, rcond=None)
        residual = target - design @ coefficients
        r2 = 1.0 - residual.var() / target.var() if target.var() > 0 else float("nan")
        fits.append({"retention": float(coefficients[0]), "action_gains": coefficients[1:-1].round(5).tolist(),
                     "r2": float(r2), "steps": int(kept.sum())})
    return fits


def damping(retention: float, dt: float) -> float:
    """d_a = (1 − ρ_a) / Δt, at least :data:`LEAST_DAMPING_PER_STEP` / Δt (1/s)."""
    return max(1.0 - retention, LEAST_DAMPING_PER_STEP) / dt


def diagnose(env_name: str, actions: str | None, episodes: int, steps: int, seed: int) -> dict:
    """The step fit of every state axis of ``env_name``, with ``actions`` (None: the scheme of
    the environment's settings, ``data.actions``, else the random walk)."""
    env = make_env(env_name, image_size=16)
    try:
        scheme = actions or dataset_scheme(env_name)[0]
        states, taken = simulated_states(env, scheme, episodes, steps, seed)
        fits = step_fit(states, taken, np.asarray(env.state_low, float), np.asarray(env.state_high, float))
        dt = env.dt
    finally:
        env.close()
    axes = [{"axis": name, **fit, "damping": damping(fit["retention"], dt)} for name, fit in zip(env.state_names, fits)]
    return {"env": env_name, "actions": scheme, "dt": dt, "default_damping": DAMPING_PER_STEP / dt, "axes": axes}


def markdown(summary: dict) -> list[str]:
    """The lines of ``results.md``: where and how it was measured, then one row per axis."""
    return [f"Measured on {summary['machine']} in {summary['minutes']:.1f} min: `{summary['command']}`.", "",
            f"{summary['episodes']} episodes of {summary['steps']} actions per environment, states only. ρ: the "
            "share of its last step that an axis keeps, fitted with the actions' terms (the module docstring of "
            "`experiments/step_dynamics.py`); d = (1 − ρ)/Δt: the prior's damping that keeps the same share "
            f"(default {DAMPING_PER_STEP}/Δt, ρ = {1 - DAMPING_PER_STEP}).", "",
            *markdown_table(["environment", "actions", "Δt", "axis", "ρ", "R² of the fit", "steps fitted",
                             "d matching ρ (1/s)", "default d (1/s)"],
                            ([run["env"], run["actions"], f"{run['dt']:g} s", axis["axis"], f"{axis['retention']:.3f}",
                              f"{axis['r2']:.3f}", str(axis["steps"]), f"{axis['damping']:.3g}",
                              f"{run['default_damping']:.3g}"]
                             for run in summary["runs"] for axis in run["axes"]))]


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=list(ENVS), metavar="NAME", help=f"environments: {NAME_FORMS}")
    parser.add_argument("--actions", default=None, choices=ACTION_SCHEMES,
                        help="action scheme (default: each environment's data.actions, else random_walk)")
    args = episode_arguments(parser, argv, ROOT / "results" / "step_dynamics", least_steps=3)
    started = time.perf_counter()
    try:
        runs = [diagnose(env, args.actions, args.episodes, args.steps, args.seed) for env in args.envs]
    except UnknownEnvError as error:
        parser.error(str(error))
    summary = episodes_summary("experiments.step_dynamics", argv, started, args, runs)
    write_results(args.out, "results", summary, markdown(summary))
    return summary


if __name__ == "__main__":
    main()
