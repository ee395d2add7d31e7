"""PanelPush: a fault/test load on the panel, a constant world force at a panel frame."""

import dataclasses

from avic_drake.bounds import FORCE_WHY, MAX_FORCE, MAX_RUN_TIME
from avic_drake.cell.cutting import MillingConfigError
from avic_drake.validation import Rule, check_fields

#: A push's force component [N]: at most MAX_FORCE in magnitude (avic_drake.bounds).
_FORCE = Rule(lo=-MAX_FORCE, hi=MAX_FORCE, unit="N", why=FORCE_WHY)
#: Its start and duration [s]: within the longest run.
_TIME_WHY = "the longest run; avic_drake.bounds"


@dataclasses.dataclass(kw_only=True)
class PanelPush:
    """A test/fault load on the panel: a constant world force at a panel frame for a while."""

    # Start time [s]; >= 0.
    start: float = 0.0
    # Duration [s]; > 0.
    duration: float = 0.1
    # Force on the panel, world frame [N]; each component at most MAX_FORCE = 1e5 in magnitude.
    force: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Panel frame the force acts at (e.g. support_point_1).
    frame: str = "support_point_1"

    def validate(self, prefix: str = "panel_pushes") -> None:
        """Raise MillingConfigError naming the first bad field."""
        check_fields(
            self,
            prefix,
            {
                "start": Rule(lo=0.0, hi=MAX_RUN_TIME, unit="s", why=_TIME_WHY),
                "duration": Rule(lo=0.0, hi=MAX_RUN_TIME, lo_open=True, unit="s", why=_TIME_WHY),
            },
            error=MillingConfigError,
        )
        if not (isinstance(self.force, list) and len(self.force) == 3):
            raise MillingConfigError(f"{prefix}.force must be a 3-vector [N], got {self.force!r}")
        for index, value in enumerate(self.force):
            _FORCE.check(value, f"{prefix}.force[{index}]", error=MillingConfigError)

    def active(self, time: float) -> bool:
        """True while the push acts: start <= time < start + duration."""
        return self.start <= time < self.start + self.duration
