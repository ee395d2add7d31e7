"""Shared test helpers."""

import os

# As the command line does (avic_drake/cli.py): one BLAS thread per process, so the two
# test processes (pytest-xdist) and the commands they start do not oversubscribe the CPUs.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import signal  # noqa: E402

import pytest  # noqa: E402

from avic_drake.metrics import SegmentMetrics  # noqa: E402


def pytest_configure(config) -> None:
    """The default dispositions of the signals the command turns into exit codes. A suite
    started under ``nohup`` or as a background job of a non-interactive shell inherits
    SIGHUP and SIGINT ignored (SIG_IGN survives exec), and the command keeps an ignored
    signal ignored by design (``deferred_signals``): the signal tests and their child
    processes then saw exit 0. Runs in the main process and in every xdist worker."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    for signum in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(signum, signal.SIG_DFL)


@pytest.fixture
def make_segment():
    """Builds a SegmentMetrics with plausible values; keyword arguments override them."""

    def make(**changes) -> SegmentMetrics:
        values = dict(
            start=0.0,
            end=1.0,
            desired_force=5.0,
            initial_force=0.0,
            rise_time=0.1,
            settled=True,
            settling_time=0.2,
            overshoot=0.5,
            steady_state_error=0.01,
            iae=0.3,
        )
        return SegmentMetrics(**{**values, **changes})

    return make


@pytest.fixture
def no_runs(monkeypatch):
    """Fails the test if any run starts (Executor.map): bad input must be refused first."""
    from avic_drake import executor

    def refuse(self, tasks, *args, **kwargs):
        raise AssertionError(f"{len(list(tasks))} tasks ran: the input should have been refused")

    monkeypatch.setattr(executor.Executor, "map", refuse)
