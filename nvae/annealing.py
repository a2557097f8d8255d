"""Schedules for loss weights."""

from dataclasses import dataclass


@dataclass(frozen=True)
class LinearSchedule:
    """Weight ``start`` until ``begin_step``, then linear to ``end`` at ``end_step``, then ``end``.

    The NVAE paper anneals the KL weight β from 0.001 to 1 between epochs 30 and 60 of 300
    (Jaques et al. 2021, App. B); here the position is the optimiser step, so that a resumed run
    continues the schedule where it stopped.
    """

    start: float = 1e-3
    end: float = 1.0
    begin_step: int = 0
    end_step: int = 1

    def __post_init__(self) -> None:
        if self.end_step < self.begin_step:
            raise ValueError(f"end_step ({self.end_step}) precedes begin_step ({self.begin_step})")

    def __call__(self, step: int) -> float:
        if step <= self.begin_step:
            return self.start
        if step >= self.end_step:
            return self.end
        fraction = (step - self.begin_step) / (self.end_step - self.begin_step)
        return self.start + fraction * (self.end - self.start)
