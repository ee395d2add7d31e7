"""Builds the force controller diagram: the same ports for IC and AVIC, for any plant."""

from __future__ import annotations

from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from avic_drake.control.config import (
    AdaptiveVariableImpedance,
    ConstantImpedance,
    ControllerConfig,
)
from avic_drake.control.errors import ControllerConfigError
from avic_drake.control.ripple_filter import require_resolved_window
from avic_drake.control.switching import Mode
from avic_drake.systems.baselines import BASELINE_CONFIGS, MakeBaselineController
from avic_drake.systems.force_error import ForceErrorEstimator
from avic_drake.systems.fuzzy_damping import FuzzyDampingLaw
from avic_drake.systems.impedance import ImpedanceLaw
from avic_drake.systems.mode_switch import FuzzyPiSwitch
from avic_drake.systems.pi_damping import PiDampingLaw
from avic_drake.systems.ripple_filter import MovingAverageForceFilter
from avic_drake.systems.sensor import SensorParams
from avic_drake.systems.stiffness_estimator import StiffnessNoiseEstimator
from avic_drake.validation import check_range

#: Input ports of every controller diagram.
CONTROLLER_INPUTS = ("measured_force", "desired_force", "reference_position")
#: Output ports of every controller diagram.
CONTROLLER_OUTPUTS = (
    "commanded_position",
    "force_error",
    "damping",
    "damping_force",
    "mode",
)


