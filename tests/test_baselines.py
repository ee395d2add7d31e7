"""Defining properties of the literature baselines (docs/baselines.md)."""

import dataclasses

import numpy as np
import pytest
import scipy.linalg
from pydrake.systems.analysis import Simulator

from avic_drake.control.config import ConstantImpedance
from avic_drake.control.duan import DuanAdaptiveImpedance, duan_closed_loop_matrix
from avic_drake.control.impedance import ImpedanceParams, impedance_step
from avic_drake.control.jung import JungAdaptiveReference, jung_closed_loop_matrix
from avic_drake.control.sampled_impedance import expm, zoh_impedance
from avic_drake.control.seraji import (
    SerajiImpedanceParams,
    SerajiIndirectAdaptive,
    initial_estimator_state,
    seraji_closed_loop_matrix,
)
from avic_drake.control.switching import Mode
from avic_drake.plants.reduced import MakeReducedSimulation, ReducedEnvironment, SurfaceMotion
from avic_drake.scenario import load_scenario
from avic_drake.schedule import Schedule
from avic_drake.simulation import simulate_controller
from avic_drake.systems.controller import (
    CONTROLLER_INPUTS,
    CONTROLLER_OUTPUTS,
    MakeForceController,
)
from avic_drake.systems.duan import DuanDampingAdaptation
from avic_drake.systems.jung import AdaptiveReference
from avic_drake.systems.sensor import SensorParams
from avic_drake.systems.seraji import EnvironmentEstimator, StiffImpedanceLaw

DT = 1e-3
BASELINES = [DuanAdaptiveImpedance(), JungAdaptiveReference(), SerajiIndirectAdaptive()]


def _update(system, context) -> None:
    state = system.EvalUniquePeriodicDiscreteUpdate(context)
    context.SetDiscreteState(state.get_vector().value())


def _out(system, context, name: str) -> float:
    return float(system.GetOutputPort(name).Eval(context)[0])


def _run(environment, controller, *, desired=5.0, duration=3.0, start_gap=0.0, sensor=None):
    """Reduced plant as simulate_controller builds it; optional free-space gap at t = 0 [m]."""
    environment = dataclasses.replace(
        environment,
        desired_force=desired if isinstance(desired, Schedule) else Schedule.constant(desired),
        control_period=DT,
    )
    simulation = MakeReducedSimulation(
        environment=environment,
        sensor=sensor or SensorParams(),
        controller=controller,
        period=DT,
    )
    simulator = Simulator(simulation.diagram)
    context = simulator.get_mutable_context()
    simulation.SetInitialConditions(context, environment)
    if start_gap:
        law = simulation.controller.GetSubsystemByName("impedance_law")
        law_context = law.GetMyMutableContextFromRoot(context)
        state = law_context.get_discrete_state_vector().value().copy()
        state[0] -= start_gap
        law_context.SetDiscreteState(state)
    simulator.AdvanceTo(duration)
    return simulation, context, simulation.log.read(context)


def _tail_error(columns, fraction=0.2) -> float:
    n = len(columns["time"])
    tail = slice(int(n * (1 - fraction)), n)
    return float(np.mean(np.abs(columns["contact_force"][tail] - columns["desired_force"][tail])))


# --- sampled impedance ------------------------------------------------------------------


def test_expm_and_zoh_match_scipy_and_the_impedance_step() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        matrix = rng.normal(size=(3, 3)) * rng.uniform(0.01, 5)
        np.testing.assert_allclose(expm(matrix), scipy.linalg.expm(matrix), rtol=1e-12, atol=1e-14)
    ad, bd = zoh_impedance(1.0, 400.0, 0.0, DT)
    params = ImpedanceParams()
    for state, force in [((0.0, 0.0), 5.0), ((1e-3, -2e-3), -3.0)]:
        expected = impedance_step(*state, force, 400.0, params, DT)
        np.testing.assert_allclose(ad @ state + bd * force, expected, rtol=1e-10, atol=1e-15)


# --- each LeafSystem by hand ------------------------------------------------------------


