"""The trimming cell's configuration: dataclasses loaded from YAML, and their validation.

Importing it builds nothing (no multibody builder, no model parsing): ``avic_drake.scenario``
reads a ``!TrimmingCell`` through these types, and ``MakeSimulation`` imports the builder
only when a run starts.
"""

import dataclasses
import math
from typing import TYPE_CHECKING

from pydrake.multibody.plant import MultibodyPlantConfig

from avic_drake.cell.cutting import MillingConfigError, MillingParams
from avic_drake.cell.names import (
    CELL_DIRECTIVES_URL,
    SUPPORT_POINTS,
    SUPPORT_ROBOTS,
    TRIM_END,
    TRIM_START,
)
from avic_drake.cell.panel_push import PanelPush
from avic_drake.cell.sequencing import SupervisorParams
from avic_drake.control.ripple_filter import (
    AUTO_WINDOW,
    TOOTH_GAIN_TOLERANCE,
    TOOTH_MAX_SPAN,
    moving_average_gain,
    tooth_window,
)
from avic_drake.control.sampled_stability import DEFAULT_STIFFNESS_RANGE
from avic_drake.errors import ConfigError
from avic_drake.validation import (
    POSITIVE,
    Rule,
    check_fields,
    check_plant_config,
    check_stiffness_range,
)

if TYPE_CHECKING:
    from avic_drake.environment import EnvironmentHandle


#: Name of the run without support (``TrimmingCell.compare_unsupported``).
NO_SUPPORT_RUN = "no_support"


class CellConfigError(ConfigError):
    """A trimming-cell setting is invalid or cannot be realised (e.g. an unreachable support
    point); raised before anything is simulated, with the field or robot and point named."""


@dataclasses.dataclass(kw_only=True)
class InnerLoopParams:
    """Joint PD gains and differential-IK limits of every robot's position loop."""

    # Factors on the SDF's drake:controller_gains (p, d) of every robot joint; > 0.
    stiffness_scale: float = 1.0
    damping_scale: float = 1.0
    # Fraction of the SDF joint velocity limits differential IK may command; in (0, 1].
    joint_velocity_fraction: float = 0.5
    # Margin kept from the SDF joint position limits by differential IK and IK [rad]; >= 0
    # and less than half the narrowest joint range of the robots (checked with the models).
    joint_limit_margin: float = 0.02

    def validate(self, prefix: str = "inner_loop") -> None:
        check_fields(
            self,
            prefix,
            {
                "stiffness_scale": POSITIVE,
                "damping_scale": POSITIVE,
                "joint_velocity_fraction": Rule(lo=0.0, hi=1.0, lo_open=True),
                "joint_limit_margin": Rule(lo=0.0, unit="rad"),
            },
            error=CellConfigError,
        )


@dataclasses.dataclass(kw_only=True)
class SupportVisit:
    """One support point a supporting element visits, in order."""

    # Support point frame of the workpiece (support_point_1 or support_point_2).
    support_point: str = "support_point_1"
    # δx_e = x̂_e - x_e [m]: the controller is told the surface is this much deeper along n.
    surface_position_error: float = 0.003
    # Time the force is held after contact [s]; > 0.
    hold_duration: float = 5.0
    # Earliest time the move to this point may start [s]; >= 0.
    start_time: float = 0.0


@dataclasses.dataclass(kw_only=True)
class SupportElement:
    """A support robot and the points it visits (its own force controller, same config)."""

    # Model instance name: support_robot_1 or support_robot_2.
    robot: str = "support_robot_1"
    # Visits, in order.
    visits: list[SupportVisit] = dataclasses.field(
        default_factory=lambda: [
            SupportVisit(support_point="support_point_1"),
            SupportVisit(support_point="support_point_2"),
        ]
    )


@dataclasses.dataclass(kw_only=True)
class VisualizationParams:
    """Meshcat recording written as replay_<controller>.html."""

    # Record the run into replay_<controller>.html (a headless Meshcat is created if none is given).
    record: bool = True
    # Frame rate of the visualizers and the recording [1/s]; in [1, 120].
    frames_per_second: float = 32.0
    # Show contact force arrows and hydroelastic contact surfaces (ContactVisualizer).
    contact_forces: bool = True


@dataclasses.dataclass(kw_only=True)
class RigidHingePanel:
    """The rigid panel on a hinge with a torsional spring (``models/workpiece.sdf``, loaded by
    ``cell.dmd.yaml``): 4500 / 500 N/m at the support points, one mode. Fast; the default."""


