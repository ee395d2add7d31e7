"""Cutting conditions of the cell's end mill and the straight-flute reference model, plain numpy.

The cell's force is the helical slice model of :mod:`avic_drake.process.helix_milling`
(``MillingParams.helix_cut()``; helix angle β = 30° by default, PC/ABS coefficients from
:data:`avic_drake.process.material.PC_ABS` at that β unless given). This module keeps the
zero-helix (straight-flute) model below as the reference the helix model must reduce to at
β = 0 (tests/test_helix_milling.py::test_zero_helix_equals_the_straight_flute_model).

Straight-flute mechanistic model (Altintas, *Manufacturing Automation*, 2nd ed., Ch. 2.4),
lumped over the axial depth, per tooth j at immersion angle φ_j (measured from the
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

Defaults: a Ø6 mm two-flute carbide end mill, 30° helix, at 12000 rpm and 0.05 mm/tooth (feed
20 mm/s) trimming 1.5 mm (25 % radial immersion, up milling, φ_ex = 60°) off the 2.5 mm edge of
the paper's workpiece (a plastic dashboard part, Sect. 7), in PC/ABS (K_tc, K_rc, K_ac = 123,
27, 39 N/mm² at β = 30° by the oblique transformation; see ``material.py``): a tangential force
of up to ~21 N, an axial (panel-normal) force of mean 1.2 N, and a 400 Hz tooth-passing
excitation. Units: mm and N inside the pure functions (as in the machining literature), SI at
the Drake interface.
"""

import dataclasses
import math

import numpy as np

from avic_drake.bounds import MAX_RUN_TIME
from avic_drake.errors import ConfigError
from avic_drake.process.helix_milling import HelixCut
from avic_drake.process.material import PC_ABS, CuttingCoefficients, Material
from avic_drake.validation import Rule, check_fields, check_int


class MillingConfigError(ConfigError):
    """A milling parameter breaks a rule; the message names it."""


#: Most teeth (flutes) of a cutter [-]: trimming end mills have 1-4, fine-pitch finishing
#: mills a few dozen at most. The helix model keeps one column per tooth and slice.
MAX_TEETH = 36
#: Most axial slices of the helix model [-]: the midpoint rule's error falls as 1/n², and
#: the default 12 already agrees with the closed form (``helix_milling.exact_forces``) to
#: well under 1 %; 500 is far past any visible change.
MAX_AXIAL_SLICES = 500
#: Most force samples per control period [-]: the default 40 already resolves each tooth
#: pass of the default cut (400 Hz) with 100 samples; 1000 resolve a 60 000 rpm,
#: 36-tooth cut (36 kHz) with over 27 per pass at 1 kHz. Beyond, only the load time grows.
MAX_SAMPLES_PER_PERIOD = 1000
#: Most helix-model evaluations per control period, teeth × slices × samples (default
#: 2 × 12 × 40 = 960): the cut's force table is built at load, one row of this many per
#: distinct start angle (thousands at an irregular spindle speed: 3283 over 3.5 s of cut
#: at 12345.6 rpm, 0.3-0.5 s to build at the default, 9-12 s at this bound on 2 loaded
#: cores), so this keeps the load within seconds, never minutes.
MAX_EVALUATIONS_PER_PERIOD = 20_000
#: Spindle speeds [rpm]: from a slow manual mill to a high-speed spindle.
MIN_SPINDLE_SPEED = 100.0
MAX_SPINDLE_SPEED = 60_000.0
#: Feed per tooth [mm]: 1 um (micro-milling) to 10 mm (a roughing cutter far past its rating).
MIN_FEED_PER_TOOTH = 1e-3
MAX_FEED_PER_TOOTH = 10.0
#: Largest tool diameter and axial depth of cut [mm].
MAX_CUTTER_SIZE = 100.0
#: Shortest move of the milling robot from HOME to trim_start (and back) [s].
MIN_APPROACH_DURATION = 0.1

