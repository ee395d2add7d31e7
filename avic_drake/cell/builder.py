"""MakeTrimmingCell: the robot trimming cell (Sect. 2, Fig. 1-2) as a Drake MultibodyPlant,
closed around the same force controller as the reduced plant.

Drake's order: ``AddMultibodyPlant(plant_config)`` -> ``LoadCellModels`` (model directives)
-> ``Finalize`` -> joint PD gains -> connect. Each supporting element is added by
:func:`avic_drake.cell.element.AddSupportElement`. The milling robot follows the trim path
kinematically (IK at waypoints before the simulation, cubic interpolation, PD tracking),
and the cutting force of :mod:`avic_drake.cell.milling` acts on the panel at the tool's
point on the path. Idle support robots hold HOME. Every robot has gravity compensation.
The control period is the plant's time step. Returns the common
:class:`~avic_drake.environment.EnvironmentHandle`.
"""

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.multibody.tree import RigidBody
from pydrake.systems.framework import Context, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from avic_drake.cell.config import CellConfigError, FlexiblePanel, TrimmingCell
from avic_drake.cell.deflection import PanelDeflection
from avic_drake.cell.element import (
    DERIVED_COLUMNS,
    ELEMENT_COLUMNS,
    AddSupportElement,
    SupportElementSystems,
)
from avic_drake.cell.inner_loop import AddJointTrajectoryLoop
from avic_drake.cell.milling import MakeTrimPath, MillingForceSource, PanelStrip
from avic_drake.cell.models import LoadCellModels, MakeRobotControlPlant
from avic_drake.cell.names import (
    HOME_POSITIONS,
    MILLING_ROBOT,
    SUPPORT_POINTS,
    SUPPORT_ROBOTS,
    TRIM_END,
    TRIM_START,
    WORKPIECE,
)
from avic_drake.cell.planning import MillingTrajectory
from avic_drake.cell.sequencing import AXIS_PHASES
from avic_drake.control.config import ControllerConfig
from avic_drake.environment import ElementHandle, EnvironmentHandle, Event
from avic_drake.metrics import CUT_POINT_COLUMN, SUPPORT_DEFLECTION_COLUMNS
from avic_drake.process.flexible_panel import FlexiblePanelParams
from avic_drake.process.material import PC_ABS
from avic_drake.process.panel_plant import PanelWarping
from avic_drake.recording import AddSignalLogger
from avic_drake.systems.sensor import SensorParams


