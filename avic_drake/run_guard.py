"""How a command-line run ends: one line and an exit code for each way it can stop.

- bad input (any :class:`~avic_drake.errors.ConfigError`): ``avic-drake: error: ...``, exit 2;
- a diverged run (:class:`~avic_drake.errors.DivergenceError`): ``avic-drake: diverged: ...``,
  exit 3;
- Ctrl-C (KeyboardInterrupt): ``avic-drake: interrupted at t = 1.234 s (AVIC), nothing
  written``, exit 130;
- SIGTERM or SIGHUP (``kill``, a closed terminal, a batch system's time limit): raised as
  :class:`~avic_drake.errors.Terminated`, a KeyboardInterrupt, so the same clean-up runs
  (the staging folder is deleted, worker processes stop): ``avic-drake: terminated by
  SIGTERM at t = 1.234 s (AVIC), nothing written``, exit 128 + the signal (143, 129).
  Python's default would end the process at once and leave the staging folder behind.

An interrupt that lands after the output folder was committed
(:func:`~avic_drake.run_folder.written_folders`) says so instead of "nothing written".

The simulated time comes from a :class:`SimulationClock` that the run loop attaches each
simulator to (``clock.attach(simulator, controller)``), so it is read from the simulator's
context at the moment of the interrupt: Drake's ``AdvanceTo`` returns control to Python
in every Python system's callback, where the KeyboardInterrupt is raised, and the
context keeps the time of the last completed step.

While pydrake's extension modules are imported, these signals are held back
(:func:`~avic_drake.deferred_signals.signals_deferred`) and delivered when the
imports are done: pybind11 would turn a KeyboardInterrupt raised inside a module's
initialisation into ``ImportError: initialization failed``, beside a ``Could not
initialize pydrake`` log line.
"""

import signal
import sys
import threading
from collections.abc import Callable
from typing import TextIO

from avic_drake.deferred_signals import GUARDED_SIGNALS
from avic_drake.errors import (
    EXIT_BAD_INPUT,
    EXIT_DIVERGED,
    EXIT_OK,
    ConfigError,
    DivergenceError,
    Terminated,
    exit_code,
)
from avic_drake.run_folder import forget_written, written_folders


class SimulationClock:
    """The simulated time of the run in progress (0 before the first simulator is attached)."""

    def __init__(self) -> None:
        self._simulator = None
        self.controller: str | None = None

    def attach(self, simulator, controller: str | None = None) -> None:
        """The run loop calls this with each new Simulator before advancing it."""
        self._simulator = simulator
        self.controller = controller

    @property
    def time(self) -> float:
        if self._simulator is None:
            return 0.0
        return float(self._simulator.get_context().get_time())


def interrupted_message(
    clock: SimulationClock | None, error: KeyboardInterrupt | None = None
) -> str:
    """``interrupted at t = ... s (controller), nothing written`` (``terminated by SIGTERM``
    for a :class:`~avic_drake.errors.Terminated`; the folder when one was already written)."""
    time = clock.time if clock is not None else 0.0
    who = f" ({clock.controller})" if clock is not None and clock.controller else ""
    how = f"terminated by {error.name}" if isinstance(error, Terminated) else "interrupted"
    written = written_folders()
    if written:
        what = f"after {', '.join(str(p) for p in written)} was written whole"
    else:
        what = "nothing written"
    return f"{how} at t = {time:.3f} s{who}, {what}"


def _raise_for(signum: int) -> None:
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated(signum)


def _default_handler(signum: int) -> object:
    return signal.default_int_handler if signum == signal.SIGINT else signal.SIG_DFL


def run_guarded(
    body: Callable[[], object],
    *,
    clock: SimulationClock | None = None,
    stream: TextIO | None = None,
    program: str = "avic-drake",
) -> int:
    """Call ``body``; return the exit code, printing one line for each way it can fail."""
    stream = sys.stderr if stream is None else stream
    # A guarded signal raises its exception (KeyboardInterrupt, Terminated) and is also
    # noted: inside a pybind call the interrupt can surface as another exception (a
    # TypeError from set_value seen 1.5 s into a run), which is then reported as the
    # interrupt it was.
    received: list[int] = []

    def note_interrupt(signum, frame):
        received.append(signum)
        _raise_for(signum)

    previous = {}
    if threading.current_thread() is threading.main_thread():
        for signum in GUARDED_SIGNALS:
            current = signal.getsignal(signum)
            if current is _default_handler(signum):
                previous[signum] = current
                signal.signal(signum, note_interrupt)
    forget_written()
    try:
        body()
    except KeyboardInterrupt as e:
        print(f"{program}: {interrupted_message(clock, e)}", file=stream)
        return exit_code(e)
    except DivergenceError as e:
        print(f"{program}: diverged: {e}; nothing written", file=stream)
        return EXIT_DIVERGED
    except ConfigError as e:
        print(f"{program}: error: {_one_line(str(e))}", file=stream)
        return EXIT_BAD_INPUT
    except Exception:
        if received:
            error = KeyboardInterrupt() if received[0] == signal.SIGINT else Terminated(received[0])
            print(f"{program}: {interrupted_message(clock, error)}", file=stream)
            return exit_code(error)
        raise
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    return EXIT_OK


def _one_line(text: str) -> str:
    """The message on one line (a multi-line error is joined with '; ')."""
    return "; ".join(line.strip() for line in text.splitlines() if line.strip()) or "bad input"
