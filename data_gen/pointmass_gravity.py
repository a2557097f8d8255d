"""The point mass under a weak gravity along the image's y axis (the study's "latent gravity").

Same model, camera, limits and dt = 0.5 s as ``pointmass`` (``pointmass.xml``), with the
gravity vector replaced by g = (0, -0.1, 0) m/s^2 after loading: it pulls the ball towards
the bottom of the image (the camera has y up). Weight m g = 0.1 kg x 0.1 m/s^2 = 0.01 N
against a motor gear of 0.1 N, so u = 1 still moves the ball either way along y; with the
damping of 1 N s/m the ball left alone sinks at 1 cm/s, 5 mm per step, and a P controller
leaves a steady-state error that an integral term removes.
"""

import numpy as np
import torch

from data_gen.pointmass import PointMassEnv

GRAVITY = (0.0, -0.1, 0.0)  # m/s^2, world frame: -y is down in the image


class PointMassGravityEnv(PointMassEnv):
    """Point mass on slide joints x, y (limits +-0.3 m) with gravity -0.1 m/s^2 along y.

    Arguments:
        image_size: side of the square image in pixels.
        frame_skip: physics steps of 0.02 s per action; 25 gives dt = 0.5 s.
        seed: seed of the initial-state generator.
        device: torch device of the returned tensors.
    """

    def __init__(
        self,
        *,
        image_size: int = 64,
        frame_skip: int | None = None,
        seed: int | None = None,
        device: str | torch.device = "cpu",
    ) -> None:
        super().__init__(image_size=image_size, frame_skip=frame_skip, seed=seed,
                         device=device)
        self._model.opt.gravity[:] = np.array(GRAVITY)
