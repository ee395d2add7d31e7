"""Issue 11 in the trimming cell: a cutting-force ripple larger than ε, and the AVIC that holds.

The parts of the design (README "A cutting force whose ripple is larger than ε"), each shown
here: the moving average on the force AVIC acts on (``force_filter_window``), the scheduled
PI integral held while the velocity clamp saturates, and the PI-mode damping floor
``robust.pi_damping_fraction``. The two slow tests run the cell (~38 s and ~20 s wall on
a shared 2-core machine): the heavy cut as it is, trimming_cell with shorter holds.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

import avic_drake.batch as batch_module
from avic_drake.batch import simulate_batch
from avic_drake.batch_inputs import BatchError, BatchRun
from avic_drake.control.config import AdaptiveVariableImpedance
from avic_drake.control.errors import ControllerConfigError
from avic_drake.control.gain_schedule import RobustDefaults
from avic_drake.control.impedance import ImpedanceParams
from avic_drake.control.pi import PiParams
from avic_drake.control.ripple_filter import (
    moving_average_controller,
    moving_average_gain,
    prefiltered,
)
from avic_drake.control.sampled_loop import impedance_controller
from avic_drake.control.sampled_stability import SampledStabilityError, check_controller
from avic_drake.control.stiffness_estimator import StiffnessEstimatorParams
from avic_drake.control.switching import SwitchParams
from avic_drake.errors import ConfigError
from avic_drake.plants.reduced import ReducedEnvironment
from avic_drake.scenario import Scenario, apply_overrides, load_scenario
from avic_drake.schedule import Schedule
from avic_drake.simulation import simulate_controller
from avic_drake.systems.ripple_filter import MovingAverageForceFilter
from avic_drake.systems.sensor import SensorParams

F_D = 15.0
#: The estimator of trimming_cell_heavy_cut's AVIC (iteration 3: no identified PI mode).
CELL_ESTIMATOR = StiffnessEstimatorParams(
    contact_force=0.05, max_decrease=0.2, identified_tolerance=0.0, level_window=0.0
)
# The paper's threshold ε, which trimming_cell's AVIC runs with.
PAPER_EPSILON = 0.8


def _cell_avic() -> AdaptiveVariableImpedance:
    """The AVIC of trimming_cell_heavy_cut.yaml (robust schedule + the cell's two fields),
    its automatic force filter resolved by the cell: 20 samples at the cut's 50 Hz."""
    _, scenario = load_scenario("trimming_cell_heavy_cut")
    (avic,) = [c for c in scenario.controllers if c.name == "AVIC"]
    assert avic.force_filter_window == 0
    avic = scenario.environment.resolve_controller(avic)
    assert avic.schedule and avic.force_filter_window == 20
    assert avic.robust.pi_damping_fraction == 1.0
    assert avic.robust.position_lag == 0.01 and avic.damp_reference_velocity
    assert avic.robust.integral_ratio == 0.0
    assert avic.estimator == CELL_ESTIMATOR
    return avic


# ----------------------------------------------------------------------------- the filter


def test_moving_average_removes_the_tooth_passing_ripple_of_both_cuts() -> None:
    """W = 20 at 1 kHz: |H| = 0 at every multiple of 50 Hz (the heavy cut's 50 Hz, the
    default cut's 400 Hz), 1 at DC; the LeafSystem returns the mean exactly after W samples."""
    assert moving_average_gain(20, 1e-3, 0.0) == pytest.approx(1.0)
    for f in (50.0, 100.0, 150.0, 400.0):
        assert moving_average_gain(20, 1e-3, f) < 1e-12
    assert moving_average_gain(20, 1e-3, 25.0) > 0.5

    t = np.arange(200) * 1e-3
    signal = 15.0 + 0.9 * np.sin(2 * np.pi * 50 * t + 0.3) + 0.4 * np.sin(2 * np.pi * 400 * t)
    builder = DiagramBuilder()
    filt = builder.AddSystem(MovingAverageForceFilter(20, period=1e-3))
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    source = builder.AddSystem(
        TrajectorySource(PiecewisePolynomial.ZeroOrderHold(t, signal[None, :]))
    )
    builder.Connect(source.get_output_port(), filt.GetInputPort("measured_force"))
    sink = builder.AddSystem(VectorLogSink(1, publish_period=1e-3))
    builder.Connect(filt.GetOutputPort("filtered_force"), sink.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.15)
    out = sink.FindLog(simulator.get_context()).data()[0]
    assert np.ptp(signal[20:150]) > 2.0
    assert np.max(np.abs(out[20:150] - 15.0)) < 1e-9
    with pytest.raises(ValueError, match="window"):
        MovingAverageForceFilter(0)


def test_prefiltered_loop_is_the_filter_then_the_controller() -> None:
    """The sampled check's series form equals running the moving average, then the
    controller, sample by sample."""
    rng = np.random.default_rng(1)
    controller = impedance_controller(1.0, 57.0, 1e-3)
    combined = prefiltered(controller, 7)
    filt = moving_average_controller(7)
    u = rng.normal(size=60)
    xf, xc, x = np.zeros(6), np.zeros(controller.A.shape[0]), np.zeros(combined.A.shape[0])
    for value in u:
        y_f = filt.C @ xf + filt.D * value
        expected = controller.C @ xc + controller.D * y_f
        assert combined.C @ x + combined.D * value == pytest.approx(expected, abs=1e-15)
        xf = filt.A @ xf + filt.B * value
        xc = controller.A @ xc + controller.B * y_f
        x = combined.A @ x + combined.B * value


def test_the_stability_check_sees_the_filter_delay() -> None:
    """The paper's PI mode on 5000 N/m passes at 1 kHz, but not behind a 20-sample
    average (9.5 ms more delay at its crossover (1 + k_p) k_e / b_d = 262 rad/s)."""
    paper = AdaptiveVariableImpedance(
        schedule=False,
        impedance=ImpedanceParams(damping=400.0),
        pi=PiParams(kp=20.0, ki=2.0),
        switch=SwitchParams(min_dwell=0),
    )
    check_controller(paper, stiffnesses=[5000.0])
    with pytest.raises(SampledStabilityError, match="PI mode unstable at k_e = 5000"):
        check_controller(dataclasses.replace(paper, force_filter_window=20), stiffnesses=[5000.0])
    # The cell's scheduled AVIC with the filter passes the cell's declared range.
    check_controller(_cell_avic(), stiffness_range=(200.0, 1e4))


def test_filter_window_sets_dead_time_latency_and_is_validated() -> None:
    avic = _cell_avic()
    plain = dataclasses.replace(avic, force_filter_window=1)
    assert avic.dead_time(1e-3) - plain.dead_time(1e-3) == pytest.approx(9.5e-3)
    assert avic.resolved_estimator(1e-3).latency - plain.resolved_estimator(1e-3).latency == 10
    for bad in (-1, 1001, 2.5, True):
        with pytest.raises(ControllerConfigError, match="AVIC.force_filter_window"):
            dataclasses.replace(avic, force_filter_window=bad).validate()
    with pytest.raises(BatchError, match="force_filter_window"):
        simulate_batch([BatchRun(controller=avic)], duration=0.01)


def test_robust_rules_and_estimator_load_from_yaml() -> None:
    """``robust:`` and ``estimator:`` fields are settable in a scenario (they were not: the
    modules' postponed annotations reached pydrake's YAML loader as strings)."""
    avic = yaml_load_typed(
        schema=AdaptiveVariableImpedance,
        data="robust: {pi_damping_fraction: 1.0, position_lag: 0.01}\n"
        "estimator: {stiffness_range: [100, 2000]}\ndamp_reference_velocity: true",
    )
    assert avic.robust.pi_damping_fraction == 1.0
    assert avic.robust.position_lag == 0.01 and avic.damp_reference_velocity
    assert avic.estimator.stiffness_range == [100.0, 2000.0]
    with pytest.raises(ControllerConfigError, match="robust.pi_damping_fraction"):
        RobustDefaults(pi_damping_fraction=-1.0).validate()


# ------------------------------------------------------ anti-windup and the PI damping floor


def _clamped_presses(cases: list[tuple[float, float]], *, anti_windup: bool = True) -> list:
    """Overshoot [N] of the robust AVIC pressing 15 N from touch behind a 50 mm/s clamp, a
    5 ms sensor delay and 5 ms lag (the cell's loop, reduced; batch engine = diagram), for
    each (k_e [N/m], robust.pi_damping_fraction) in ``cases``, with the PI integral
    (``integral_ratio`` 5; the default has none since iteration 8) whose wind-up is held."""
    runs = [
        BatchRun(
            controller=AdaptiveVariableImpedance(
                impedance=ImpedanceParams(damping=400.0, max_velocity=0.05),
                robust=RobustDefaults(pi_damping_fraction=fraction, integral_ratio=5.0),
                estimator=CELL_ESTIMATOR,
            ),
            environment=ReducedEnvironment(
                stiffness=Schedule.constant(stiffness), desired_force=Schedule.constant(F_D)
            ),
            sensor=SensorParams(delay=0.005, lag_time_constant=0.005),
        )
        for stiffness, fraction in cases
    ]
    saturated = batch_module.velocity_saturated
    if not anti_windup:
        batch_module.velocity_saturated = lambda v, e, limit: np.zeros(np.shape(e), dtype=bool)
    try:
        result = simulate_batch(runs, duration=2.5, columns=("contact_force",))
    finally:
        batch_module.velocity_saturated = saturated
    force = result.columns["contact_force"]
    assert np.all(np.abs(force[:, -200:].mean(axis=1) - F_D) < 0.01)
    return [float(v) for v in force.max(axis=1) - F_D]


def test_integral_held_while_the_velocity_clamp_saturates() -> None:
    """On 460 N/m (the cell's point 2) the clamped approach winds J up: overshoot
    0.81 N without the hold, 0.26 N with it (measured)."""
    (wound,) = _clamped_presses([(460.0, 0.0)], anti_windup=False)
    (held,) = _clamped_presses([(460.0, 0.0)])
    assert wound > 0.6 and held < 0.35


def test_pi_mode_keeping_the_user_damping_absorbs_the_approach_momentum() -> None:
    """b_PI >= b_d: overshoot 0.26 -> 0.09 N on 460 N/m and 0.73 -> 0.15 N on 2500 N/m
    (measured), the crossover ω_c unchanged."""
    soft_light, soft_heavy, stiff_light, stiff_heavy = _clamped_presses(
        [(460.0, 0.0), (460.0, 1.0), (2500.0, 0.0), (2500.0, 1.0)]
    )
    assert soft_heavy < 0.15 < 0.2 < soft_light
    assert stiff_heavy < 0.25 < 0.6 < stiff_light


def test_batch_equals_the_diagram_through_the_clamp_and_the_held_integral() -> None:
    """The batch engine holds J on the same samples as the diagram (1e-12 N)."""
    controller = AdaptiveVariableImpedance(
        impedance=ImpedanceParams(damping=400.0, max_velocity=0.05),
        robust=RobustDefaults(pi_damping_fraction=1.0, integral_ratio=5.0),
    )
    environment = ReducedEnvironment(
        stiffness=Schedule.constant(460.0), desired_force=Schedule.constant(F_D)
    )
    sensor = SensorParams(delay=0.005, lag_time_constant=0.005)
    batch = simulate_batch(
        [BatchRun(controller=controller, environment=environment, sensor=sensor)],
        duration=1.0,
        columns=("contact_force", "damping_force"),
    ).columns
    scenario = Scenario(duration=1.0, environment=environment, sensor=sensor)
    scenario.controllers = [controller]
    diagram = simulate_controller(scenario, controller).columns
    # The clamp saturates on the way in (0.65 s at 50 mm/s to 15 N on 460 N/m).
    assert np.max(np.abs(np.diff(diagram["commanded_position"][:600]))) == pytest.approx(5e-5)
    for name in ("contact_force", "damping_force"):
        assert np.max(np.abs(batch[name][0] - diagram[name])) < 1e-12


# ----------------------------------------------------------------------------- the cell


def _hold_numbers(run, hold, f_d: float = F_D) -> dict:
    """Per hold: the project's metrics, mode switches, ripple of the second half and the
    overshoot of the tooth-period mean force (the transient without the ripple)."""
    c = run.columns
    t, f, mode = c["time"], c["measured_force"], c["mode"]
    start, end = hold.segment.start, hold.segment.end
    window = (t >= start) & (t < end)
    half = (t >= 0.5 * (start + end)) & (t < end)
    mean_force = np.convolve(f, np.ones(20) / 20)[: len(f)]
    return {
        "overshoot": hold.overshoot,
        "mean_overshoot": max(float(mean_force[window].max()) - f_d, 0.0),
        "ss_percent": hold.steady_state_error_percent,
        "rms_percent": hold.rms_error_second_half_percent,
        "switches": int(np.count_nonzero(np.diff(mode[window]))),
        "ripple": float(np.abs(f[half] - f[half].mean()).max()),
        "ripple_pp": float(np.ptp(f[half])),
    }


def _run_cell(
    name: str,
    avic: AdaptiveVariableImpedance,
    holds: tuple[float, float],
    *,
    sets: tuple[str, ...] = (),
    f_d: float = F_D,
):
    """``name`` (with ``--set`` assignments ``sets``) with the given hold durations [s],
    stopped 0.3 s after the second hold (contact at point 1 at ~3.17 s, 3.33 s from leaving
    it to contact at point 2). Returns the per-hold numbers and the run."""
    _, scenario = load_scenario(name)
    scenario = apply_overrides(scenario, sets=list(sets))
    scenario.environment.visualization.record = False
    for visit, hold in zip(scenario.environment.support_elements[0].visits, holds, strict=True):
        visit.hold_duration = hold
    run = simulate_controller(scenario, avic, duration=3.17 + holds[0] + 3.33 + holds[1] + 0.3)
    assert [h.complete for h in run.holds] == [True, True]
    return [_hold_numbers(run, h, f_d) for h in run.holds], run


def _pad_lag(run, window: float = 0.1) -> float:
    """Time constant [s] of the one-pole fit x_p(k+1) - x_p(k) = α (x_c(k) - x_p(k)) of the
    pad to the commanded position over the first ``window`` of the first hold."""
    c = run.columns
    t, x_c, x_p = c["time"], c["commanded_position"], c["pad_position"]
    start = run.holds[0].segment.start
    inside = ((t >= start) & (t < start + window))[:-1]
    error, step = (x_c - x_p)[:-1][inside], np.diff(x_p)[inside]
    alpha = float(np.dot(step, error) / np.dot(error, error))
    return -float(t[1] - t[0]) / np.log(1.0 - alpha)


def _assert_acceptance(holds: list[dict], ic_overshoot: list[float], f_d: float = F_D) -> None:
    for hold in holds:
        assert hold["ss_percent"] <= 2.0, hold
        assert hold["rms_percent"] <= 5.0, hold
        assert hold["switches"] <= 3, hold
    # Overshoot below IC's (the cell acceptance as tests/test_cell.py reads it: the largest
    # over the holds), and per hold below IC's or, ripple aside, within the 2 % band.
    assert max(h["overshoot"] for h in holds) < max(ic_overshoot)
    for hold, ic in zip(holds, ic_overshoot, strict=True):
        assert hold["overshoot"] < ic or hold["mean_overshoot"] <= 0.02 * f_d, hold


@pytest.mark.slow
def test_heavy_cut_ripple_exceeds_epsilon_and_avic_meets_the_acceptance() -> None:
    """trimming_cell_heavy_cut as it is (5 s holds; the ripple grows as the cut moves away
    from the hinge, so the holds keep their times): the 50 Hz ripple at the pad exceeds the
    paper's ε at point 2, and the cell's AVIC meets the acceptance with <= 3 switches per
    hold. IC's overshoots 3.24 / 0.14 N are measured on the same scenario (README).

    With the reference damped on the commanded velocity, T_d allowing for the pad's lag and
    PI mode without the integral, the tooth-mean force does not overshoot (0.000 N at both
    points; 1.83 / 0.15 N before, README), and the pad's measured lag behind x_c in contact
    is the 10 ms the schedule allows for (9.5 ms, one-pole fit)."""
    holds, run = _run_cell("trimming_cell_heavy_cut", _cell_avic(), (5.0, 5.0))
    assert holds[1]["ripple"] > PAPER_EPSILON, holds[1]
    _assert_acceptance(holds, ic_overshoot=[3.24, 0.14])
    assert max(h["mean_overshoot"] for h in holds) < 0.05, holds
    assert _pad_lag(run) == pytest.approx(_cell_avic().robust.position_lag, rel=0.3)


@pytest.mark.slow
def test_trimming_cell_acceptance_with_the_same_avic() -> None:
    """trimming_cell (holds 1 s and 2.5 s) with the heavy-cut scenario's AVIC: the same
    acceptance. IC's overshoots 3.16 / 0.02 N (README trimming-cell table, 5 s holds)."""
    holds, _ = _run_cell("trimming_cell", _cell_avic(), (1.0, 2.5))
    _assert_acceptance(holds, ic_overshoot=[3.16, 0.02])


def test_tooth_window_nulls_the_tooth_passing_ripple_and_its_harmonics() -> None:
    """``force_filter_window: 0`` (automatic): whole ripple periods in a window of at least
    20 ms, the fewest that leave at most TOOTH_GAIN_TOLERANCE of the ripple; 1 where no
    window up to 0.1 s can help."""
    from avic_drake.control.ripple_filter import TOOTH_GAIN_TOLERANCE, tooth_window

    assert tooth_window(50.0, 1e-3) == 20  # the heavy cut: 3000 rpm, one tooth
    assert tooth_window(40.0, 1e-3) == 25  # 2400 rpm: 20 samples would pass 23 %
    assert tooth_window(400.0, 1e-3) == 20  # trimming_cell: 12000 rpm, two teeth
    assert tooth_window(400.0, 5e-4) == 40  # the same 20 ms at 2 kHz
    assert tooth_window(1000.0, 1e-3) == 1  # aliases to a constant force
    assert tooth_window(0.0, 1e-3) == 1
    assert tooth_window(1999.6, 1e-3) == 1  # aliases to 0.4 Hz: no window up to 0.1 s
    rng = np.random.default_rng(3)
    for frequency in rng.uniform(5.0, 2000.0, 200):
        window = tooth_window(frequency, 1e-3)
        gain = moving_average_gain(window, 1e-3, frequency)
        alias = abs(frequency * 1e-3 - round(frequency * 1e-3))  # cycles per sample
        if window > 1:
            assert 20 <= window <= 100, (frequency, window)
        if alias > 1.0 / 25:  # four periods fit in 100 samples after the first 20
            assert window > 1, frequency
            if gain > TOOTH_GAIN_TOLERANCE:  # then no window over those periods is within it
                span = np.arange(20, min(100, int(20 + 4.5 / alias)) + 1)
                gains = [moving_average_gain(w, 1e-3, frequency) for w in span]
                assert min(gains) > TOOTH_GAIN_TOLERANCE, (frequency, window)
        if gain <= 1e-9:  # a whole number of periods: every harmonic is gone too
            harmonics = frequency * np.arange(2, 6)
            assert np.all(moving_average_gain(window, 1e-3, harmonics) < 1e-9)


def test_automatic_window_is_resolved_by_the_cell_and_refused_elsewhere() -> None:

    _, heavy = load_scenario("trimming_cell_heavy_cut")
    (avic,) = [c for c in heavy.controllers if c.name == "AVIC"]
    slower = apply_overrides(heavy, sets=["environment.milling.spindle_speed=2400.0"])
    assert slower.environment.resolve_controller(avic).force_filter_window == 25
    # Unresolved, the config builds neither loops nor systems.
    with pytest.raises(ValueError, match=r"0 \(automatic\) is resolved by the environment"):
        check_controller(avic, stiffness_range=(200.0, 1e4))
    # The check sees the resolved filter: its dead time holds 12 ms of group delay at 2400 rpm.
    assert max(m.stiffness for m in slower.stability_margins()) == 1e4
    with pytest.raises(ConfigError, match=r"force_filter_window = 0 \(automatic\).*milling"):
        apply_overrides(heavy, sets=["environment.milling.enabled=false"])
    _, reduced = load_scenario("paper_6_1")
    with pytest.raises(ConfigError, match=r"AVIC.force_filter_window = 0 .*reduced plant"):
        apply_overrides(reduced, sets=["controllers[1].force_filter_window=0"])
    # An explicit window that misses the tooth-passing frequency loads, with a note.
    mistuned = apply_overrides(slower, sets=["controllers[1].force_filter_window=20"])
    (note,) = mistuned.notes()
    assert note == (
        "AVIC: force_filter_window = 20 samples passes 23 % of the 40 Hz tooth-passing "
        "ripple; 0 (automatic) gives 25 samples"
    )
    assert heavy.notes() == []


@pytest.mark.slow
def test_heavy_cut_at_another_spindle_speed_meets_the_acceptance() -> None:
    """trimming_cell_heavy_cut at 2400 rpm (40 Hz): with the window fixed at 20 samples the
    ripple leaks into the loop and point 2's steady-state error is 2.77 % (IC: 1.45 %); the
    automatic window (25) meets the acceptance. IC's overshoots on this cut: 3.39 / 0.11 N
    (scratch cellvar.py, the same 5 s holds)."""
    _, heavy = load_scenario("trimming_cell_heavy_cut")
    (avic,) = [c for c in heavy.controllers if c.name == "AVIC"]  # the cell resolves W = 0
    holds, _ = _run_cell(
        "trimming_cell_heavy_cut",
        avic,
        (5.0, 5.0),
        sets=("environment.milling.spindle_speed=2400.0",),
    )
    _assert_acceptance(holds, ic_overshoot=[3.39, 0.11])


@pytest.mark.slow
def test_heavy_cut_at_another_hold_force_meets_the_acceptance() -> None:
    """trimming_cell_heavy_cut holding 20 N: IC overshoots 1.77 / 0.05 N (scratch
    cellvar2.py, the same 5 s holds); the cell AVIC meets the acceptance and its tooth-mean
    force does not overshoot (0.000 / 0.000 N measured; 0.14 / 0.14 N with the PI integral
    on)."""
    holds, _ = _run_cell(
        "trimming_cell_heavy_cut",
        _cell_avic(),
        (5.0, 5.0),
        sets=("environment.supervisor.hold_force=20.0",),
        f_d=20.0,
    )
    _assert_acceptance(holds, ic_overshoot=[1.77, 0.05], f_d=20.0)
    assert max(h["mean_overshoot"] for h in holds) < 0.05, holds
