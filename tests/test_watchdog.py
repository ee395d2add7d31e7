"""The watchdog stops a run at the first non-finite or out-of-envelope value."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Integrator, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from avic_drake.control.config import AdaptiveVariableImpedance
from avic_drake.control.pi import PiParams
from avic_drake.control.switching import SwitchParams
from avic_drake.errors import DivergenceError
from avic_drake.plants.reduced import MakeReducedSimulation, ReducedEnvironment
from avic_drake.recording import AddSignalLogger
from avic_drake.systems.sensor import SensorParams
from avic_drake.systems.watchdog import (
    FORCE_ENVELOPE_FACTOR,
    LOG_CHECK_PERIODS,
    AdvanceWithWatchdog,
    Envelope,
    Watchdog,
    default_envelopes,
    first_violation,
    first_violation_in_log,
    log_envelope,
)


def _ramp_diagram(rates, envelopes, period=1e-3):
    """x(t) = rates * t into a Watchdog (first input) and a constant 1 (other inputs)."""
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(np.asarray(rates, dtype=float)))
    ramp = builder.AddSystem(Integrator(len(rates)))
    builder.Connect(source.get_output_port(), ramp.get_input_port())
    watchdog = builder.AddNamedSystem("watchdog", Watchdog(envelopes, period=period))
    builder.Connect(ramp.get_output_port(), watchdog.get_input_port(0))
    for index in range(1, len(envelopes)):
        one = builder.AddSystem(ConstantVectorSource(np.ones(envelopes[index].size)))
        builder.Connect(one.get_output_port(), watchdog.get_input_port(index))
    return builder.Build(), watchdog


def test_inputs_are_named_by_their_signals():
    watchdog = Watchdog(default_envelopes(5.0))
    names = [watchdog.get_input_port(i).get_name() for i in range(watchdog.num_input_ports())]
    assert names == ["measured_force", "contact_force", "position_error", "damping"]
    limits = {e.signal: e.limit for e in watchdog.envelopes}
    assert limits["measured_force"] == FORCE_ENVELOPE_FACTOR * 5.0 == 500.0
    assert default_envelopes(0.0)[0].limit == 100.0  # floor when f_d = 0


def test_a_run_that_leaves_its_envelope_stops_at_once():
    # force = 100 N/s * t leaves |f| <= 50 N just after t = 0.5 s.
    diagram, watchdog = _ramp_diagram([100.0], [Envelope("measured_force", limit=50.0)])
    simulator = Simulator(diagram)
    with pytest.raises(DivergenceError) as caught:
        AdvanceWithWatchdog(simulator, watchdog, 3.0, controller="AVIC")
    error = caught.value
    assert (error.controller, error.signal, error.limit) == ("AVIC", "measured_force", 50.0)
    assert error.time == pytest.approx(0.501, abs=1.5e-3)
    assert 50.0 < error.value <= 50.2
    # It stopped there: the simulator did not go on to 3 s.
    assert simulator.get_context().get_time() == pytest.approx(error.time, abs=1.5e-3)


def test_a_run_inside_its_envelope_is_untouched():
    diagram, watchdog = _ramp_diagram([1.0], [Envelope("measured_force", limit=50.0)])
    simulator = Simulator(diagram)
    AdvanceWithWatchdog(simulator, watchdog, 1.0, controller="IC")
    assert simulator.get_context().get_time() == 1.0
    assert watchdog.violation(watchdog.GetMyContextFromRoot(simulator.get_context())) is None


def test_a_non_finite_signal_is_caught_and_named_with_its_element():
    envelopes = [Envelope("state", size=2), Envelope("damping")]
    diagram, watchdog = _ramp_diagram([0.0, math.inf], envelopes)
    simulator = Simulator(diagram)
    with pytest.raises(
        DivergenceError,
        match=r"IC: the run diverged at t = 0.00\d+ s: "
        r"state\[1\] = (inf|nan) is not finite",
    ):
        AdvanceWithWatchdog(simulator, watchdog, 1.0, controller="IC")


def test_first_violation():
    envelopes = [Envelope("a", limit=1.0), Envelope("b", size=2)]
    assert first_violation([np.array([1.0]), np.array([0.0, 5.0])], envelopes) is None
    assert first_violation([np.array([1.5]), np.array([np.nan, 0])], envelopes) == (0, 0, 1.5)
    index, element, value = first_violation([np.array([0.0]), np.array([0, np.nan])], envelopes)
    assert (index, element) == (1, 1) and math.isnan(value)


def test_watchdog_arguments():
    with pytest.raises(ValueError, match="at least one"):
        Watchdog([])
    with pytest.raises(ValueError, match="period"):
        Watchdog([Envelope("a")], period=0.0)


def test_first_violation_in_log_names_the_first_bad_sample_across_blocks():
    envelope = log_envelope(("measured_force", "damping"), 1.0)  # |f| <= 100 N; damping finite
    n = 70_000  # more than one scan block
    times = np.arange(n) * 1e-3
    data = np.zeros((2, n))
    assert first_violation_in_log(times, data, envelope) is None
    data[1, 66_000] = np.nan  # in the second block
    data[0, 66_001] = 1e3
    found = first_violation_in_log(times, data, envelope)
    assert (found.signal, found.time, found.limit) == ("damping", times[66_000], math.inf)
    assert math.isnan(found.value)
    data[0, 12] = -100.5  # an earlier one, in the first block
    found = first_violation_in_log(times, data, envelope)
    assert (found.signal, found.time, found.value, found.limit) == (
        "measured_force",
        0.012,
        -100.5,
        100.0,
    )


def _logged(source, *, force_scale=1.0, period=1e-3):
    builder = DiagramBuilder()
    system = builder.AddSystem(source)
    log = AddSignalLogger(
        builder,
        {"measured_force": system.get_output_port()},
        period=period,
        force_scale=force_scale,
    )
    return builder.Build(), log


def test_the_log_watchdog_stops_within_its_check_period_and_names_the_first_sample():
    # f = 1000 N/s * t leaves |f| <= 100 N just after t = 0.1 s. The watchdog checks every
    # LOG_CHECK_PERIODS = 10 periods, so the run stops by t = 0.11 s; the log scan names
    # the first violating sample, t = 0.101 s, as a check every period would.
    builder = DiagramBuilder()
    rate = builder.AddSystem(ConstantVectorSource([1000.0]))
    ramp = builder.AddSystem(Integrator(1))
    builder.Connect(rate.get_output_port(), ramp.get_input_port())
    log = AddSignalLogger(
        builder, {"measured_force": ramp.get_output_port()}, period=1e-3, force_scale=1.0
    )
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(3.0)
    stopped = simulator.get_context().get_time()
    assert LOG_CHECK_PERIODS == 10
    assert 0.1 < stopped <= 0.1 + LOG_CHECK_PERIODS * 1e-3 + 1e-9
    with pytest.raises(DivergenceError) as caught:
        log.check(simulator.get_context(), controller="AVIC")
    error = caught.value
    assert (error.controller, error.signal, error.limit) == ("AVIC", "measured_force", 100.0)
    assert error.time == pytest.approx(0.101, abs=1e-9)


def test_an_excursion_between_two_checks_still_fails_the_run():
    # One logged sample (t = 53 ms) is out of the envelope; the checks at 50 and 60 ms see
    # nothing, the run goes on, and the scan of the log names that sample.
    pulse = PiecewisePolynomial.ZeroOrderHold([0.0, 0.0525, 0.0535, 1.0], [[0.0, 1e3, 0.0, 0.0]])
    diagram, log = _logged(TrajectorySource(pulse))
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.2)
    assert simulator.get_context().get_time() == 0.2
    with pytest.raises(DivergenceError, match=r"t = 0.0530 s: measured_force") as caught:
        log.check(simulator.get_context(), controller="IC")
    assert caught.value.value == 1e3
    # The same log without the pulse passes.
    quiet = PiecewisePolynomial.ZeroOrderHold([0.0, 1.0], [[1.0, 1.0]])
    diagram, log = _logged(TrajectorySource(quiet))
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.2)
    log.check(simulator.get_context(), controller="IC")


def test_a_diverging_reduced_run_stops_within_ten_periods_naming_its_first_sample():
    # PI held on (ε huge) with k_p = 1e5: the sampled loop blows up in a few ticks.
    controller = AdaptiveVariableImpedance(
        name="PI",
        schedule=False,
        pi=PiParams(kp=1e5, ki=0.0),
        switch=SwitchParams(threshold=1e9, min_dwell=0),
    )
    environment = ReducedEnvironment()
    simulation = MakeReducedSimulation(
        environment=environment, sensor=SensorParams(), controller=controller, period=1e-3
    )
    simulator = Simulator(simulation.diagram)
    context = simulator.get_mutable_context()
    simulation.SetInitialConditions(context, environment)
    simulator.AdvanceTo(1.0)
    stopped = context.get_time()
    with pytest.raises(DivergenceError) as caught:
        simulation.log.check(context, controller="PI")
    error = caught.value
    assert error.controller == "PI" and error.signal == "commanded_position"
    assert error.time <= stopped <= error.time + LOG_CHECK_PERIODS * 1e-3 + 1e-9
    assert stopped < 0.05
