"""Build-time planning of the cell: pose IK, each visit's approach axis, the milling path.

Everything here runs before the simulation: IK (cached per robot, base and target) checks
that every support point and the trim path are reachable within the joint limits
(CellConfigError naming robot and point if not), resolves each visit's approach axis,
and gives the milling robot its joint trajectory.
"""

import dataclasses
import functools
import math

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame
from pydrake.solvers import Solve
from pydrake.trajectories import PiecewisePolynomial

from avic_drake.bounds import MIN_SCHEDULE_SPACING
from avic_drake.cell.config import CellConfigError, SupportElement, TrimmingCell
from avic_drake.cell.milling import TrimPath
from avic_drake.cell.models import MakeRobotControlPlant
from avic_drake.cell.names import HOME_POSITIONS, MILLING_ROBOT, PAD_TIP, SUPPORT_POINTS, TOOL_TIP
from avic_drake.cell.sequencing import VisitPlan


def SolvePoseIk(
    plant: MultibodyPlant,
    frame: Frame,
    p_WE: np.ndarray,
    z_W: np.ndarray,
    q_guess: np.ndarray,
    *,
    margin: float = 0.0,
    position_tolerance: float = 1e-5,
    angle_tolerance: float = math.radians(0.5),
) -> np.ndarray | None:
    """Joint positions putting ``frame`` at p_WE with its +z along z_W, or None.

    The roll about z is left free; the solution stays ``margin`` inside the joint limits and
    as close to ``q_guess`` as possible.
    """
    ik = InverseKinematics(plant, with_joint_limits=False)
    q = ik.q()
    prog = ik.get_mutable_prog()
    lower = plant.GetPositionLowerLimits() + margin
    upper = plant.GetPositionUpperLimits() - margin
    prog.AddBoundingBoxConstraint(lower, upper, q)
    ik.AddPositionConstraint(
        frame,
        np.zeros(3),
        plant.world_frame(),
        p_WE - position_tolerance,
        p_WE + position_tolerance,
    )
    ik.AddAngleBetweenVectorsConstraint(
        frame, np.array([0.0, 0.0, 1.0]), plant.world_frame(), z_W, 0.0, angle_tolerance
    )
    prog.AddQuadraticErrorCost(np.eye(len(q_guess)), q_guess, q)
    prog.SetInitialGuess(q, np.clip(q_guess, lower, upper))
    result = Solve(prog)
    if not result.is_success():
        return None
    return result.GetSolution(q)


@dataclasses.dataclass(frozen=True)
class _IkKey:
    directives: str
    robot: str
    X_WB: tuple
    target: tuple
    margin: float


@functools.lru_cache(maxsize=256)
def _CachedIk(key: _IkKey, frame_name: str) -> tuple | None:
    control_plant = MakeRobotControlPlant(
        key.directives, key.robot, RigidTransform(np.asarray(key.X_WB).reshape(4, 4))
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
    directives: str,
    robot: str,
    X_WB: RigidTransform,
    frame_name: str,
    p_WE: np.ndarray,
    z_W: np.ndarray,
    q_guess: np.ndarray,
    margin: float,
) -> np.ndarray | None:
    key = _IkKey(
        str(directives),
        robot,
        tuple(np.round(X_WB.GetAsMatrix4().ravel(), 12)),
        tuple(np.round(np.concatenate([p_WE, z_W, q_guess]), 12)),
        margin,
    )
    q = _CachedIk(key, frame_name)
    return None if q is None else np.asarray(q)


def PlanVisits(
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
            q = _Ik(cell.directives, element.robot, X_WB, PAD_TIP, p_WE, n_W, home, margin)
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
        q = _Ik(
            cell.directives,
            MILLING_ROBOT,
            X_WB,
            TOOL_TIP,
            p_WE,
            z_W,
            guess,
            cell.inner_loop.joint_limit_margin,
        )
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
    if times[1] < MIN_SCHEDULE_SPACING:
        # The move starts at 0 (start_time = approach_duration, to rounding): no HOME hold.
        times, positions = [0.0, *times[2:]], [home, *positions[2:]]
    return PiecewisePolynomial.CubicShapePreserving(
        np.asarray(times), np.column_stack(positions), zero_end_point_derivatives=True
    )
