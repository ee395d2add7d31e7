"""Logs named scalar signals of a diagram at the control rate, and reads them back."""

import dataclasses

import numpy as np
from pydrake.systems.framework import Context, DiagramBuilder, OutputPort
from pydrake.systems.primitives import Multiplexer, VectorLogSink

from avic_drake.errors import DivergenceError
from avic_drake.systems.watchdog import (
    LOG_CHECK_PERIODS,
    Watchdog,
    first_violation_in_log,
    log_envelope,
    raise_if_diverged,
)

#: Columns every run's CSV log has first, in this order (cells append their own after).
LOG_COLUMNS = (
    "time",
    "desired_force",
    "measured_force",
    "contact_force",
    "damping",
    "damping_force",
    "mode",
    "commanded_position",
    "surface_position",
)


@dataclasses.dataclass
class SignalLog:
    """Handle to one VectorLogSink and the names of its rows."""

    sink: VectorLogSink
    names: tuple[str, ...]
    # Checks the logged row every LOG_CHECK_PERIODS periods (None: unchecked).
    watchdog: Watchdog | None = None

    def read(self, root_context: Context) -> dict[str, np.ndarray]:
        """Columns ``time`` and every signal, from a simulated ``root_context``."""
        log = self.sink.FindLog(root_context)
        data = log.data()
        columns = {"time": log.sample_times().copy()}
        for row, name in enumerate(self.names):
            columns[name] = data[row].copy()
        return columns

    def check(self, root_context: Context, *, controller: str) -> None:
        """DivergenceError naming the first logged sample outside the watchdog's envelope
        (every sample is scanned, also those between its checks); nothing if unchecked."""
        if self.watchdog is None:
            return
        log = self.sink.FindLog(root_context)
        (envelope,) = self.watchdog.envelopes
        violation = first_violation_in_log(log.sample_times(), log.data(), envelope)
        if violation is not None:
            raise DivergenceError(
                controller, violation.time, violation.signal, violation.value, violation.limit
            )
        raise_if_diverged(root_context, self.watchdog, controller=controller)


def AddSignalLogger(
    builder: DiagramBuilder,
    signals: dict[str, OutputPort],
    *,
    period: float,
    force_scale: float | None = None,
) -> SignalLog:
    """Multiplexes the size-1 ``signals`` into one VectorLogSink publishing every ``period``.

    With ``force_scale`` [N] a Watchdog (avic_drake.systems.watchdog) checks the same
    row every LOG_CHECK_PERIODS periods against ``log_envelope``: every signal finite, forces
    within max(100 force_scale, 100 N) (``watchdog.force_envelope``), commanded positions
    within 10 m; it ends the run at the first
    failed check. ``SignalLog.watchdog`` is it; ``SignalLog.check`` then scans every logged
    sample and names the first violation.
    """
    names = tuple(signals)
    mux = builder.AddNamedSystem("signal_mux", Multiplexer([1] * len(names)))
    for index, name in enumerate(names):
        builder.Connect(signals[name], mux.get_input_port(index))
    sink = builder.AddNamedSystem("signal_log", VectorLogSink(len(names), period))
    builder.Connect(mux.get_output_port(), sink.get_input_port())
    watchdog = None
    if force_scale is not None:
        watchdog = builder.AddNamedSystem(
            "watchdog",
            Watchdog([log_envelope(names, force_scale)], period=LOG_CHECK_PERIODS * period),
        )
        builder.Connect(mux.get_output_port(), watchdog.get_input_port(0))
    return SignalLog(sink, names, watchdog)