#: Physical ranges of the cut (the spindle and feed of real trimming, the times within the
#: longest run, avic_drake.bounds.MAX_RUN_TIME): a value outside is a typo, and the trim path's
#: times (start_time + path length / feed speed) and the force table stay representable.
_PHYSICAL_RANGES = {
    "spindle_speed": Rule(
        lo=MIN_SPINDLE_SPEED, hi=MAX_SPINDLE_SPEED, unit="rpm", why="a milling spindle's range"
    ),
    "feed_per_tooth": Rule(
        lo=MIN_FEED_PER_TOOTH, hi=MAX_FEED_PER_TOOTH, unit="mm", why="1 um to 10 mm per tooth"
    ),
    "axial_depth": Rule(lo=0.0, hi=MAX_CUTTER_SIZE, lo_open=True, unit="mm"),
    "tool_diameter": Rule(lo=0.0, hi=MAX_CUTTER_SIZE, lo_open=True, unit="mm"),
    "start_time": Rule(lo=0.0, hi=MAX_RUN_TIME, unit="s", why="the longest run; avic_drake.bounds"),
    "approach_duration": Rule(
        lo=MIN_APPROACH_DURATION,
        hi=MAX_RUN_TIME,
        unit="s",
        why="the milling robot's move from HOME; at most the longest run",
    ),
}
#: Cutting coefficients K_tc, K_rc, K_ac [N/mm²] (hardened steel is ~3000) and edge
#: coefficients K_te, K_re, K_ae [N/mm] (~10-100).
_CUTTING_COEFFICIENT = Rule(lo=0.0, hi=1e4, unit="N/mm²", why="hardened steel is ~3000")
_EDGE_COEFFICIENT = Rule(lo=0.0, hi=1e3, unit="N/mm", why="metals are ~10-100")


