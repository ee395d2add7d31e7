"""The reduced 1-D contact environment: the paper's Simulink model (Sect. 6, Fig. 9).

A perfect inner position loop (x = x_c, the paper's assumption in Sect. 3.2),
a spring environment f_e = k_e(t) max(x - x_e(t), 0) (Eq. 3, unilateral), and
the reference x_r the controller is given: the surface estimate x̂_e = x_e + δx_e
(Sect. 3.3), where the surface may move (a curved surface, Eq. 11).
"""

import dataclasses
import math

from pydrake.systems.framework import (
    BasicVector,
    Context,
    Diagram,
    DiagramBuilder,
    LeafSystem,
    OutputPort,
)
from pydrake.systems.primitives import ConstantVectorSource

from avic_drake.bounds import FORCE_WHY, MAX_FORCE
from avic_drake.control import _array as xp
from avic_drake.control._array import Real
from avic_drake.control.config import ControllerConfig
from avic_drake.control.ripple_filter import AUTO_WINDOW
from avic_drake.environment import ElementHandle, EnvironmentHandle
from avic_drake.recording import AddSignalLogger, SignalLog
from avic_drake.schedule import Schedule, ScheduleError
from avic_drake.systems.controller import MakeForceController
from avic_drake.systems.schedule_source import MakeScheduleSource
from avic_drake.systems.sensor import AddForceSensor, SensorParams
from avic_drake.validation import Rule, check_fields, check_stiffness_range

#: Largest surface amplitude and reference offset [m] (and drift [m/s]) of the 1-D plant:
#: a supporting pad's travel is centimetres; 1e300 overflowed the run (an audit).
MAX_TRAVEL = 1.0
TRAVEL_WHY = "a pad's travel"


@dataclasses.dataclass(kw_only=True)
class SurfaceMotion:
    """x_e(t) = amplitude sin(2π frequency t) + velocity t [m]; all zero: a flat, fixed surface."""

    # Amplitude of the surface's sinusoidal motion [m].
    amplitude: float = 0.0
    # Its frequency [Hz]; in [0, 1/(2 T)), T the control period (ReducedEnvironment.validate:
    # at or above the Nyquist frequency the sampled motion aliases).
    frequency: float = 0.0
    # Steady drift of the surface along the normal [m/s].
    velocity: float = 0.0

    def position(self, time: float) -> float:
        return (
            self.amplitude * math.sin(2.0 * math.pi * self.frequency * time) + self.velocity * time
        )


