"""The milling disturbance as a Drake system: the trim path and the cutting force on the panel.

The force is the helical end-mill model of :mod:`avic_drake.process.helix_milling` (Altintas,
axial slices with lag angle; cut conditions in :class:`~avic_drake.cell.cutting.MillingParams`),
placed on the panel at the tool's point on the straight trim path as an externally applied
spatial force, together with any :class:`PanelPush` fault loads. A flexible panel is a chain
of strips: the force acts on the strip that contains the current cut point, at that point's
place in the strip's body frame, so it follows the strip's current pose.

Cost: the per-period mean force of the control steps of the cut is tabulated in blocks of
TABLE_BLOCK_STEPS steps, each built when the run first reaches it (the mean over a period
depends only on the cutter angle at its start modulo the tooth pitch; a block's distinct
angles are evaluated once, vectorised), and so are the ExternallyAppliedSpatialForce
records; a step looks its entry up. Only the last TABLE_BLOCKS_KEPT blocks are kept, so the
time and memory follow the steps simulated, never the cut's length: at 100 rpm the 0.32 m
trim takes 1920 s, 1.9e6 steps, which a 0.3 s run used to tabulate whole (97 s, 1 GB).
"""

import dataclasses
import math

import numpy as np
from pydrake.common.value import Value
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import Context, LeafSystem

from avic_drake.cell.cutting import MillingParams
from avic_drake.cell.panel_push import PanelPush
from avic_drake.process.helix_milling import HelixMillingModel
from avic_drake.process.material import PC_ABS, Material


@dataclasses.dataclass
class TrimPath:
    """The tool contact point on the panel: straight from trim_start to trim_end.

    ``p_start_B`` / ``p_end_B`` are in the panel's reference body frame B (the rigid panel, or
    the flexible panel's clamped root strip); ``R_WT`` is the tool feed frame in world
    (nominal, undeflected panel); ``start_time`` / ``end_time`` bound the cut.
    """

    p_start_B: np.ndarray  # noqa: N815 -- monogram notation: p of the start in body B
    p_end_B: np.ndarray  # noqa: N815 -- monogram notation: p of the end in body B
    R_WT: RotationMatrix
    start_time: float
    end_time: float

    def fraction(self, time: float) -> float:
        """Path parameter s in [0, 1] at ``time`` (constant feed between start and end)."""
        span = self.end_time - self.start_time
        return min(max((time - self.start_time) / span, 0.0), 1.0)

    def point_B(self, time: float) -> np.ndarray:
        s = self.fraction(time)
        return (1.0 - s) * self.p_start_B + s * self.p_end_B

    def cutting(self, time: float) -> bool:
        return self.start_time <= time < self.end_time


@dataclasses.dataclass(frozen=True)
class PanelStrip:
    """One rigid body of the panel and where its frame S sits in the reference frame B at rest."""

    body: BodyIndex
    X_BS: RigidTransform


def StripUnder(strips: list[PanelStrip], p_B: np.ndarray, feed_B: np.ndarray) -> int:
    """Index of the strip containing the point p_B: the last strip (strips ordered along the
    panel) whose frame origin lies at or before p_B along the feed direction ``feed_B``."""
    origins = np.array([feed_B @ s.X_BS.translation() for s in strips])
    return StripLocator(origins)(float(feed_B @ p_B))


class StripLocator:
    """Index of the strip at a position along the feed: the last origin at or before it."""

    def __init__(self, origins_along: np.ndarray):
        self._origins = np.asarray(origins_along, dtype=float)

    def __call__(self, along: float) -> int:
        return max(int(np.searchsorted(self._origins, along + 1e-12, side="right")) - 1, 0)


def MakeTrimPath(
    X_BS: RigidTransform,
    X_BE: RigidTransform,
    params: MillingParams,
    R_WB: RotationMatrix | None = None,
) -> TrimPath:
    """The path between the trim frames (poses in the panel body frame B), fed at v_f.

    ``R_WB`` is the undeflected panel body's orientation in world (default: aligned).
    """
    p_start, p_end = X_BS.translation(), X_BE.translation()
    direction = p_end - p_start
    length = float(np.linalg.norm(direction))
    x_axis = direction / length
    z_axis = X_BS.rotation().matrix()[:, 2]
    R_BT = RotationMatrix(np.column_stack([x_axis, np.cross(z_axis, x_axis), z_axis]))
    return TrimPath(
        p_start_B=p_start,
        p_end_B=p_end,
        R_WT=(R_WB or RotationMatrix()) @ R_BT,
        start_time=params.start_time,
        end_time=params.start_time + length / params.feed_speed,
    )


