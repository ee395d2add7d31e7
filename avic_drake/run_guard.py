"""How a command-line run ends: one line and an exit code for each way it can stop.

- bad input (any :class:`~avic_drake.errors.ConfigError`): ``avic-drake: error: ...``, exit 2;
- a diverged run (:class:`~avic_drake.errors.DivergenceError`): ``avic-drake: diverged: ...``,
  exit 3;
- Ctrl-C (KeyboardInterrupt): ``avic-drake: interrupted at t = 1.234 s (AVIC), nothing
  written``, exit 130.

The simulated time comes from a :class:`SimulationClock` that the run loop attaches each
simulator to (``clock.attach(simulator, controller)``), so it is read from the simulator's
context at the moment of the interrupt: Drake's ``AdvanceTo`` returns control to Python
in every Python system's callback, where the KeyboardInterrupt is raised, and the
context keeps the time of the last completed step.

While pydrake's extension modules are imported, Ctrl-C is held back
(:func:`interrupts_deferred`) and raised when the imports are done: pybind11 would turn a
KeyboardInterrupt raised inside a module's initialisation into ``ImportError:
initialization failed``, beside a ``Could not initialize pydrake`` log line.
"""

import contextlib
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from typing import TextIO

from avic_drake.errors import (
    EXIT_BAD_INPUT,
    EXIT_DIVERGED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    ConfigError,
    DivergenceError,
)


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


def interrupted_message(clock: SimulationClock | None) -> str:
    """``interrupted at t = ... s (controller), nothing written``."""
    time = clock.time if clock is not None else 0.0
    who = f" ({clock.controller})" if clock is not None and clock.controller else ""
    return f"interrupted at t = {time:.3f} s{who}, nothing written"


@contextlib.contextmanager
def interrupts_deferred() -> Iterator[None]:
    """Hold SIGINT back while the block runs, then raise KeyboardInterrupt if one came.

    A Python-level handler that only notes the signal (a signal mask would not do: numpy's
    BLAS threads would take the signal). Outside the main thread, or when SIGINT has a
    handler other than Python's default or run_guarded's, the block runs as it is.
    """
    main = threading.current_thread() is threading.main_thread()
    current = signal.getsignal(signal.SIGINT) if main else None
    if not main or not _interrupts_ours(current):
        yield
        return
    received: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, frame: received.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, current)
    if received:
        raise KeyboardInterrupt


def _interrupts_ours(handler: object) -> bool:
    """Python's default SIGINT handler, or run_guarded's (which only also notes it)."""
    return handler is signal.default_int_handler or getattr(handler, "_avic_guard", False)


def run_guarded(
    body: Callable[[], object],
    *,
    clock: SimulationClock | None = None,
    stream: TextIO | None = None,
    program: str = "avic-drake",
) -> int:
    """Call ``body``; return the exit code, printing one line for each way it can fail."""
    stream = sys.stderr if stream is None else stream
    # Ctrl-C raises KeyboardInterrupt as usual, and is also noted: inside a pybind call the
    # interrupt can surface as another exception (a TypeError from set_value seen 1.5 s
    # into a run), which is then reported as the interrupt it was.
    received: list[int] = []

    def note_interrupt(signum, frame):
        received.append(signum)
        raise KeyboardInterrupt

    note_interrupt._avic_guard = True  # type: ignore[attr-defined]
    main = threading.current_thread() is threading.main_thread()
    previous = signal.getsignal(signal.SIGINT) if main else None
    guard = main and previous is signal.default_int_handler
    if guard:
        signal.signal(signal.SIGINT, note_interrupt)
    try:
        body()
    except KeyboardInterrupt:
        print(f"{program}: {interrupted_message(clock)}", file=stream)
        return EXIT_INTERRUPTED
    except DivergenceError as e:
        print(f"{program}: diverged: {e}; nothing written", file=stream)
        return EXIT_DIVERGED
    except ConfigError as e:
        print(f"{program}: error: {_one_line(str(e))}", file=stream)
        return EXIT_BAD_INPUT
    except Exception:
        if received:
            print(f"{program}: {interrupted_message(clock)}", file=stream)
            return EXIT_INTERRUPTED
        raise
    finally:
        if guard:
            signal.signal(signal.SIGINT, previous)
    return EXIT_OK


def _one_line(text: str) -> str:
    """The message on one line (a multi-line error is joined with '; ')."""
    return "; ".join(line.strip() for line in text.splitlines() if line.strip()) or "bad input"
