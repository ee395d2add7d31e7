"""The sampled-loop stability check against the Drake diagram and against simulation."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
from avic_drake.control.controller_loops import (
    controller_loops,
    fuzzy_damping_interval,
    register_loops,
)
from avic_drake.control.impedance import ImpedanceParams, impedance_step
from avic_drake.control.jung import JungAdaptiveReference
from avic_drake.control.pi import PiParams
from avic_drake.control.sampled_loop import (
    DiscreteController,
    ModeLoop,
    closed_loop_matrix,
    impedance_controller,
    impedance_zoh,
    pi_controller,
    sensor_chain,
)
from avic_drake.control.sampled_stability import (
    DEFAULT_STIFFNESS_RANGE,
    MIN_DECAY_RATE,
    SampledStabilityError,
    StabilityMargin,
    analyze_controller,
    analyze_loop,
    check_controller,
    format_margins,
    step_remaining,
    stiffness_grid,
)
from avic_drake.control.stability import check_pi_stability, pi_routh_conditions
from avic_drake.control.switching import SwitchParams
from avic_drake.plants.reduced import MakeReducedSimulation, ReducedEnvironment
from avic_drake.schedule import Schedule
from avic_drake.systems.sensor import SensorParams

PAPER = ImpedanceParams(mass=1.0, damping=400.0)


def _pi_only(impedance: ImpedanceParams, kp: float, ki: float) -> AdaptiveVariableImpedance:
    """AVIC held in PI mode (ε huge) with the anti-windup clamp out of reach."""
    return AdaptiveVariableImpedance(
        schedule=False,
        name="PI",
        impedance=impedance,
        pi=PiParams(kp=kp, ki=ki, integral_limit=1e12),
        switch=SwitchParams(threshold=1e9, min_dwell=0),
    )


def _drake_forces(config, *, stiffness, desired, sensor, period, steps, initial_force):
    """Measured and true force at t_k, k = 0..steps-1, from the real diagram.

    Starts pressed (x_e = x_r = 0, e_x(0) = initial_force / k_e, at rest) with the sensor's
    lag and delay line holding initial_force.
    """
    environment = ReducedEnvironment(
        stiffness=Schedule.constant(stiffness),
        desired_force=Schedule.constant(desired),
        control_period=period,
    )
    simulation = MakeReducedSimulation(
        environment=environment,
        sensor=sensor,
        controller=config,
        period=period,
    )
    simulator = Simulator(simulation.diagram)
    context = simulator.get_mutable_context()
    impedance = simulation.controller.GetSubsystemByName("impedance_law")
    impedance.GetMyMutableContextFromRoot(context).SetDiscreteState(
        [initial_force / stiffness, 0.0]
    )
    force_sensor = simulation.diagram.GetSubsystemByName("force_sensor")
    sensor_context = force_sensor.GetMyMutableContextFromRoot(context)
    if sensor_context.num_discrete_state_groups():  # the ideal sensor has no state
        size = sensor_context.get_discrete_state_vector().size()
        sensor_context.SetDiscreteState(np.full(size, initial_force))
    simulator.AdvanceTo((steps - 0.5) * period)
    columns = simulation.log.read(context)
    assert len(columns["time"]) == steps
    np.testing.assert_allclose(columns["time"], np.arange(steps) * period, atol=1e-12)
    return columns["measured_force"], columns["contact_force"]


def _model_forces(controller, *, stiffness, desired, sensor, period, steps, initial_force):
    """The same run from the linear model: z(k+1) = A z(k), in deviation coordinates."""
    a = closed_loop_matrix(controller, stiffness=stiffness, period=period, sensor=sensor)
    _, _, cs, ds = sensor_chain(sensor, period)
    nc = controller.A.shape[0]
    z = np.zeros(a.shape[0])
    z[0] = (initial_force - desired) / stiffness  # e_x - e_x*; ė_x = 0, ∫e_f = 0
    z[nc:] = initial_force - desired  # lag output and delay line hold the initial force
    measured, true = [], []
    for _ in range(steps):
        command = controller.C @ z[:nc]
        true.append(desired + stiffness * command)
        measured.append(desired + cs @ z[nc:] + ds * stiffness * command)
        z = a @ z
    return np.array(measured), np.array(true)


def simulate_updates(
    *,
    mass,
    damping,
    kp,
    ki,
    stiffness,
    period,
    desired,
    steps,
    initial_force,
    alpha=1.0,
    delay_steps=0,
    integral_limit=np.inf,
    windows=None,
):
    """The diagram's periodic update, vectorised over points (arrays broadcast).

    Per tick, as the systems run it: f = k_e max(e_x, 0); the sensor reads f_{k-n} through
    the lag α; e_f = y - f_d; u = k_p e_f + k_i I (PI active while f_d > 0; k_p = k_i = 0
    is IC); the impedance takes the exact ZOH step with F = -e_f - u; I += T e_f, clamped.
    Returns measured forces (steps, N) or, with ``windows`` = [(k0, k1), ...], the
    per-window max |e_f| and the minimum true force.
    """
    mass, damping, kp, ki, stiffness, alpha, delay_steps, initial_force = np.broadcast_arrays(
        *(
            np.asarray(v, dtype=float)
            for v in (mass, damping, kp, ki, stiffness, alpha, delay_steps, initial_force)
        )
    )
    n = mass.shape[0]
    delays = delay_steps.astype(int)
    length = int(delays.max()) + 1
    line = np.repeat(initial_force[:, None], length, axis=1)
    rows = np.arange(n)
    e = initial_force / stiffness
    v = np.zeros(n)
    integral = np.zeros(n)
    lag = initial_force.copy()
    decay = np.exp(-damping * period / mass)
    bound = np.where(ki > 0, integral_limit / np.where(ki > 0, ki, 1.0), 0.0)
    out = None if windows is not None else np.empty((steps, n))
    peaks = [np.zeros(n) for _ in windows or []]
    min_force = np.full(n, np.inf)
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(steps):
            force = stiffness * np.maximum(e, 0.0)
            line[:, k % length] = force
            delayed = line[rows, (k - delays) % length]
            measured = lag + alpha * (delayed - lag)
            error = measured - desired
            drive = -error - (kp * error + ki * integral)
            v_ss = drive / damping
            e = e + v_ss * period + (v - v_ss) * (mass / damping) * (1.0 - decay)
            v = v_ss + (v - v_ss) * decay
            integral = np.clip(integral + error * period, -bound, bound)
            lag = measured
            if out is not None:
                out[k] = measured
            else:
                min_force = np.minimum(min_force, force)
                for peak, (k0, k1) in zip(peaks, windows, strict=True):
                    if k0 <= k < k1:
                        np.maximum(peak, np.abs(error), out=peak)
    return out if out is not None else (peaks, min_force)


# Configurations for the model-vs-diagram comparison:
# (label, controller config, k_e, f_d, sensor, period, initial force).
_DIAGRAM_CASES = [
    ("IC paper", ConstantImpedance(impedance=PAPER), 500.0, 5.0, SensorParams(), 1e-3, 4.0),
    (
        "IC lag+delay",
        ConstantImpedance(impedance=ImpedanceParams(mass=1.0, damping=50.0)),
        5000.0,
        5.0,
        SensorParams(lag_time_constant=3e-3, delay=2e-3),
        1e-3,
        4.5,
    ),
    ("PI paper", _pi_only(PAPER, 20.0, 2.0), 1000.0, 10.0, SensorParams(), 1e-3, 8.0),
    (
        "PI lag+delay 0.5 ms",
        _pi_only(ImpedanceParams(mass=1.0, damping=100.0), 5.0, 20.0),
        2000.0,
        5.0,
        SensorParams(lag_time_constant=2e-3, delay=1.5e-3),
        5e-4,
        4.0,
    ),
    (
        "PI low damping (growing)",
        _pi_only(ImpedanceParams(mass=1.0, damping=10.0), 20.0, 2.0),
        1100.0,
        5.0,
        SensorParams(),
        1e-3,
        4.8,
    ),
]


def _loop_of(config, period):
    if isinstance(config, ConstantImpedance):
        imp = config.impedance
        return impedance_controller(imp.mass, imp.damping, period)
    return pi_controller(config.impedance, config.pi, period)


def test_zoh_matrices_are_the_code_s_impedance_step() -> None:
    phi, gamma = impedance_zoh(1.3, 70.0, 1e-3)
    params = ImpedanceParams(mass=1.3, damping=70.0, damping_floor=1.0)
    for state, drive in (((1.0, 0.0), 0.0), ((0.0, 1.0), 0.0), ((0.0, 0.0), 1.0)):
        expected = impedance_step(*state, drive, 70.0, params, 1e-3)
        np.testing.assert_allclose(phi @ state + gamma * drive, expected, rtol=1e-14, atol=1e-18)


@pytest.mark.parametrize("case", _DIAGRAM_CASES, ids=[c[0] for c in _DIAGRAM_CASES])
def test_linear_model_and_vectorised_update_equal_the_drake_diagram(case) -> None:
    """Sample by sample, 1e-9 relative: the A matrix (incl. the one-sample delay) is exact.

    A model with one more sample of computation delay is far off, so the delay count is
    pinned down by the diagram, not assumed.
    """
    _, config, stiffness, desired, sensor, period, initial = case
    steps = 400
    kwargs = dict(
        stiffness=stiffness,
        desired=desired,
        sensor=sensor,
        period=period,
        steps=steps,
        initial_force=initial,
    )
    drake_measured, drake_true = _drake_forces(config, **kwargs)
    assert drake_true.min() > 0, "the comparison needs the run to stay in contact"
    model_measured, model_true = _model_forces(_loop_of(config, period), **kwargs)
    scale = np.abs(drake_true).max()
    np.testing.assert_allclose(model_true, drake_true, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(model_measured, drake_measured, rtol=0, atol=1e-9 * scale)

    pi = getattr(config, "pi", PiParams(kp=0.0, ki=0.0))
    n = int(round(sensor.delay / period))
    tau = sensor.lag_time_constant
    updates = simulate_updates(
        mass=[config.impedance.mass],
        damping=config.impedance.damping,
        kp=pi.kp,
        ki=pi.ki,
        stiffness=stiffness,
        period=period,
        desired=desired,
        steps=steps,
        initial_force=initial,
        alpha=1.0 if tau <= 0 else 1.0 - math.exp(-period / tau),
        delay_steps=n,
    )[:, 0]
    np.testing.assert_allclose(updates, drake_measured, rtol=0, atol=1e-9 * scale)

    # One extra sample of delay in the loop: clearly not the diagram.
    late = SensorParams(lag_time_constant=tau, delay=(n + 1) * period)
    late_measured, _ = _model_forces(_loop_of(config, period), **{**kwargs, "sensor": late})
    assert np.abs(late_measured[:steps] - drake_measured).max() > 1e-4 * scale


def test_vectorised_update_equals_drake_through_contact_loss() -> None:
    """IC on 1e6 N/m chatters off the surface; the nonlinear update still matches Drake."""
    config = ConstantImpedance(impedance=PAPER)
    drake_measured, drake_true = _drake_forces(
        config,
        stiffness=1e6,
        desired=5.0,
        sensor=SensorParams(),
        period=1e-3,
        steps=300,
        initial_force=4.0,
    )
    assert drake_true.min() == 0.0 and drake_true.max() > 10.0  # it does lose contact
    updates = simulate_updates(
        mass=[1.0],
        damping=400.0,
        kp=0.0,
        ki=0.0,
        stiffness=1e6,
        period=1e-3,
        desired=5.0,
        steps=300,
        initial_force=4.0,
    )[:, 0]
    np.testing.assert_allclose(updates, drake_measured, rtol=0, atol=1e-9 * drake_true.max())


def test_issue_cases_are_refused_and_the_paper_passes() -> None:
    kp2000 = AdaptiveVariableImpedance(
        schedule=False, impedance=PAPER, pi=PiParams(kp=2000.0, ki=2.0)
    )
    with pytest.raises(SampledStabilityError) as error:
        check_controller(kp2000, stiffnesses=[500.0])
    message = str(error.value)
    assert "\n" not in message
    assert message.startswith("AVIC: PI mode unstable at k_e = 500 N/m")
    assert "|z| = 1.027" in message

    ic = ConstantImpedance(impedance=PAPER)
    with pytest.raises(SampledStabilityError, match=r"^IC: IC mode unstable at k_e = 1e\+06"):
        check_controller(ic, stiffnesses=[1e6])

    low = AdaptiveVariableImpedance(
        schedule=False,
        impedance=ImpedanceParams(mass=1.0, damping=10.0),
        pi=PiParams(kp=20.0, ki=2.0),
        switch=SwitchParams(threshold=0.8),
    )
    margins = {
        m.stiffness: m
        for m in analyze_controller(low, stiffnesses=[950.0, 1100.0])
        if m.mode == "PI"
    }
    # The issue measured these oscillatory poles growing at +0.03 and +0.81 1/s.
    assert margins[950.0].continuous_pole.real == pytest.approx(0.026, abs=0.005)
    assert margins[1100.0].continuous_pole.real == pytest.approx(0.81, abs=0.01)
    for m in margins.values():
        assert not m.stable and abs(m.dominant_pole.imag) > 0.1
    with pytest.raises(SampledStabilityError, match="PI mode unstable at k_e = 1100"):
        check_controller(low, stiffnesses=[800.0, 950.0, 1100.0])
    # At 5 kHz the same gains converge (issue 11).
    check_controller(low, period=2e-4, stiffnesses=[800.0, 950.0, 1100.0])

    paper = AdaptiveVariableImpedance(schedule=False, impedance=PAPER, pi=PiParams(kp=20.0, ki=2.0))
    passed = check_controller(paper, stiffnesses=[500.0, 1000.0], stiffness_range=(500.0, 1000.0))
    assert {m.mode for m in passed} == {"PI", "fuzzy"}
    assert min(m.decay_rate for m in passed) > MIN_DECAY_RATE
    check_controller(ConstantImpedance(impedance=PAPER), stiffness_range=(500.0, 1000.0))


def test_routh_passes_where_the_sampled_check_refuses() -> None:
    """What the README's Routh section says the continuous conditions miss."""
    pi = PiParams(kp=2000.0, ki=2.0)
    check_pi_stability(PAPER, pi)  # no error: every Routh condition holds
    assert all(c.holds for c in pi_routh_conditions(PAPER, pi))
    continuous = np.roots([PAPER.mass, PAPER.damping, (1 + pi.kp) * 500.0, pi.ki * 500.0])
    assert continuous.real.max() < 0
    (margin,) = analyze_loop(
        pi_controller(PAPER, pi, 1e-3),
        controller="AVIC",
        mode="PI",
        period=1e-3,
        stiffnesses=[500.0],
    )
    assert not margin.stable


