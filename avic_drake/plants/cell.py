"""The robot trimming cell (Sect. 2, Fig. 1-2) as a Drake MultibodyPlant, closed around the
same force controller as the reduced plant.

Drake's order: ``AddMultibodyPlant(plant_config)`` -> ``LoadCellModels`` (model directives)
-> ``Finalize`` -> joint PD gains -> connect. Per supporting element (a support robot with
visits): wrist F/T sensor (``ft_sensor_weld`` reaction) -> ``AddForceSensor`` sensor model
-> ``MakeForceController(config)`` (unchanged) -> ``PadPoseCommand`` -> differential IK ->
PD actuators, sequenced by a ``SupportSupervisor``. The milling robot follows the trim path
kinematically (IK at waypoints before the simulation, cubic interpolation, PD tracking),
and the cutting force of ``milling.py`` acts on the panel at the tool's point on the path.
Idle support robots hold HOME. Every robot has gravity compensation.
"""

import dataclasses
import functools
import math
import time

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.geometry import Meshcat, SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Demultiplexer,
    TrajectorySource,
)
from pydrake.trajectories import PiecewisePolynomial

from avic_drake.control.config import ControllerConfig
from avic_drake.plants.ft_sensor import PadContactForce, WristForceSensor
from avic_drake.plants.inner_loop import (
    AddJointPdWithGravityCompensation,
    AddRobotPositionLoop,
    InnerLoopParams,
    MakeRobotControlPlant,
    NormalAxisProbe,
    PadPoseCommand,
    RobotInnerLoop,
    SolvePoseIk,
)
from avic_drake.plants.milling import (
    MakeTrimPath,
    MillingConfigError,
    MillingForceSource,
    MillingParams,
    PanelPush,
    TrimPath,
)
from avic_drake.plants.models import (
    CELL_DIRECTIVES_URL,
    HOME_POSITIONS,
    MILLING_ROBOT,
    PACKAGE_NAME,
    PAD_TIP,
    SUPPORT_POINTS,
    SUPPORT_ROBOTS,
    TOOL_TIP,
    TRIM_END,
    TRIM_START,
    WORKPIECE,
    LoadCellModels,
)
from avic_drake.plants.reduced import AddForceSensor
from avic_drake.plants.supervisor import (
    AXIS_PHASES,
    ForceControlGate,
    HoldRecord,
    SupervisorParams,
    SupportSupervisor,
    VisitPlan,
)
from avic_drake.progress import AdvanceWithProgress
from avic_drake.recording import LOG_COLUMNS, AddSignalLogger, SignalLog
from avic_drake.systems.controller import MakeForceController
from avic_drake.systems.sensor import SensorParams

ROBOT_MODEL_URLS = {
    **{robot: f"package://{PACKAGE_NAME}/support_robot.sdf" for robot in SUPPORT_ROBOTS},
    MILLING_ROBOT: f"package://{PACKAGE_NAME}/milling_robot.sdf",
}
#: Signals logged per supporting element (prefixed "<robot>." for all but the first).
ELEMENT_COLUMNS = (
    *LOG_COLUMNS[1:],
    "phase",
    "reference_position",
    "pad_position",
    "support_point",
)


class CellConfigError(ValueError):
    """A trimming-cell setting is invalid or cannot be realised (e.g. an unreachable support
    point); raised before anything is simulated, with the field or robot and point named."""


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
    """Meshcat recording written as replay.html."""

    # Record the run into replay.html (a headless Meshcat is created if none is given).
    record: bool = True
    # Frame rate of the visualizers and the recording [1/s]; in [1, 120].
    frames_per_second: float = 32.0
    # Show contact force arrows and hydroelastic contact surfaces (ContactVisualizer).
    contact_forces: bool = True


def _DefaultPlantConfig() -> MultibodyPlantConfig:
    return MultibodyPlantConfig(
        time_step=1e-3,
        discrete_contact_approximation="similar",  # SAP solver; see the scenarios
        contact_model="hydroelastic_with_fallback",
    )


