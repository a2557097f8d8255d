"""The summary that ``train.py`` prints after ``fit``: evaluate the best checkpoint and say
where everything is."""

from pathlib import Path

import lightning as L

from eval.common import load_model_and_env, training_actions, validation_episodes, validation_episodes_if_any
from eval.control import agreement_text, run_control
from eval.latent_map import control_frame_pearson, dataset_held_out, run_latent_map
from models.resume import LAST_FILE


def report_run(trainer: L.Trainer, control_episodes: int = 50, control_horizon: int = 100,
               control_axes: str = "model", control_seed: int = 0) -> dict:
    """Evaluate the run's best checkpoint (latent map, and P control from pixels with the paper's
    Kp = 8 per latent width over ``control_episodes`` random start/goal pairs of
    ``control_horizon`` steps (drawn from ``control_seed``), on the latent axes ``control_axes``
    of :func:`controllers.axes.control_axes`; no oracle, run ``python -m eval.control`` for it) into
    ``<run>/eval`` and print a summary. A dataset that names no environment (``--data.path`` of
    recordings made without a simulator) gives the latent map of its validation episodes and no
    control.

    Returns:
        ``{"latent_map": metrics, "control": metrics}`` (control omitted for 0 episodes or no env).
    """
    last = Path(trainer.checkpoint_callback.dirpath) / LAST_FILE
    checkpoint = trainer.checkpoint_callback.best_model_path or str(last)
    run_dir = Path(trainer.log_dir)
    out_dir = run_dir / "eval"
    model, env, data_hparams = load_model_and_env(Path(checkpoint), device=str(trainer.strategy.root_device))
    held_out = None
    if env is None:
        datamodule = trainer.datamodule
        first, val = len(datamodule.train_episodes()), datamodule.val_episodes()
        held_out = dataset_held_out(val, datamodule.meta,
                                    source=f"{datamodule.path}, validation episodes {first}..{first + len(val) - 1}")
    results = {"latent_map": run_latent_map(model, env, out_dir / "latent_map", held_out=held_out,
                                            env_name=data_hparams["env"], actions=training_actions(data_hparams))}
    if control_episodes > 0 and env is not None:
        validation = (validation_episodes_if_any(env, data_hparams) if control_axes == "model"  # the action agreement
                      else validation_episodes(env, data_hparams))
        results["control"] = run_control(
            model, env, out_dir / "control", episodes=control_episodes, horizon=control_horizon,
            env_name=data_hparams["env"], oracle=False, axes=control_axes, validation=validation, seed=control_seed,
        )
    frames = trainer.global_step * trainer.world_size * data_hparams["batch_size"] * (data_hparams["seq_len"] + 1)
    lines = [
        "",
        f"run directory     {run_dir}",
        f"TensorBoard       tensorboard --logdir {run_dir.parent}",
        f"checkpoints       best {checkpoint}",
        f"                  last {last}",
        f"figures, metrics  {out_dir}",
        f"training images   {frames:,} frames encoded ({trainer.global_step} steps)",
        f"latent map        |pearson| {[round(r, 3) for r in results['latent_map']['pearson']]}, "
        f"affine R2 {results['latent_map']['r2']:.3f}, reconstruction gain "
        f"{results['latent_map']['reconstruction_gain']:.3f}",
    ]
    if env is None:
        lines.append("P control         none: the dataset names no environment to run (see docs/own_robot.md)")
    elif "control" in results:
        control = results["control"]
        lines.append(
            f"P control         success {control['success_rate']:.0%} of {control['episodes']} episodes "
            f"({control['axes']['mode']} axes), "
            f"final error median {control['final_error_median']:.4f} {env.state_unit}"
            + ("" if control.get("ee_final_error_median") is None
               else f" (end effector {control['ee_final_error_median'] * 1000:.1f} mm)")
        )
        frame = control_frame_pearson(out_dir / "latent_map", control)
        if frame is not None:
            lines.append(f"latent map        |pearson| in P control's frame {[round(r, 3) for r in frame]}")
        if "action_agreement" in control:
            lines.append(f"action axes       {agreement_text(control['action_agreement'])}")
    print("\n".join(lines), flush=True)
    return results
