"""nvae.annealing: the linear β schedule."""

import pytest

from nvae.annealing import LinearSchedule


def test_linear_schedule():
    """β holds its start until begin_step, rises linearly to its end at end_step and stays there; an
    end before the beginning is refused."""
    schedule = LinearSchedule(start=0.001, end=1.0, begin_step=10, end_step=20)
    assert schedule(0) == 0.001 and schedule(10) == 0.001
    assert schedule(15) == pytest.approx(0.5005)
    assert schedule(20) == 1.0 and schedule(10_000) == 1.0
    with pytest.raises(ValueError):
        LinearSchedule(begin_step=5, end_step=1)