@dataclasses.dataclass(kw_only=True)
class ReducedEnvironment:
    """The paper's simulation plant: spring environment, perfect position loop, f_d schedule."""

    # Desired force f_d(t) [N], piecewise constant; every value in [0, MAX_FORCE = 1e5].
    desired_force: Schedule = dataclasses.field(default_factory=lambda: Schedule.constant(5.0))
    # Control (and logging) period [s]; in (0, 0.01]. The paper's DAQ samples at 1 kHz.
    control_period: float = 1e-3

    # Environment stiffness k_e(t) [N/m]; every value > 0.
    stiffness: Schedule = dataclasses.field(default_factory=lambda: Schedule.constant(500.0))
    # Motion of the surface x_e(t) (Eq. 11: a curved surface).
    surface: SurfaceMotion = dataclasses.field(default_factory=SurfaceMotion)
    # δx_e = x̂_e - x_e [m]: error of the surface position the controller is given.
    reference_offset: float = 0.0
    # True: x̂_e(t) follows the surface motion; False: the controller assumes a fixed surface.
    reference_follows_surface: bool = True
    # [k_min, k_max] [N/m] the sampled-loop check covers besides the schedule's k_e values
    # (control/sampled_stability.py); empty: only the values the schedule runs.
    stiffness_range: list[float] = dataclasses.field(default_factory=list)

    def validate(self, prefix: str = "environment") -> None:
        """Raise ScheduleError naming the first bad field."""
        self.desired_force.validate(
            f"{prefix}.desired_force", minimum=0.0, maximum=MAX_FORCE, unit="N", why=FORCE_WHY
        )
        check_fields(
            self,
            prefix,
            {
                "control_period": Rule(lo=0.0, hi=0.01, lo_open=True, unit="s"),
                "reference_offset": Rule(lo=-MAX_TRAVEL, hi=MAX_TRAVEL, unit="m", why=TRAVEL_WHY),
            },
            error=ScheduleError,
        )
        self.stiffness.validate(f"{prefix}.stiffness", minimum=0.0, strict=True)
        nyquist = 0.5 / self.control_period
        check_fields(
            self.surface,
            f"{prefix}.surface",
            {
                "amplitude": Rule(lo=-MAX_TRAVEL, hi=MAX_TRAVEL, unit="m", why=TRAVEL_WHY),
                "frequency": Rule(
                    lo=0.0,
                    hi=nyquist,
                    hi_open=True,
                    unit="Hz",
                    why=f"below the Nyquist frequency 1/(2 T) of control_period T = "
                    f"{self.control_period:g} s: the plant and the log sample the surface "
                    "once per period, so a faster motion aliases",
                ),
                "velocity": Rule(
                    lo=-MAX_TRAVEL, hi=MAX_TRAVEL, unit="m/s", why="1 m of travel per second"
                ),
            },
            error=ScheduleError,
        )
        if not isinstance(self.reference_follows_surface, bool):
            raise ScheduleError(f"{prefix}.reference_follows_surface must be true or false")
        if self.stiffness_range:
            check_stiffness_range(
                self.stiffness_range, f"{prefix}.stiffness_range", error=ScheduleError
            )

    @property
    def has_geometry(self) -> bool:
        """A 1-D plant: nothing to show in Meshcat."""
        return False

    def segment_times(self, duration: float) -> list[float]:
        """Start times of the segments of constant schedules (f_d and k_e), in [0, duration)."""
        times = set(self.desired_force.times) | set(self.stiffness.times)
        return sorted(t for t in times if t < duration)

    def check_controllers(self, controllers: list) -> None:
        """Every controller config runs on the reduced plant, but an automatic force filter
        (``force_filter_window: 0`` follows a milling cell's tooth-passing frequency)."""
        for controller in controllers:
            self.resolve_controller(controller)

    def resolve_controller(self, controller):
        """``controller`` itself; ScheduleError for an automatic force filter window."""
        if getattr(controller, "force_filter_window", None) == AUTO_WINDOW:
            raise ScheduleError(
                f"controllers: {controller.name}.force_filter_window = 0 (automatic) follows "
                "the tooth-passing frequency of a TrimmingCell's milling; the reduced plant "
                "has none: give the window in samples (1 = no filter)"
            )
        return controller

    def filter_notes(self, controllers: list) -> list[str]:
        """None: the reduced plant has no cutting-force ripple."""
        return []

    def force_scale(self) -> float:
        """The largest force [N] a settled loop meets: the largest f_d, times the largest
        step up of k_e (at a fixed penetration a step k_1 -> k_2 multiplies the force by
        k_2 / k_1 at once). The watchdog's envelope and summary.py's bound are multiples of
        it: a 100x step (50 -> 5000 N/m) on a settled 5 N was "diverged" at 500 N."""
        values = self.stiffness.values
        steps = [after / before for before, after in zip(values[:-1], values[1:], strict=True)]
        return max(self.desired_force.values) * max([1.0, *steps])

    def stability_stiffnesses(
        self, duration: float | None = None
    ) -> tuple[tuple[float, float] | None, list[float]]:
        """(range, exact k_e values) the sampled-loop check covers: every k_e the stiffness
        schedule runs (within ``duration`` [s] if given: a breakpoint at or after the end is
        never reached), plus ``stiffness_range`` if one is declared (None otherwise)."""
        declared = tuple(self.stiffness_range) if self.stiffness_range else None
        pairs = zip(self.stiffness.times, self.stiffness.values, strict=True)
        reached = [k for t, k in pairs if duration is None or t < duration or t == 0]
        return declared, sorted(set(reached))

    def MakeSimulation(self, *, sensor: SensorParams, controller: ControllerConfig, meshcat=None):
        """The plant around ``controller`` as an EnvironmentHandle (``meshcat`` is unused)."""
        simulation = MakeReducedSimulation(
            environment=self, sensor=sensor, controller=controller, period=self.control_period
        )
        return EnvironmentHandle(
            diagram=simulation.diagram,
            log=simulation.log,
            set_initial_conditions=lambda context: simulation.SetInitialConditions(context, self),
            elements=[ElementHandle("element")],
            period=self.control_period,
        )

    def surface_position(self, time: float) -> float:
        return self.surface.position(time)

    def reference_position(self, time: float) -> float:
        surface = self.surface_position(time) if self.reference_follows_surface else 0.0
        return surface + self.reference_offset


def contact_force(stiffness: Real, commanded_position: Real, surface_position: Real) -> Real:
    """Eq. 3 with x = x_c, unilateral: k_e max(x_c - x_e, 0) (floats or (N,) arrays)."""
    return stiffness * xp.maximum(commanded_position - surface_position, 0.0)