@dataclasses.dataclass(kw_only=True)
class FlexiblePanel:
    """The flexible PC/ABS cantilever plate, a chain of strips (``models/flexible_panel.sdf``,
    loaded by ``cell_flexible.dmd.yaml``; avic_drake.process.flexible_panel). Its stiffness at
    the support points and its modes follow from the plate's geometry and material."""

    # Apply the twist joints' warping coupling (PanelWarping, on the plant's applied
    # generalized force input); without it the torsion mode is 18 % low.
    warping: bool = True


def _DefaultPlantConfig() -> MultibodyPlantConfig:
    return MultibodyPlantConfig(
        time_step=1e-3,
        discrete_contact_approximation="similar",  # SAP solver; see the scenarios
        contact_model="hydroelastic_with_fallback",
    )


@dataclasses.dataclass(kw_only=True)
class TrimmingCell:
    """The multibody trimming cell: models, supporting elements, milling, inner loop."""

    # Model directives (package:// URL or path). They must load the selected workpiece:
    # cell.dmd.yaml the rigid hinge panel, cell_flexible.dmd.yaml the flexible one.
    directives: str = CELL_DIRECTIVES_URL
    # The panel: `!RigidHingePanel {}` (default) or `!FlexiblePanel {...}`.
    workpiece: RigidHingePanel | FlexiblePanel = dataclasses.field(default_factory=RigidHingePanel)
    # False: no support element touches the panel (every support robot holds HOME): the panel
    # alone under the same cut. The controllers still run (and are named), idle.
    support: bool = True
    # Also run the panel alone under the same cut (as `support: false`), first, reported as
    # the run NO_SUPPORT_RUN, through the same run loop.
    compare_unsupported: bool = False
    # Plant time step [s] (= the control and logging period; in (0, 0.01]), contact model,
    # SAP (pydrake's own config).
    plant_config: MultibodyPlantConfig = dataclasses.field(default_factory=_DefaultPlantConfig)
    # Supporting elements; robots unique. Support robots not listed hold HOME.
    support_elements: list[SupportElement] = dataclasses.field(
        default_factory=lambda: [SupportElement()]
    )
    # Phase sequencing and force limits shared by every element.
    supervisor: SupervisorParams = dataclasses.field(default_factory=SupervisorParams)
    # Joint PD gains and differential IK limits.
    inner_loop: InnerLoopParams = dataclasses.field(default_factory=InnerLoopParams)
    # Cutting-force model and the milling robot's schedule.
    milling: MillingParams = dataclasses.field(default_factory=MillingParams)
    # Fault/test loads on the panel (none by default).
    panel_pushes: list[PanelPush] = dataclasses.field(default_factory=list)
    # Recording / live view.
    visualization: VisualizationParams = dataclasses.field(default_factory=VisualizationParams)
    # [k_min, k_max] [N/m]: the contact stiffness the force loop sees at any support point,
    # which the sampled-loop check covers (control/sampled_stability.py). The default
    # brackets the pad in series with the panel, ~460 N/m (point 2) to ~2500 N/m (point 1),
    # and the pad alone (~6e3 N/m), which is what the loop sees above the panel's mode:
    # a factor 2.3 below the softest and 1.7 above the stiffest. Empty: "unknown stiffness",
    # sampled_stability.DEFAULT_STIFFNESS_RANGE = (50, 1e5) N/m.
    stiffness_range: list[float] = dataclasses.field(default_factory=lambda: [200.0, 1e4])

    @property
    def control_period(self) -> float:
        """The cell runs plant, sensor, controller and log at one rate: the plant's step [s]."""
        return self.plant_config.time_step

    @property
    def has_geometry(self) -> bool:
        """The cell has a scene to show in Meshcat."""
        return True

    def force_scale(self) -> float:
        """The largest force [N] a settled support meets: the supervisor's hold force (the
        watchdog's envelope and summary.py's bound are multiples of it)."""
        return float(self.supervisor.hold_force)

    def segment_times(self, duration: float) -> list[float]:
        """No schedule segments: a cell run's segments are the holds its elements report."""
        return []

    def stability_stiffnesses(
        self, duration: float | None = None
    ) -> tuple[tuple[float, float] | None, list[float]]:
        """(range, exact k_e values) the sampled-loop check covers: ``stiffness_range``,
        or DEFAULT_STIFFNESS_RANGE when it is empty; no exact values (the cell has no
        stiffness schedule)."""
        if self.stiffness_range:
            return tuple(self.stiffness_range), []
        return DEFAULT_STIFFNESS_RANGE, []

    def check_controllers(self, controllers: list) -> None:
        """CellConfigError if a controller cannot run in the cell."""
        if self.compare_unsupported and any(c.name == NO_SUPPORT_RUN for c in controllers):
            raise CellConfigError(
                f"controllers: the name {NO_SUPPORT_RUN!r} is the environment's "
                "compare_unsupported run; rename the controller"
            )
        for controller in controllers:
            # With f_d > 0 and no contact (re-approach, search) the law drives the pad forward
            # at up to f_d / b; the clamp keeps that speed bounded on the real robot.
            if not controller.impedance.max_velocity > 0:
                raise CellConfigError(
                    f"controllers: {controller.name}.impedance.max_velocity must be > 0 [m/s] "
                    "in a TrimmingCell (it bounds the re-approach speed), "
                    f"got {controller.impedance.max_velocity}"
                )
            self.resolve_controller(controller)

    def resolve_controller(self, controller):
        """``controller`` with an automatic ``force_filter_window`` (0) replaced by the
        window of the milling's tooth-passing frequency (``ripple_filter.tooth_window``);
        any other controller as it is. CellConfigError if 0 is asked with milling off."""
        if getattr(controller, "force_filter_window", None) != AUTO_WINDOW:
            return controller
        if not self.milling.enabled:
            raise CellConfigError(
                f"controllers: {controller.name}.force_filter_window = 0 (automatic) follows "
                "the tooth-passing frequency of the milling, and milling.enabled is false; "
                "give the window in samples (1 = no filter)"
            )
        window = tooth_window(self.milling.tooth_passing_frequency, self.control_period)
        return dataclasses.replace(controller, force_filter_window=window)

    def _late_visits(self, duration: float) -> list[tuple[str, SupportElement, SupportVisit]]:
        return [
            (f"environment.support_elements[{i}].visits[{j}]", element, visit)
            for i, element in enumerate(self.support_elements)
            for j, visit in enumerate(element.visits)
            if visit.start_time >= duration
        ]

    def check_duration(self, duration: float) -> None:
        """CellConfigError if no visit starts before the run ends (``duration`` [s]): such a
        run only parks the robots, and its acceptance table would be empty."""
        late = self._late_visits(duration)
        if len(late) == sum(len(e.visits) for e in self.support_elements):
            first = min(visit.start_time for _, _, visit in late)
            raise CellConfigError(
                f"no support visit starts before the run ends (duration = {duration:g} s; "
                f"the first starts at t = {first:g} s): nothing would be supported; lengthen "
                "duration or move the visits' start_time"
            )

    def visit_notes(self, duration: float) -> list[str]:
        """One line per visit whose start_time is at or after the run's end: it is not run
        and has no row in the acceptance table (a short ``--duration`` look is fine)."""
        return [
            f"{where} ({element.robot} to {visit.support_point}) starts at t = "
            f"{visit.start_time:g} s, at or after the run's end (duration = {duration:g} s): "
            "it is not run and has no row in the table"
            for where, element, visit in self._late_visits(duration)
        ]

    def filter_notes(self, controllers: list) -> list[str]:
        """One line per controller whose force filter (explicit, or the automatic one
        resolved) leaves more than TOOTH_GAIN_TOLERANCE of the tooth-passing ripple in,
        with milling on; a window of 1 (no filter) is the user's choice and has none."""
        if not self.milling.enabled:
            return []
        frequency = self.milling.tooth_passing_frequency
        period = self.control_period
        best = tooth_window(frequency, period)
        notes = []
        for controller in controllers:
            window = getattr(controller, "force_filter_window", 1)
            if window == 1:
                continue
            used = best if window == AUTO_WINDOW else window
            gain = float(moving_average_gain(used, period, frequency))
            if gain <= TOOTH_GAIN_TOLERANCE:
                continue
            if window == AUTO_WINDOW:
                notes.append(
                    f"{controller.name}: force_filter_window = 0 (automatic): no moving "
                    f"average up to {TOOTH_MAX_SPAN:g} s removes the {frequency:.4g} Hz "
                    f"tooth-passing ripple at T = {period:g} s (window {used} passes "
                    f"{100 * gain:.0f} %)"
                )
            else:
                notes.append(
                    f"{controller.name}: force_filter_window = {window} samples passes "
                    f"{100 * gain:.0f} % of the {frequency:.4g} Hz tooth-passing ripple; "
                    f"0 (automatic) gives {best} samples"
                )
        return notes

    def MakeSimulation(self, *, sensor, controller, meshcat=None) -> "EnvironmentHandle":
        """The cell diagram around ``controller`` (see avic_drake.cell.builder)."""
        from avic_drake.cell.builder import MakeTrimmingCell

        return MakeTrimmingCell(
            cell=self,
            sensor=sensor,
            controller=self.resolve_controller(controller),
            meshcat=meshcat,
        )

    def validate(self, prefix: str = "environment") -> None:
        """Raise CellConfigError naming the first field that breaks its rule."""
        try:
            self._validate(prefix)
        except (ValueError, MillingConfigError) as e:
            from avic_drake.cell.models import ModelError

            if isinstance(e, CellConfigError | ModelError):
                raise  # a model file's own error names the file (tests/test_cell.py)
            raise CellConfigError(str(e)) from None

    def _validate(self, prefix: str) -> None:
        check_plant_config(self.plant_config, f"{prefix}.plant_config", error=CellConfigError)
        step = self.plant_config.time_step
        if not (math.isfinite(step) and 0 < step <= 0.01):
            raise CellConfigError(
                f"{prefix}.plant_config.time_step must be in (0, 0.01] s (a discrete plant; it "
                f"is the control period too), got {step}"
            )
        if not self.support_elements:
            raise CellConfigError(f"{prefix}.support_elements: at least one is needed")
        robots = [e.robot for e in self.support_elements]
        for index, element in enumerate(self.support_elements):
            where = f"{prefix}.support_elements[{index}]"
            if element.robot not in SUPPORT_ROBOTS:
                raise CellConfigError(
                    f"{where}.robot must be one of {', '.join(SUPPORT_ROBOTS)}, "
                    f"got {element.robot!r}"
                )
            if robots.count(element.robot) > 1:
                raise CellConfigError(f"{where}.robot {element.robot!r} is listed twice")
            if not element.visits:
                raise CellConfigError(f"{where}.visits: at least one visit is needed")
            for j, visit in enumerate(element.visits):
                at = f"{where}.visits[{j}]"
                check_fields(visit, at, error=CellConfigError)
                if visit.support_point not in SUPPORT_POINTS:
                    raise CellConfigError(
                        f"{at}.support_point must be one of {', '.join(SUPPORT_POINTS)}, "
                        f"got {visit.support_point!r}"
                    )
                error = visit.surface_position_error
                if not (math.isfinite(error) and abs(error) < self.supervisor.standoff):
                    raise CellConfigError(
                        f"{at}.surface_position_error must be finite and smaller in magnitude "
                        f"than supervisor.standoff = {self.supervisor.standoff} m, got {error}"
                    )
                if not visit.hold_duration > 0:
                    raise CellConfigError(
                        f"{at}.hold_duration must be > 0 [s], got {visit.hold_duration}"
                    )
                if not visit.start_time >= 0:
                    raise CellConfigError(
                        f"{at}.start_time must be >= 0 [s], got {visit.start_time}"
                    )
        self.supervisor.validate(f"{prefix}.supervisor")
        self.inner_loop.validate(f"{prefix}.inner_loop")
        self.milling.validate(f"{prefix}.milling")
        frames = (*SUPPORT_POINTS, TRIM_START, TRIM_END)
        for index, push in enumerate(self.panel_pushes):
            push.validate(f"{prefix}.panel_pushes[{index}]")
            if push.frame not in frames:
                raise CellConfigError(
                    f"{prefix}.panel_pushes[{index}].frame must be one of {', '.join(frames)}, "
                    f"got {push.frame!r}"
                )
        if self.stiffness_range:
            check_stiffness_range(
                self.stiffness_range, f"{prefix}.stiffness_range", error=CellConfigError
            )
        check_fields(
            self.visualization,
            f"{prefix}.visualization",
            {"frames_per_second": Rule(lo=1.0, hi=120.0, unit="1/s")},
            error=CellConfigError,
        )
        if not (isinstance(self.directives, str) and self.directives):
            raise CellConfigError(
                f"{prefix}.directives must be a model directives file (package:// URL or "
                f"path), got {self.directives!r}"
            )
        # Imported here: pydrake's parser, which the config's types do not need.
        from avic_drake.cell.models import CheckCellModels, CheckJointLimitMargin

        CheckCellModels(self.directives, f"{prefix}.directives")
        # Bounded by the robots' joint ranges, known once the models load.
        CheckJointLimitMargin(
            self.directives,
            self.inner_loop.joint_limit_margin,
            f"{prefix}.inner_loop.joint_limit_margin",
        )
