"""Learning from demonstrations in the learned latent space: recording them, identifying the goals
of a switching P controller, and executing them from pixels.

:mod:`demos.experts` (the scripted experts: the true-state oracle along via-points or a closed
curve), :mod:`demos.record` (demonstration datasets in the training data's format, the truth in a
sidecar for scoring, ``python -m demos.record``), :mod:`demos.segmentation` (the switching P law
fitted by dynamic programming over segments), :mod:`demos.goals` (identification, execution from
pixels and its scores, ``python -m demos.goals``), :mod:`demos.figures`, :mod:`demos.measure`
(the measured run behind ``results/demos/goals``).

Layer: above ``benchmarks`` and ``eval`` (it reads checkpoints through ``eval.common`` and
describes the machine with ``benchmarks.machine``), below ``experiments``.
"""

from demos.experts import CurveTracker, ViaPointExpert, curve_reference
from demos.segmentation import SwitchingFit, fit_switching_p

__all__ = ["CurveTracker", "SwitchingFit", "ViaPointExpert", "curve_reference", "fit_switching_p"]
