"""Write a dataset in the format of ``data_gen/dataset.py`` with plain numpy: how to bring your
own recordings (another simulator, or a camera with joint encoders) to ``train.py``.

    python docs/examples/write_dataset.py data/my_recording [--episodes 200] [--steps 30] [--image-size 64]
    python train.py fit --data.path data/my_recording
    python -m eval.latent_map CKPT --data.path data/my_recording --out out/latent_map

The recording here is synthetic so that the example runs anywhere: a disc pushed around a
0.6 m square by two motors, drawn by numpy. Replace :func:`record` by your own frames, true
states and actions; :func:`write_dataset` writes any such arrays. See ``docs/own_robot.md``.
"""

import argparse
import hashlib
import json
from pathlib import Path

import numpy as np

DT = 0.5  # seconds between frames, one action each


def record(rng: np.random.Generator, steps: int, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One episode from rest at a random place under a random walk of actions.

    The disc (mass 0.1 kg, damping 1 N s/m, 0.1 N per unit of action) moves by
    m dv/dt = 0.1 u - v, integrated in 25 steps of 0.02 s per action, inside |x|, |y| <= 0.3 m.

    Returns:
        pixels uint8 (T+1, H, W, 3), state float32 (T+1, 2) (x, y in metres) and action
        float32 (T, 2) in [-1, 1], ``action[t]`` applied between frames t and t+1.
    """
    position, velocity = rng.uniform(-0.3, 0.3, 2), np.zeros(2)
    actions = np.clip(np.cumsum(rng.normal(0.0, 0.5, (steps, 2)), axis=0), -1.0, 1.0)
    states = [position.copy()]
    for u in actions:
        for _ in range(25):
            velocity += 0.02 * (0.1 * u - velocity) / 0.1
            position = np.clip(position + 0.02 * velocity, -0.3, 0.3)
        states.append(position.copy())
    states = np.asarray(states, dtype=np.float32)
    return draw(states, size), states, actions.astype(np.float32)


def draw(states: np.ndarray, size: int) -> np.ndarray:
    """uint8 images (N, size, size, 3) of a red disc of radius 4 cm at each (x, y) of ``states``
    (N, 2) on a grey square 0.72 m wide, x to the right and y up."""
    centres = (np.arange(size) + 0.5) / size * 0.72 - 0.36
    x, y = centres[None, None, :], -centres[None, :, None]  # image rows run downwards
    disc = (x - states[:, 0, None, None]) ** 2 + (y - states[:, 1, None, None]) ** 2 < 0.04 ** 2
    pixels = np.full((len(states), size, size, 3), 217, dtype=np.uint8)
    pixels[disc] = (230, 38, 25)
    return pixels


def write_dataset(out: Path, pixels: np.ndarray, state: np.ndarray, action: np.ndarray, dt: float,
                  state_names: list[str], state_low: list[float], state_high: list[float],
                  action_names: list[str], chunk_episodes: int = 8) -> None:
    """Write N recorded episodes of T actions as the dataset directory ``out``.

    Arguments:
        pixels: uint8 (N, T+1, H, W, 3) camera frames, H = W.
        state: float32 (N, T+1, S) true state at each frame (for evaluation only).
        action: float32 (N, T, A), ``action[:, t]`` applied between frames t and t+1.
        dt: seconds between frames.
        state_names, state_low, state_high: S names and the box of the states.
        action_names: A names.
        chunk_episodes: episodes per checksum.
    """
    episodes, steps = action.shape[:2]
    (out / "data").mkdir(parents=True)
    meta = {"format_version": 2, "env": None, "dt": dt, "image_size": pixels.shape[2],
            "state_names": state_names, "state_low": state_low, "state_high": state_high,
            "action_names": action_names, "episodes": episodes, "steps": steps,
            "chunk_episodes": chunk_episodes, "arrays": {}}
    for key, array in {"pixels": pixels, "state": state, "action": action}.items():
        np.save(out / "data" / f"{key}.npy", array)
        chunks = [array[first:first + chunk_episodes] for first in range(0, episodes, chunk_episodes)]
        meta["arrays"][key] = {"shape": list(array.shape), "dtype": str(array.dtype),
                               "sha256": [hashlib.sha256(chunk.tobytes()).hexdigest() for chunk in chunks]}
    (out / "meta.json").write_text(json.dumps(meta, indent=2) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="dataset directory to create")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--image-size", type=int, default=64)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    recorded = [record(rng, args.steps, args.image_size) for _ in range(args.episodes)]
    pixels, state, action = (np.stack(arrays) for arrays in zip(*recorded))
    write_dataset(args.out, pixels, state, action, DT, ["x", "y"], [-0.3, -0.3], [0.3, 0.3], ["fx", "fy"])
    print(f"wrote {args.out}: {args.episodes} episodes of {args.steps} actions")


if __name__ == "__main__":
    main()