@dataclasses.dataclass(kw_only=True)
class TrimmingCell:
    """The multibody trimming cell: models, supporting elements, milling, inner loop."""

    # Model directives (package:// URL or path).
    directives: str = CELL_DIRECTIVES_URL
    # Plant time step [s] (= the control period), contact model, SAP (pydrake's own config).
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

    def validate(self, prefix: str = "environment") -> None:
        """Raise CellConfigError naming the first field that breaks its rule."""
        try:
            self._validate(prefix)
        except (ValueError, MillingConfigError) as e:
            if isinstance(e, CellConfigError):
                raise
            raise CellConfigError(str(e)) from None

    def _validate(self, prefix: str) -> None:
        step = self.plant_config.time_step
        if not (math.isfinite(step) and step > 0):
            raise CellConfigError(
                f"{prefix}.plant_config.time_step must be > 0 (a discrete plant), got {step}"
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
        fps = self.visualization.frames_per_second
        if not 1 <= fps <= 120:
            raise CellConfigError(
                f"{prefix}.visualization.frames_per_second must be in [1, 120], got {fps}"
            )


# ----------------------------------------------------------------------------- build


@dataclasses.dataclass
class SupportElementHandles:
    """The systems of one supporting element."""

    robot: str
    supervisor: SupportSupervisor
    controller: Diagram
    loop: RobotInnerLoop
    # Prefix of this element's log columns: "" for the first element, "<robot>." after.
    prefix: str = ""


@dataclasses.dataclass
class TrimmingCellSimulation:
    """What a caller needs from the cell diagram."""

    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: SceneGraph
    elements: list[SupportElementHandles]
    log: SignalLog
    initial_positions: dict[str, np.ndarray]
    trim_path: TrimPath
    meshcat: Meshcat | None = None
    # Per-robot control plants: InverseDynamics and differential IK hold references to them.
    control_plants: list[MultibodyPlant] = dataclasses.field(default_factory=list)

    def SetInitialConditions(self, root_context: Context) -> None:
        """Robots at HOME, panel at rest, inner loops initialised on HOME."""
        plant_context = self.plant.GetMyMutableContextFromRoot(root_context)
        for robot, q in self.initial_positions.items():
            self.plant.SetPositions(plant_context, self.plant.GetModelInstanceByName(robot), q)
        for element in self.elements:
            element.loop.SetInitialConditions(root_context)


@dataclasses.dataclass(frozen=True)
class _IkKey:
    robot: str
    X_WB: tuple
    target: tuple
    margin: float


@functools.lru_cache(maxsize=256)
def _CachedIk(key: _IkKey, frame_name: str) -> tuple | None:
    control_plant = MakeRobotControlPlant(
        ROBOT_MODEL_URLS[key.robot], RigidTransform(np.asarray(key.X_WB).reshape(4, 4))
    )
    p_WE = np.asarray(key.target[:3])
    z_W = np.asarray(key.target[3:6])
    q_guess = np.asarray(key.target[6:])
    q = SolvePoseIk(
        control_plant,
        control_plant.GetFrameByName(frame_name),
        p_WE,
        z_W,
        q_guess,
        margin=key.margin,
    )
    return None if q is None else tuple(q)


def _Ik(
    robot: str,
    X_WB: RigidTransform,
    frame_name: str,
    p_WE: np.ndarray,
    z_W: np.ndarray,
    q_guess: np.ndarray,
    margin: float,
) -> np.ndarray | None:
    key = _IkKey(
        robot,
        tuple(np.round(X_WB.GetAsMatrix4().ravel(), 12)),
        tuple(np.round(np.concatenate([p_WE, z_W, q_guess]), 12)),
        margin,
    )
    q = _CachedIk(key, frame_name)
    return None if q is None else np.asarray(q)


def _PlanVisits(
    cell: TrimmingCell,
    element: SupportElement,
    control_plant: MultibodyPlant,
    X_WB: RigidTransform,
    X_WS0: dict[str, RigidTransform],
) -> list[VisitPlan]:
    """Resolves each visit's approach axis; CellConfigError if the robot cannot reach it."""
    params = cell.supervisor
    margin = cell.inner_loop.joint_limit_margin
    home = HOME_POSITIONS[element.robot]
    pad_tip = control_plant.GetFrameByName(PAD_TIP)
    context = control_plant.CreateDefaultContext()
    plans = []
    for visit in element.visits:
        X_WS = X_WS0[visit.support_point]
        n_W = X_WS.rotation().matrix()[:, 2]
        solutions = []
        for depth in (-params.standoff, params.reach_depth):
            p_WE = X_WS.translation() + depth * n_W
            q = _Ik(element.robot, X_WB, PAD_TIP, p_WE, n_W, home, margin)
            if q is None:
                raise CellConfigError(
                    f"{element.robot} cannot reach {visit.support_point}: no joint configuration "
                    f"within its joint limits (margin {margin} rad) puts {PAD_TIP} at "
                    f"{depth * 1e3:+.0f} mm along the normal, "
                    f"p_W = {np.round(p_WE, 3).tolist()} m, "
                    "with the pad axis along the normal"
                )
            solutions.append(q)
        control_plant.SetPositions(context, solutions[0])
        R_WE = pad_tip.CalcPoseInWorld(context).rotation()
        plans.append(
            VisitPlan(
                support_point=visit.support_point,
                point_index=SUPPORT_POINTS.index(visit.support_point),
                X_WA=RigidTransform(R_WE, X_WS.translation()),
                surface_estimate=visit.surface_position_error,
                hold_duration=visit.hold_duration,
                start_time=visit.start_time,
            )
        )
    return plans


def MillingTrajectory(
    cell: TrimmingCell, path: TrimPath, X_WB: RigidTransform, X_WP: RigidTransform
) -> PiecewisePolynomial:
    """Milling robot joints: HOME, move to trim_start, the cut (IK every ~2 cm), back HOME.

    ``X_WP`` is the panel body pose (undeflected). Raises CellConfigError if a waypoint is
    out of reach.
    """
    milling = cell.milling
    home = HOME_POSITIONS[MILLING_ROBOT]
    z_W = path.R_WT.matrix()[:, 2]
    length = float(np.linalg.norm(path.p_end_B - path.p_start_B))
    count = max(2, int(math.ceil(length / 0.02)) + 1)
    times = [0.0, path.start_time - milling.approach_duration]
    positions = [home, home]
    guess = home
    for s in np.linspace(0.0, 1.0, count):
        p_B = (1.0 - s) * path.p_start_B + s * path.p_end_B
        p_WE = X_WP @ p_B + milling.tool_tip_depth * z_W
        q = _Ik(MILLING_ROBOT, X_WB, TOOL_TIP, p_WE, z_W, guess, cell.inner_loop.joint_limit_margin)
        if q is None:
            raise CellConfigError(
                f"{MILLING_ROBOT} cannot reach the trim path at s = {s:.2f}, "
                f"p_W = {np.round(p_WE, 3).tolist()} m"
            )
        times.append(path.start_time + s * (path.end_time - path.start_time))
        positions.append(q)
        guess = q
    times.append(path.end_time + milling.approach_duration)
    positions.append(home)
    if times[1] <= 0.0:
        times, positions = times[1:], positions[1:]
    return PiecewisePolynomial.CubicShapePreserving(
        np.asarray(times), np.column_stack(positions), zero_end_point_derivatives=True
    )


def MakeTrimmingCell(
    *,
    cell: TrimmingCell,
    sensor: SensorParams,
    controller: ControllerConfig,
    period: float = 1e-3,
    meshcat: Meshcat | None = None,
) -> TrimmingCellSimulation:
    """The cell diagram around ``controller`` (one copy per supporting element), logged.

    With ``meshcat``, adds the visualizers (see avic_drake.visualization). Raises
    CellConfigError (before anything is simulated) if a support point or the trim path is
    out of reach or a setting breaks its rule, and ModelError if a model file is missing or
    broken.
    """
    cell.validate()
    if not math.isclose(period, cell.plant_config.time_step):
        raise CellConfigError(
            f"the control period ({period} s) must equal plant_config.time_step "
            f"({cell.plant_config.time_step} s)"
        )
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(cell.plant_config, builder)
    LoadCellModels(plant, cell.directives)
    plant.Finalize()

    default_context = plant.CreateDefaultContext()
    workpiece = plant.GetModelInstanceByName(WORKPIECE)
    X_WS0 = {
        name: plant.GetFrameByName(name, workpiece).CalcPoseInWorld(default_context)
        for name in SUPPORT_POINTS
    }
    panel = plant.GetBodyByName("panel", workpiece)
    X_WP = panel.EvalPoseInWorld(default_context)

    def base_pose(robot: str) -> RigidTransform:
        model = plant.GetModelInstanceByName(robot)
        return plant.GetFrameByName("base_link", model).CalcPoseInWorld(default_context)

    # Milling: the trim path, the force on the panel, and the milling robot's trajectory.
    X_PS = plant.GetFrameByName(TRIM_START, workpiece).CalcPose(default_context, panel.body_frame())
    X_PE = plant.GetFrameByName(TRIM_END, workpiece).CalcPose(default_context, panel.body_frame())
    path = MakeTrimPath(X_PS, X_PE, cell.milling, X_WP.rotation())
    pushes = [
        (
            push,
            plant.GetFrameByName(push.frame, workpiece)
            .CalcPose(default_context, panel.body_frame())
            .translation(),
        )
        for push in cell.panel_pushes
    ]
    milling_force = builder.AddNamedSystem(
        "milling_force",
        MillingForceSource(cell.milling, path, panel.index(), pushes=pushes, period=period),
    )
    builder.Connect(
        milling_force.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port()
    )
    milling_model = plant.GetModelInstanceByName(MILLING_ROBOT)
    milling_control = MakeRobotControlPlant(
        ROBOT_MODEL_URLS[MILLING_ROBOT], base_pose(MILLING_ROBOT)
    )
    control_plants = [milling_control]
    trajectory = MillingTrajectory(cell, path, base_pose(MILLING_ROBOT), X_WP)
    _AddJointTrajectoryLoop(
        builder,
        plant,
        milling_model,
        milling_control,
        trajectory,
        cell.inner_loop,
        name=MILLING_ROBOT,
    )

    # Supporting elements (and idle support robots at HOME).
    elements: list[SupportElementHandles] = []
    signals: dict[str, object] = {}
    active = {element.robot: element for element in cell.support_elements}
    for robot in SUPPORT_ROBOTS:
        model = plant.GetModelInstanceByName(robot)
        control_plant = MakeRobotControlPlant(ROBOT_MODEL_URLS[robot], base_pose(robot))
        control_plants.append(control_plant)
        home = HOME_POSITIONS[robot]
        if robot not in active:
            hold = PiecewisePolynomial(home.reshape(-1, 1))
            _AddJointTrajectoryLoop(
                builder, plant, model, control_plant, hold, cell.inner_loop, name=robot
            )
            continue
        plans = _PlanVisits(cell, active[robot], control_plant, base_pose(robot), X_WS0)
        loop = AddRobotPositionLoop(
            builder,
            plant,
            model,
            control_plant,
            name=robot,
            initial_positions=home,
            params=cell.inner_loop,
            period=period,
            end_effector=PAD_TIP,
        )
        home_context = control_plant.CreateDefaultContext()
        control_plant.SetPositions(home_context, home)
        X_W_home = control_plant.GetFrameByName(PAD_TIP).CalcPoseInWorld(home_context)

        wrist = builder.AddNamedSystem(f"{robot}.wrist_ft_sensor", WristForceSensor(plant, model))
        builder.Connect(
            plant.get_reaction_forces_output_port(), wrist.GetInputPort("reaction_forces")
        )
        force_sensor = AddForceSensor(builder, sensor, period=period, prefix=f"{robot}.")
        builder.Connect(
            wrist.GetOutputPort("normal_force"), force_sensor.GetInputPort("true_force")
        )
        force_controller = builder.AddNamedSystem(
            f"{robot}.force_controller", MakeForceController(controller, period=period)
        )
        supervisor = builder.AddNamedSystem(
            f"{robot}.supervisor",
            SupportSupervisor(cell.supervisor, plans, X_W_home, name=robot, period=period),
        )
        pose_command = builder.AddNamedSystem(f"{robot}.pad_pose_command", PadPoseCommand())
        measured = force_sensor.GetOutputPort("measured_force")
        commanded = force_controller.GetOutputPort("commanded_position")
        gate = builder.AddNamedSystem(f"{robot}.force_control_gate", ForceControlGate())
        builder.Connect(measured, gate.GetInputPort("measured_force"))
        builder.Connect(
            supervisor.GetOutputPort("desired_force"), gate.GetInputPort("desired_force")
        )
        builder.Connect(
            gate.GetOutputPort("gated_force"), force_controller.GetInputPort("measured_force")
        )
        builder.Connect(measured, supervisor.GetInputPort("measured_force"))
        builder.Connect(
            supervisor.GetOutputPort("desired_force"),
            force_controller.GetInputPort("desired_force"),
        )
        builder.Connect(
            supervisor.GetOutputPort("reference_position"),
            force_controller.GetInputPort("reference_position"),
        )
        builder.Connect(commanded, supervisor.GetInputPort("commanded_position"))
        builder.Connect(commanded, pose_command.GetInputPort("commanded_position"))
        builder.Connect(
            supervisor.GetOutputPort("axis_pose"), pose_command.GetInputPort("axis_pose")
        )
        builder.Connect(
            supervisor.GetOutputPort("use_commanded_position"),
            pose_command.GetInputPort("use_commanded_position"),
        )
        builder.Connect(pose_command.GetOutputPort("pose"), loop.diff_ik.get_input_port(0))

        probe = builder.AddNamedSystem(
            f"{robot}.normal_axis_probe",
            NormalAxisProbe(
                plant,
                plant.GetFrameByName(PAD_TIP, model),
                [plant.GetFrameByName(name, workpiece) for name in SUPPORT_POINTS],
            ),
        )
        builder.Connect(plant.get_body_poses_output_port(), probe.GetInputPort("body_poses"))
        builder.Connect(
            supervisor.GetOutputPort("support_point"), probe.GetInputPort("support_point")
        )
        probe_split = builder.AddNamedSystem(f"{robot}.normal_axis_split", Demultiplexer(2))
        builder.Connect(probe.GetOutputPort("positions"), probe_split.get_input_port())
        contact = builder.AddNamedSystem(
            f"{robot}.pad_contact_force",
            PadContactForce(
                plant,
                scene_graph,
                model,
                [X_WS0[name].rotation().matrix()[:, 2] for name in SUPPORT_POINTS],
            ),
        )
        builder.Connect(
            plant.get_contact_results_output_port(), contact.GetInputPort("contact_results")
        )
        builder.Connect(
            supervisor.GetOutputPort("support_point"), contact.GetInputPort("support_point")
        )
        prefix = "" if not elements else f"{robot}."
        element_signals = {
            "desired_force": supervisor.GetOutputPort("desired_force"),
            "measured_force": measured,
            "contact_force": contact.GetOutputPort("contact_force"),
            "damping": force_controller.GetOutputPort("damping"),
            "damping_force": force_controller.GetOutputPort("damping_force"),
            "mode": force_controller.GetOutputPort("mode"),
            "commanded_position": commanded,
            "surface_position": probe_split.get_output_port(1),
            "phase": supervisor.GetOutputPort("phase"),
            "reference_position": supervisor.GetOutputPort("nominal_reference"),
            "pad_position": probe_split.get_output_port(0),
            "support_point": supervisor.GetOutputPort("support_point"),
        }
        signals.update({prefix + name: port for name, port in element_signals.items()})
        elements.append(
            SupportElementHandles(robot, supervisor, force_controller, loop, prefix=prefix)
        )

    # Keep the first element's signals first (LOG_COLUMNS order), then the cell's own.
    ordered = {name: signals[name] for name in ELEMENT_COLUMNS}
    ordered.update({name: port for name, port in signals.items() if name not in ordered})
    demux = builder.AddNamedSystem("cutting_force_components", Demultiplexer(3))
    builder.Connect(milling_force.GetOutputPort("cutting_force"), demux.get_input_port())
    ordered["cutting_force_normal"] = demux.get_output_port(1)
    log = AddSignalLogger(builder, ordered, period=period)

    if meshcat is not None:
        from avic_drake.visualization import AddCellVisualization

        AddCellVisualization(builder, plant, scene_graph, meshcat, cell.visualization, path, X_WP)

    diagram = builder.Build()
    diagram.set_name(f"trimming_cell_{controller.name}")
    initial = {robot: HOME_POSITIONS[robot] for robot in (*SUPPORT_ROBOTS, MILLING_ROBOT)}
    return TrimmingCellSimulation(
        diagram=diagram,
        plant=plant,
        scene_graph=scene_graph,
        elements=elements,
        log=log,
        initial_positions=initial,
        trim_path=path,
        meshcat=meshcat,
        control_plants=control_plants,
    )


def _AddJointTrajectoryLoop(
    builder: DiagramBuilder,
    plant: MultibodyPlant,
    model,
    control_plant: MultibodyPlant,
    trajectory: PiecewisePolynomial,
    params: InnerLoopParams,
    *,
    name: str,
) -> None:
    """PD tracking of a joint trajectory [q(t), q̇(t)] with gravity compensation."""
    AddJointPdWithGravityCompensation(builder, plant, model, control_plant, params, name=name)
    if trajectory.get_number_of_segments() == 0:
        q = trajectory.value(0.0).ravel()
        source = ConstantVectorSource(np.concatenate([q, np.zeros_like(q)]))
    else:
        source = TrajectorySource(trajectory, output_derivative_order=1)
    source = builder.AddNamedSystem(f"{name}.joint_trajectory", source)
    builder.Connect(source.get_output_port(), plant.get_desired_state_input_port(model))


# ----------------------------------------------------------------------------- run


@dataclasses.dataclass
class CellRun:
    """One controller's run in the cell: log columns, holds, events, timing, replay."""

    columns: dict[str, np.ndarray]
    holds: list[dict]
    events: list[str]
    wall_time: float
    real_time_factor: float
    replay_html: str | None = None


def hold_metrics(
    columns: dict[str, np.ndarray], record: HoldRecord, robot: str, prefix: str, hold_force: float
) -> dict:
    """Force and inner-loop metrics of one hold, from the log columns."""
    from avic_drake.metrics import segment_metrics

    t = columns["time"]
    force = columns[prefix + "measured_force"]
    segment = segment_metrics(t, force, hold_force, record.contact_time, record.end, 0.0)
    inside = (t >= record.contact_time - 1e-9) & (t < record.end - 1e-9)
    second_half = (t >= 0.5 * (record.contact_time + record.end) - 1e-9) & (t < record.end - 1e-9)
    error = columns[prefix + "tracking_error"]  # x_c - x, see _AddDerivedColumns
    rms = float(np.sqrt(np.mean((force[second_half] - hold_force) ** 2)))
    return {
        "robot": robot,
        "support_point": record.support_point,
        "complete": record.complete,
        "segment": segment.as_dict(),
        "peak_force": float(force[inside].max()),
        "overshoot": segment.overshoot,
        "steady_state_error": segment.steady_state_error,
        "steady_state_error_percent": 100.0 * segment.steady_state_error / hold_force,
        "rms_error_second_half": rms,
        "rms_error_second_half_percent": 100.0 * rms / hold_force,
        "tracking_error_rms": float(np.sqrt(np.mean(error[inside] ** 2))),
        "tracking_error_max": float(np.abs(error[inside]).max()),
    }


def SimulateTrimmingCell(
    *,
    cell: TrimmingCell,
    sensor: SensorParams,
    controller: ControllerConfig,
    period: float,
    duration: float,
    random_seed: int = 0,
    meshcat: Meshcat | None = None,
    record: bool | None = None,
    progress: bool = False,
) -> CellRun:
    """Builds and simulates the cell around ``controller``; records replay.html if asked.

    ``record`` defaults to ``cell.visualization.record``; a headless Meshcat is created for the
    recording if ``meshcat`` is None. ``progress`` shows a bar in simulated seconds.
    """
    record = cell.visualization.record if record is None else record
    live = meshcat is not None
    if record and meshcat is None:
        meshcat = Meshcat()
    if meshcat is not None:
        meshcat.Delete()
        meshcat.DeleteAddedControls()
    simulation = MakeTrimmingCell(
        cell=cell, sensor=sensor, controller=controller, period=period, meshcat=meshcat
    )
    simulator = Simulator(simulation.diagram)
    context = simulator.get_mutable_context()
    simulation.diagram.SetRandomContext(context, RandomGenerator(random_seed))
    simulation.SetInitialConditions(context)
    if record:
        meshcat.StartRecording(
            frames_per_second=cell.visualization.frames_per_second,
            # A caller's (live) Meshcat keeps updating; a headless one only records.
            set_visualizations_while_recording=live,
        )
    simulator.Initialize()
    start = time.perf_counter()
    AdvanceWithProgress(
        simulator, duration, description=f"{controller.name} in the cell", enabled=progress
    )
    wall = time.perf_counter() - start
    replay = None
    if record:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        replay = meshcat.StaticHtml()
    columns = simulation.log.read(context)
    _AddDerivedColumns(columns, simulation)
    holds, events = [], []
    for element in simulation.elements:
        events += element.supervisor.events(context)
        for record_ in element.supervisor.holds(context):
            if record_.end - record_.contact_time >= 2 * period:
                holds.append(
                    hold_metrics(
                        columns, record_, element.robot, element.prefix, cell.supervisor.hold_force
                    )
                )
    events.sort(key=lambda text: float(text.split()[0][2:]))
    return CellRun(
        columns=columns,
        holds=holds,
        events=events,
        wall_time=wall,
        real_time_factor=duration / wall if wall > 0 else float("inf"),
        replay_html=replay,
    )


def _AddDerivedColumns(columns: dict[str, np.ndarray], simulation: TrimmingCellSimulation) -> None:
    """tracking_error = x_c - x (inner loop) per element, NaN where x_c is not the pad command.

    Outside the axis phases (waiting, free moves) the pad follows a Cartesian move, not
    x_c, and the difference would be a distance between unrelated points.
    """
    axis_phases = [float(phase) for phase in AXIS_PHASES]
    for element in simulation.elements:
        prefix = element.prefix
        error = columns[prefix + "commanded_position"] - columns[prefix + "pad_position"]
        on_axis = np.isin(columns[prefix + "phase"], axis_phases)
        columns[prefix + "tracking_error"] = np.where(on_axis, error, np.nan)
