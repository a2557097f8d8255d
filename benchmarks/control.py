"""Closed-loop control speed from pixels: steps/s and the share of each part of a step.

    python -m benchmarks.control [--envs pointmass reacher2] [--steps 300] [--image-size 64]
        [--checkpoint CKPT] [--device cpu] [--out results/benchmarks]

One control step from pixels is: render the camera image, encode it (x_t = E[q(x | I_t)]),
compute the PID action, and step the physics for one Δt. For each environment, measured in one
run on the same model and the same states:

* ``pipeline``: steps/s of :func:`controllers.episode.run_episode` as ``eval.control`` runs it
  (torchrl environment, P control from pixels; no GIF);
* each with every ``--threads`` count of torch threads (one image per encoder call: on a busy
  2-core machine one thread was much faster than two);
* ``parts``: a plain loop that times each part separately (``Renderer.render``, the encoder
  call, the PID update, ``frame_skip`` × ``mj_step``), with its steps/s and each part's share.

The model is the checkpoint's (its environment then is the checkpoint's) or, without one, a
freshly initialised default NVAE (the same networks and cost; the actions are then arbitrary,
which does not change the timing). Writes ``control.json`` and ``control.md`` to ``--out``.
"""

import json
import time
from datetime import datetime, timezone
from pathlib import Path

from data_gen import make_env  # first: sets MUJOCO_GL before mujoco is imported

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from controllers.episode import run_episode  # noqa: E402
from controllers.latent import PAPER_GAINS, LatentPID, latent_width  # noqa: E402
from controllers.laws import PIDController  # noqa: E402
from eval.common import load_for_cli, writable_dir  # noqa: E402
from eval.tables import markdown_table  # noqa: E402
from benchmarks.machine import machine, write_results  # noqa: E402
from nvae.encoding import encode_pixels, torch_threads  # noqa: E402
from nvae.errors import OneLineArgumentParser, exit_on_user_error  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PARTS = ("render", "encode", "control", "physics")


def fresh_model(env, device: str):
    """A default NVAE for ``env``'s image size and actions, untrained, in eval mode."""
    from models import NVAE

    model = NVAE(image_size=env.image_size, action_dim=len(env.action_names), dt=env.dt)
    return model.to(device).eval()


def time_parts(model, env, steps: int, seed: int = 0) -> dict:
    """Seconds spent in each part over ``steps`` control steps of a plain loop."""
    rng = np.random.default_rng(seed)
    mj_model, data = env._model, mujoco.MjData(env._model)
    env.write_state(data, env.sample_state(rng))
    mujoco.mj_forward(mj_model, data)
    renderer = mujoco.Renderer(mj_model, env.image_size, env.image_size)
    x_goal = encode_pixels(model, env.render_state(env.sample_state(rng)))
    pid = PIDController(PAPER_GAINS["kp"], dt=env.dt)
    spent = dict.fromkeys(PARTS, 0.0)
    for _ in range(steps):
        t0 = time.perf_counter()
        renderer.update_scene(data, camera=env._camera)
        pixels = renderer.render()
        t1 = time.perf_counter()
        x_t = encode_pixels(model, pixels)
        t2 = time.perf_counter()
        u = pid(x_goal - x_t).numpy()
        t3 = time.perf_counter()
        data.ctrl[:] = u
        mujoco.mj_step(mj_model, data, nstep=env._frame_skip)
        t4 = time.perf_counter()
        for part, seconds in zip(PARTS, (t1 - t0, t2 - t1, t3 - t2, t4 - t3)):
            spent[part] += seconds
    renderer.close()
    return spent


def pipeline_steps_per_s(model, env, steps: int, seed: int = 0) -> float:
    """Control steps/s of ``controllers.episode.run_episode`` (P control from pixels, one episode)."""
    rng = np.random.default_rng(seed)
    policy = LatentPID(model, PIDController(PAPER_GAINS["kp"], dt=env.dt), latent_width(model, env, rng, 16))
    start, goal = env.sample_state(rng), env.sample_state(rng)
    t0 = time.perf_counter()
    run_episode(model, env, policy, start, goal, steps)
    return steps / (time.perf_counter() - t0)