def MakeTrimmingCell(
    *,
    cell: TrimmingCell,
    sensor: SensorParams,
    controller: ControllerConfig,
    meshcat: Meshcat | None = None,
) -> EnvironmentHandle:
    """The cell diagram around ``controller`` (one copy per supporting element), logged.

    With ``cell.visualization.record`` (or a ``meshcat``) it adds the visualizers (see
    avic_drake.visualization); the process's headless ``RecordingMeshcat`` records if ``meshcat``
    is None. Raises CellConfigError (before anything is simulated) if a support point or
    the trim path is out of reach or a setting breaks its rule, and ModelError if a model
    file is missing or broken.
    """
    cell.validate()
    period = cell.control_period
    live = meshcat is not None
    record = cell.visualization.record
    if record and meshcat is None:
        from avic_drake.visualization import RecordingMeshcat

        meshcat = RecordingMeshcat()
    if meshcat is not None:
        meshcat.Delete()
        meshcat.DeleteAddedControls()
        meshcat.DeleteRecording()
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
    panel, strips = PanelBodies(plant, cell, default_context)
    X_WP = panel.EvalPoseInWorld(default_context)
    if isinstance(cell.workpiece, FlexiblePanel) and cell.workpiece.warping:
        warping = builder.AddNamedSystem(
            "panel_warping", PanelWarping(plant, workpiece, FlexiblePanelParams())
        )
        builder.Connect(plant.get_state_output_port(), warping.get_input_port())
        builder.Connect(warping.get_output_port(), plant.get_applied_generalized_force_input_port())

    def base_pose(robot: str):
        model = plant.GetModelInstanceByName(robot)
        return plant.GetFrameByName("base_link", model).CalcPoseInWorld(default_context)

    # Milling: the trim path, the force on the panel, and the milling robot's trajectory.
    X_PS = plant.GetFrameByName(TRIM_START, workpiece).CalcPose(default_context, panel.body_frame())
    X_PE = plant.GetFrameByName(TRIM_END, workpiece).CalcPose(default_context, panel.body_frame())
    path = MakeTrimPath(X_PS, X_PE, cell.milling, X_WP.rotation())
    pushes = []
    for push in cell.panel_pushes:
        frame = plant.GetFrameByName(push.frame, workpiece)
        pushes.append((push, frame.body().index(), frame.GetFixedPoseInBodyFrame().translation()))
    milling_force = builder.AddNamedSystem(
        "milling_force",
        MillingForceSource(
            cell.milling, path, strips=strips, pushes=pushes, period=period, material=PC_ABS
        ),
    )
    # The deflection is a metric: computed after the run from the logged plant state
    # (avic_drake.cell.deflection), not by a LeafSystem at every step.
    deflection = PanelDeflection(
        plant,
        path,
        X_WP,
        strips,
        [plant.GetFrameByName(name, workpiece) for name in SUPPORT_POINTS],
        [X_WS0[name] for name in SUPPORT_POINTS],
    )
    state_log = builder.AddNamedSystem(
        "plant_state_log", VectorLogSink(plant.num_multibody_states(), period)
    )
    builder.Connect(plant.get_state_output_port(), state_log.get_input_port())
    builder.Connect(
        milling_force.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port()
    )
    milling_control = MakeRobotControlPlant(
        cell.directives, MILLING_ROBOT, base_pose(MILLING_ROBOT)
    )
    control_plants = [milling_control]
    trajectory = MillingTrajectory(cell, path, base_pose(MILLING_ROBOT), X_WP)
    AddJointTrajectoryLoop(
        builder,
        plant,
        plant.GetModelInstanceByName(MILLING_ROBOT),
        milling_control,
        trajectory,
        cell.inner_loop,
        name=MILLING_ROBOT,
    )

    # Supporting elements (and idle support robots at HOME).
    elements: list[SupportElementSystems] = []
    signals: dict[str, object] = {}
    active = {element.robot: element for element in cell.support_elements} if cell.support else {}
    for robot in SUPPORT_ROBOTS:
        control_plant = MakeRobotControlPlant(cell.directives, robot, base_pose(robot))
        control_plants.append(control_plant)
        if robot not in active:
            hold = PiecewisePolynomial(HOME_POSITIONS[robot].reshape(-1, 1))
            AddJointTrajectoryLoop(
                builder,
                plant,
                plant.GetModelInstanceByName(robot),
                control_plant,
                hold,
                cell.inner_loop,
                name=robot,
            )
            continue
        systems, element_signals = AddSupportElement(
            builder,
            plant=plant,
            cell=cell,
            element=active[robot],
            control_plant=control_plant,
            X_WB=base_pose(robot),
            X_WS0=X_WS0,
            sensor=sensor,
            controller=controller,
            period=period,
            prefix="" if not elements else f"{robot}.",
        )
        elements.append(systems)
        signals.update(element_signals)

    # Columns: each element's (the first's first, in LOG_COLUMNS order), then the cell's own.
    # Without support the element columns are constants (no force, no contact). The
    # elements' DERIVED_COLUMNS and the deflection come from the state log after the run;
    # derive_columns puts them at their place in ``column_order``.
    if not elements:
        signals = _IdleElementSignals(builder)
    prefixes = [element.prefix for element in elements] or [""]
    column_order = ["time", *(p + name for p in prefixes for name in ELEMENT_COLUMNS)]
    column_order += ["cutting_force_normal", CUT_POINT_COLUMN, *SUPPORT_DEFLECTION_COLUMNS]
    ordered = {name: signals[name] for name in column_order if name in signals}
    demux = builder.AddNamedSystem("cutting_force_components", Demultiplexer(3))
    builder.Connect(milling_force.GetOutputPort("cutting_force"), demux.get_input_port())
    ordered["cutting_force_normal"] = demux.get_output_port(1)
    log = AddSignalLogger(builder, ordered, period=period, force_scale=cell.force_scale())

    if meshcat is not None:
        from avic_drake.visualization import AddCellVisualization

        AddCellVisualization(builder, plant, scene_graph, meshcat, cell.visualization, path, X_WP)

    diagram = builder.Build()
    diagram.set_name(f"trimming_cell_{controller.name}")
    initial = {robot: HOME_POSITIONS[robot] for robot in (*SUPPORT_ROBOTS, MILLING_ROBOT)}

    def set_initial_conditions(root_context: Context) -> None:
        """Robots at HOME, panel at rest, inner loops initialised on HOME."""
        plant_context = plant.GetMyMutableContextFromRoot(root_context)
        for robot, q in initial.items():
            plant.SetPositions(plant_context, plant.GetModelInstanceByName(robot), q)
        for element in elements:
            element.loop.SetInitialConditions(root_context)

    def events(root_context: Context) -> list[Event]:
        return [e for element in elements for e in element.supervisor.events(root_context)]

    def derive_columns(columns: dict[str, np.ndarray], root_context: Context) -> None:
        """The columns computed from the logged plant state, in ``column_order``, then the
        inner-loop tracking error."""
        log = state_log.FindLog(root_context)
        if not np.array_equal(log.sample_times(), columns["time"]):
            raise RuntimeError("plant_state_log and signal_log sampled at different times")
        states = log.data()
        for element in elements:
            p = element.prefix
            points = columns[p + "support_point"]
            contact = element.contact_log.FindLog(root_context).data()
            rows = [element.contact_force.columns(states, contact, points)]
            rows += list(element.axis_probe.columns(states, points))
            for name, row in zip(DERIVED_COLUMNS, rows, strict=True):
                columns[p + name] = row
        values = deflection.columns(columns["time"], states)
        for name, row in zip((CUT_POINT_COLUMN, *SUPPORT_DEFLECTION_COLUMNS), values, strict=True):
            columns[name] = row
        logged = dict(columns)
        columns.clear()
        columns.update({name: logged.pop(name) for name in column_order})
        columns.update(logged)
        AddTrackingErrorColumns(columns, [element.prefix for element in elements])

    handle = EnvironmentHandle(
        diagram=diagram,
        log=log,
        set_initial_conditions=set_initial_conditions,
        elements=[ElementHandle(e.robot, e.prefix, holds=e.supervisor.holds) for e in elements],
        period=period,
        events=events,
        derive_columns=derive_columns,
        meshcat=meshcat,
        record_frames_per_second=cell.visualization.frames_per_second if record else None,
        live=live,
        trim_window=(path.start_time, path.end_time) if cell.milling.enabled else None,
        # InverseDynamics and differential IK hold references to the control plants.
        keep_alive=[plant, scene_graph, control_plants, elements, path],
    )
    return handle