def test_fuzzy_mode_covers_the_floor_clipped_damping_interval() -> None:
    config = AdaptiveVariableImpedance(schedule=False, impedance=PAPER)
    assert fuzzy_damping_interval(config) == pytest.approx((20.0, 780.0))
    low = AdaptiveVariableImpedance(
        schedule=False, impedance=ImpedanceParams(mass=1.0, damping=10.0)
    )
    assert fuzzy_damping_interval(low) == pytest.approx((10.0, 390.0))  # the floor clips
    # Frozen low damping fails on a stiff surface before b_d does: the grid sees it.
    # (b = 20 N s/m loses stability at k_e ≈ 4.01e4 N/m at 1 kHz, b_d = 400 at ≈ 8.6e5.)
    margins = analyze_controller(config, stiffnesses=[5e4])
    fuzzy = next(m for m in margins if m.mode == "fuzzy")
    assert not fuzzy.stable and fuzzy.damping == pytest.approx(20.0)
    (b_d_only,) = analyze_loop(
        impedance_controller(1.0, 400.0, 1e-3),
        controller="x",
        mode="IC",
        period=1e-3,
        stiffnesses=[5e4],
    )
    assert b_d_only.stable


def test_stiffness_grid_and_the_unknown_stiffness_default() -> None:
    grid = stiffness_grid()
    assert grid[0] == DEFAULT_STIFFNESS_RANGE[0] and grid[-1] == pytest.approx(1e5)
    assert len(grid) == 25
    assert stiffness_grid(stiffnesses=[500.0, 1000.0]) == [500.0, 1000.0]
    mixed = stiffness_grid((100.0, 1e4), [777.0], points=3)
    assert mixed == pytest.approx([100.0, 777.0, 1000.0, 1e4])
    with pytest.raises(ValueError, match="stiffness_range"):
        stiffness_grid((10.0, 1.0))
    with pytest.raises(ValueError, match="k_e must be > 0"):
        stiffness_grid(stiffnesses=[0.0])
    # The paper's AVIC gains at 1 kHz do not hold on the whole unknown range.
    with pytest.raises(SampledStabilityError, match="AVIC: PI mode unstable"):
        check_controller(AdaptiveVariableImpedance(schedule=False, impedance=PAPER))