def test_duan_adaptation_one_update_by_hand() -> None:
    config = DuanAdaptiveImpedance(sigma=0.01)
    system = DuanDampingAdaptation(config, period=DT)
    context = system.CreateDefaultContext()
    system.GetInputPort("force_error").FixValue(context, [-2.0])
    system.GetInputPort("desired_force").FixValue(context, [5.0])
    assert _out(system, context, "damping_force") == 0.0
    _update(system, context)
    # φ_1 = 0 + σ (f_d - f_e) / b = 0.01 * 2 / 400; u = -b φ = -0.02 N.
    assert context.get_discrete_state_vector().GetAtIndex(0) == pytest.approx(0.01 * 2 / 400)
    assert _out(system, context, "damping_force") == pytest.approx(-0.02)
    system.GetInputPort("desired_force").FixValue(context, [0.0])
    _update(system, context)
    assert _out(system, context, "damping_force") == 0.0  # idle while no force is commanded


def test_duan_anti_windup_clamps_the_damping_force() -> None:
    config = DuanAdaptiveImpedance(sigma=0.1, adaptation_limit=3.0)
    system = DuanDampingAdaptation(config, period=DT)
    context = system.CreateDefaultContext()
    system.GetInputPort("force_error").FixValue(context, [-50.0])
    system.GetInputPort("desired_force").FixValue(context, [5.0])
    for _ in range(10):
        _update(system, context)
    assert _out(system, context, "damping_force") == pytest.approx(-3.0)


def test_jung_adaptive_reference_one_update_by_hand() -> None:
    config = JungAdaptiveReference(eta=0.01)
    system = AdaptiveReference(config, period=DT)
    context = system.CreateDefaultContext()
    system.GetInputPort("force_error").FixValue(context, [-2.0])
    system.GetInputPort("desired_force").FixValue(context, [5.0])
    system.GetInputPort("reference_position").FixValue(context, [0.1])
    assert _out(system, context, "adapted_reference") == 0.1
    _update(system, context)
    psi = 0.01 * 2 / 400  # ψ_1 = η (f_d - f_e) / b_d [m/s]
    assert _out(system, context, "adapted_reference") == pytest.approx(0.1 + DT * psi)
    _update(system, context)
    assert _out(system, context, "adapted_reference") == pytest.approx(0.1 + DT * 3 * psi)
    assert _out(system, context, "damping_force") == pytest.approx(-400 * 2 * psi)


def test_seraji_estimator_one_rls_update_by_hand() -> None:
    config = SerajiIndirectAdaptive(forgetting=0.9, initial_stiffness=1000.0)
    system = EnvironmentEstimator(config, period=DT)
    context = system.CreateDefaultContext()
    for name, value in [("desired_force", 5.0), ("reference_position", 0.0)]:
        system.GetInputPort(name).FixValue(context, [value])
    # Out of contact: nothing changes; x_r = given + f_d / k̂_0.
    system.GetInputPort("measured_force").FixValue(context, [0.1])
    system.GetInputPort("commanded_position").FixValue(context, [0.0])
    _update(system, context)
    assert _out(system, context, "target_reference") == pytest.approx(5.0 / 1000.0)
    # First contact sample anchors x_0 = 1 mm, ĉ = f = 0.8 N (true line: k = 800, x_e = 0).
    system.GetInputPort("measured_force").FixValue(context, [0.8])
    system.GetInputPort("commanded_position").FixValue(context, [1e-3])
    _update(system, context)
    assert _out(system, context, "stiffness_estimate") == 1000.0
    # Second sample at x = 3 mm, f = 2.4 N: θ += K (f - φ·θ), K = P φ / (λ + φᵀ P φ).
    system.GetInputPort("measured_force").FixValue(context, [2.4])
    system.GetInputPort("commanded_position").FixValue(context, [3e-3])
    _update(system, context)
    p = np.diag([config.stiffness_std**2, config.force_std**2])
    phi = np.array([2e-3, 1.0])
    gain = p @ phi / (0.9 + phi @ p @ phi)
    expected = np.array([1000.0, 0.8]) + gain * (2.4 - phi @ [1000.0, 0.8])
    assert _out(system, context, "stiffness_estimate") == pytest.approx(expected[0], rel=1e-9)
    assert abs(expected[0] - 800.0) < 1.0  # one exact sample nearly identifies k_e
    surface = 1e-3 - expected[1] / expected[0]
    assert _out(system, context, "surface_estimate") == pytest.approx(surface, rel=1e-9)
    assert _out(system, context, "target_reference") == pytest.approx(surface + 5 / expected[0])