def PanelBodies(
    plant: MultibodyPlant, cell: TrimmingCell, context: Context
) -> tuple[RigidBody, list[PanelStrip]]:
    """The panel's reference body B (``panel``, or the flexible panel's clamped
    ``panel_root``) and every moving body of the panel as a PanelStrip, ordered along x.

    Raises CellConfigError if the directives' workpiece is not the one ``cell.workpiece``
    selects.
    """
    workpiece = plant.GetModelInstanceByName(WORKPIECE)
    flexible = isinstance(cell.workpiece, FlexiblePanel)
    reference = "panel_root" if flexible else "panel"
    if not plant.HasBodyNamed(reference, workpiece):
        kind = type(cell.workpiece).__name__
        raise CellConfigError(
            f"environment.workpiece is !{kind} but environment.directives "
            f"({cell.directives}) load a workpiece without the body {reference!r}; use "
            + ("cell_flexible.dmd.yaml" if flexible else "cell.dmd.yaml")
        )
    panel = plant.GetBodyByName(reference, workpiece)
    X_BW = panel.EvalPoseInWorld(context).inverse()
    bodies = [
        plant.get_body(index)
        for index in plant.GetBodyIndices(workpiece)
        if plant.get_body(index).name().startswith("panel")
    ]
    strips = [PanelStrip(body.index(), X_BW @ body.EvalPoseInWorld(context)) for body in bodies]
    strips.sort(key=lambda strip: strip.X_BS.translation()[0])
    return panel, strips


def _IdleElementSignals(builder: DiagramBuilder) -> dict[str, object]:
    """Zero sources for the element columns of a run without support (the log keeps them)."""
    zero = builder.AddNamedSystem("no_support_signals", ConstantVectorSource(np.zeros(1)))
    return {name: zero.get_output_port() for name in ELEMENT_COLUMNS}


def AddTrackingErrorColumns(columns: dict[str, np.ndarray], prefixes: list[str]) -> None:
    """tracking_error = x_c - x (inner loop) per element, NaN where x_c is not the pad command.

    Outside the axis phases (waiting, free moves) the pad follows a Cartesian move, not
    x_c, and the difference would be a distance between unrelated points.
    """
    axis_phases = [float(phase) for phase in AXIS_PHASES]
    for prefix in prefixes:
        error = columns[prefix + "commanded_position"] - columns[prefix + "pad_position"]
        on_axis = np.isin(columns[prefix + "phase"], axis_phases)
        columns[prefix + "tracking_error"] = np.where(on_axis, error, np.nan)
