"""Cutting force of an end mill trimming the panel edge: the milling disturbance (Sect. 2).

Mechanistic model (Altintas, *Manufacturing Automation*, 2nd ed., Ch. 2.4), lumped over
the axial depth (zero helix angle), per tooth j at immersion angle φ_j (measured from the
cutter's normal direction y, clockwise rotation, tooth pitch 2π/N):

    h_j = f_z sin φ_j                              (chip thickness, while φ_st <= φ_j <= φ_ex)
    F_t,j = K_tc a h_j + K_te a,   F_r,j = K_rc a h_j + K_re a,   F_a,j = K_ac a h_j + K_ae a

    F_x = Σ_j (-F_t,j cos φ_j - F_r,j sin φ_j)      (feed direction)
    F_y = Σ_j (+F_t,j sin φ_j - F_r,j cos φ_j)      (normal to the feed, in the panel plane)
    F_z = Σ_j F_a,j                                  (along the tool axis)

(F_x, F_y, F_z) is the force the workpiece exerts on the tool, in the tool's feed frame;
the panel receives its negative. Tool feed frame T: x = feed direction (trim_start -> trim_end,
world +x), z = tool axis pointing from the spindle into the panel (the trim frames' +z, world
-y), y = z × x (world +z). The axial component on the workpiece therefore points *towards the
spindle* (world +y, away from the supports), as for a right-hand-helix cutter turning clockwise
(chips evacuated upwards). It is the only component that loads the panel's hinge: the in-plane
components act in a plane containing the hinge axis.

Defaults: a Ø6 mm two-flute carbide end mill at 12000 rpm and 0.05 mm/tooth (feed 20 mm/s)
trimming 1.5 mm (25 % radial immersion, up milling, φ_ex = 60°) off the 2.5 mm edge of the
paper's workpiece (a plastic dashboard part, Sect. 7). The coefficients are those of a filled
thermoplastic (ABS/PP class; roughly a fifth of Altintas' Al7075 values), giving a tangential
force of up to ~24 N, an axial force of ~1.3-5.6 N (mean 1.2 N) and a 400 Hz tooth-passing
excitation. Units: mm and N inside the pure functions (as in the machining literature), SI at
the Drake interface.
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


class MillingConfigError(ValueError):
    """A milling parameter breaks a rule; the message names it."""


@dataclasses.dataclass(kw_only=True)
class MillingParams:
    """Cutting conditions and mechanistic coefficients (units in each comment)."""

    # Apply the cutting force at all (the milling robot moves either way).
    enabled: bool = True
    # Spindle speed n [rpm]; > 0.
    spindle_speed: float = 12000.0
    # Number of teeth (flutes) N; >= 1.
    number_of_teeth: int = 2
    # Feed per tooth f_z [mm]; > 0. The feed speed is f_z N n / 60 [mm/s].
    feed_per_tooth: float = 0.05
    # Axial depth of cut a [mm] (the panel thickness); > 0.
    axial_depth: float = 2.5
    # Tool diameter D [mm]; > 0.
    tool_diameter: float = 6.0
    # Radial engagement a_e / D; in (0, 1].
    radial_engagement: float = 0.25
    # Up (conventional) milling if true, down (climb) milling if false.
    up_milling: bool = True
    # Tangential, radial, axial cutting coefficients K_tc, K_rc, K_ac [N/mm²]; >= 0.
    k_tc: float = 150.0
    k_rc: float = 60.0
    k_ac: float = 40.0
    # Tangential, radial, axial edge coefficients K_te, K_re, K_ae [N/mm]; >= 0.
    k_te: float = 3.0
    k_re: float = 2.0
    k_ae: float = 0.5
    # Time the tool reaches trim_start and starts cutting [s]; >= approach_duration.
    start_time: float = 1.5
    # Time of the milling robot's move from HOME to trim_start (and back at the end) [s]; > 0.
    approach_duration: float = 1.5
    # Depth of the tool tip past the milling face along the tool axis [m] (cuts through).
    tool_tip_depth: float = 0.003
    # Force samples averaged over each control period (the plant holds the input constant
    # for a step, so it receives the period's mean force, not an aliased sample); >= 1.
    samples_per_period: int = 40

    def validate(self, prefix: str = "milling") -> None:
        """Raise MillingConfigError naming the first field that breaks its rule."""
        positive = (
            "spindle_speed",
            "feed_per_tooth",
            "axial_depth",
            "tool_diameter",
            "approach_duration",
        )
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise MillingConfigError(f"{prefix}.{name} must be > 0, got {value}")
        for name in ("k_tc", "k_rc", "k_ac", "k_te", "k_re", "k_ae"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise MillingConfigError(f"{prefix}.{name} must be >= 0, got {value}")
        if self.number_of_teeth < 1:
            raise MillingConfigError(
                f"{prefix}.number_of_teeth must be >= 1, got {self.number_of_teeth}"
            )
        if not 0 < self.radial_engagement <= 1:
            raise MillingConfigError(
                f"{prefix}.radial_engagement (a_e/D) must be in (0, 1], "
                f"got {self.radial_engagement}"
            )
        if not self.start_time >= self.approach_duration:
            raise MillingConfigError(
                f"{prefix}.start_time must be >= approach_duration = {self.approach_duration} s, "
                f"got {self.start_time}"
            )
        if self.samples_per_period < 1:
            raise MillingConfigError(
                f"{prefix}.samples_per_period must be >= 1, got {self.samples_per_period}"
            )

    @property
    def feed_speed(self) -> float:
        """Feed speed v_f = f_z N n / 60 [m/s]."""
        return self.feed_per_tooth * self.number_of_teeth * self.spindle_speed / 60.0 * 1e-3

    @property
    def tooth_passing_frequency(self) -> float:
        """N n / 60 [Hz]."""
        return self.number_of_teeth * self.spindle_speed / 60.0


def immersion_angles(params: MillingParams) -> tuple[float, float]:
    """(φ_st, φ_ex) [rad]: up milling 0 .. acos(1 - 2 a_e/D); down milling π - that .. π."""
    swept = math.acos(1.0 - 2.0 * params.radial_engagement)
    return (0.0, swept) if params.up_milling else (math.pi - swept, math.pi)


def tool_forces(params: MillingParams, rotation_angle: float | np.ndarray) -> np.ndarray:
    """(F_x, F_y, F_z) on the tool [N] at the cutter rotation angle(s) [rad] (shape (..., 3)).

    Tooth j sits at φ_j = rotation_angle + j 2π/N; rotation_angle = Ω t.
    """
    angle = np.asarray(rotation_angle, dtype=float)
    start, exit_ = immersion_angles(params)
    a, fz = params.axial_depth, params.feed_per_tooth
    force = np.zeros((*angle.shape, 3))
    for tooth in range(params.number_of_teeth):
        phi = np.mod(angle + tooth * 2.0 * math.pi / params.number_of_teeth, 2.0 * math.pi)
        engaged = (phi >= start) & (phi <= exit_)
        h = fz * np.sin(phi)
        tangential = np.where(engaged, params.k_tc * a * h + params.k_te * a, 0.0)
        radial = np.where(engaged, params.k_rc * a * h + params.k_re * a, 0.0)
        axial = np.where(engaged, params.k_ac * a * h + params.k_ae * a, 0.0)
        force[..., 0] += -tangential * np.cos(phi) - radial * np.sin(phi)
        force[..., 1] += tangential * np.sin(phi) - radial * np.cos(phi)
        force[..., 2] += axial
    return force


def mean_tool_forces(params: MillingParams) -> np.ndarray:
    """Mean (F_x, F_y, F_z) over a revolution [N], closed form (Altintas Eq. 2.57-2.59)."""
    start, exit_ = immersion_angles(params)
    n, a, fz = params.number_of_teeth, params.axial_depth, params.feed_per_tooth

    def between(f):
        return f(exit_) - f(start)

    fx = n * a * fz / (8 * math.pi) * between(
        lambda p: params.k_tc * math.cos(2 * p) - params.k_rc * (2 * p - math.sin(2 * p))
    ) + n * a / (2 * math.pi) * between(
        lambda p: -params.k_te * math.sin(p) + params.k_re * math.cos(p)
    )
    fy = n * a * fz / (8 * math.pi) * between(
        lambda p: params.k_tc * (2 * p - math.sin(2 * p)) + params.k_rc * math.cos(2 * p)
    ) - n * a / (2 * math.pi) * between(
        lambda p: params.k_te * math.cos(p) + params.k_re * math.sin(p)
    )
    fz_mean = (
        n * a / (2 * math.pi) * between(lambda p: -params.k_ac * fz * math.cos(p) + params.k_ae * p)
    )
    return np.array([fx, fy, fz_mean])


def rotation_angle_at(params: MillingParams, time: float | np.ndarray) -> np.ndarray:
    """Cutter rotation Ω (t - start_time) [rad], Ω = 2π n / 60."""
    return 2.0 * math.pi * params.spindle_speed / 60.0 * (np.asarray(time) - params.start_time)


@dataclasses.dataclass(kw_only=True)
class PanelPush:
    """A test/fault load on the panel: a constant world force at a panel frame for a while."""

    # Start time [s]; >= 0.
    start: float = 0.0
    # Duration [s]; > 0.
    duration: float = 0.1
    # Force on the panel, world frame [N].
    force: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Panel frame the force acts at (e.g. support_point_1).
    frame: str = "support_point_1"

    def validate(self, prefix: str = "panel_pushes") -> None:
        if not (self.start >= 0 and self.duration > 0 and len(self.force) == 3):
            raise MillingConfigError(
                f"{prefix}: start must be >= 0, duration > 0 and force a 3-vector, got {self}"
            )


@dataclasses.dataclass
class TrimPath:
    """The tool contact point on the panel: straight from trim_start to trim_end.

    ``p_start_B`` / ``p_end_B`` are in the panel body frame B; ``R_WT`` is the tool feed
    frame in world (nominal, undeflected panel); ``start_time`` / ``end_time`` bound the cut.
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