def MakeForceController(
    config: ControllerConfig,
    *,
    period: float = 1e-3,
    sensor: SensorParams | None = None,
    reference_tracks_surface: bool = False,
) -> Diagram:
    """Returns a Diagram named after ``config.name``, running at 1/period.

    Inputs: measured_force [N], desired_force [N], reference_position x_r [m]
    (along the contact normal). Outputs: commanded_position x_c [m],
    force_error e_f [N], damping b_d + Δb [N s/m], damping_force u [N] (PI
    branch), mode (Mode: 0 IC, 1 fuzzy, 2 PI). The position is along the
    contact normal, positive into the surface, in whatever frame the plant uses.
    ``sensor`` (the scenario's force sensor; default ideal) sets the loop dead time and the
    estimator latency of the scheduled AVIC (``AdaptiveVariableImpedance.schedule``), which
    adds a ``StiffnessNoiseEstimator`` inside the diagram; ``force_filter_window`` > 1 adds a
    ``MovingAverageForceFilter`` in front of everything AVIC reads the force through. The
    external ports stay the same.
    ``reference_tracks_surface`` is the plant's word that x_r is its estimate of the surface
    (the reduced plant: x̂_e(t) + δx_e, moving with a known surface): the estimator then
    measures the press on e_x = x_c - x_r, so the surface's known motion is not read as
    stiffness (README "Iteration 7: the press measured against the surface"). False (the cell, whose
    reference is the supervisor's path into a surface at rest): on x_c.
    ControllerConfigError if ``config`` or ``period`` (finite, in (0, 0.01] s) breaks a rule.
    """
    if isinstance(config, BASELINE_CONFIGS):
        return MakeBaselineController(config, period=period)
    config.validate()
    check_range(period, "period", 0.0, 0.01, lo_open=True, unit="s", error=ControllerConfigError)
    builder = DiagramBuilder()
    estimator = builder.AddNamedSystem(
        "force_error_estimator",
        ForceErrorEstimator(
            period=period,
            rate_filter_time_constant=getattr(config, "rate_filter_time_constant", 0.0),
        ),
    )
    adaptive = isinstance(config, AdaptiveVariableImpedance)
    law_impedance = config.law_impedance() if adaptive else config.impedance
    damp_reference = adaptive and config.damp_reference_velocity
    impedance = builder.AddNamedSystem(
        "impedance_law",
        ImpedanceLaw(law_impedance, period=period, damp_reference_velocity=damp_reference),
    )
    window = require_resolved_window(config)
    if window > 1:
        # AVIC acts on the moving average of the measured force (control/ripple_filter.py).
        force_filter = builder.AddNamedSystem(
            "force_filter", MovingAverageForceFilter(window, period=period)
        )
        builder.ExportInput(force_filter.GetInputPort("measured_force"), "measured_force")
        measured = force_filter.GetOutputPort("filtered_force")
        builder.Connect(measured, estimator.GetInputPort("measured_force"))
    else:
        builder.ExportInput(estimator.GetInputPort("measured_force"), "measured_force")
        measured = None
    desired = builder.ExportInput(estimator.GetInputPort("desired_force"), "desired_force")
    if damp_reference:
        builder.ConnectInput(desired, impedance.GetInputPort("desired_force"))
    builder.ExportInput(impedance.GetInputPort("reference_position"), "reference_position")
    error = estimator.GetOutputPort("force_error")
    builder.Connect(error, impedance.GetInputPort("force_error"))

    if adaptive:
        sensor = sensor or SensorParams()
        delay, lag = sensor.delay, sensor.lag_time_constant
        schedule = config.schedule_context(period, delay, lag)
        fuzzy = builder.AddNamedSystem(
            "fuzzy_damping_law", FuzzyDampingLaw(config.fuzzy, schedule=schedule)
        )
        switch = builder.AddNamedSystem(
            "fuzzy_pi_switch", FuzzyPiSwitch(config.switch, period=period, schedule=schedule)
        )
        pi = builder.AddNamedSystem(
            "pi_damping_law",
            PiDampingLaw(config.pi, law_impedance, period=period, schedule=schedule),
        )
        if schedule is not None:
            stiffness = builder.AddNamedSystem(
                "stiffness_noise_estimator",
                StiffnessNoiseEstimator(
                    config.resolved_estimator(period, delay, lag), period=period
                ),
            )
            if measured is None:
                builder.ConnectInput("measured_force", stiffness.GetInputPort("measured_force"))
            else:
                builder.Connect(measured, stiffness.GetInputPort("measured_force"))
            press = "position_error" if reference_tracks_surface else "commanded_position"
            builder.Connect(
                impedance.GetOutputPort(press), stiffness.GetInputPort("press_position")
            )
            k_hat = stiffness.GetOutputPort("stiffness_estimate")
            sigma = stiffness.GetOutputPort("noise_std_estimate")
            builder.Connect(k_hat, fuzzy.GetInputPort("stiffness_estimate"))
            builder.ConnectInput(desired, fuzzy.GetInputPort("desired_force"))
            builder.Connect(k_hat, pi.GetInputPort("stiffness_estimate"))
            builder.Connect(sigma, pi.GetInputPort("noise_std_estimate"))
            builder.Connect(
                pi.GetOutputPort("damping_increment"), switch.GetInputPort("pi_damping_increment")
            )
            builder.ConnectInput(desired, switch.GetInputPort("desired_force"))
            builder.Connect(sigma, switch.GetInputPort("noise_std_estimate"))
            identified = stiffness.GetOutputPort("stiffness_identified")
            builder.Connect(identified, pi.GetInputPort("stiffness_identified"))
            builder.Connect(identified, switch.GetInputPort("stiffness_identified"))
        builder.Connect(error, fuzzy.GetInputPort("force_error"))
        builder.Connect(
            estimator.GetOutputPort("force_error_rate"), fuzzy.GetInputPort("force_error_rate")
        )
        builder.Connect(error, switch.GetInputPort("force_error"))
        builder.Connect(error, pi.GetInputPort("force_error"))
        builder.ConnectInput(desired, pi.GetInputPort("desired_force"))
        fuzzy_increment = fuzzy.GetOutputPort("damping_increment")
        builder.Connect(fuzzy_increment, switch.GetInputPort("fuzzy_damping_increment"))
        builder.Connect(fuzzy_increment, pi.GetInputPort("fuzzy_damping_increment"))
        builder.Connect(switch.GetOutputPort("mode"), pi.GetInputPort("mode"))
        builder.Connect(
            impedance.GetOutputPort("velocity_error"), pi.GetInputPort("velocity_error")
        )
        builder.Connect(pi.GetOutputPort("damping_force"), switch.GetInputPort("pi_damping_force"))
        increment = switch.GetOutputPort("damping_increment")
        damping_force = switch.GetOutputPort("damping_force")
        mode = switch.GetOutputPort("mode")
    elif isinstance(config, ConstantImpedance):
        zero = builder.AddNamedSystem("zero", ConstantVectorSource([0.0]))
        constant = builder.AddNamedSystem(
            "constant_mode", ConstantVectorSource([float(Mode.CONSTANT)])
        )
        increment = damping_force = zero.get_output_port()
        mode = constant.get_output_port()
    else:
        raise TypeError(f"unknown controller configuration {type(config).__name__}")

    builder.Connect(increment, impedance.GetInputPort("damping_increment"))
    builder.Connect(damping_force, impedance.GetInputPort("damping_force"))
    builder.ExportOutput(impedance.GetOutputPort("commanded_position"), "commanded_position")
    builder.ExportOutput(error, "force_error")
    builder.ExportOutput(impedance.GetOutputPort("damping"), "damping")
    builder.ExportOutput(damping_force, "damping_force")
    builder.ExportOutput(mode, "mode")
    diagram = builder.Build()
    diagram.set_name(config.name)
    return diagram
