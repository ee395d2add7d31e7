"""Piecewise-constant schedules (k_e(t), f_d(t)) as plain data."""

import bisect
import dataclasses

from avic_drake.bounds import MAX_RUN_TIME, MAX_SCHEDULE_POINTS, MIN_SCHEDULE_SPACING
from avic_drake.errors import ConfigError
from avic_drake.validation import Rule, check_finite

#: Times within this of a breakpoint count as at it (float event times).
TIME_TOLERANCE = 1e-9


#: A breakpoint's rule: within the longest run (avic_drake.bounds.MAX_RUN_TIME).
_TIME = Rule(lo=0.0, hi=MAX_RUN_TIME, unit="s", why="the longest run; avic_drake.bounds")


class ScheduleError(ConfigError):
    """A schedule breaks a rule; the message names the field."""


@dataclasses.dataclass(kw_only=True)
class Schedule:
    """A piecewise-constant signal: ``values[i]`` holds from ``times[i]`` on."""

    # Breakpoints [s]: the first one 0, each at least MIN_SCHEDULE_SPACING (1e-6 s) after the
    # one before, none after MAX_RUN_TIME (2e4 s, the longest run; avic_drake.bounds); at
    # most MAX_SCHEDULE_POINTS (1000) of them.
    times: list[float] = dataclasses.field(default_factory=lambda: [0.0])
    # The value from each breakpoint on (unit of the signal); one per time.
    values: list[float] = dataclasses.field(default_factory=lambda: [0.0])

    def validate(
        self,
        name: str,
        *,
        minimum: float | None = None,
        strict: bool = False,
        maximum: float | None = None,
        unit: str = "",
        why: str = "",
    ) -> None:
        """Raise ScheduleError naming ``name`` if the schedule is malformed or out of range
        (every value above ``minimum``, or at it unless ``strict``, and at most ``maximum``)."""
        if len(self.times) == 0 or len(self.times) != len(self.values):
            raise ScheduleError(
                f"{name}: times and values must be non-empty and of equal length "
                f"(got {len(self.times)} times, {len(self.values)} values)"
            )
        if len(self.times) > MAX_SCHEDULE_POINTS:
            raise ScheduleError(
                f"{name}: at most {MAX_SCHEDULE_POINTS} breakpoints (each is a segment of the "
                f"metrics and a value the load check analyses; avic_drake.bounds), got "
                f"{len(self.times)}"
            )
        if self.times[0] != 0:
            raise ScheduleError(f"{name}.times must start at 0, got {self.times[0]}")
        for earlier, later in zip(self.times, self.times[1:], strict=False):
            if not later > earlier:
                raise ScheduleError(f"{name}.times must be strictly increasing, got {self.times}")
        for index, time in enumerate(self.times):
            _TIME.check(time, f"{name}.times[{index}]", error=ScheduleError)
        for index, (earlier, later) in enumerate(zip(self.times, self.times[1:], strict=False)):
            if not later - earlier >= MIN_SCHEDULE_SPACING * (1.0 - 1e-9):
                raise ScheduleError(
                    f"{name}.times[{index + 1}] must be at least {MIN_SCHEDULE_SPACING:g} s after "
                    f"times[{index}] = {earlier!r} (breakpoints of a sampled schedule), "
                    f"got {later!r}"
                )
        for index, value in enumerate(self.values):
            check_finite(value, f"{name}.values[{index}]", error=ScheduleError)
            if minimum is not None and (value <= minimum if strict else value < minimum):
                rule = ">" if strict else ">="
                raise ScheduleError(f"{name}.values must be {rule} {minimum}, got {value}")
            if maximum is not None and not value <= maximum:
                raise ScheduleError(
                    f"{name}.values[{index}] must be <= {maximum:g}{f' [{unit}]' if unit else ''}"
                    f"{f' ({why})' if why else ''}, got {value!r}"
                )

    def value_at(self, time: float) -> float:
        """The value in force at ``time`` (right-continuous)."""
        index = bisect.bisect_right(self.times, time + TIME_TOLERANCE) - 1
        return self.values[max(index, 0)]

    @classmethod
    def constant(cls, value: float) -> "Schedule":
        return cls(times=[0.0], values=[value])