class MillingForceSource(LeafSystem):
    """The cutting force on the panel (and any PanelPush faults), as spatial forces.

    .. pydrake_system::
        name: MillingForceSource
        output_ports:
        - spatial_forces
        - cutting_force

    ``spatial_forces`` is a ``List[ExternallyAppliedSpatialForce_[float]]`` for the plant's
    applied_spatial_force input; ``cutting_force`` is the world force on the panel [N] (3).
    Both hold, at time t, the mean over [t, t + period) of the tooth-by-tooth force.
    """

    def __init__(
        self,
        params: MillingParams,
        path: TrimPath,
        panel: BodyIndex,
        *,
        pushes: list[tuple[PanelPush, np.ndarray]] = (),
        period: float = 1e-3,
    ):
        super().__init__()
        self._params = params
        self._path = path
        self._panel = panel
        self._pushes = list(pushes)
        self._offsets = (np.arange(params.samples_per_period) + 0.5) / params.samples_per_period
        self._period = period
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: Value[list[ExternallyAppliedSpatialForce_[float]]]([]),
            self._CalcSpatialForces,
            {self.time_ticket()},
        )
        self.DeclareVectorOutputPort(
            "cutting_force", 3, self._CalcCuttingForce, {self.time_ticket()}
        )

    def cutting_force_W(self, time: float) -> np.ndarray:
        """Mean world force on the panel over [time, time + period) [N]."""
        if not (self._params.enabled and self._path.cutting(time)):
            return np.zeros(3)
        times = time + self._offsets * self._period
        on_tool_T = tool_forces(self._params, rotation_angle_at(self._params, times)).mean(axis=0)
        return -(self._path.R_WT.matrix() @ on_tool_T)

    def _CalcCuttingForce(self, context: Context, output) -> None:
        output.SetFromVector(self.cutting_force_W(context.get_time()))

    def _CalcSpatialForces(self, context: Context, output) -> None:
        time = context.get_time()
        forces = []
        cutting = self.cutting_force_W(time)
        if np.any(cutting):
            forces.append(self._Force(self._path.point_B(time), cutting))
        for push, p_BQ in self._pushes:
            if push.start <= time < push.start + push.duration:
                forces.append(self._Force(p_BQ, np.asarray(push.force, dtype=float)))
        output.set_value(forces)

    def _Force(
        self, p_BoBq_B: np.ndarray, f_W: np.ndarray
    ) -> ExternallyAppliedSpatialForce_[float]:
        applied = ExternallyAppliedSpatialForce_[float]()
        applied.body_index = self._panel
        applied.p_BoBq_B = p_BoBq_B
        applied.F_Bq_W = SpatialForce(np.zeros(3), f_W)
        return applied