def test_generic_loop_from_python_control_and_registration() -> None:
    import control

    period = 1e-3
    ic = impedance_controller(1.0, 400.0, period)
    tf = control.ss2tf(control.ss(ic.A, ic.B, ic.C, ic.D, period))
    from_tf = DiscreteController.from_control(tf, period=period)
    for k in (500.0, 1e6):
        expected = np.linalg.eigvals(closed_loop_matrix(ic, stiffness=k, period=period))
        got = np.linalg.eigvals(closed_loop_matrix(from_tf, stiffness=k, period=period))
        np.testing.assert_allclose(np.sort_complex(got), np.sort_complex(expected), atol=1e-9)
    with pytest.raises(ValueError, match="dt = period"):
        DiscreteController.from_control(control.ss(ic.A, ic.B, ic.C, ic.D, 2e-3), period=period)

    class Baseline:  # a stand-in config type: the IC loop with k_d > 0 (Seraji-like)
        name = "Seraji1997"

    register_loops(
        Baseline,
        lambda config, period: [
            ModeLoop("Seraji1997", impedance_controller(1.0, 400.0, period, stiffness=100.0))
        ],
    )
    (margin,) = analyze_controller(Baseline(), stiffnesses=[500.0])
    assert margin.controller == "Seraji1997" and margin.stable
    # k_d = 0 through the matrix exponential equals the closed form.
    tiny = impedance_controller(1.0, 400.0, period, stiffness=1e-300)
    np.testing.assert_allclose(tiny.A, ic.A, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(tiny.B, ic.B, rtol=1e-9, atol=1e-15)
    with pytest.raises(TypeError, match="register_loops"):
        analyze_controller(object())


def test_margins_table_names_every_row() -> None:
    margins = analyze_controller(
        AdaptiveVariableImpedance(schedule=False, impedance=PAPER), stiffnesses=[500.0, 1e5]
    )
    table = format_margins(margins)
    lines = table.splitlines()
    assert lines[0].split()[:3] == ["controller", "mode", "k_e"]
    assert len(lines) == 2 + len(margins) + 1
    assert "UNSTABLE" in table and " ok" in table
    worst = format_margins(margins, worst_only=True)
    assert len(worst.splitlines()) == 2 + 2 + 1
    m = StabilityMargin("c", "IC", 1.0, 1e-3, 0.5, complex(0.5, 0.0))
    assert m.decay_rate == pytest.approx(-math.log(0.5) / 1e-3) and m.damping_ratio == 1.0


def test_check_agrees_with_simulation_on_a_gain_stiffness_period_grid() -> None:
    """At least 200 points: every point the check passes converges in the real update;
    every point it calls unstable does not (it grows, limit-cycles off the surface or
    diverges). Points refused only by the floor are counted, not asserted."""
    rng = np.random.default_rng(11)
    count = 240
    periods = np.array([5e-4, 1e-3, 2e-3])
    period = periods[rng.integers(0, 3, count)]
    damping = np.exp(rng.uniform(math.log(10.0), math.log(1000.0), count))
    ic = rng.random(count) < 0.25
    kp = np.where(ic, 0.0, np.exp(rng.uniform(math.log(0.5), math.log(3000.0), count)))
    ki = np.where(ic, 0.0, rng.choice([0.0, 2.0, 20.0, 200.0], count))
    # Loop gain (1 + k_p) k_e T / b_d log-uniform around the sampled boundary.
    gain = np.exp(rng.uniform(math.log(0.03), math.log(30.0), count))
    stiffness = np.clip(gain * damping / ((1.0 + kp) * period), 10.0, 1e7)
    delay_steps = rng.choice([0, 0, 1, 2], count)
    lag = rng.choice([0.0, 0.0, 2e-3], count)
    alpha = np.where(lag > 0, 1.0 - np.exp(-period / np.where(lag > 0, lag, 1.0)), 1.0)

    status = []
    for i in range(count):
        sensor = SensorParams(lag_time_constant=lag[i], delay=delay_steps[i] * period[i])
        pi = PiParams(kp=kp[i], ki=ki[i])
        loop = (
            impedance_controller(1.0, damping[i], period[i])
            if ic[i]
            else pi_controller(ImpedanceParams(mass=1.0, damping=damping[i]), pi, period[i])
        )
        (margin,) = analyze_loop(
            loop,
            controller="grid",
            mode="IC" if ic[i] else "PI",
            period=period[i],
            sensor=sensor,
            stiffnesses=[stiffness[i]],
        )
        status.append("pass" if margin.passes() else ("unstable" if not margin.stable else "slow"))
    status = np.array(status)

    desired, horizon = 5.0, 24.0
    converged = np.zeros(count, dtype=bool)
    lost_contact = np.zeros(count, dtype=bool)
    diverged = np.zeros(count, dtype=bool)
    for t in periods:
        index = np.flatnonzero(period == t)
        steps = int(round(horizon / t))
        windows = [(int(0.05 * steps), int(0.15 * steps)), (int(0.9 * steps), steps)]
        (early, late), min_force = simulate_updates(
            mass=np.ones(index.size),
            damping=damping[index],
            kp=kp[index],
            ki=ki[index],
            stiffness=stiffness[index],
            period=t,
            desired=desired,
            steps=steps,
            initial_force=0.9 * desired,
            alpha=alpha[index],
            delay_steps=delay_steps[index],
            windows=windows,
        )
        finite = np.isfinite(late) & np.isfinite(early)
        decayed = (late < 0.7 * early) | (late < 1e-9 * desired)
        converged[index] = finite & decayed & (late < 0.1 * desired) & (min_force > 0)
        lost_contact[index] = min_force <= 0
        diverged[index] = ~finite | (late > 1e3 * desired)

    passes, unstable, slow = status == "pass", status == "unstable", status == "slow"
    summary = (
        f"{count} points: {passes.sum()} pass, {unstable.sum()} unstable "
        f"({(unstable & lost_contact).sum()} lose contact, {(unstable & diverged).sum()} "
        f"diverge), {slow.sum()} below the floor ({(slow & converged).sum()} converge)"
    )
    print(summary)
    assert count >= 200 and passes.sum() >= 60 and unstable.sum() >= 60, summary
    bad_pass = np.flatnonzero(passes & ~converged)
    assert bad_pass.size == 0, f"check passed but simulation did not converge: {bad_pass}"
    bad_unstable = np.flatnonzero(unstable & converged)
    assert bad_unstable.size == 0, f"check refused but simulation converged: {bad_unstable}"

    # A few grid points in the Drake diagram itself (PI ones must pass Routh to be built).
    buildable = ic | (ki < damping * (1.0 + kp))
    picks = [*np.flatnonzero(passes & buildable)[:3], *np.flatnonzero(unstable & buildable)[:3]]
    assert len(picks) == 6
    for i in picks:
        impedance = ImpedanceParams(mass=1.0, damping=damping[i], damping_floor=1e-3)
        config = (
            ConstantImpedance(impedance=impedance) if ic[i] else _pi_only(impedance, kp[i], ki[i])
        )
        sensor = SensorParams(lag_time_constant=lag[i], delay=delay_steps[i] * period[i])
        drake_measured, _ = _drake_forces(
            config,
            stiffness=stiffness[i],
            desired=desired,
            sensor=sensor,
            period=period[i],
            steps=300,
            initial_force=0.9 * desired,
        )
        updates = simulate_updates(
            mass=[1.0],
            damping=damping[i],
            kp=kp[i],
            ki=ki[i],
            stiffness=stiffness[i],
            period=period[i],
            desired=desired,
            steps=300,
            initial_force=0.9 * desired,
            alpha=alpha[i],
            delay_steps=delay_steps[i],
        )[:, 0]
        scale = np.abs(drake_measured).max()
        np.testing.assert_allclose(updates, drake_measured, rtol=0, atol=1e-9 * scale)


def _drake_force(config, stiffness: float, sensor: SensorParams, duration: float):
    """(time, true contact force) of a Drake run from zero force, f_d = 5 N."""
    from avic_drake.scenario import Scenario
    from avic_drake.simulation import simulate_controller

    environment = ReducedEnvironment(
        stiffness=Schedule(times=[0.0], values=[stiffness]),
        desired_force=Schedule(times=[0.0], values=[5.0]),
    )
    scenario = Scenario(duration=duration, environment=environment, sensor=sensor)
    run = simulate_controller(scenario, config)
    return run.columns["time"], run.columns["contact_force"]


def _late_force(config, stiffness: float, sensor: SensorParams, duration: float = 4.0):
    """True contact force over the last second of a Drake run from zero force, f_d = 5 N."""
    time, force = _drake_force(config, stiffness, sensor, duration)
    return force[time >= duration - 1.0]


def test_ringing_loops_are_refused_with_one_line() -> None:
    """Stable, but ringing through a run: refused, named, and the Drake run shows why."""
    from avic_drake.control.duan import DuanAdaptiveImpedance
    from avic_drake.control.jung import JungAdaptiveReference

    duan = DuanAdaptiveImpedance(impedance=ImpedanceParams(mass=1.0, damping=203.0), sigma=0.0621)
    sensor = SensorParams(delay=5e-4, lag_time_constant=2e-3)
    (margin,) = analyze_controller(duan, period=5e-4, sensor=sensor, stiffnesses=[3580.0])
    assert margin.stable and margin.decay_rate > MIN_DECAY_RATE and margin.ringing
    with pytest.raises(SampledStabilityError) as error:
        check_controller(duan, period=5e-4, sensor=sensor, stiffnesses=[3580.0])
    message = str(error.value)
    assert "\n" not in message
    assert message.startswith("Duan2018: adaptive-damping mode rings at k_e = 3580 N/m")
    assert "zeta = 0.00312" in message and "decay 0.1486 1/s" in message
    assert "RINGING" in format_margins([margin])

    jung = JungAdaptiveReference(impedance=PAPER, eta=5.0)
    with pytest.raises(SampledStabilityError, match=r"^Jung2004: adaptive-reference mode rings"):
        check_controller(jung, stiffnesses=[500.0])
    late = _late_force(jung, 500.0, SensorParams())
    assert np.ptp(late) > 0.1, "4 s after the step Jung's force still rings"
    # ζ above 0.1 but a 1.8 s period decaying at 0.63 1/s (b_d = 400 on 500 N/m): it rings
    # through the run too (ptp 0.83 N in the last second of 4 s), and is refused since the
    # floor also counts a visible period (RINGING_PERIOD; until then it passed).
    slow = JungAdaptiveReference(impedance=PAPER, eta=0.01)
    with pytest.raises(SampledStabilityError, match=r"rings .* zeta = 0\.177, period 1\.8 s"):
        check_controller(slow, stiffnesses=[500.0])
    assert np.ptp(_late_force(slow, 500.0, SensorParams())) > 0.5
    # The audit's two gap points on paper_6_1 (ζ = 0.102, periods 1.1 s and 1.0 s).
    for gap in (
        DuanAdaptiveImpedance(impedance=PAPER, sigma=0.025),
        JungAdaptiveReference(impedance=PAPER, eta=0.03),
    ):
        with pytest.raises(SampledStabilityError, match=r"zeta = 0\.102, period 1\.[01]\d* s"):
            check_controller(gap, stiffnesses=[500.0])
    # The same law on a lighter impedance (pair at 2.6 1/s, ζ = 0.36) settles and passes.
    light = JungAdaptiveReference(impedance=ImpedanceParams(mass=1.0, damping=100.0), eta=0.01)
    check_controller(light, stiffnesses=[500.0])
    assert np.abs(_late_force(light, 500.0, SensorParams()) - 5.0).max() < 0.01


def test_ringing_floor_agrees_with_drake_runs_of_the_baselines() -> None:
    """Random Duan / Jung gains, stiffnesses, dampings and sensors in the Drake diagram (4 s
    from zero force to f_d = 5 N): no point the check passes still rings in its last second
    (>= 4 mean crossings and a peak-to-peak above 10 % of f_d), and every point it refuses
    as ringing is still outside the ±2 % band there. The sample holds passes that are
    lightly damped but fast (ζ < 0.1, decay >= 1 1/s): the floor needs a slow decay too."""
    from avic_drake.control.duan import DuanAdaptiveImpedance
    from avic_drake.control.jung import JungAdaptiveReference

    rng = np.random.default_rng(5)
    counts = {"pass": 0, "ringing": 0, "light pass": 0}
    for i in range(60):
        damping = float(np.exp(rng.uniform(math.log(50.0), math.log(1000.0))))
        stiffness = float(np.exp(rng.uniform(math.log(200.0), math.log(2e4))))
        sensor = SensorParams(lag_time_constant=float(rng.choice([0.0, 2e-3])))
        gain = float(np.exp(rng.uniform(math.log(1e-3), math.log(3.0))))
        impedance = ImpedanceParams(mass=1.0, damping=damping)
        if i % 2 == 0:
            if gain >= damping * 1e-3:  # Duan's Routh bound σ < b_d λ / m_d: refused earlier
                continue
            config = DuanAdaptiveImpedance(impedance=impedance, sigma=gain)
        else:
            config = JungAdaptiveReference(impedance=impedance, eta=gain)
        (margin,) = analyze_controller(config, sensor=sensor, stiffnesses=[stiffness])
        if not margin.stable:
            continue
        late = _late_force(config, stiffness, sensor)
        crossings = int(np.sum(np.diff(np.sign(late - late.mean())) != 0))
        rings = crossings >= 4 and np.ptp(late) > 0.5
        where = f"point {i}: {config.name} gain {gain:.3g}, b {damping:.3g}, k_e {stiffness:.3g}"
        if margin.passes():
            counts["pass"] += 1
            counts["light pass"] += margin.damping_ratio < 0.1
            assert not rings, f"{where}: passed but rings (ptp {np.ptp(late):.3g} N)"
        elif margin.ringing:
            counts["ringing"] += 1
            assert np.abs(late - 5.0).max() > 0.1, f"{where}: refused as ringing but settled"
    assert counts["pass"] >= 15 and counts["ringing"] >= 4 and counts["light pass"] >= 3, counts


def _tail_deviation(config, stiffness: float, sensor: SensorParams, duration: float) -> float:
    """max |f - f_d| / f_d over the last 20 % of a Drake run from zero force, f_d = 5 N."""
    time, force = _drake_force(config, stiffness, sensor, duration)
    return float(np.abs(force[time >= 0.8 * duration] - 5.0).max() / 5.0)


@pytest.mark.parametrize(
    "config, stiffness, sensor",
    [
        (ConstantImpedance(impedance=ImpedanceParams(mass=1.0, damping=3000.0)), 200.0, None),
        (
            ConstantImpedance(impedance=PAPER),
            500.0,
            SensorParams(delay=0.002, lag_time_constant=5e-3),
        ),
        (JungAdaptiveReference(impedance=PAPER, eta=0.003), 500.0, None),
    ],
)
def test_step_remaining_is_the_drake_runs_unsettled_tail(config, stiffness, sensor) -> None:
    """The settling note's figure against an independent reference: the Drake diagram's
    own true force over the last 20 % of a 3 s run from rest (f_d = 5 N)."""
    (loop,) = controller_loops(config, 1e-3)
    predicted = step_remaining(
        loop.controller, stiffness=stiffness, period=1e-3, sensor=sensor, steps=3000
    )
    measured = _tail_deviation(config, stiffness, sensor or SensorParams(), 3.0)
    assert predicted == pytest.approx(measured, rel=0.02, abs=1e-3)


def test_a_slow_loop_loads_with_a_settling_note_and_a_fast_one_without() -> None:
    """Stable but slow (IC, b_d = 3000 on 200 N/m: 85 % of the step left after 3 s) is not
    refused (the check is about stability) but named in a note; IC at b_d = 100 on 2000 N/m
    (decay 20 1/s), and AVIC's modes, get none."""
    from avic_drake.scenario import Scenario

    def scenario(damping, stiffness):
        environment = ReducedEnvironment(
            stiffness=Schedule(times=[0.0], values=[stiffness]),
            desired_force=Schedule(times=[0.0], values=[5.0]),
        )
        impedance = ImpedanceParams(mass=1.0, damping=damping)
        controllers = [
            ConstantImpedance(name="IC", impedance=impedance),
            AdaptiveVariableImpedance(name="AVIC", impedance=impedance),
        ]
        return Scenario(duration=3.0, environment=environment, controllers=controllers)

    slow = scenario(3000.0, 200.0)
    slow.validate()
    assert slow.notes() == []  # run's notes: its own table says "not settled"
    (note,) = slow.settling_notes()
    assert note.startswith("IC: IC mode is stable but slow: a step of f_d is still 85.2 %")
    assert "3 s segment on k_e = 200 N/m" in note
    assert scenario(100.0, 2000.0).settling_notes() == []
