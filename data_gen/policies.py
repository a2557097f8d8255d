"""Random action sequences used to record datasets.

Two schemes, named in each dataset's metadata:

* ``random_walk`` (the default, as in public NVAE reproductions): smooth, persistent pushes,

      u_0 ~ U(-1, 1)^A,   u_{t+1} = clip(u_t + eps_t, -1, 1),   eps_t ~ N(0, std^2 I),

  which carry the robot across its workspace in long strokes (the point mass spends about a
  third of its time against a wall).
* ``uniform``: independent actions, u_t ~ U(-1, 1)^A. States cover the workspace more evenly,
  but the motion jitters from step to step. On the point mass (2 seeds, before the NVAE's
  transition warm-up was added) the latent map organised itself more slowly from these data:
  worst-axis |r| ≈ 0.2 after 500 steps, against 0.89-0.95 with the random walk.
"""

import numpy as np

ACTION_SCHEMES = ("random_walk", "uniform")
RANDOM_WALK_STD = 0.5


def sample_actions(scheme: str, rng: np.random.Generator, steps: int, action_dim: int) -> np.ndarray:
    """Draw one episode of actions.

    Arguments:
        scheme: one of ``ACTION_SCHEMES``.
        rng: generator to draw from (one per episode, for reproducibility).
        steps: number of actions T.
        action_dim: action dimension A.

    Returns:
        float32 array (T, A) with entries in [-1, 1].
    """
    if scheme == "uniform":
        return rng.uniform(-1.0, 1.0, size=(steps, action_dim)).astype(np.float32)
    if scheme == "random_walk":
        return random_walk_actions(rng, steps, action_dim, RANDOM_WALK_STD)
    raise ValueError(f"unknown action scheme {scheme!r}; valid schemes: {', '.join(ACTION_SCHEMES)}")


def scheme_description(scheme: str) -> str:
    """The scheme as recorded in dataset metadata, e.g. ``"random_walk(std=0.5)"``."""
    return f"random_walk(std={RANDOM_WALK_STD:g})" if scheme == "random_walk" else scheme


def random_walk_actions(
    rng: np.random.Generator, steps: int, action_dim: int, std: float = RANDOM_WALK_STD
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