def PeriodMeanForces(
    params: MillingParams,
    step_times: np.ndarray,
    period: float,
    material: Material = PC_ABS,
) -> np.ndarray:
    """Mean (F_x, F_y, F_z) on the tool over [t_k, t_k + period) for every t_k [N], (K, 3).

    ``samples_per_period`` midpoint samples of the helix model per period. The mean depends
    only on the cutter angle at t_k modulo the tooth pitch (identical, equally spaced teeth),
    so each distinct start angle (to 1e-12 rad) is evaluated once, in chunks.
    """
    model = HelixMillingModel(params.helix_cut(material))
    omega = 2.0 * math.pi * params.spindle_speed / 60.0
    pitch = 2.0 * math.pi / params.number_of_teeth
    start = np.round(np.mod(omega * (np.asarray(step_times) - params.start_time), pitch), 12)
    unique, inverse = np.unique(start, return_inverse=True)
    offsets = (np.arange(params.samples_per_period) + 0.5) / params.samples_per_period
    angles = omega * period * offsets
    means = np.empty((len(unique), 3))
    # Rows per chunk: at most 2^19 (angle, tooth, slice) entries per temporary array
    # (4 MiB each; the default cut's 960 per row gives the 512 rows this always used).
    chunk = max(
        1, min(512, 2**19 // (len(angles) * model.cut.number_of_teeth * model.cut.axial_slices))
    )
    for i in range(0, len(unique), chunk):
        theta = unique[i : i + chunk, None] + angles[None, :]
        means[i : i + chunk] = model.forces(theta).mean(axis=1)
    return means[inverse.ravel()]


#: Control steps per block of MillingForceSource's table (5 s at 1 kHz: an irregular
#: spindle speed's start angles repeat within it), and the blocks kept.
TABLE_BLOCK_STEPS = 5000
TABLE_BLOCKS_KEPT = 2


class MillingForceSource(LeafSystem):
    """The cutting force on the panel (and any PanelPush faults), as spatial forces.

    .. pydrake_system::
        name: MillingForceSource
        output_ports:
        - spatial_forces
        - cutting_force

    ``spatial_forces`` is a ``List[ExternallyAppliedSpatialForce_[float]]`` for the plant's
    applied_spatial_force input; ``cutting_force`` is the world force on the panel [N] (3).
    Both hold, at time t, the mean over [t, t + period) of the helix model's force. ``strips``
    (default: one rigid body ``panel`` with B = its frame) are the panel's bodies in order
    along the trim path; ``pushes`` are (push, body, point in that body's frame).
    """

    def __init__(
        self,
        params: MillingParams,
        path: TrimPath,
        panel: BodyIndex | None = None,
        *,
        strips: list[PanelStrip] | None = None,
        pushes: list[tuple[PanelPush, BodyIndex, np.ndarray]] = (),
        period: float = 1e-3,
        material: Material = PC_ABS,
    ):
        super().__init__()
        if strips is None:
            if panel is None:
                raise ValueError("MillingForceSource: give the panel body or its strips")
            strips = [PanelStrip(panel, RigidTransform())]
        self._params = params
        self._path = path
        self._strips = list(strips)
        self._pushes = list(pushes)
        self._period = period
        self._material = material
        # Table of the cut: entry i is the step starting at (k0 + i) * period, for the
        # steps in [start_time, end_time). Blocks of TABLE_BLOCK_STEPS entries are built
        # when a run first reaches them and the last TABLE_BLOCKS_KEPT kept, so the cost
        # follows the steps simulated, not the cut's length (a slow feed's cut lasts hours).
        self._k0 = int(math.ceil(path.start_time / period - 1e-9))
        if self._k0 * period < path.start_time:
            self._k0 += 1
        k1 = int(math.ceil(path.end_time / period - 1e-9))
        self._steps = max(k1 - self._k0, 0) if params.enabled else 0
        feed_B = path.p_end_B - path.p_start_B
        feed_B = feed_B / np.linalg.norm(feed_B)
        self._blocks: dict[int, tuple[np.ndarray, list]] = {}
        self._feed_B = feed_B
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: Value[list[ExternallyAppliedSpatialForce_[float]]]([]),
            self._CalcSpatialForces,
            {self.time_ticket()},
        )
        self.DeclareVectorOutputPort(
            "cutting_force", 3, self._CalcCuttingForce, {self.time_ticket()}
        )

    def _Step(self, time: float) -> int | None:
        """Index into the cut's table of the step starting at ``time``, or None off the table."""
        k = time / self._period
        index = int(round(k)) - self._k0
        if abs(k - round(k)) > 1e-6 or not 0 <= index < self._steps:
            return None
        return index

    def _Entry(self, index: int) -> tuple[np.ndarray, list]:
        """(world force on the panel [N], its spatial forces) of table entry ``index``."""
        block, offset = divmod(index, TABLE_BLOCK_STEPS)
        if block not in self._blocks:
            if len(self._blocks) >= TABLE_BLOCKS_KEPT:
                del self._blocks[next(iter(self._blocks))]
            self._blocks[block] = self._Block(block)
        forces_W, applied = self._blocks[block]
        return forces_W[offset], applied[offset]

    def _Block(self, block: int) -> tuple[np.ndarray, list]:
        """Table block ``block``: the mean forces of its steps, vectorised, and their records."""
        first = block * TABLE_BLOCK_STEPS
        last = min(first + TABLE_BLOCK_STEPS, self._steps)
        times = (self._k0 + np.arange(first, last)) * self._period
        on_tool_T = PeriodMeanForces(self._params, times, self._period, self._material)
        forces_W = -(on_tool_T @ self._path.R_WT.matrix().T)
        applied = [
            [self._Force(*self._OnStrip(self._path.point_B(time), self._feed_B), f_W)]
            if f_W.any()
            else []
            for time, f_W in zip(times, forces_W, strict=True)
        ]
        return forces_W, applied

    def _OnStrip(self, p_B: np.ndarray, feed_B: np.ndarray) -> tuple[BodyIndex, np.ndarray]:
        strip = self._strips[StripUnder(self._strips, p_B, feed_B)]
        return strip.body, strip.X_BS.inverse() @ p_B

    def cutting_force_W(self, time: float) -> np.ndarray:
        """Mean world force on the panel over [time, time + period) [N]."""
        if not (self._params.enabled and self._path.cutting(time)):
            return np.zeros(3)
        index = self._Step(time)
        if index is not None:
            return self._Entry(index)[0]
        on_tool_T = PeriodMeanForces(self._params, np.array([time]), self._period, self._material)
        return -(self._path.R_WT.matrix() @ on_tool_T[0])

    def cut_strip(self, time: float) -> int:
        """Index (into ``strips``) of the strip under the cut point at ``time``."""
        return StripUnder(self._strips, self._path.point_B(time), self._feed_B)

    def _CalcCuttingForce(self, context: Context, output) -> None:
        output.SetFromVector(self.cutting_force_W(context.get_time()))

    def _CalcSpatialForces(self, context: Context, output) -> None:
        time = context.get_time()
        index = self._Step(time) if self._path.cutting(time) else None
        if index is not None:
            forces = self._Entry(index)[1]
        else:
            cutting = self.cutting_force_W(time)
            forces = []
            if np.any(cutting):
                body, p = self._OnStrip(self._path.point_B(time), self._feed_B)
                forces.append(self._Force(body, p, cutting))
        active = [(b, p, push) for push, b, p in self._pushes if push.active(time)]
        if active:
            forces = forces + [
                self._Force(body, p_BQ, np.asarray(push.force, dtype=float))
                for body, p_BQ, push in active
            ]
        output.set_value(forces)

    @staticmethod
    def _Force(
        body: BodyIndex, p_BoBq_B: np.ndarray, f_W: np.ndarray
    ) -> ExternallyAppliedSpatialForce_[float]:
        applied = ExternallyAppliedSpatialForce_[float]()
        applied.body_index = body
        applied.p_BoBq_B = p_BoBq_B
        applied.F_Bq_W = SpatialForce(np.zeros(3), f_W)
        return applied