def benchmark(env_name: str | None, steps: int, image_size: int, device: str, checkpoint: Path | None) -> dict:
    """One row of the table: pipeline steps/s, plain-loop steps/s and the parts' shares."""
    if checkpoint is not None:
        model, env, data_hparams = load_for_cli(checkpoint, device)
        env_name = data_hparams["env"]
    else:
        env = make_env(env_name, image_size=image_size)
        model = fresh_model(env, device)
    with torch.no_grad():
        encode_pixels(model, env.render_state(env.sample_state(np.random.default_rng(0))))  # warm-up
        pipeline = pipeline_steps_per_s(model, env, steps)
        spent = time_parts(model, env, steps)
    total = sum(spent.values())
    return {
        "env": env_name,
        "model": type(model).__name__ + ("" if checkpoint else " (untrained)"),
        "image_size": env.image_size,
        "device": device,
        "steps": steps,
        "pipeline_steps_per_s": pipeline,
        "loop_steps_per_s": steps / total,
        "ms_per_step": {part: 1000 * seconds / steps for part, seconds in spent.items()},
        "share": {part: seconds / total for part, seconds in spent.items()},
    }


@exit_on_user_error
def main(argv: list[str] | None = None) -> list[dict]:
    parser = OneLineArgumentParser(prog="python -m benchmarks.control", description=__doc__.split("\n\n")[0])
    parser.add_argument("--envs", nargs="+", default=["pointmass", "reacher2"], help="environments (no checkpoint)")
    parser.add_argument("--steps", type=int, default=300, help="control steps per measurement (default: 300)")
    parser.add_argument("--image-size", type=int, default=64, help="image side (no checkpoint; default: 64)")
    parser.add_argument("--checkpoint", type=Path, default=None, help="time this trained model (and its env)")
    parser.add_argument("--device", default="cpu", help="torch device of the model (default: cpu)")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2],
                        help="torch thread counts to measure each env with (default: 1 2)")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks", help="output directory")
    args = parser.parse_args(argv)
    if args.steps < 1 or args.image_size < 8:
        parser.error("--steps must be >= 1 and --image-size >= 8")
    writable_dir(args.out)
    started = time.perf_counter()
    names = [None] if args.checkpoint else args.envs
    rows = []
    for name in names:
        for threads in args.threads:
            with torch_threads(threads):
                rows.append({**benchmark(name, args.steps, args.image_size, args.device, args.checkpoint),
                             "torch_threads": threads})
            print(json.dumps({k: v for k, v in rows[-1].items() if k not in ("ms_per_step", "share")}), flush=True)
    minutes = (time.perf_counter() - started) / 60
    command = "python -m benchmarks.control " + " ".join(argv if argv is not None else __import__("sys").argv[1:])
    summary = {"measured": datetime.now(timezone.utc).isoformat(timespec="seconds"), "machine": machine(),
               "duration_min": minutes, "command": command.strip(), "rows": rows}
    write_results(args.out, "control", summary, table(summary))
    return rows


def table(summary: dict) -> list[str]:
    """The lines of ``control.md``, from ``summary`` alone."""
    return [
        f"Measured {summary['measured']} on {summary['machine']}, in {summary['duration_min']:.1f} min: "
        f"`{summary['command']}`.",
        "",
        *markdown_table(["env", "model", "image", "device", "threads", "pipeline steps/s", "plain loop steps/s",
                         *PARTS],
                        ([r["env"], r["model"], f"{r['image_size']}px", r["device"], r["torch_threads"],
                          f"{r['pipeline_steps_per_s']:.0f}", f"{r['loop_steps_per_s']:.0f}",
                          *(f"{r['ms_per_step'][p]:.2f} ms ({r['share'][p]:.0%})" for p in PARTS)]
                         for r in summary["rows"])),
    ]


if __name__ == "__main__":
    main()