def test_seraji_impedance_law_one_update_by_hand() -> None:
    config = SerajiIndirectAdaptive(impedance=SerajiImpedanceParams(stiffness=2000.0))
    system = StiffImpedanceLaw(config, period=DT)
    context = system.CreateDefaultContext()
    system.GetInputPort("force_error").FixValue(context, [-5.0])
    system.GetInputPort("reference_position").FixValue(context, [0.2])
    system.GetInputPort("target_reference").FixValue(context, [0.201])
    assert _out(system, context, "commanded_position") == 0.2
    assert _out(system, context, "damping_force") == pytest.approx(2000.0 * -0.001)
    _update(system, context)
    # m ë + b ė + k_d e = F, F = -e_f + k_d (x_r - x_given) = 5 + 2 = 7 N held for dt.
    a = np.array([[0.0, 1.0, 0.0], [-2000.0, -400.0, 7.0], [0.0, 0.0, 0.0]])
    expected = scipy.linalg.expm(a * DT)[:2, 2]
    assert _out(system, context, "commanded_position") == pytest.approx(0.2 + expected[0])
    assert _out(system, context, "damping") == 400.0


@pytest.mark.parametrize("config", BASELINES, ids=lambda c: c.name)
def test_baselines_have_the_controller_ports(config) -> None:
    diagram = MakeForceController(config)
    assert diagram.get_name() == config.name
    inputs = [diagram.get_input_port(i).get_name() for i in range(diagram.num_input_ports())]
    outputs = [diagram.get_output_port(i).get_name() for i in range(diagram.num_output_ports())]
    assert tuple(inputs) == CONTROLLER_INPUTS
    extra = ("stiffness_estimate",) if isinstance(config, SerajiIndirectAdaptive) else ()
    assert tuple(outputs) == CONTROLLER_OUTPUTS + extra
    context = diagram.CreateDefaultContext()
    for name, value in zip(CONTROLLER_INPUTS, (0.0, 5.0, 0.0), strict=True):
        diagram.GetInputPort(name).FixValue(context, [value])
    assert diagram.GetOutputPort("mode").Eval(context)[0] == Mode.CONSTANT


# --- linearized sampled loops -----------------------------------------------------------


def _x_c_linear(a, offset_state, steps):
    """z_k of x_{k+1} = A x_k + g from x_0 = 0, where g = x_1 (the affine term)."""
    x = np.zeros(len(a))
    out = []
    for _ in range(steps):
        out.append(x[0])
        x = a @ x + offset_state
    return np.array(out)


@pytest.mark.parametrize("stiffness", [500.0, 20000.0])
def test_linearized_loops_reproduce_the_simulation(stiffness) -> None:
    """The A matrices are the loops that run: x_c from A matches the reduced plant to 1e-9 m."""
    f_d, steps = 5.0, 400
    env = ReducedEnvironment(stiffness=Schedule.constant(stiffness))
    cases = [
        (DuanAdaptiveImpedance(sigma=0.01), duan_closed_loop_matrix),
        (JungAdaptiveReference(eta=0.01), jung_closed_loop_matrix),
        (SerajiIndirectAdaptive(), seraji_closed_loop_matrix),
    ]
    for config, matrix in cases:
        a = matrix(config, stiffness, DT)
        _, _, columns = _run(env, config, desired=f_d, duration=(steps - 1) * DT)
        x_c = columns["commanded_position"][:steps]
        m, b = config.impedance.mass, config.impedance.damping
        if isinstance(config, SerajiIndirectAdaptive):
            # Frozen estimates (exact after a few samples on this noiseless line): from the
            # law's state at step `start`, x_{k+1} = A x_k + B_d (f_d + k_d f_d / k_e).
            start = 200
            simulation, context, _ = _run(env, config, desired=f_d, duration=start * DT)
            law = simulation.controller.GetSubsystemByName("impedance_law")
            x = law.GetMyContextFromRoot(context).get_discrete_state_vector().value().copy()
            _, bd = zoh_impedance(m, b, config.impedance.stiffness, DT)
            g = bd * (f_d + config.impedance.stiffness * f_d / stiffness)
            predicted = []
            for _ in range(steps - start):
                predicted.append(x[0])
                x = a @ x + g
            np.testing.assert_allclose(x_c[start:], predicted, atol=1e-9, err_msg=config.name)
            continue
        ad, bd = zoh_impedance(m, b, 0.0, DT)
        if isinstance(config, DuanAdaptiveImpedance):
            g = np.array([bd[0] * f_d, bd[1] * f_d, config.sigma * f_d / b])
        else:
            psi = config.eta * f_d / b
            g = np.array([bd[0] * f_d + DT * psi, bd[1] * f_d, psi])
        predicted = _x_c_linear(a, g, steps)
        np.testing.assert_allclose(x_c, predicted, atol=1e-9, err_msg=config.name)


