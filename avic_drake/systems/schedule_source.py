"""Sources of a piecewise-constant Schedule of time: a LeafSystem, and a C++ one."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, Context, LeafSystem
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from avic_drake.bounds import MAX_RUN_TIME, MIN_SCHEDULE_SPACING
from avic_drake.schedule import TIME_TOLERANCE, Schedule, ScheduleError

#: Span after the last breakpoint of the PiecewisePolynomial a schedule becomes [s].
_HOLD_SPAN = 1e9


class ScheduleSource(LeafSystem):
    """Outputs ``schedule.value_at(t)``.

    .. pydrake_system::
        name: ScheduleSource
        output_ports:
        - value
    """

    def __init__(self, schedule: Schedule):
        super().__init__()
        self._schedule = schedule
        self.DeclareVectorOutputPort("value", 1, self._CalcValue, {self.time_ticket()})

    def _CalcValue(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, self._schedule.value_at(context.get_time()))


def schedule_trajectory(schedule: Schedule) -> PiecewisePolynomial:
    """The schedule as a zero-order-hold PiecewisePolynomial equal to ``value_at``.

    Breakpoints move ``TIME_TOLERANCE`` earlier, as ``Schedule.value_at`` counts times
    within it of a breakpoint as at it; the last value holds for ``_HOLD_SPAN`` more. A
    validated schedule's breakpoints (at most bounds.MAX_RUN_TIME, at least
    MIN_SCHEDULE_SPACING apart) stay in order through both; any other is a ScheduleError,
    not Drake's RuntimeError.
    """
    times = np.asarray(schedule.times, dtype=float) - TIME_TOLERANCE
    values = np.asarray(schedule.values, dtype=float)
    breaks = np.append(times, times[-1] + _HOLD_SPAN)
    if not (np.all(np.isfinite(breaks)) and np.all(np.diff(breaks) >= MIN_SCHEDULE_SPACING / 2)):
        raise ScheduleError(
            f"schedule times {schedule.times} must be finite, at most {MAX_RUN_TIME:g} s and "
            f"at least {MIN_SCHEDULE_SPACING:g} s apart (Schedule.validate)"
        )
    samples = np.append(values, values[-1]).reshape(1, -1)
    return PiecewisePolynomial.ZeroOrderHold(breaks, samples)


def MakeScheduleSource(schedule: Schedule) -> TrajectorySource:
    """A C++ TrajectorySource with the output ``Schedule.value_at(t)`` (cheaper per step)."""
    return TrajectorySource(schedule_trajectory(schedule))
