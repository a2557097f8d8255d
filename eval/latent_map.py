"""Latent map of a trained model: encode held-out states, draw them, score the map.

    python -m eval.latent_map CKPT --out DIR [--grid 20] [--max-states 4096] [--neighbours 10]
        [--kl-sequences 16] [--kl-steps 10] [--seed 0] [--device cpu] [--tensorboard RUN_DIR]
        [--data.env NAME] [--data.path DATASET]

States: the cell centres of a regular grid over the state box when ``grid**S ≤ max-states``,
else ``max-states`` uniform samples from ``--seed``; training states are continuous uniform
samples, so neither set holds a training state. Every state is rendered at rest and encoded,
x = E[q(x | I)].

With ``--data.path DATASET`` (needed where no simulator is known: a model trained on recordings
made without one) the frames and true states come from that dataset instead
(:func:`dataset_held_out`): ``max-states`` frames evenly spaced over its validation episodes if
the model was trained on it (the same split as training), else over all its episodes, and the
held-out sequences are its first episodes. Writes to DIR:

* ``latent_map.png``: pairwise panels of the true space (joint space, and end-effector space
  for arms), and of the latent means, all coloured by a smooth gradient over the true space;
* ``metrics.json``:
  ``correlation_matrix`` (D × S Pearson r), ``axis_matching`` (latent axis and sign per true
  axis, Hungarian method on |r|) with ``pearson`` (per-axis |r| under it) and ``pearson_mean``,
  ``r2`` / ``r2_per_axis`` (affine R² of the least-squares map latent → state),
  ``local_smoothness`` (k-nearest-neighbour overlap, see :func:`nvae.metrics.local_smoothness`),
  ``heldout_terms`` (every loss term, unweighted, on fresh random-action sequences of the action
  scheme the model was trained on, ``sequence_actions``: a transition fitted to uniform actions
  is not scored on the random walk's faster motion) and
  ``transition_prior_kl`` (the mean KL(q(x_{t+1}|I_{t+1}) ‖ p(x_{t+1}|x_t,u_t,…)) per step of
  those sequences; null for the VAE, whose prior is N(0, I)), ``latent_std``, counts and files;
  ``reconstruction_gain``: :func:`nvae.metrics.reconstruction_gain` of the held-out frames
  decoded from x = E[q(x | I)], against their mean frame, and ``prediction_gain``: the same for
  the one-step predictions of the fresh sequences (frame I_{t+1} decoded from the transition's
  prediction from t; null for models without one);
  ``posterior_correlation``: how much the posterior couples its latent axes on held-out frames,
  the mean |off-diagonal correlation| of Cov q(x | I) (:func:`posterior_correlation`: exact for
  the Gaussian posteriors, 0 for the diagonal one; from samples for a flow);
* ``reconstructions.png``: held-out frames above their decodings (and, where the model
  predicts, frames I_{t+1} of the fresh sequences above their one-step predictions);
* ``latents.npz``: the held-out ``states (N, S)`` and their latent means ``latents (N, D)``, for
  scores of parts of the state space (e.g. :func:`nvae.metrics.binned_scores`).
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict
from torch import nn

from data_gen.datamodule import validation_count
from data_gen.dataset import load_dataset
from data_gen.kinematics import end_effector_positions
from data_gen.mujoco_env import MujocoEnv
from data_gen.rendering import render_states
from eval.common import (
    HELDOUT_SEED,
    add_heldout_state_args,
    base_parser,
    heldout_episodes,
    load_for_cli,
    log_to_tensorboard,
    positive_int,
    require_env,
    save_figure,
    to_jsonable,
    training_actions,
    training_dataset,
    writable_dir,
    write_json,
)
from nvae.distributions import latent_covariance
from nvae.encoding import encode_frames
from nvae.errors import UserError, exit_on_user_error
from nvae.figures import image_rows_figure, latent_map_figure
from nvae.images import pixels_to_tensor, tensor_to_pixels
from nvae.metrics import (
    affine_r2,
    affine_r2_per_axis,
    correlation_matrix,
    latent_axis_order,
    local_smoothness,
    match_axes,
    mean_abs_correlation,
    reconstruction_gain,
    sample_columns,
)

POSTERIOR_FRAMES, POSTERIOR_SAMPLES = 256, 1024  # of posterior_correlation


def grid_states(low: np.ndarray, high: np.ndarray, grid: int) -> np.ndarray:
    """Cell centres of a regular grid over the state box: ``grid`` points per axis.

    s_k = low + (k + 1/2) (high - low) / grid, k = 0 .. grid-1, for every axis; the training
    data are continuous uniform samples, so these exact states are held out.

    Arguments:
        low: ``(S,)`` lower state limits.
        high: ``(S,)`` upper state limits.
        grid: points per axis.

    Returns:
        ``(grid**S, S)`` float32 states, axis 0 varying slowest.
    """
    axes = [lo + (np.arange(grid) + 0.5) * (hi - lo) / grid for lo, hi in zip(low, high)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes)).astype(np.float32)


def heldout_states(env: MujocoEnv, grid: int, max_states: int, seed: int = 0) -> tuple[np.ndarray, str]:
    """The grid of :func:`grid_states` if it has at most ``max_states`` points, else
    ``max_states`` uniform samples; returns ``(states (N, S), "grid" | "uniform")``.

    The samples are drawn from ``SeedSequence([HELDOUT_SEED, seed, 1])``, a stream that neither
    a dataset's episodes (``SeedSequence([dataset seed, i])``, :func:`data_gen.recording.episode_rng`)
    nor :func:`eval.common.heldout_episodes` (``SeedSequence([HELDOUT_SEED, i])``) draw from."""
    if grid ** len(env.state_names) <= max_states:
        return grid_states(env.state_low, env.state_high, grid), "grid"
    # the last word is not 0: SeedSequence([a, b, 0]) is SeedSequence([a, b]), held-out episode b's
    rng = np.random.default_rng(np.random.SeedSequence([HELDOUT_SEED, seed, 1]))
    return np.stack([env.sample_state(rng) for _ in range(max_states)]), "uniform"


@torch.no_grad()
def heldout_loss_terms(model: nn.Module, batch: dict[str, torch.Tensor], seed: int = 0) -> dict:
    """The model's unweighted loss terms on a batch of fresh random-action sequences (see
    :func:`eval.common.heldout_episodes`), and its transition-prior KL among them.

    For the NVAE the KL term is KL(q(x_{t+1} | I_{t+1}) ‖ p(x_{t+1} | x_t, u_t; v_t)) (Jaques et
    al. 2021, eq. 7), for the VRNN KL(q(x_t | I_t, h_{t-1}) ‖ p(x_t | h_{t-1}, u_{t-1})), for E2C
    its ``transition_kl``; each averaged over steps and sequences (nats per step; ``_mc`` keys are
    one-sample Monte-Carlo estimates). The VAE has no transition prior.

    Returns:
        ``{"heldout_terms": {name: value}, "transition_prior_kl": value or None,
        "transition_prior_kl_key": name or None}``.
    """
    batch = {key: value.to(model.device) for key, value in batch.items()}
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        terms = {name: float(value) for name, value in model.loss_terms(batch).items()}
    key = next((k for k in ("transition_kl", "transition_kl_mc") if k in terms), None)
    if key is None and (hasattr(model, "transition") or hasattr(model, "prior")):
        key = next((k for k in ("kl", "kl_mc") if k in terms), None)
    return {"heldout_terms": terms, "transition_prior_kl": None if key is None else terms[key],
            "transition_prior_kl_key": key}


@torch.no_grad()
def decoded_frames(model: nn.Module, latents: torch.Tensor, batch_size: int = 256) -> np.ndarray:
    """uint8 images ``(N, H, W, 3)`` decoded from latents ``(N, D)``: the means of p(I | x)."""
    return np.concatenate([tensor_to_pixels(model.decode(chunk.to(model.device))).cpu().numpy()
                           for chunk in latents.split(batch_size)])


def pixel_gain(decoded: np.ndarray, targets: np.ndarray) -> float:
    """:func:`nvae.metrics.reconstruction_gain` of uint8 images ``(N, H, W, 3)`` against the
    mean of the targets."""
    return reconstruction_gain(pixels_to_tensor(torch.as_tensor(decoded)), pixels_to_tensor(torch.as_tensor(targets)))


@torch.no_grad()
def heldout_predictions(model: nn.Module, batch: dict[str, torch.Tensor]) -> dict[str, np.ndarray] | None:
    """The model's one-step predictions of held-out sequences as uint8 frames ``(N, H, W, 3)``
    (``target``, ``prediction``, ``reconstruction``; see
    :meth:`models.base.LatentModel.one_step_predictions`), or None for models without them."""
    rows = model.one_step_predictions({key: value.to(model.device) for key, value in batch.items()})
    if rows is None:
        return None
    return {name: tensor_to_pixels(images.flatten(0, 1)).cpu().numpy() for name, images in rows.items()}


@torch.no_grad()
def posterior_correlation(model: nn.Module, pixels: np.ndarray, max_frames: int = POSTERIOR_FRAMES,
                          num_samples: int = POSTERIOR_SAMPLES, seed: int = 0, batch_size: int = 16) -> dict:
    """How much the posterior couples its latent axes on held-out frames: the mean over at most
    ``max_frames`` evenly spaced frames I of :func:`nvae.metrics.mean_abs_correlation` of
    Cov q(x | I) (:func:`nvae.distributions.latent_covariance`).

    The covariance is exact for the Gaussian posteriors (so the diagonal one scores 0); a flow's is
    estimated from ``num_samples`` samples per frame (seeded by ``seed``), and the sample
    correlations of a posterior that couples nothing still average about √(2 / (π K)), 0.025 for
    K = 1024: differences below that floor are noise.

    Arguments:
        model: trained model with ``encode`` and ``latent_dim``.
        pixels: uint8 ``(N, H, W, 3)`` held-out frames.

    Returns:
        ``{"posterior_correlation": value (None for a one-axis latent), "posterior_correlation_frames":
        frames used, "posterior_correlation_samples": K (None where exact)}``.
    """
    frames = pixels[sample_columns(len(pixels), max_frames)]
    if model.latent_dim < 2:
        return {"posterior_correlation": None, "posterior_correlation_frames": len(frames),
                "posterior_correlation_samples": None}
    values, samples = [], None
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        for start in range(0, len(frames), batch_size):
            q = model.encode(torch.as_tensor(frames[start:start + batch_size]).to(model.device))
            covariance, samples = latent_covariance(q, num_samples)
            values.append(mean_abs_correlation(covariance).cpu())
    return {"posterior_correlation": float(torch.cat(values).mean()), "posterior_correlation_frames": len(frames),
            "posterior_correlation_samples": samples}


@dataclass
class HeldOut:
    """What a latent map is drawn from: frames, their true states and the state box.

    Attributes:
        pixels: uint8 ``(N, H, W, 3)`` frames.
        states: ``(N, S)`` their true states.
        state_low, state_high: ``(S,)`` box of the states (colours and ranges of the figure).
        state_names: ``S`` axis names.
        sampling: how the frames were chosen (``"grid"``, ``"uniform"``, ``"dataset"``).
        grid: points per axis of a grid, else None.
        ee_pos: ``(N, 3 E)`` end-effector positions of the states, or None.
        sequences: a batch of sequences for the held-out loss terms and one-step predictions
            (``pixels (B, T+1, H, W, 3)``, ``state (B, T+1, S)``, ``action (B, T, A)``), or None.
        sequence_actions: the random action scheme of rendered ``sequences``; None for a
            dataset's own episodes or no sequences.
        source: where the frames come from, in words (recorded as ``source`` in the metrics).
    """

    pixels: np.ndarray
    states: np.ndarray
    state_low: np.ndarray
    state_high: np.ndarray
    state_names: list[str]
    sampling: str
    grid: int | None = None
    ee_pos: np.ndarray | None = None
    sequences: dict[str, torch.Tensor] | None = None
    source: str = "rendered states"
    sequence_actions: str | None = None


def rendered_held_out(env: MujocoEnv, grid: int = 20, max_states: int = 4096, kl_sequences: int = 16,
                      kl_steps: int = 10, seed: int = 0, actions: str = "random_walk") -> HeldOut:
    """Held-out states of the simulator (:func:`heldout_states`), each rendered at rest, and
    ``kl_sequences`` fresh sequences of ``kl_steps`` transitions of the random action scheme
    ``actions`` (``data_gen.policies``; none for 0)."""
    states, sampling = heldout_states(env, grid, max_states, seed)
    return HeldOut(pixels=render_states(env, states, progress="rendering held-out states"), states=states, state_low=env.state_low,
                   state_high=env.state_high, state_names=list(env.state_names), sampling=sampling,
                   grid=grid if sampling == "grid" else None, ee_pos=end_effector_positions(env, states),
                   sequences=heldout_episodes(env, kl_sequences, kl_steps, actions) if kl_sequences > 0 else None,
                   sequence_actions=actions if kl_sequences > 0 else None)


def dataset_held_out(episodes: TensorDict, meta: dict, max_states: int = 4096, kl_sequences: int = 16,
                     kl_steps: int = 10, source: str = "dataset frames") -> HeldOut:
    """Frames of recorded episodes with their true states: ``max_states`` frames evenly spaced over
    all of them (all if fewer), and the first ``kl_steps`` transitions of the first
    ``kl_sequences`` episodes as sequences (none for 0).

    Arguments:
        episodes: TensorDict, batch [N], laid out as in ``data_gen.dataset``.
        meta: the dataset's ``meta.json`` (state box and names).
        source: where the episodes come from, in words.
    """
    pixels, states = episodes["pixels"].flatten(0, 1), episodes["state"].flatten(0, 1)
    chosen = sample_columns(len(pixels), max_states)
    ee_pos = episodes["ee_pos"].flatten(0, 1)[chosen].numpy() if "ee_pos" in episodes.keys() else None
    sequences = None
    if kl_sequences > 0:
        steps = min(kl_steps, episodes["action"].shape[1])
        sequences = {"pixels": episodes["pixels"][:kl_sequences, :steps + 1], "state": episodes["state"][:kl_sequences, :steps + 1],
                     "action": episodes["action"][:kl_sequences, :steps]}
    return HeldOut(pixels=pixels[chosen].numpy(), states=states[chosen].numpy(), state_low=np.asarray(meta["state_low"]),
                   state_high=np.asarray(meta["state_high"]), state_names=list(meta["state_names"]), sampling="dataset",
                   ee_pos=ee_pos, sequences=sequences, source=source)


def run_latent_map(
    model: nn.Module,
    env: MujocoEnv | None,
    out_dir: Path,
    *,
    held_out: HeldOut | None = None,
    grid: int = 20,
    env_name: str | None = None,
    max_states: int = 4096,
    neighbours: int = 10,
    kl_sequences: int = 16,
    kl_steps: int = 10,
    seed: int = 0,
    actions: str = "random_walk",
    tensorboard: Path | None = None,
) -> dict:
    """Encode held-out frames, write ``latent_map.png`` and ``metrics.json`` (see the module doc).

    Arguments:
        model: trained model in eval mode (``encode``, ``latent_dim``, ``loss_terms``).
        env: environment the model was trained on, which renders the held-out states (see
            :func:`rendered_held_out`); None with ``held_out``.
        out_dir: output directory, created if missing.
        held_out: the frames to map instead (e.g. a dataset's, :func:`dataset_held_out`); then
            ``grid``, ``max_states``, ``kl_sequences`` and ``kl_steps`` are unused.
        grid: states per axis of the grid.
        env_name: name recorded in the JSON (default: the env's class name, or None).
        max_states: largest grid; above it, this many uniform samples instead.
        neighbours: k of the local-smoothness score.
        kl_sequences: fresh sequences for the held-out loss terms (0: skip them).
        kl_steps: transitions per sequence (≥ 2: the NVAE needs x_{t-1}, x_t, x_{t+1}).
        actions: random action scheme of those sequences (``data_gen.policies``): the one the
            model was trained on, which its checkpoint's ``data`` hyper-parameters hold.
        seed: seed of the uniform states and of the loss terms' samples.
        tensorboard: TensorBoard log directory to add the figure and numbers to, or None.

    Returns:
        The metrics written to ``metrics.json``, as plain Python (lists, floats).
    """
    writable_dir(out_dir)
    if held_out is None:
        held_out = rendered_held_out(env, grid, max_states, kl_sequences, kl_steps, seed, actions)
        env_name = env_name or type(env).__name__
    states, pixels = held_out.states, held_out.pixels
    latents = encode_frames(model, pixels, progress="encoding held-out states")
    decoded = decoded_frames(model, latents)
    states_t = latents.new_tensor(states)
    corr = correlation_matrix(latents, states_t)
    match = match_axes(corr)
    metrics = {
        "env": env_name,
        "model": type(model).__name__,
        "sampling": held_out.sampling,
        "source": held_out.source,
        "grid": held_out.grid,
        "num_states": len(states),
        "state_names": held_out.state_names,
        "latent_dim": latents.shape[1],
        "pearson": match.abs_r,
        "pearson_mean": float(match.abs_r.mean()),
        "r2": affine_r2(latents, states_t),
        "r2_per_axis": affine_r2_per_axis(latents, states_t),
        "correlation_matrix": corr,
        "axis_matching": {"latent_axis_per_state_axis": match.perm, "signs": match.signs},
        "local_smoothness": local_smoothness(latents, states_t, min(neighbours, len(states) - 1)),
        "local_smoothness_k": min(neighbours, len(states) - 1),
        "latent_std": latents.std(0),
        "reconstruction_gain": pixel_gain(decoded, pixels),
        "prediction_gain": None,
        "sequence_actions": held_out.sequence_actions,
        **posterior_correlation(model, pixels, seed=seed),
    }
    if held_out.ee_pos is not None:
        ee_t = latents.new_tensor(held_out.ee_pos)
        metrics["ee_r2"] = affine_r2(latents, ee_t)
        metrics["ee_local_smoothness"] = local_smoothness(latents, ee_t, metrics["local_smoothness_k"])
    columns = sample_columns(len(states), 10)
    rows = {"held-out frame": pixels[columns], "decoded E[q(x|I)]": decoded[columns]}
    if held_out.sequences is not None:
        batch = held_out.sequences
        metrics.update(heldout_loss_terms(model, batch, seed))
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            predictions = heldout_predictions(model, batch)
        if predictions is not None:
            metrics["prediction_gain"] = pixel_gain(predictions["prediction"], predictions["target"])
            steps = sample_columns(len(predictions["target"]), 10)
            rows.update({"frame I_{t+1}": predictions["target"][steps],
                         "predicted from t": predictions["prediction"][steps]})
    order = latent_axis_order(match, latents.shape[1])
    fig = latent_map_figure(states, latents.numpy(), held_out.state_low, held_out.state_high, held_out.state_names,
                            order, held_out.ee_pos)
    gains = f"reconstruction gain {metrics['reconstruction_gain']:.3f}" + (
        "" if metrics["prediction_gain"] is None else f", prediction gain {metrics['prediction_gain']:.3f}")
    reconstructions = image_rows_figure(rows, f"held-out frames and their decodings: {gains}")
    np.savez_compressed(out_dir / "latents.npz", states=states, latents=latents.numpy())
    metrics["files"] = {"figure": save_figure(fig, out_dir / "latent_map.png").name,
                        "reconstructions": save_figure(reconstructions, out_dir / "reconstructions.png").name,
                        "latents": "latents.npz"}
    metrics = to_jsonable(metrics)
    write_json(metrics, out_dir / "metrics.json")
    scalars = {"pearson_mean": metrics["pearson_mean"], "pearson_min": min(metrics["pearson"]),
               "affine_r2": metrics["r2"], "local_smoothness": metrics["local_smoothness"],
               "reconstruction_gain": metrics["reconstruction_gain"]}
    if metrics["prediction_gain"] is not None:
        scalars["prediction_gain"] = metrics["prediction_gain"]
    if metrics.get("transition_prior_kl") is not None:
        scalars["transition_prior_kl"] = metrics["transition_prior_kl"]
    log_to_tensorboard(tensorboard, "eval_latent_map", {"latent_map": fig, "reconstructions": reconstructions}, scalars)
    return metrics


def control_frame_pearson(latent_map_dir: Path, control: dict) -> list[float] | None:
    """Per-axis |r| (Hungarian-matched, as ``pearson``) of the held-out latent means of
    ``latent_map_dir/latents.npz`` read in the frame of P control's response mixing: the
    coordinates u = M (x / w), M ``(A, D)`` the mixing rows of ``control["axes"]["per_action"]``
    and w ``control["latent_width"]`` (:func:`controllers.axes.response_mixing`; no true state
    goes into M). Where the latent is a linear mix of the state axes, ``pearson`` falls and this
    one does not. None unless the control drove the actions through the response
    (``axes["mode"] == "response"``): every other mode is a signed permutation, whose |r| is
    ``pearson``'s."""
    axes = control.get("axes") or {}
    if axes.get("mode") != "response":
        return None
    with np.load(latent_map_dir / "latents.npz") as encoded:
        states, latents = torch.as_tensor(encoded["states"]), torch.as_tensor(encoded["latents"])
    mixing = torch.tensor([row["mixing"] for row in axes["per_action"]], dtype=torch.float64)
    width = torch.tensor(control["latent_width"], dtype=torch.float64)
    frame = (latents.double() / width) @ mixing.T
    return match_axes(correlation_matrix(frame, states.double())).abs_r.tolist()


def dataset_for_model(path: Path, model: nn.Module, data_hparams: dict) -> tuple[TensorDict, dict, str]:
    """The episodes of the dataset at ``path`` that a latent map of ``model`` may use as held out:
    its validation episodes if the model was trained on it (the DataModule's split), else all.

    Returns:
        ``(episodes, meta, description)``, e.g. ``"data/x, validation episodes 38..39"``.

    Raises:
        UserError: not a dataset (see :func:`data_gen.dataset.load_dataset`), or one whose image
        or action size differs from the model's.
    """
    episodes, meta = load_dataset(path)
    if meta["image_size"] != model.image_size or len(meta["action_names"]) != model.action_dim:
        raise UserError(f"the dataset {path} has {meta['image_size']} px images and {len(meta['action_names'])} "
                        f"actions, the model takes {model.image_size} px and {model.action_dim}")
    count = len(episodes)
    n_val = validation_count(data_hparams.get("val_fraction", 0.0), count)
    if path.resolve() == training_dataset(data_hparams).resolve() and 0 < n_val < count:
        return episodes[count - n_val:], meta, f"{path}, validation episodes {count - n_val}..{count - 1}"
    return episodes, meta, f"{path}, episodes 0..{count - 1}"


@exit_on_user_error
def main(argv: list[str] | None = None) -> dict:
    parser = base_parser("python -m eval.latent_map",
                         "Latent map, latent/true-state correlation, smoothness and held-out KL of a trained model.")
    add = parser.add_argument
    add_heldout_state_args(parser, grid=20, max_states=4096)
    add("--neighbours", type=positive_int, default=10, help="k of the local-smoothness score (default: 10)")
    add("--kl-sequences", type=int, default=16, help="fresh sequences for the held-out KL (0: skip; default: 16)")
    add("--kl-steps", type=positive_int, default=10, help="transitions per held-out sequence (default: 10)")
    add("--data.path", dest="data_path", type=Path, default=None, metavar="DATASET",
        help="map the frames and true states of this dataset instead of rendering states (its validation episodes "
             "if the model was trained on it); needed where the checkpoint names no simulator")
    args = parser.parse_args(argv)
    if args.kl_sequences < 0 or args.kl_steps < 2:
        parser.error("--kl-sequences must be >= 0 and --kl-steps >= 2")
    writable_dir(args.out)
    model, env, data_hparams = load_for_cli(args.checkpoint, args.device, args.env)
    held_out = None
    if args.data_path is not None:
        episodes, meta, source = dataset_for_model(args.data_path, model, data_hparams)
        held_out = dataset_held_out(episodes, meta, args.max_states, args.kl_sequences, args.kl_steps, source)
    else:
        require_env(env, "eval.latent_map", args.checkpoint, data_hparams,
                    alternative=", or --data.path DATASET to map a dataset's frames")
    metrics = run_latent_map(model, env, args.out, held_out=held_out, grid=args.grid, env_name=args.env or data_hparams["env"],
                             max_states=args.max_states, neighbours=args.neighbours, kl_sequences=args.kl_sequences,
                             kl_steps=args.kl_steps, seed=args.seed, actions=training_actions(data_hparams),
                             tensorboard=args.tensorboard)
    pearson = ", ".join(f"{name}={r:.3f}" for name, r in zip(metrics["state_names"], metrics["pearson"]))
    kl = metrics.get("transition_prior_kl")
    print(f"latent map of {metrics['num_states']} held-out states ({metrics['source']}): |r| {pearson}; affine R² {metrics['r2']:.3f}; "
          f"local smoothness {metrics['local_smoothness']:.3f}; reconstruction gain {metrics['reconstruction_gain']:.3f}"
          + ("" if metrics["prediction_gain"] is None else f", prediction gain {metrics['prediction_gain']:.3f}")
          + ("" if kl is None else f"; held-out transition KL {kl:.3g} nats/step"))
    print(f"wrote {', '.join(str(args.out / name) for name in metrics['files'].values())} and {args.out / 'metrics.json'}")
    return metrics


if __name__ == "__main__":
    main()