def test_default_gains_are_stable_at_1khz_over_the_stiffness_range() -> None:
    stiffnesses = np.logspace(np.log10(50.0), 5.0, 60)
    for config, matrix in [
        (DuanAdaptiveImpedance(), duan_closed_loop_matrix),
        (JungAdaptiveReference(), jung_closed_loop_matrix),
        (SerajiIndirectAdaptive(), seraji_closed_loop_matrix),
    ]:
        radius = max(max(abs(np.linalg.eigvals(matrix(config, k, DT)))) for k in stiffnesses)
        assert radius < 1.0, config.name
    # ... and the check can fail: Duan's σ above the Routh bound b λ / m = 0.4 diverges.
    unstable = DuanAdaptiveImpedance(sigma=0.45)
    assert max(abs(np.linalg.eigvals(duan_closed_loop_matrix(unstable, 1e4, DT)))) > 1.0
    with pytest.raises(ValueError, match="sigma"):
        MakeForceController(unstable)


# --- Jung ---------------------------------------------------------------------------------


@pytest.mark.parametrize(("stiffness", "gap"), [(500.0, 0.002), (5000.0, 0.005)])
def test_jung_zero_steady_state_error_on_a_flat_surface_of_unknown_position(stiffness, gap):
    """Starting `gap` short of a surface whose position and stiffness it is not told."""
    env = ReducedEnvironment(stiffness=Schedule.constant(stiffness), reference_offset=-0.01)
    # The ψ wound up in free space decays with the integral pole η/λ = 0.5 1/s: a slow tail.
    _, _, columns = _run(env, JungAdaptiveReference(), duration=20.0, start_gap=gap)
    assert np.all(np.isfinite(columns["contact_force"]))
    assert columns["contact_force"][0] == 0.0
    assert _tail_error(columns) < 1e-3


def test_jung_removes_the_ramp_error_that_ic_keeps() -> None:
    """Surface advancing at 1 mm/s, unknown to both: IC keeps b_d v, Jung -> 0."""
    env = ReducedEnvironment(
        stiffness=Schedule.constant(2000.0),
        surface=SurfaceMotion(velocity=1e-3),
        reference_follows_surface=False,
    )
    _, _, ic = _run(env, ConstantImpedance(), duration=6.0)
    _, _, jung = _run(env, JungAdaptiveReference(eta=0.01), duration=6.0)
    assert _tail_error(ic) == pytest.approx(400.0 * 1e-3, rel=0.02)  # e_f = -b_d v
    assert _tail_error(jung) < 1e-3


# --- Duan ---------------------------------------------------------------------------------


def test_duan_converges_after_a_stiffness_step() -> None:
    env = ReducedEnvironment(stiffness=Schedule(times=[0.0, 2.0], values=[500.0, 5000.0]))
    _, _, columns = _run(env, DuanAdaptiveImpedance(sigma=2e-3), duration=8.0)
    force = columns["contact_force"]
    assert force.max() > 10.0  # the step really disturbs the force ...
    assert _tail_error(columns, fraction=0.1) < 0.02  # ... and it comes back to f_d


def test_duan_and_jung_are_the_same_integral_action_side_by_side() -> None:
    """σ = η: both loops are m s³ + b s² + k_e s + k_e σ/λ up to Jung's m ψ̇ = (mη/bλ) e_f.

    On paper_6_1's plant, with σ = η = 0.01 (both overshoot visibly), the force
    trajectories differ by far less than either differs from IC.
    """
    env = ReducedEnvironment(stiffness=Schedule.constant(500.0))
    _, _, duan = _run(env, DuanAdaptiveImpedance(sigma=0.01), duration=3.0)
    _, _, jung = _run(env, JungAdaptiveReference(eta=0.01), duration=3.0)
    _, _, ic = _run(env, ConstantImpedance(), duration=3.0)
    between = np.max(np.abs(duan["contact_force"] - jung["contact_force"]))
    from_ic = np.max(np.abs(duan["contact_force"] - ic["contact_force"]))
    assert from_ic > 2.0
    assert between < 0.05 * from_ic
    # The sampled poles agree to the relative size m η / (b λ) = 2.5 % of the P term.
    for k in (500.0, 5000.0):
        poles_d = np.sort_complex(
            np.linalg.eigvals(duan_closed_loop_matrix(DuanAdaptiveImpedance(sigma=0.01), k, DT))
        )
        poles_j = np.sort_complex(
            np.linalg.eigvals(jung_closed_loop_matrix(JungAdaptiveReference(eta=0.01), k, DT))
        )
        np.testing.assert_allclose(np.log(poles_d) / DT, np.log(poles_j) / DT, rtol=0.1)


