"""Random action sequences used to record datasets.

The scheme is a random walk clipped to the action box [-1, 1]^A (as in public NVAE
reproductions): it gives smooth, persistent pushes that cover the workspace better than
independent uniform actions, which mostly cancel out over a few steps.

    u_0     ~ U(-1, 1)^A
    u_{t+1} = clip(u_t + eps_t, -1, 1),   eps_t ~ N(0, std^2 I)
"""

import numpy as np


def random_walk_actions(
    rng: np.random.Generator, steps: int, action_dim: int, std: float = 0.5
) -> np.ndarray:
    """Draw one episode of clipped random-walk actions.

    Arguments:
        rng: generator to draw from (one per episode, for reproducibility).
        steps: number of actions T.
        action_dim: action dimension A.
        std: standard deviation of the per-step increment eps_t.

    Returns:
        float32 array (T, A) with entries in [-1, 1].
    """
    actions = np.empty((steps, action_dim), dtype=np.float32)
    u = rng.uniform(-1.0, 1.0, size=action_dim)
    for t in range(steps):
        actions[t] = u
        u = np.clip(u + rng.normal(0.0, std, size=action_dim), -1.0, 1.0)
    return actions


def random_walk_name(std: float = 0.5) -> str:
    """The scheme's name as recorded in dataset metadata, e.g. ``"random_walk(std=0.5)"``."""
    return f"random_walk(std={std:g})"
