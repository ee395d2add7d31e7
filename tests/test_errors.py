"""The error family, exit codes, run-cost bounds and the Ctrl-C/divergence guard."""

import io
import math

import pytest

from avic_drake import bounds
from avic_drake.errors import (
    EXIT_BAD_INPUT,
    EXIT_DIVERGED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    ConfigError,
    DivergenceError,
    FolderBusyError,
    OutputFolderError,
    RunCostError,
    exit_code,
)
from avic_drake.run_guard import SimulationClock, interrupted_message, run_guarded


def test_every_config_error_is_a_value_error_and_exits_2():
    for cls in (ConfigError, OutputFolderError, FolderBusyError, RunCostError):
        assert issubclass(cls, ConfigError) and issubclass(cls, ValueError)
        assert exit_code(cls("x")) == EXIT_BAD_INPUT
    assert exit_code(DivergenceError("IC", 1.0, "measured_force", math.inf)) == EXIT_DIVERGED
    assert exit_code(KeyboardInterrupt()) == EXIT_INTERRUPTED
    with pytest.raises(TypeError, match="bug"):
        exit_code(ZeroDivisionError())


def test_divergence_error_names_controller_time_and_signal():
    e = DivergenceError("AVIC", 0.123456, "measured_force", 1e6, 500.0)
    assert (e.controller, e.time, e.signal, e.value, e.limit) == (
        "AVIC",
        0.123456,
        "measured_force",
        1e6,
        500.0,
    )
    assert str(e).startswith("AVIC: the run diverged at t = 0.1235 s: measured_force")
    assert "<= 500" in str(e)
    assert "not finite" in str(DivergenceError("IC", 2.0, "damping", math.nan))
    assert not issubclass(DivergenceError, ValueError)


@pytest.mark.parametrize(
    ("duration", "period", "match"),
    [
        (math.inf, 1e-3, "duration must be finite"),
        (1e9, 1e-3, r"1e\+12 control steps.*limit is 2e\+06"),
        (3.0, 1e-8, r"3e\+08 control steps"),
        (-1.0, 1e-3, "duration must be finite and > 0"),
        (1.0, 0.0, "control_period must be finite and > 0"),
    ],
)
def test_run_cost_refuses_runs_beyond_the_step_bound(duration, period, match):
    with pytest.raises(RunCostError, match=match):
        bounds.check_run_cost(duration, period)


def test_run_cost_estimate_of_an_accepted_run():
    largest = bounds.MAX_CONTROL_STEPS * 1e-3
    cost = bounds.check_run_cost(largest, 1e-3, controllers=2, plant="cell")
    assert cost.steps == pytest.approx(bounds.MAX_CONTROL_STEPS)
    assert cost.wall_time == pytest.approx(2 * bounds.MAX_CONTROL_STEPS * 1.6e-3)
    assert "about 107 min and 640 MB of log" in cost.describe()
    with pytest.raises(RunCostError):
        bounds.check_run_cost(largest * 1.001, 1e-3)
    assert "1.88 s" in bounds.estimate_run_cost(3.0, 1e-3, controllers=5).describe()


def test_delay_line_is_bounded_in_samples():
    assert bounds.check_delay_samples(0.0, 1e-3) == 0
    assert bounds.check_delay_samples(0.0104, 1e-3) == 10
    assert bounds.check_delay_samples(0.1, 1e-3) == bounds.MAX_DELAY_SAMPLES == 100
    with pytest.raises(RunCostError, match=r"sensor.delay = 0.102 s is 102 samples"):
        bounds.check_delay_samples(0.102, 1e-3)
    with pytest.raises(RunCostError, match=r"sensor.delay = 1e\+06 s is 1e\+09 samples"):
        bounds.check_delay_samples(1e6, 1e-3)
    with pytest.raises(RunCostError, match="sensor.delay"):
        bounds.check_delay_samples(math.inf, 1e-3)


