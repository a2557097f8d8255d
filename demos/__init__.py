"""Learning from demonstrations in the learned latent space: recording them, identifying the goals
of a switching P controller, fitting movement primitives, and executing both from pixels.

:mod:`demos.experts` (the scripted experts: the true-state oracle along via-points or a closed
curve), :mod:`demos.record` (demonstration datasets in the training data's format, the truth in a
sidecar for scoring, ``python -m demos.record``), :mod:`demos.segmentation` (the switching P law
fitted by dynamic programming over segments), :mod:`demos.goals` (identification, execution from
pixels and its scores, ``python -m demos.goals``), :mod:`demos.dmp` (discrete and rhythmic DMPs,
batched over latent axes), :mod:`demos.primitives` (DMPs of latent trajectories changed and
executed from pixels, ``python -m demos.primitives``), :mod:`demos.figures`, :mod:`demos.measure`
and :mod:`demos.measure_primitives` (the measured runs behind ``results/demos/``);
:mod:`demos.cli` holds what the three CLIs share (the checkpoint and the demonstrations it can read).

Layer: above ``benchmarks`` and ``eval`` (it reads checkpoints through ``eval.common`` and
describes the machine with ``benchmarks.machine``), below ``experiments``.
"""

from demos.dmp import DiscreteDMP, RhythmicDMP, estimate_period, fit_discrete_dmp, fit_rhythmic_dmp, normalised_mse
from demos.experts import CurveTracker, ViaPointExpert, curve_reference
from demos.segmentation import SwitchingFit, fit_switching_p

__all__ = ["CurveTracker", "DiscreteDMP", "RhythmicDMP", "SwitchingFit", "ViaPointExpert", "curve_reference",
           "estimate_period", "fit_discrete_dmp", "fit_rhythmic_dmp", "fit_switching_p", "normalised_mse"]
