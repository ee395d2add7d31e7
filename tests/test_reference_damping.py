"""The cell AVIC's two allowances for the robot it runs on (README "The reference that moves
on, and the pad that lags x_c"): ``damp_reference_velocity`` and ``robust.position_lag``.

A reference that keeps moving after contact is a ramp for the k_d = 0 force loop (Eq. 12),
which it absorbs with a force offset b ẋ_r; damping the commanded velocity removes it. The
position lag joins the schedule's dead time and the estimator's latency.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Gain,
    TrajectorySource,
    VectorLogSink,
)
from pydrake.trajectories import PiecewisePolynomial

from avic_drake.batch import simulate_batch
from avic_drake.batch_inputs import BatchError, BatchRun
from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
from avic_drake.control.errors import ControllerConfigError
from avic_drake.control.gain_schedule import (
    MAX_POSITION_LAG,
    RobustDefaults,
    loop_dead_time,
    scheduled_pi,
)
from avic_drake.control.impedance import ImpedanceParams, reference_drive
from avic_drake.plants.reduced import ReducedEnvironment
from avic_drake.scenario import Scenario
from avic_drake.schedule import Schedule
from avic_drake.simulation import simulate_controller
from avic_drake.systems.controller import MakeForceController

F_D = 15.0
STIFFNESS = 2000.0


def _spring_run(config, *, ramp_speed: float, duration: float = 1.5) -> np.ndarray:
    """The force [N] at 1 kHz of ``config`` on a spring f = k_e x_c (surface at 0) whose
    reference x_r = v t starts on the surface and ramps on at ``ramp_speed`` [m/s]."""
    builder = DiagramBuilder()
    controller = builder.AddSystem(MakeForceController(config, period=1e-3))
    reference = builder.AddSystem(
        TrajectorySource(
            PiecewisePolynomial.FirstOrderHold([0.0, 10.0], np.array([[0.0, 10.0 * ramp_speed]]))
        )
    )
    desired = builder.AddSystem(ConstantVectorSource([F_D]))
    spring = builder.AddSystem(Gain(STIFFNESS, 1))
    builder.Connect(reference.get_output_port(), controller.GetInputPort("reference_position"))
    builder.Connect(desired.get_output_port(), controller.GetInputPort("desired_force"))
    builder.Connect(controller.GetOutputPort("commanded_position"), spring.get_input_port())
    builder.Connect(spring.get_output_port(), controller.GetInputPort("measured_force"))
    log = builder.AddSystem(VectorLogSink(1, publish_period=1e-3))
    builder.Connect(spring.get_output_port(), log.get_input_port())
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(duration)
    return log.FindLog(simulator.get_context()).data()[0]


@pytest.mark.parametrize(
    "config",
    [
        AdaptiveVariableImpedance(schedule=False),
        AdaptiveVariableImpedance(),
        AdaptiveVariableImpedance(
            impedance=ImpedanceParams(damping=400.0, max_velocity=0.05),
            robust=RobustDefaults(pi_damping_fraction=1.0),
        ),
    ],
    ids=["paper", "robust", "cell-like"],
)
def test_damping_the_commanded_velocity_removes_the_ramp_offset(config) -> None:
    """A reference ramping on at 20 mm/s: Eq. 12 holds f above f_d by an offset (0.33 N for
    the paper's law after 1.5 s, 0.20 N for the robust one, measured); damping ẋ_c instead
    brings f to f_d (< 1 mN), and lowers the peak."""
    plain = _spring_run(config, ramp_speed=0.02)
    damped = _spring_run(dataclasses.replace(config, damp_reference_velocity=True), ramp_speed=0.02)
    assert plain[-1] - F_D > 0.1
    assert abs(damped[-1] - F_D) < 1e-3
    assert damped.max() < plain.max()


def test_a_reference_at_rest_runs_exactly_as_eq_12() -> None:
    """Without reference motion the option changes nothing (the reduced plant, 1e-12 N)."""
    environment = ReducedEnvironment(
        stiffness=Schedule.constant(STIFFNESS), desired_force=Schedule.constant(5.0)
    )
    runs = []
    for flag in (False, True):
        controller = AdaptiveVariableImpedance(damp_reference_velocity=flag)
        scenario = Scenario(duration=0.5, environment=environment)
        scenario.controllers = [controller]
        runs.append(simulate_controller(scenario, controller).columns["contact_force"])
    assert np.max(np.abs(runs[0] - runs[1])) < 1e-12
    assert runs[0].max() > 4.9


def test_reference_drive_is_the_damping_on_the_reference_velocity() -> None:
    assert reference_drive(3.0, 400.0, 0.0021, 0.0020, True, 1e-3) == pytest.approx(3.0 - 40.0)
    assert reference_drive(3.0, 400.0, 0.0021, 0.0020, False, 1e-3) == 3.0


def test_no_damping_of_the_reference_while_no_force_is_commanded() -> None:
    """f_d = 0 (the cell's approach and retract): the pad follows the reference."""
    builder = DiagramBuilder()
    config = AdaptiveVariableImpedance(damp_reference_velocity=True)
    controller = builder.AddSystem(MakeForceController(config, period=1e-3))
    reference = builder.AddSystem(
        TrajectorySource(PiecewisePolynomial.FirstOrderHold([0.0, 1.0], np.array([[0.0, 0.02]])))
    )
    builder.Connect(reference.get_output_port(), controller.GetInputPort("reference_position"))
    zero = builder.AddSystem(ConstantVectorSource([0.0]))
    builder.Connect(zero.get_output_port(), controller.GetInputPort("desired_force"))
    builder.Connect(zero.get_output_port(), controller.GetInputPort("measured_force"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.5)
    x_c = controller.GetOutputPort("commanded_position").Eval(
        controller.GetMyContextFromRoot(simulator.get_context())
    )[0]
    assert x_c == pytest.approx(0.01, abs=1e-9)


def test_the_options_are_validated_and_the_batch_engine_refuses_the_reference_damping() -> None:
    for bad in (1, "yes", None):
        with pytest.raises(ControllerConfigError, match="AVIC.damp_reference_velocity"):
            AdaptiveVariableImpedance(damp_reference_velocity=bad).validate()
    for bad in (-0.01, MAX_POSITION_LAG * 1.5, float("nan")):
        with pytest.raises(ControllerConfigError, match="robust.position_lag"):
            AdaptiveVariableImpedance(robust=RobustDefaults(position_lag=bad)).validate()
    with pytest.raises(BatchError, match="damp_reference_velocity"):
        simulate_batch(
            [BatchRun(controller=AdaptiveVariableImpedance(damp_reference_velocity=True))],
            duration=0.01,
        )
    # IC has neither option: the baseline keeps Eq. 9.
    assert not hasattr(ConstantImpedance(), "damp_reference_velocity")


def test_position_lag_joins_the_dead_time_and_the_estimator_latency() -> None:
    """T_d and the latency grow by the lag, as if it were the sensor's."""
    lagged = AdaptiveVariableImpedance(robust=RobustDefaults(position_lag=0.01))
    plain = AdaptiveVariableImpedance()
    assert lagged.dead_time(1e-3) == pytest.approx(loop_dead_time(1e-3, 0.0, 0.01))
    expected = plain.dead_time(1e-3, 0.002, 0.013)
    assert lagged.dead_time(1e-3, 0.002, 0.003) == pytest.approx(expected)
    latency = lagged.resolved_estimator(1e-3).latency - plain.resolved_estimator(1e-3).latency
    assert latency == 10
    # The schedule runs slower gains behind it: the PI crossover min(.., 0.3 / T_d) drops.
    assert lagged.schedule_context(1e-3).dead_time > 5 * plain.schedule_context(1e-3).dead_time


def test_integral_ratio_zero_runs_pi_mode_without_the_integral() -> None:
    """``robust.integral_ratio: 0``: k_i = 0 (scalar and batch arrays), the loop is type 1
    through the k_d = 0 impedance and still settles on f_d; the batch engine equals the
    diagram (1e-12 N); anything else below 1 is refused naming the field."""
    off = RobustDefaults(integral_ratio=0.0)
    args = dict(mass=1.0, damping=400.0, dead_time=0.0115, period=1e-3, desired_force=15.0)
    args["noise_std"] = 0.0
    _, _, ki = scheduled_pi(off, stiffness=2500.0, **args)
    assert ki == 0.0
    assert RobustDefaults().integral_ratio == 0.0  # the default since iteration 8
    _, _, ki_on = scheduled_pi(RobustDefaults(integral_ratio=5.0), stiffness=2500.0, **args)
    assert ki_on > 0
    mixed = RobustDefaults(integral_ratio=np.array([0.0, 5.0]))
    _, _, kis = scheduled_pi(mixed, stiffness=np.array([2500.0, 2500.0]), **args)
    assert kis[0] == 0.0 and kis[1] == pytest.approx(ki_on)
    for bad in (0.5, 1.0):
        with pytest.raises(ControllerConfigError, match=r"integral_ratio must be > 1 or 0"):
            RobustDefaults(integral_ratio=bad).validate()
    with pytest.raises(ControllerConfigError, match=r"robust.integral_ratio must be"):
        RobustDefaults(integral_ratio=-1.0).validate()

    controller = AdaptiveVariableImpedance(
        impedance=ImpedanceParams(damping=400.0, max_velocity=0.05),
        robust=RobustDefaults(pi_damping_fraction=1.0, integral_ratio=0.0),
    )
    environment = ReducedEnvironment(
        stiffness=Schedule.constant(2500.0), desired_force=Schedule.constant(F_D)
    )
    batch = simulate_batch(
        [BatchRun(controller=controller, environment=environment)],
        duration=1.5,
        columns=("contact_force",),
    ).columns["contact_force"][0]
    scenario = Scenario(duration=1.5, environment=environment)
    scenario.controllers = [controller]
    diagram = simulate_controller(scenario, controller).columns["contact_force"]
    assert np.max(np.abs(batch - diagram)) < 1e-12
    assert abs(diagram[-1] - F_D) < 1e-3