@pytest.mark.parametrize("latency", [101, 10**9, -1])
def test_estimator_latency_is_bounded_like_the_delay_line(latency):
    """The estimator's position history (latency + 2 samples) is allocated at load: 1e9
    used to ask for 7.45 GiB (an OOM kill on a 24 GB machine), not an error."""
    from avic_drake.control.config import AdaptiveVariableImpedance
    from avic_drake.control.errors import ControllerConfigError
    from avic_drake.control.stiffness_estimator import StiffnessEstimatorParams

    config = AdaptiveVariableImpedance(estimator=StiffnessEstimatorParams(latency=latency))
    with pytest.raises(ControllerConfigError, match=rf"estimator.latency .* \[0, 100\].*{latency}"):
        config.validate()
    AdaptiveVariableImpedance(
        estimator=StiffnessEstimatorParams(latency=bounds.MAX_DELAY_SAMPLES)
    ).validate()


@pytest.mark.parametrize("lag_samples", [-1.0, math.inf, math.nan])
def test_estimator_lag_samples_is_a_finite_number_of_samples(lag_samples):
    """``estimator.lag_samples`` (the jump wait's lag, iteration 11) sets a wait of 5 τ / T
    samples: a negative, infinite or NaN value is an error naming the field."""
    from avic_drake.control.config import AdaptiveVariableImpedance
    from avic_drake.control.errors import ControllerConfigError
    from avic_drake.control.stiffness_estimator import StiffnessEstimatorParams

    config = AdaptiveVariableImpedance(estimator=StiffnessEstimatorParams(lag_samples=lag_samples))
    with pytest.raises(ControllerConfigError, match=r"estimator.lag_samples must be a finite"):
        config.validate()


class _FakeContext:
    def __init__(self, time):
        self._time = time

    def get_time(self):
        return self._time


class _FakeSimulator:
    def __init__(self, time):
        self._context = _FakeContext(time)

    def get_context(self):
        return self._context


def test_run_guarded_ends_each_way_with_one_line_and_its_code():
    clock = SimulationClock()
    assert clock.time == 0.0

    def interrupted():
        clock.attach(_FakeSimulator(1.2345), "AVIC")
        raise KeyboardInterrupt

    def bad():
        raise ConfigError("duration must be finite and > 0 [s], got inf\nsecond line")

    def diverged():
        raise DivergenceError("IC", 0.5, "measured_force", math.nan)

    for body, code, text in (
        (
            interrupted,
            EXIT_INTERRUPTED,
            "avic-drake: interrupted at t = 1.234 s (AVIC), nothing written",
        ),
        (
            bad,
            EXIT_BAD_INPUT,
            "avic-drake: error: duration must be finite and > 0 [s], got inf; second line",
        ),
        (diverged, EXIT_DIVERGED, "avic-drake: diverged: IC: the run diverged at t = 0.5000 s"),
        (lambda: None, EXIT_OK, ""),
    ):
        stream = io.StringIO()
        assert run_guarded(body, clock=clock, stream=stream) == code
        out = stream.getvalue()
        assert out.startswith(text)
        assert out.count("\n") == (1 if text else 0)


def test_a_bug_is_not_swallowed():
    def bug():
        raise ZeroDivisionError

    with pytest.raises(ZeroDivisionError):
        run_guarded(bug, stream=io.StringIO())


def test_interrupted_message_without_a_run():
    assert interrupted_message(None) == "interrupted at t = 0.000 s, nothing written"


def test_an_interrupt_that_surfaces_as_another_exception_is_reported_as_the_interrupt():
    """Inside a pybind call a Ctrl-C can come out as a TypeError (seen 1.5 s into a run);
    run_guarded notes the signal, so that run ends as interrupted, exit 130, one line."""
    import os
    import signal

    def interrupted_bug():
        try:
            os.kill(os.getpid(), signal.SIGINT)
        except KeyboardInterrupt:
            raise TypeError("set_value(): incompatible function arguments") from None

    stream = io.StringIO()
    assert run_guarded(interrupted_bug, stream=stream) == 130
    assert stream.getvalue().strip() == "avic-drake: interrupted at t = 0.000 s, nothing written"
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