@dataclasses.dataclass(kw_only=True)
class MillingParams:
    """Cutting conditions and mechanistic coefficients (units in each comment)."""

    # Apply the cutting force at all (the milling robot moves either way).
    enabled: bool = True
    # Spindle speed n [rpm]; in [MIN_SPINDLE_SPEED, MAX_SPINDLE_SPEED] = [100, 60000].
    spindle_speed: float = 12000.0
    # Number of teeth (flutes) N; in [1, MAX_TEETH].
    number_of_teeth: int = 2
    # Feed per tooth f_z [mm]; in [1e-3, 10]. The feed speed is f_z N n / 60 [mm/s].
    feed_per_tooth: float = 0.05
    # Axial depth of cut a [mm] (the panel thickness); in (0, 100].
    axial_depth: float = 2.5
    # Tool diameter D [mm]; in (0, 100].
    tool_diameter: float = 6.0
    # Radial engagement a_e / D; in (0, 1].
    radial_engagement: float = 0.25
    # Up (conventional) milling if true, down (climb) milling if false.
    up_milling: bool = True
    # Helix angle β of the flutes [deg]; in [0, 90). 0 is the straight-flute model.
    helix_angle: float = 30.0
    # Axial slices of the helix model (disk elements over the axial depth); in
    # [1, MAX_AXIAL_SLICES].
    axial_slices: int = 12
    # Tangential, radial, axial cutting coefficients K_tc, K_rc, K_ac [N/mm²]; in [0, 1e4]. None:
    # from the workpiece material (PC/ABS, avic_drake.process.material) at this helix angle,
    # so the panel's density and modulus and the cutting forces come from one Material.
    k_tc: float | None = None
    k_rc: float | None = None
    k_ac: float | None = None
    # Tangential, radial, axial edge coefficients K_te, K_re, K_ae [N/mm]; in [0, 1e3]. None: the
    # material's.
    k_te: float | None = None
    k_re: float | None = None
    k_ae: float | None = None
    # Time the tool reaches trim_start and starts cutting [s]; >= approach_duration, <= 2e4
    # (bounds.MAX_RUN_TIME).
    start_time: float = 1.5
    # Time of the milling robot's move from HOME to trim_start (and back at the end) [s]; in
    # [MIN_APPROACH_DURATION = 0.1, 2e4].
    approach_duration: float = 1.5
    # Depth of the tool tip past the milling face along the tool axis [m] (cuts through).
    tool_tip_depth: float = 0.003
    # Force samples averaged over each control period (the plant holds the input constant
    # for a step, so it receives the period's mean force, not an aliased sample); in
    # [1, MAX_SAMPLES_PER_PERIOD], and teeth × slices × samples <= MAX_EVALUATIONS_PER_PERIOD.
    samples_per_period: int = 40

    def validate(self, prefix: str = "milling") -> None:
        """Raise MillingConfigError naming the first field that breaks its rule."""
        rules = dict(_PHYSICAL_RANGES)
        rules["helix_angle"] = Rule(lo=0.0, hi=90.0, hi_open=True, unit="deg")
        check_fields(self, prefix, rules, error=MillingConfigError)
        for name, most, why in (
            ("number_of_teeth", MAX_TEETH, "a cutter has at most a few dozen teeth"),
            ("axial_slices", MAX_AXIAL_SLICES, "slices of the helix model's midpoint rule"),
            ("samples_per_period", MAX_SAMPLES_PER_PERIOD, "force samples per control period"),
        ):
            check_int(
                getattr(self, name), f"{prefix}.{name}", 1, most, why=why, error=MillingConfigError
            )
        evaluations = self.number_of_teeth * self.axial_slices * self.samples_per_period
        if evaluations > MAX_EVALUATIONS_PER_PERIOD:
            raise MillingConfigError(
                f"{prefix}: number_of_teeth × axial_slices × samples_per_period = "
                f"{self.number_of_teeth} × {self.axial_slices} × {self.samples_per_period} = "
                f"{evaluations} must be <= {MAX_EVALUATIONS_PER_PERIOD} (helix-model "
                "evaluations per control period; the cut's force table is built at load)"
            )
        # The coefficients are ``float | None`` (None: the material's), which check_fields
        # leaves alone; a given value is checked here.
        for name in ("k_tc", "k_rc", "k_ac", "k_te", "k_re", "k_ae"):
            value = getattr(self, name)
            if value is not None:
                rule = _CUTTING_COEFFICIENT if name[-1] == "c" else _EDGE_COEFFICIENT
                rule.check(value, f"{prefix}.{name}", error=MillingConfigError)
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

    def coefficients(self, material: Material = PC_ABS) -> CuttingCoefficients:
        """The mechanistic coefficients: each field given, else ``material``'s at the helix."""
        derived = material.cutting_coefficients(math.radians(self.helix_angle))
        return CuttingCoefficients(
            **{
                name: getattr(derived, name) if getattr(self, name) is None else getattr(self, name)
                for name in ("k_tc", "k_rc", "k_ac", "k_te", "k_re", "k_ae")
            }
        )

    def helix_cut(self, material: Material = PC_ABS) -> HelixCut:
        """The helical end mill and its cut for :class:`~avic_drake.process.helix_milling.
        HelixMillingModel` (the cell's force model)."""
        return HelixCut(
            diameter=self.tool_diameter,
            number_of_teeth=self.number_of_teeth,
            helix_angle=math.radians(self.helix_angle),
            axial_depth=self.axial_depth,
            feed_per_tooth=self.feed_per_tooth,
            radial_engagement=self.radial_engagement,
            up_milling=self.up_milling,
            coefficients=self.coefficients(material),
            axial_slices=self.axial_slices,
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
    """Straight-flute (β = 0) (F_x, F_y, F_z) on the tool [N] at the cutter rotation angle(s)
    [rad] (shape (..., 3)), with ``params.coefficients()``; the helix angle is ignored.

    Tooth j sits at φ_j = rotation_angle + j 2π/N; rotation_angle = Ω t.
    """
    k = params.coefficients()
    angle = np.asarray(rotation_angle, dtype=float)
    start, exit_ = immersion_angles(params)
    a, fz = params.axial_depth, params.feed_per_tooth
    force = np.zeros((*angle.shape, 3))
    for tooth in range(params.number_of_teeth):
        phi = np.mod(angle + tooth * 2.0 * math.pi / params.number_of_teeth, 2.0 * math.pi)
        engaged = (phi >= start) & (phi <= exit_)
        h = fz * np.sin(phi)
        tangential = np.where(engaged, k.k_tc * a * h + k.k_te * a, 0.0)
        radial = np.where(engaged, k.k_rc * a * h + k.k_re * a, 0.0)
        axial = np.where(engaged, k.k_ac * a * h + k.k_ae * a, 0.0)
        force[..., 0] += -tangential * np.cos(phi) - radial * np.sin(phi)
        force[..., 1] += tangential * np.sin(phi) - radial * np.cos(phi)
        force[..., 2] += axial
    return force


def mean_tool_forces(params: MillingParams) -> np.ndarray:
    """Mean (F_x, F_y, F_z) over a revolution [N], closed form (Altintas Eq. 2.57-2.59); the
    same for any helix angle."""
    params = dataclasses.replace(params, **dataclasses.asdict(params.coefficients()))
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