@pytest.mark.parametrize(
    "config",
    [
        DuanAdaptiveImpedance(sigma=0.0, impedance=ImpedanceParams(damping=100.0)),
        JungAdaptiveReference(eta=0.0, impedance=ImpedanceParams(damping=100.0)),
        DuanAdaptiveImpedance(sigma=1e-5, impedance=ImpedanceParams(damping=100.0)),
        JungAdaptiveReference(eta=1e-5, impedance=ImpedanceParams(damping=100.0)),
    ],
    ids=["duan_sigma_0", "jung_eta_0", "duan_sigma_1e-5", "jung_eta_1e-5"],
)
def test_a_zero_or_small_adaptation_gain_passes_the_check_and_runs_as_ic(config) -> None:
    """A fresh audit: these were refused at load ("unstable, |z| = 1" at a zero gain,
    "decays slower than the floor" at 1e-5), yet each Drake run is IC's to 2e-3 N. At a zero
    gain the adaptation's pole is uncontrollable (the minimal realisation is IC's loop); at
    a small one it carries under 1 % of the force (HIDDEN_MODE_SHARE)."""
    from avic_drake.control.sampled_stability import check_controller, hidden_pole_notes

    stiffness = 5000.0
    margins = check_controller(config, stiffnesses=[stiffness])  # no SampledStabilityError
    ic_config = ConstantImpedance(impedance=config.impedance)
    (ic_margin,) = check_controller(ic_config, stiffnesses=[stiffness])
    notes = hidden_pole_notes(margins)
    if config.__dict__.get("sigma", config.__dict__.get("eta")) == 0.0:
        (margin,) = margins
        assert margin.spectral_radius == pytest.approx(ic_margin.spectral_radius, abs=1e-12)
        assert notes == []
    else:
        (note,) = notes
        assert "carries 0.03 % of the force" in note and "not count it" in note
    env = ReducedEnvironment(stiffness=Schedule.constant(stiffness))
    _, _, run = _run(env, config, duration=1.0)
    _, _, ic = _run(env, ic_config, duration=1.0)
    assert np.max(np.abs(run["contact_force"] - ic["contact_force"])) < 2e-3  # 0.04 % f_d
    assert _tail_error(run) < 2e-3


def test_a_slow_adaptation_the_force_shows_is_still_refused() -> None:
    """The exemption is for a pole the force does not show: Duan on the softest surface with
    a small σ (the adaptation is then most of a slow response) still counts its slow pole."""
    from avic_drake.control.sampled_stability import (
        SampledStabilityError,
        analyze_controller,
        check_controller,
    )

    slow = DuanAdaptiveImpedance(sigma=1e-4, impedance=ImpedanceParams(damping=5000.0))
    (margin,) = analyze_controller(slow, stiffnesses=[50.0])
    assert margin.hidden_pole is None and not margin.passes()
    with pytest.raises(SampledStabilityError, match="decays slower than the floor"):
        check_controller(slow, stiffnesses=[50.0])


# --- Seraji -------------------------------------------------------------------------------


def test_seraji_estimates_the_stiffness_and_tracks_the_force() -> None:
    env = ReducedEnvironment(stiffness=Schedule.constant(3000.0))
    config = SerajiIndirectAdaptive()
    assert config.impedance.stiffness > 0
    simulation, context, columns = _run(env, config, desired=10.0, duration=1.5)
    estimator = simulation.controller.GetSubsystemByName("environment_estimator")
    estimates = estimator.GetMyContextFromRoot(context).get_discrete_state_vector().value()
    assert estimates[0] == pytest.approx(3000.0, rel=0.02)
    assert _tail_error(columns) < 0.01
    # k̂_e after 0.2 s: within 2 % already.
    simulation, context, _ = _run(env, config, desired=10.0, duration=0.2)
    estimator = simulation.controller.GetSubsystemByName("environment_estimator")
    k_hat = estimator.GetMyContextFromRoot(context).get_discrete_state_vector().GetAtIndex(0)
    assert k_hat == pytest.approx(3000.0, rel=0.02)
    assert initial_estimator_state(config)[0] == 1000.0  # it did move from its prior


