"""The watchdog: stops a run whose signals become non-finite or leave their envelope.

``Watchdog`` has one vector input port per watched signal (``measured_force``,
``commanded_position``, ...). At every control period it checks each: finite, and
``|value| <= limit``. The first violation is latched into its discrete state (time, signal,
element, value) and its update returns ``EventStatus.ReachedTermination``, so
``Simulator.AdvanceTo`` returns at once (a Failed status would make Drake throw a
RuntimeError whose text would have to be parsed). :func:`AdvanceWithWatchdog` turns a
latched violation into :class:`~avic_drake.errors.DivergenceError` naming the controller, the
time and the signal. The envelope is documented in :func:`default_envelopes`.

Cost: each check is one Python discrete update, a few µs, about a third of a reduced run
when made every control period. The log watchdog (``recording.AddSignalLogger``) therefore
checks every :data:`LOG_CHECK_PERIODS` control periods, and ``SignalLog.check`` then scans
every logged sample (:func:`first_violation_in_log`, one vectorised pass): a violation that
persists (a non-finite value stays non-finite, a divergence grows) stops the run within
LOG_CHECK_PERIODS periods (10 ms at 1 kHz), and the error names the first violating sample
exactly, as a check every period would. An excursion that returns into the envelope between
two checks does not stop the run early but still fails it, naming that sample.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, DiscreteValues, EventStatus, LeafSystem

from avic_drake.errors import DivergenceError

#: A force beyond this multiple of the run's force scale (the largest f_d, times the
#: largest step up of k_e: :func:`force_envelope`) is a divergence.
FORCE_ENVELOPE_FACTOR = 100.0
#: Floor of the force envelope [N] (f_d may be 0 for a whole run).
FORCE_ENVELOPE_FLOOR = 100.0
#: A commanded position beyond this magnitude is a divergence [m]: the cell's robots reach
#: about 1.8 m, and the reduced plant starts at 0 touching the surface.
POSITION_ENVELOPE = 10.0
#: The log watchdog checks the logged row every this many control periods (10 ms at 1 kHz).
LOG_CHECK_PERIODS = 10
#: Samples per block of :func:`first_violation_in_log` (bounds its temporary memory).
_SCAN_BLOCK = 65536


def force_envelope(force_scale: float) -> float:
    """|f| bound of a run [N]: max(100 x ``force_scale``, 100 N). The scale is the largest
    force a settled loop meets: the largest f_d (the cell's hold force), times the largest
    step up of k_e on the reduced plant (``ReducedEnvironment.force_scale``)."""
    return max(FORCE_ENVELOPE_FACTOR * force_scale, FORCE_ENVELOPE_FLOOR)


def log_envelope(names: Sequence[str], force_scale: float) -> Envelope:
    """The envelope of a multiplexed log row: forces (``*measured_force``, ``*contact_force``)
    within :func:`force_envelope`, ``*commanded_position`` within POSITION_ENVELOPE, every
    signal finite."""
    force = force_envelope(force_scale)

    def limit(name: str) -> float:
        if name.endswith(("measured_force", "contact_force")):
            return force
        if name.endswith("commanded_position"):
            return POSITION_ENVELOPE
        return math.inf

    return Envelope(
        "signals",
        size=len(names),
        element_names=tuple(names),
        element_limits=tuple(limit(n) for n in names),
    )


@dataclasses.dataclass(frozen=True)
class Envelope:
    """One watched signal: its input port name, size and bound on |value| (inf: finite only)."""

    signal: str
    size: int = 1
    limit: float = math.inf
    unit: str = ""
    # Optional per-element names and limits of a vector signal (a multiplexed log row).
    element_names: tuple[str, ...] = ()
    element_limits: tuple[float, ...] = ()

    def name_of(self, element: int) -> str:
        if self.element_names:
            return self.element_names[element]
        return self.signal if self.size == 1 else f"{self.signal}[{element}]"

    def limit_of(self, element: int) -> float:
        return self.element_limits[element] if self.element_limits else self.limit

    def limits(self) -> np.ndarray:
        """(size,) bound of each element with inf replaced by the largest float, so that
        ``abs(x) <= limits`` is False exactly for a non-finite or out-of-bound x."""
        bound = self.element_limits if self.element_limits else (self.limit,) * self.size
        return np.minimum(np.asarray(bound, dtype=float), np.finfo(float).max)


def default_envelopes(force_scale: float) -> list[Envelope]:
    """The envelope of a force-control run.

    - ``measured_force``, ``contact_force``: |f| <= max(100 force_scale, 100 N);
    - ``position_error`` (commanded minus reference position): |e_x| <= 10 m;
    - ``damping``: finite.
    """
    force = force_envelope(force_scale)
    return [
        Envelope("measured_force", limit=force, unit="N"),
        Envelope("contact_force", limit=force, unit="N"),
        Envelope("position_error", limit=POSITION_ENVELOPE, unit="m"),
        Envelope("damping", unit="N s/m"),
    ]


@dataclasses.dataclass(frozen=True)
class Violation:
    """The first check that failed: when, which signal (and element), its value, the limit."""

    time: float
    signal: str
    value: float
    limit: float


def first_violation_in_log(
    times: np.ndarray, data: np.ndarray, envelope: Envelope
) -> Violation | None:
    """The first logged sample (column of ``data``, shape (size, n)) that is non-finite or
    out of ``envelope``, scanning all samples in blocks; None if every sample is inside."""
    limits = envelope.limits()[:, None]
    for start in range(0, data.shape[1], _SCAN_BLOCK):
        block = data[:, start : start + _SCAN_BLOCK]
        with np.errstate(invalid="ignore"):
            bad = ~(np.abs(block) <= limits)
        columns = np.flatnonzero(bad.any(axis=0))
        if columns.size:
            column = int(columns[0])
            element = int(np.argmax(bad[:, column]))
            return Violation(
                time=float(times[start + column]),
                signal=envelope.name_of(element),
                value=float(block[element, column]),
                limit=envelope.limit_of(element),
            )
    return None


def first_violation(
    values: Sequence[np.ndarray], envelopes: Sequence[Envelope]
) -> tuple[int, int, float] | None:
    """(envelope index, element, value) of the first non-finite or out-of-bound value."""
    for index, (value, envelope) in enumerate(zip(values, envelopes, strict=True)):
        x = np.asarray(value, dtype=float).ravel()
        limit = np.asarray(envelope.element_limits) if envelope.element_limits else envelope.limit
        with np.errstate(invalid="ignore"):
            bad = ~np.isfinite(x) | (np.abs(x) > limit)
        if bad.any():
            element = int(np.argmax(bad))
            return index, element, float(x[element])
    return None


class Watchdog(LeafSystem):
    """Checks its inputs every ``period``; latches the first violation and ends the run.

    .. pydrake_system::
        name: Watchdog
        input_ports:
        - (one per Envelope, named by its signal)

    State: [tripped (0/1), time, envelope index, element, value].
    """

    def __init__(self, envelopes: Sequence[Envelope], *, period: float = 1e-3):
        super().__init__()
        if not envelopes:
            raise ValueError("Watchdog: at least one envelope is needed")
        if not (math.isfinite(period) and period > 0):
            raise ValueError(f"Watchdog: period must be finite and > 0 [s], got {period}")
        self._envelopes = list(envelopes)
        self._limits = [e.limits() for e in self._envelopes]
        self._inputs = [self.DeclareVectorInputPort(e.signal, e.size) for e in self._envelopes]
        self._state = self.DeclareDiscreteState(5)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=period, offset_sec=0.0, update=self._UpdateCheck
        )

    @property
    def envelopes(self) -> list[Envelope]:
        return list(self._envelopes)

    def _UpdateCheck(self, context: Context, discrete_state: DiscreteValues) -> EventStatus:
        state = context.get_discrete_state(self._state).value()
        if state[0]:
            return EventStatus.ReachedTermination(self, "diverged")
        values = [p.Eval(context) for p in self._inputs]
        # Fast path, one comparison per input: False for NaN, inf and |x| > limit alike.
        if all((np.abs(v) <= limit).all() for v, limit in zip(values, self._limits, strict=True)):
            return EventStatus.Succeeded()
        found = first_violation(values, self._envelopes)
        index, element, value = found
        discrete_state.set_value(
            self._state, np.array([1.0, context.get_time(), index, element, value])
        )
        return EventStatus.ReachedTermination(self, f"{self._envelopes[index].signal} diverged")

    def violation(self, context: Context) -> Violation | None:
        """The latched violation in this system's ``context``, if any."""
        tripped, time, index, element, value = context.get_discrete_state(self._state).value()
        if not tripped:
            return None
        envelope = self._envelopes[int(index)]
        return Violation(
            time=float(time),
            signal=envelope.name_of(int(element)),
            value=float(value),
            limit=envelope.limit_of(int(element)),
        )


def AdvanceWithWatchdog(
    simulator: Simulator, watchdog: Watchdog, end_time: float, *, controller: str
) -> None:
    """``simulator.AdvanceTo(end_time)``; DivergenceError if the watchdog stopped it."""
    simulator.AdvanceTo(end_time)
    raise_if_diverged(simulator.get_context(), watchdog, controller=controller)


def raise_if_diverged(root_context: Context, watchdog: Watchdog, *, controller: str) -> None:
    """DivergenceError if ``watchdog`` has latched a violation (``root_context``: the diagram's)."""
    violation = watchdog.violation(watchdog.GetMyContextFromRoot(root_context))
    if violation is not None:
        raise DivergenceError(
            controller, violation.time, violation.signal, violation.value, violation.limit
        )
