"""Record a dataset of random-action episodes to a directory.

    python -m data_gen --env pointmass --episodes N --steps T --seed S --out DIR
        [--workers W] [--image-size 64] [--actions random_walk|uniform]

The format is documented in ``data_gen.dataset``.
"""

import argparse
import time
from pathlib import Path

from data_gen.policies import ACTION_SCHEMES
from data_gen.registry import ENVS


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Command-line arguments; bad values exit with status 2 and a one-line message."""
    parser = argparse.ArgumentParser(prog="python -m data_gen",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--env", required=True, help=f"one of: {', '.join(sorted(ENVS))}")
    parser.add_argument("--episodes", type=int, required=True, help="number of episodes N")
    parser.add_argument("--steps", type=int, required=True, help="actions per episode T")
    parser.add_argument("--seed", type=int, default=0, help="dataset seed")
    parser.add_argument("--out", type=Path, required=True, help="dataset directory to create")
    parser.add_argument("--workers", type=int, default=2, help="rendering processes")
    parser.add_argument("--image-size", type=int, default=64, help="image side in pixels")
    parser.add_argument("--actions", choices=ACTION_SCHEMES, default="random_walk",
                        help="random action scheme (see data_gen.policies)")
    args = parser.parse_args(argv)
    if args.env not in ENVS:
        parser.error(f"unknown env {args.env!r}; valid names: {', '.join(sorted(ENVS))}")
    for name in ("episodes", "steps", "workers", "image_size"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be positive, got {getattr(args, name)}")
    if args.out.exists():
        parser.error(f"{args.out} already exists; remove it or choose another --out")
    return args


def main(argv: list[str] | None = None) -> None:
    """Generate the dataset and report frames and frames/s."""
    args = parse_args(argv)
    from data_gen.dataset import generate_dataset  # heavy (torch, torchrl): after the checks

    start = time.perf_counter()
    out = generate_dataset(args.env, args.episodes, args.steps, args.seed, args.out,
                           workers=args.workers, image_size=args.image_size, actions=args.actions)
    seconds = time.perf_counter() - start
    frames = args.episodes * (args.steps + 1)
    print(f"wrote {out}: {frames} frames in {seconds:.1f} s ({frames / seconds:.0f} frames/s)")


if __name__ == "__main__":
    main()