class ReducedContactEnvironment(LeafSystem):
    """f_e = k_e(t) max(x_c - x_e(t), 0): Eq. 3 with x = x_c and no tension.

    .. pydrake_system::
        name: ReducedContactEnvironment
        input_ports:
        - commanded_position
        output_ports:
        - contact_force
        - surface_position
        - reference_position
    """

    def __init__(self, config: ReducedEnvironment):
        super().__init__()
        self._config = config
        # Shortcuts (same values): a one-value stiffness schedule, a surface that never moves.
        stiffness = config.stiffness
        self._constant_stiffness = stiffness.values[0] if len(stiffness.values) == 1 else None
        motion = config.surface
        self._static_surface = motion.amplitude == 0 and motion.velocity == 0  # as _time_signals
        self._command = self.DeclareVectorInputPort("commanded_position", 1)
        time_and_input = {self.time_ticket(), self.input_port_ticket(self._command.get_index())}
        self.DeclareVectorOutputPort("contact_force", 1, self._CalcContactForce, time_and_input)
        self.DeclareVectorOutputPort("surface_position", 1, self._CalcSurface, {self.time_ticket()})
        self.DeclareVectorOutputPort(
            "reference_position", 1, self._CalcReference, {self.time_ticket()}
        )

    def _CalcContactForce(self, context: Context, output: BasicVector) -> None:
        config = self._config
        if self._constant_stiffness is not None and self._static_surface:
            stiffness, surface = self._constant_stiffness, 0.0
        else:
            time = context.get_time()
            stiffness = config.stiffness.value_at(time)
            surface = config.surface_position(time)
        output.SetAtIndex(0, contact_force(stiffness, self._command.Eval(context).item(), surface))

    def _CalcSurface(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, self._config.surface_position(context.get_time()))

    def _CalcReference(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, self._config.reference_position(context.get_time()))


@dataclasses.dataclass
class ReducedSimulation:
    """What a caller needs from the reduced diagram."""

    diagram: Diagram
    controller: Diagram
    log: SignalLog

    def SetInitialConditions(self, root_context: Context, environment: ReducedEnvironment) -> None:
        """At rest, touching the surface: e_x(0) = x_e(0) - x̂_e(0) so x_c(0) = x_e(0)."""
        impedance = self.controller.GetSubsystemByName("impedance_law")
        context = impedance.GetMyMutableContextFromRoot(root_context)
        offset = environment.surface_position(0.0) - environment.reference_position(0.0)
        state = context.get_mutable_discrete_state_vector()
        state.SetAtIndex(0, offset)  # e_x; the law's other states keep their defaults
        state.SetAtIndex(1, 0.0)


def _time_signals(
    builder: DiagramBuilder, plant: ReducedContactEnvironment, environment: ReducedEnvironment
) -> tuple[OutputPort, OutputPort]:
    """x_e(t) and x̂_e(t): the plant's ports, or C++ constants if the surface does not move.

    Constants give the same values (x_e = 0, x̂_e = δx_e) without a Python call per step.
    """
    motion = environment.surface
    if motion.amplitude != 0 or motion.velocity != 0:
        return plant.GetOutputPort("surface_position"), plant.GetOutputPort("reference_position")
    surface = builder.AddNamedSystem(
        "surface_position", ConstantVectorSource([environment.surface_position(0.0)])
    )
    reference = builder.AddNamedSystem(
        "reference_position", ConstantVectorSource([environment.reference_position(0.0)])
    )
    return surface.get_output_port(), reference.get_output_port()


def MakeReducedSimulation(
    *,
    environment: ReducedEnvironment,
    sensor: SensorParams,
    controller: ControllerConfig,
    period: float = 1e-3,
) -> ReducedSimulation:
    """The 1-D plant of Sect. 6 closed around ``controller`` (Fig. 9), with a signal log."""
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("environment", ReducedContactEnvironment(environment))
    force_sensor = AddForceSensor(builder, sensor, period=period)
    desired = builder.AddNamedSystem("desired_force", MakeScheduleSource(environment.desired_force))
    force_controller = builder.AddNamedSystem(
        "force_controller",
        # x_r is x̂_e(t) + δx_e here: the estimator measures the press against it.
        MakeForceController(
            controller, period=period, sensor=sensor, reference_tracks_surface=True
        ),
    )
    builder.Connect(plant.GetOutputPort("contact_force"), force_sensor.GetInputPort("true_force"))
    surface, reference = _time_signals(builder, plant, environment)
    builder.Connect(
        force_sensor.GetOutputPort("measured_force"),
        force_controller.GetInputPort("measured_force"),
    )
    builder.Connect(desired.get_output_port(), force_controller.GetInputPort("desired_force"))
    builder.Connect(
        reference,
        force_controller.GetInputPort("reference_position"),
    )
    builder.Connect(
        force_controller.GetOutputPort("commanded_position"),
        plant.GetInputPort("commanded_position"),
    )
    log = AddSignalLogger(
        builder,
        {
            "desired_force": desired.get_output_port(),
            "measured_force": force_sensor.GetOutputPort("measured_force"),
            "contact_force": plant.GetOutputPort("contact_force"),
            "damping": force_controller.GetOutputPort("damping"),
            "damping_force": force_controller.GetOutputPort("damping_force"),
            "mode": force_controller.GetOutputPort("mode"),
            "commanded_position": force_controller.GetOutputPort("commanded_position"),
            "surface_position": surface,
        },
        period=period,
        force_scale=environment.force_scale(),
    )
    diagram = builder.Build()
    diagram.set_name(f"reduced_{controller.name}")
    return ReducedSimulation(diagram=diagram, controller=force_controller, log=log)