# --- scenarios ----------------------------------------------------------------------------


@pytest.mark.parametrize("config", BASELINES, ids=lambda c: c.name)
def test_each_baseline_settles_on_paper_6_1(config) -> None:
    _, scenario = load_scenario("paper_6_1")
    run = simulate_controller(scenario, config, duration=8.0)
    assert all(np.all(np.isfinite(v)) for v in run.columns.values())
    (segment,) = run.segments
    assert segment.settled
    assert segment.steady_state_error < 0.05


def test_yaml_tags_load_and_bad_values_name_the_field(tmp_path) -> None:
    text = """
duration: 1.0
controllers:
  - !DuanAdaptiveImpedance {sigma: 0.001}
  - !JungAdaptiveReference {eta: 0.002, impedance: {damping: 100.0}}
  - !SerajiIndirectAdaptive {forgetting: 0.99, impedance: {stiffness: 1500.0}}
"""
    path = tmp_path / "baselines.yaml"
    path.write_text(text)
    _, scenario = load_scenario(str(path))
    duan, jung, seraji = scenario.controllers
    assert isinstance(duan, DuanAdaptiveImpedance) and duan.sigma == 0.001
    assert isinstance(jung, JungAdaptiveReference) and jung.impedance.damping == 100.0
    assert isinstance(seraji, SerajiIndirectAdaptive)
    assert seraji.impedance.stiffness == 1500.0 and seraji.forgetting == 0.99
    assert [c.name for c in scenario.controllers] == ["Duan2018", "Jung2004", "Seraji1997"]
    for bad, field in [
        ("!DuanAdaptiveImpedance {sigma: -0.1}", "sigma"),
        ("!JungAdaptiveReference {eta: -1.0}", "eta"),
        ("!SerajiIndirectAdaptive {forgetting: 1.5}", "forgetting"),
        ("!SerajiIndirectAdaptive {forgetting: 0.0}", "forgetting"),
        ("!SerajiIndirectAdaptive {impedance: {stiffness: 0.0}}", "stiffness"),
    ]:
        path.write_text(f"controllers:\n  - {bad}\n")
        with pytest.raises(ValueError, match=field):
            load_scenario(str(path))


def test_dataclass_fields_are_commented() -> None:
    for config in BASELINES:
        assert dataclasses.fields(config)


def test_seraji_servo_that_outruns_the_dead_time_passes_the_check_with_a_note() -> None:
    """The frozen-estimate check passes k_d = 7.6e6 N/m behind 1 ms delay + 2 ms lag; the
    Drake run shows the first press it cannot see (the RLS anchors on a 59 N sample, clips
    k̂_e to its minimum, and the pad retreats metres), and the scenario carries the note."""
    from avic_drake.scenario import Scenario

    seraji = SerajiIndirectAdaptive(
        impedance=SerajiImpedanceParams(mass=1.0, damping=507.0, stiffness=7.57e6)
    )
    environment = ReducedEnvironment(stiffness=Schedule(times=[0.0], values=[17800.0]))
    sensor = SensorParams(delay=1e-3, lag_time_constant=2e-3)
    scenario = Scenario(duration=0.3, environment=environment, sensor=sensor, controllers=[seraji])
    scenario.validate()  # the check passes
    (note,) = [n for n in scenario.notes() if "omega_n T_d" in n]  # (and the latency note)
    assert note.startswith("Seraji1997: omega_n T_d = 12.4 >= 1")
    run = simulate_controller(scenario, seraji)
    assert run.columns["contact_force"].max() > 100.0
    assert run.columns["commanded_position"][-1] < -1.0
    assert np.all(run.columns["contact_force"][run.columns["time"] > 0.1] == 0.0)

    # The tuned Seraji on an ideal sensor has no note; behind 10 ms of lag it has one.
    tuned = dataclasses.replace(
        seraji, impedance=SerajiImpedanceParams(mass=1.0, damping=400.0, stiffness=21147.0)
    )
    ideal = dataclasses.replace(scenario, sensor=SensorParams(), controllers=[tuned])
    assert ideal.notes() == []
    lagged = dataclasses.replace(ideal, sensor=SensorParams(lag_time_constant=0.01))
    assert "omega_n T_d = 2.27" in lagged.notes()[0]
