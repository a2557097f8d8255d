"""Record a dataset of random-action episodes to a directory.

    python -m data_gen --env NAME --episodes N --steps T --seed S --out DIR
        [--workers W] [--shard i/n] [--image-size 64] [--actions random_walk|uniform]
        [--chunk-episodes 8] [--camera NAME]

NAME is a built-in environment (``pointmass``, ``reacher2``, ...), ``dmc:DOMAIN`` (a dm_control
suite domain, ``data_gen.dmc``) or ``package.module:Class`` (your own ``MujocoEnv`` subclass,
``docs/own_robot.md``); see ``data_gen.registry``. ``--camera NAME`` renders from another camera
than the environment's own: one of its MJCF or a pose of ``configs/cameras/ENV.yaml``
(``data_gen.cameras``).

``--workers W`` renders in W processes (this one and W - 1 forked workers). A killed run
leaves ``DIR.partial/``, never ``DIR``: the same command again continues from the finished
chunks and gives the same data as an uninterrupted run. ``--shard i/n`` records only shard
i of n (0-based), e.g. one per machine; the run that finds every shard's chunks in
``DIR.partial/`` assembles ``DIR``, identical to an unsharded run with the same seed. The
format, resuming and sharding are documented in ``data_gen.dataset``. Set
``NVAE_TRACEBACK=1`` for tracebacks instead of one-line errors.
"""

import argparse
import re
import time
from pathlib import Path

from data_gen.policies import ACTION_SCHEMES
from data_gen.registry import NAME_FORMS, UnknownEnvError, import_path
from data_gen.workers import start_worker_server
from nvae.errors import OneLineArgumentParser, exit_on_user_error


def shard(text: str) -> tuple[int, int]:
    """``"i/n"`` -> ``(i, n)``, 0 <= i < n (an argparse type)."""
    match = re.fullmatch(r"(\d+)/(\d+)", text.strip())
    if not match or not int(match[1]) < int(match[2]):
        raise argparse.ArgumentTypeError(f"must be i/n with 0 <= i < n (e.g. 0/4), got {text!r}")
    return int(match[1]), int(match[2])


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Command-line arguments; bad values exit with status 2 and a one-line message."""
    parser = OneLineArgumentParser(prog="python -m data_gen", description=__doc__.splitlines()[0])
    parser.add_argument("--env", required=True, help=f"the environment: {NAME_FORMS}")
    parser.add_argument("--episodes", type=int, required=True, help="number of episodes N")
    parser.add_argument("--steps", type=int, required=True, help="actions per episode T")
    parser.add_argument("--seed", type=int, default=0, help="dataset seed")
    parser.add_argument("--out", type=Path, required=True, help="dataset directory to create")
    parser.add_argument("--workers", type=int, default=2, help="rendering processes")
    parser.add_argument("--shard", type=shard, default=None,
                        help="record only shard i of n (0 <= i < n), as i/n")
    parser.add_argument("--image-size", type=int, default=64, help="image side in pixels")
    parser.add_argument("--actions", choices=ACTION_SCHEMES, default="random_walk",
                        help="random action scheme (see data_gen.policies)")
    parser.add_argument("--chunk-episodes", type=int, default=8,
                        help="episodes per atomically written chunk (same for every shard)")
    parser.add_argument("--camera", default=None, metavar="NAME",
                        help="render from this camera: one of the MJCF's or of configs/cameras/ENV.yaml "
                             "(default: the environment's own)")
    args = parser.parse_args(argv)
    try:
        import_path(args.env)  # the form only: a module:Class is imported by generate_dataset
    except UnknownEnvError as error:
        parser.error(str(error))
    for name in ("episodes", "steps", "workers", "image_size", "chunk_episodes"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be positive, got {getattr(args, name)}")
    if args.out.exists():
        parser.error(f"{args.out} already exists (a finished dataset); remove it or choose another --out")
    return args


@exit_on_user_error
def main(argv: list[str] | None = None) -> None:
    """Generate the dataset (or one shard of it) and report frames and frames/s."""
    start = time.perf_counter()
    args = parse_args(argv)
    if args.workers > 1:  # the worker server imports torch while this process does
        start_worker_server()
    from data_gen.recording import generate_dataset  # heavy (torch, torchrl): after the checks

    out = generate_dataset(args.env, args.episodes, args.steps, args.seed, args.out,
                           workers=args.workers, image_size=args.image_size, actions=args.actions,
                           shard=args.shard, chunk_episodes=args.chunk_episodes, camera=args.camera)
    seconds = time.perf_counter() - start
    if out == args.out:
        frames = args.episodes * (args.steps + 1)
        print(f"wrote {out}: {frames} frames in {seconds:.1f} s ({frames / seconds:.0f} frames/s "
              f"including start-up)")
    else:
        print(f"shard {args.shard[0]}/{args.shard[1]} done in {seconds:.1f} s")


if __name__ == "__main__":
    main()
