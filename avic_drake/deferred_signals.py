"""Hold the interrupting signals back while a block runs, then deliver them.

Two places must not be cut short: the import of pydrake's extension modules (pybind11 turns
a KeyboardInterrupt raised inside a module's initialisation into ``ImportError:
initialization failed``) and the swap of an output folder (two renames and the deletion of
the old folder). :func:`signals_deferred` replaces the Python-level handler of each of
:data:`GUARDED_SIGNALS` by one that only notes the signal; when the block ends it puts the
handlers back and raises the first noted signal again (``signal.raise_signal``), so it
lands as it would have: run_guarded's handler raises KeyboardInterrupt or Terminated,
Python's default SIGTERM ends the process.

A signal mask would not do: a signal sent to the process is delivered to any thread that
does not block it (numpy's BLAS threads, Drake's), and Python then runs its handler in the
main thread at once. Outside the main thread the block runs as it is; an ignored signal
(SIG_IGN, as under ``nohup``) stays ignored.
"""

import contextlib
import signal
import threading
from collections.abc import Iterator

#: The signals a command turns into an exception (SIGINT: KeyboardInterrupt, the others:
#: :class:`~avic_drake.errors.Terminated`) and that :func:`signals_deferred` holds back.
GUARDED_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """Note GUARDED_SIGNALS while the block runs; deliver the first one after it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []
    previous = {}
    for signum in GUARDED_SIGNALS:
        handler = signal.getsignal(signum)
        if handler is signal.SIG_IGN or handler is None:
            continue
        previous[signum] = handler
        signal.signal(signum, lambda number, frame: received.append(number))
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        if received:
            signal.raise_signal(received[0])
