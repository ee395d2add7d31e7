"""Stability of the sampled loop the Drake diagram actually runs (reduced 1-D plant).

What the continuous Routh conditions (``control/stability.py``) miss. They analyse
m_d s³ + b_d s² + (1 + k_p) k_e s + k_i k_e, a continuous loop with an ideal sensor,
and none of them depends on k_e. The diagram runs something else. It samples the force
once per period T. It holds the commanded position for a whole period. It acts on a
force that reaches the command one sample later, so every loop has a z⁻¹ in it. It may
also see the force through a sensor lag and a pure delay. Each of these adds phase lag,
and the phase lag grows with the loop gain (1 + k_p) k_e T / b_d. So a large
k_p k_e T, a low b_d, a stiff environment or a slow sensor can push the sampled poles
outside the unit circle while every Routh condition still holds. Two examples, measured
with this module:

* The paper's impedance (m_d = 1, b_d = 400) with k_p = 2000, k_i = 2 on k_e = 500 N/m at
  1 kHz: every Routh condition holds, but the sampled PI loop has the pair
  z = 0.615 ± 0.823j, |z| = 1.027, growing at 26.9 1/s at 148 Hz.
* Eq. 9 (IC, b_d = 400) on 1e6 N/m at 1 kHz: z = 0.615 ± 0.822j, |z| = 1.027. The
  continuous loop m_d s² + b_d s + k_e is stable for every k_e > 0. The sampled one is
  stable only below k_e ≈ 8.6e5 N/m. The paper's PI gains (k_p = 20, k_i = 2) hold only
  below k_e ≈ 4.1e4 N/m.

The low-damping case of issue 11 (m_d = 1, b_d = 10, k_p = 20, k_i = 2, k_e = 950 and
1100 N/m) passes Routh. Its sampled oscillatory PI poles grow at +0.03 and +0.81 1/s.
As T -> 0 the sampled poles tend to exp(s T) of the continuous ones, so the Routh
conditions describe only that limit. At a finite T they are not sufficient.

The model, read from the code (``systems/*.py``, ``control/{impedance,pi}.py``,
``plants/reduced.py``) and checked sample by sample against the Drake diagram in
``tests/test_sampled_stability.py``:

* **Tick ordering.** Every LeafSystem updates at t_k = kT (offset 0, the first update at
  t = 0), all from the same pre-update context. Sensor -> force-error estimator ->
  switch -> PI law -> impedance input are direct feedthrough within a tick. Only
  ``commanded_position`` is a state output (x_c = x_r + e_x). So the force f_k =
  k_e (x_c(k) - x_e) is the force of the state e_x(k). The update at t_k maps
  (e_x(k), ė_x(k), e_f(k)) to e_x(k + 1), which the plant sees from t_k on, and it
  appears in the force at the next sample. The loop therefore has exactly one sample of
  computation delay, f_k -> x_c(k + 1). There is no second one: no system reads another
  system's state output inside the loop.
* **Impedance, exact ZOH** (``impedance_step``). For m ë + b ė = F with F and b held over
  T: with d = exp(-bT/m), ė+ = d ė + (1 - d) F/b and
  e+ = e + (m/b)(1 - d) ė + (T - (m/b)(1 - d)) F/b. The drive F is -e_f - u.
* **IC (Eq. 9).** u = 0 and b = b_d.
* **PI mode (Eq. 20).** u = k_p e_f + k_i I, and I+ = I + T e_f uses the current sample
  (forward Euler, as ``PiDampingLaw``). The switch passes Δb = 0, so b = b_d. The
  anti-windup clamp is taken as inactive. The integral is 0 at the equilibrium (k_d = 0).
* **Sensor** (``ForceSensorModel``). n = round(delay / T) samples of pure delay, then
  y_k = y_{k-1} + α (f_{k-n} - y_{k-1}) with α = 1 - exp(-T/τ). Noise does not enter a
  linear stability check; how much of it a stable loop passes to the true force is
  :mod:`avic_drake.control.noise_gain`.
* **Environment.** f = k_e max(x - x_e, 0) with x = x_c, linear while in contact. Every
  mode is checked on a grid of k_e.
* **Fuzzy mode** (Eqs. 13-19 with Eq. 12). It is treated as the IC loop with a constant
  damping b frozen over the whole interval [b_min, b_max] = floor-clipped b_d + Δb that
  the rule table and K_b = Y_b / 3 can output, on a dense grid. This frozen-damping
  (robust) check is **necessary, not sufficient**: a time-varying b(t) can destabilise a
  loop that is stable for every frozen b.

  The rate filter of ``ForceErrorEstimator`` (ec_f, pole 1 - α_r) only feeds Δb. With b
  frozen it is outside the loop, and its pole is stable by construction. So it is
  reported by :func:`rate_filter_pole`, not counted as a loop pole.
* **Not covered.** Switching between modes (Eq. 21), the velocity clamp ``max_velocity``,
  contact loss and anti-windup saturation are nonlinear. A check per mode does not
  prove the switched loop stable.

Floor (:data:`MIN_DECAY_RATE`). The check refuses any loop that is unstable (max |z| ≥ 1).
It also refuses a loop whose slowest pole decays slower than 0.05 1/s, i.e.
|z| > exp(-0.05 T) ≈ 1 - 5e-5 at 1 kHz. That is one time constant of 20 s, twice the
longest built-in scenario (10 s): a mode that slow never settles within a run. A loop
this close to |z| = 1 also turns into a growing one under the model errors left out
above (switching, time-varying b).

The floor cannot be higher. The paper's own PI design has a slowest real pole near
-k_i / (1 + k_p) ≈ -0.095 1/s, an integrator mode with a small residue, and it must
pass. The floor is a period-independent decay rate, so one number serves every control
period.

Ringing floor (:data:`RINGING_DAMPING_RATIO`, :data:`RINGING_DECAY_RATE`,
:data:`RINGING_PERIOD`). A stable loop
can still look like a limit cycle: Duan 2018 with σ = 0.062 (b_d = 203, k_e = 3580 N/m,
0.5 ms, lagged sensor) has a pole pair with ζ = 0.003 that decays at 0.15 1/s, and its
force rings ±1.6 N at 7.6 Hz after 8 s. So the check also refuses an oscillatory pole
(complex, or real and negative: it alternates every sample) that decays slower than 1 1/s
(more than 3 s to 5 %, the length of the paper's runs) **and** either has ζ < 0.1 (more
than 1.6 cycles per e-fold) or a period 2π / |Im s| of at most 3 s (``RINGING_PERIOD``: a
full cycle before it is down to 5 %; without it ζ = 0.102 passed Duan at σ = 0.025 on
paper_6_1, period 1.1 s at 0.57 1/s, whose force still swings 1.8 N peak to peak after
4 s). Either condition alone refuses a loop that settles: the built-in matrix has
Seraji's impedance at b_d = 10 (ζ = 0.03, decaying at 4.7 1/s, gone in a second) and
Duan's and Jung's integral modes on 50 N/m (0.06 1/s, ζ = 0.68, a period of minutes). The floor
applies to the loops that run as checked (IC, PI, the baselines, the scheduled AVIC's
loops), not to the fuzzy mode's frozen-damping members, which bound a damping that the
rule table moves on (the trimming cell's flexible panel has a b_min member at ζ = 0.008),
nor to the transient start case.

Stiffness. A scenario checks the k_e values it runs, plus a declared range. When the
stiffness is unknown, :data:`DEFAULT_STIFFNESS_RANGE` = (50, 1e5) N/m applies, the
environment range of issue 11.

Baselines. A controller whose loop is linear (or linearised about its equilibrium)
registers its loops with :func:`register_loops`:

    def duan_loops(config, period):
        return [ModeLoop("Duan2018", DiscreteController(A, B, C, D))]

    register_loops(DuanAdaptiveImpedance, duan_loops)

Here (A, B, C, D) is the discrete controller from the sampled force error e_f(k) [N] to
the commanded-position deviation x_c(k) - x_c* [m], at the control period. The loop is
then closed around the same sensor and environment. :meth:`DiscreteController.from_control`
accepts a python-control ``StateSpace`` or ``TransferFunction`` with dt = period.
:func:`impedance_controller` builds the m ë + b ė + k_d e = F law, with a target
stiffness k_d for Seraji 1997. Its uncontrollable or unobservable modes count as loop
poles, so pass a minimal realisation unless those states really exist.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Iterable, Sequence

import numpy as np
import scipy.linalg

from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
from avic_drake.control.controller_loops import controller_loops, scheduled_avic_loops
from avic_drake.control.duan import DuanAdaptiveImpedance
from avic_drake.control.jung import JungAdaptiveReference
from avic_drake.control.sampled_loop import (
    DiscreteController,
    ModeLoop,
    closed_loop_matrix,
    closed_loop_system,
)
from avic_drake.errors import ConfigError
from avic_drake.systems.sensor import SensorParams

__all__ = [
    "DEFAULT_POINTS",
    "DEFAULT_STIFFNESS_RANGE",
    "MIN_DECAY_RATE",
    "RINGING_DAMPING_RATIO",
    "RINGING_DECAY_RATE",
    "RINGING_PERIOD",
    "RINGING_TAIL_FACTOR",
    "SETTLING_BAND",
    "SampledStabilityError",
    "StabilityMargin",
    "analyze_controller",
    "analyze_loop",
    "check_controller",
    "check_margins",
    "format_margins",
    "SettlingLine",
    "settling_lines",
    "step_tail",
    "step_remaining",
    "stiffness_grid",
]

#: Slowest acceptable decay rate of any sampled closed-loop pole [1/s], i.e.
#: |z| <= exp(-MIN_DECAY_RATE T). Justified in the module docstring.
MIN_DECAY_RATE = 0.05
#: An oscillatory pole below this damping ratio ζ [-] AND below RINGING_DECAY_RATE rings
#: through a run (module docstring, "Ringing floor").
RINGING_DAMPING_RATIO = 0.1
#: [1/s]: see RINGING_DAMPING_RATIO.
RINGING_DECAY_RATE = 1.0
#: A from-rest loop whose step response still swings about f_d by more than this many
#: settling bands in the last 20 % of a segment, on a pole of ζ < RINGING_DAMPING_RATIO, is
#: refused (:func:`settling_lines`); a smaller swing, or a better damped one (ζ = 0.22 at
#: b_d = 10 still swings 19 % at the end of a 0.4 s run: slow for the run, not ringing), a
#: note. The linear loop leaves out the anti-windup clamps and contact loss that
#: shrink a swing: Jung2004 at η = 0.5, b_d = 50 on 500 N/m is predicted at 2.47 % and runs
#: at 1.52 % (its ψ clamp saturates early), inside the band.
RINGING_TAIL_FACTOR = 2.0
#: ... or an oscillatory pole of period at most this [s] below RINGING_DECAY_RATE, at any ζ:
#: a full cycle within the 3 s it takes to decay to 5 % (module docstring, "Ringing floor").
RINGING_PERIOD = 3.0
#: A stable real pole slower than MIN_DECAY_RATE in a loop with ``entry_damping`` is not
#: counted against the floor when its mode carries at most this fraction of the force, both
#: in the step response of f_d and from a 1 N entry error (:func:`slow_mode_share`): half
#: the ±2 % settling band.
HIDDEN_MODE_SHARE = 0.01
#: Environment stiffness range [N/m] used when nothing is declared ("unknown stiffness").
DEFAULT_STIFFNESS_RANGE = (50.0, 1e5)
#: Log-spaced stiffness points over a range (the scenario's exact values are added).
DEFAULT_POINTS = 25


class SampledStabilityError(ConfigError):
    """A controller's sampled loop is unstable or below the floor; a one-line message."""


@dataclasses.dataclass(frozen=True)
class StabilityMargin:
    """The slowest sampled closed-loop pole of one mode on one environment stiffness."""

    # Controller name (config.name).
    controller: str
    # Mode: "IC", "PI", "fuzzy", or a baseline's mode name.
    mode: str
    # Environment stiffness k_e [N/m].
    stiffness: float
    # Control period T [s].
    period: float
    # max |z| over the closed-loop poles [-].
    spectral_radius: float
    # The pole of largest |z| (the upper one of a complex pair) [-].
    dominant_pole: complex
    # Frozen damping b of the worst member [N s/m] (fuzzy mode); None elsewhere.
    damping: float | None = None
    # A transient case (the scheduled AVIC's start at k̂_e = k_max): it must be stable, the
    # decay floor does not apply (the estimator leaves it within tens of samples).
    transient: bool = False
    # The least-decaying ringing pole z (:func:`ringing_pole`) of a loop that runs as
    # checked; None if there is none.
    ringing_pole: complex | None = None
    # A stable pole slower than the floor that is not counted (HIDDEN_MODE_SHARE), and its
    # share of the force; the radius and dominant pole above are those of the others.
    hidden_pole: complex | None = None
    hidden_share: float | None = None

    @property
    def stable(self) -> bool:
        """Asymptotically stable: every pole strictly inside the unit circle."""
        return self.spectral_radius < 1.0

    @property
    def margin(self) -> float:
        """1 - max |z| [-]; negative when unstable."""
        return 1.0 - self.spectral_radius

    @property
    def decay_rate(self) -> float:
        """-ln(max |z|) / T [1/s]: the continuous-equivalent decay of the slowest mode."""
        if self.spectral_radius <= 0.0:
            return math.inf
        return -math.log(self.spectral_radius) / self.period

    @property
    def continuous_pole(self) -> complex:
        """s = ln(z) / T of the dominant pole [1/s] (real part -decay_rate)."""
        if self.dominant_pole == 0:
            return complex(-math.inf, 0.0)
        return complex(np.log(complex(self.dominant_pole))) / self.period

    @property
    def damping_ratio(self) -> float:
        """ζ = -Re(s)/|s| of the dominant pole (1 for a real positive z or z = 0)."""
        return pole_decay_and_damping(self.dominant_pole, self.period)[1]

    @property
    def ringing(self) -> bool:
        """A stable loop with a lightly damped, slowly decaying oscillation (module doc)."""
        return self.ringing_pole is not None

    def passes(self, min_decay_rate: float = MIN_DECAY_RATE) -> bool:
        """Stable, the slowest mode decays at least at ``min_decay_rate`` [1/s] and no
        pole rings (only stable for a ``transient`` case)."""
        return self.stable and (
            self.transient or (self.decay_rate >= min_decay_rate and not self.ringing)
        )


def pole_decay_and_damping(pole: complex, period: float) -> tuple[float, float]:
    """(decay -Re s [1/s], ζ = -Re s / |s|) of s = ln z / T; (inf, 1) for z = 0."""
    if pole == 0:
        return math.inf, 1.0
    s = complex(np.log(complex(pole))) / period
    return -s.real, (-s.real / abs(s) if abs(s) > 0 else 0.0)


def _oscillatory(z: complex) -> bool:
    """Whether a sampled pole oscillates: complex, or real and negative (it alternates
    every sample)."""
    return abs(z.imag) > 1e-12 * abs(z) or z.real < 0


def ringing_pole(poles: Iterable[complex], period: float) -> complex | None:
    """The least-decaying stable pole that rings: oscillatory (Im z != 0, or z < 0: it
    alternates every sample), 0 < decay < RINGING_DECAY_RATE, and ζ < RINGING_DAMPING_RATIO
    or an oscillation period 2π / |Im s| of at most RINGING_PERIOD; else None (a growing
    pole is the instability, not ringing)."""
    worst = None
    for z in poles:
        z = complex(z)
        if abs(z) == 0 or not _oscillatory(z):
            continue
        decay, zeta = pole_decay_and_damping(z, period)
        visible = _oscillation_frequency(z, period) * RINGING_PERIOD >= 2.0 * math.pi
        rings = (zeta < RINGING_DAMPING_RATIO or visible) and 0.0 < decay < RINGING_DECAY_RATE
        if rings and (worst is None or decay < worst[0]):
            worst = (decay, z if z.imag >= 0 else z.conjugate())
    return None if worst is None else worst[1]


def slow_mode_share(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, *, stiffness: float, damping: float
) -> tuple[np.ndarray, np.ndarray]:
    """(poles, share of each mode in the true force) of the closed loop (A, b, c) of
    ``sampled_loop.closed_loop_system``: for mode i with right and left eigenvectors v, w
    (w v = 1), the larger of |(c v)(w b)| / |1 - z| over the final value of a step of f_d
    (its term in the step response) and |c v| (|w_0| / k_e + |w_1| / b) (a 1 N entry error:
    e_x = 1 N / k_e and the velocity 1 N gives the impedance, ė_x = 1 N / b). inf where
    the eigenvectors are ill-conditioned or the final value is 0."""
    poles, left, right = scipy.linalg.eig(a, left=True, right=True)
    final = c @ np.linalg.solve(np.eye(len(a)) - a, b)
    shares = np.full(len(poles), np.inf)
    if not (np.isfinite(final) and abs(final) > 0):
        return poles, shares
    for i, z in enumerate(poles):
        v, w = right[:, i], left[:, i].conj()
        scale = w @ v
        if abs(scale) < 1e-12 or abs(1 - z) < 1e-15:
            continue
        w = w / scale
        step = abs((c @ v) * (w @ b) / (1 - z)) / abs(final)
        entry = abs(c @ v) * (abs(w[0]) / stiffness + abs(w[1]) / damping)
        shares[i] = max(step, entry)
    return poles, shares


def _loop_poles(loop: ModeLoop, stiffness: float, period: float, sensor):
    """(poles counted, the hidden pole and its share or (None, None)) of one loop."""
    if loop.entry_damping is None:
        a = closed_loop_matrix(loop.controller, stiffness=stiffness, period=period, sensor=sensor)
        return np.linalg.eigvals(a), None, None
    a, noise_input, c = closed_loop_system(
        loop.controller, stiffness=stiffness, period=period, sensor=sensor
    )
    poles, shares = slow_mode_share(
        a, -noise_input, c, stiffness=stiffness, damping=loop.entry_damping
    )
    floor = math.exp(-MIN_DECAY_RATE * period)
    hidden = (
        (abs(poles.imag) < 1e-12)
        & (poles.real > floor)
        & (poles.real < 1.0)
        & (shares <= HIDDEN_MODE_SHARE)
    )
    if not hidden.any() or hidden.all():
        return poles, None, None
    worst = int(np.argmax(np.where(hidden, poles.real, -np.inf)))
    return poles[~hidden], complex(poles[worst]), float(shares[worst])


def _dominant(poles: np.ndarray) -> tuple[float, complex]:
    radii = np.abs(poles)
    top = radii.max()
    # Of the poles at (nearly) the top radius prefer the one with Im >= 0.
    candidates = [p for p, r in zip(poles, radii, strict=True) if r >= top * (1 - 1e-12)]
    pole = max(candidates, key=lambda p: (p.imag >= 0, p.real))
    return float(top), complex(pole)


def stiffness_grid(
    stiffness_range: tuple[float, float] | None = None,
    stiffnesses: Iterable[float] = (),
    *,
    points: int = DEFAULT_POINTS,
) -> list[float]:
    """Sorted k_e values: ``points`` log-spaced over the range, plus the exact ones.

    With neither a range nor exact values, :data:`DEFAULT_STIFFNESS_RANGE` is used.
    """
    exact = [float(k) for k in stiffnesses]
    for k in exact:
        if not (k > 0 and math.isfinite(k)):
            raise ValueError(f"stiffness k_e must be > 0 [N/m], got {k}")
    if stiffness_range is None and not exact:
        stiffness_range = DEFAULT_STIFFNESS_RANGE
    grid = set(exact)
    if stiffness_range is not None:
        low, high = (float(v) for v in stiffness_range)
        if not (0 < low <= high and math.isfinite(high)):
            raise ValueError(
                f"stiffness_range must be (k_min, k_max) with 0 < k_min <= k_max, "
                f"got {stiffness_range}"
            )
        if points < 1:
            raise ValueError(f"points must be >= 1, got {points}")
        count = 1 if low == high else max(points, 2)
        grid.update(float(k) for k in np.geomspace(low, high, count))
    return sorted(grid)


def analyze_loop(
    loops: DiscreteController | ModeLoop | Sequence[ModeLoop],
    *,
    controller: str,
    mode: str | None = None,
    period: float,
    sensor: SensorParams | None = None,
    stiffnesses: Iterable[float],
) -> list[StabilityMargin]:
    """One margin per (mode, k_e): the worst member of each mode's loop family.

    ``loops`` is a single controller (then ``mode`` names it), or ModeLoops; several
    ModeLoops with the same mode form a family (the fuzzy frozen-damping grid) and the
    one with the largest |z| is reported. A loop with ``entry_damping`` leaves out a slow
    pole its force does not show (HIDDEN_MODE_SHARE; ``hidden_pole`` names it).
    """
    if isinstance(loops, DiscreteController):
        if mode is None:
            raise ValueError("analyze_loop: mode is required for a bare DiscreteController")
        loops = [ModeLoop(mode, loops)]
    elif isinstance(loops, ModeLoop):
        loops = [loops]
    if not period > 0:
        raise ValueError(f"period must be > 0 [s], got {period}")
    families: dict[str, list[ModeLoop]] = {}
    for loop in loops:
        families.setdefault(loop.mode, []).append(loop)
    margins = []
    for mode_name, family in families.items():
        for k in stiffnesses:
            worst = None
            ringing = None
            for loop in family:
                poles, hidden, share = _loop_poles(loop, k, period, sensor)
                radius, pole = _dominant(poles)
                if worst is None or radius > worst[0]:
                    worst = (radius, pole, loop.damping, loop.transient, hidden, share)
                if loop.damping is None and not loop.transient:
                    candidate = ringing_pole(poles, period)
                    if candidate is not None and (ringing is None or abs(candidate) > abs(ringing)):
                        ringing = candidate
            margins.append(
                StabilityMargin(
                    controller=controller,
                    mode=mode_name,
                    stiffness=float(k),
                    period=period,
                    spectral_radius=worst[0],
                    dominant_pole=worst[1],
                    damping=worst[2],
                    transient=worst[3],
                    ringing_pole=ringing,
                    hidden_pole=worst[4],
                    hidden_share=worst[5],
                )
            )
    return margins


def analyze_controller(
    config,
    *,
    period: float = 1e-3,
    sensor: SensorParams | None = None,
    stiffness_range: tuple[float, float] | None = None,
    stiffnesses: Iterable[float] = (),
    points: int = DEFAULT_POINTS,
) -> list[StabilityMargin]:
    """Margins of every mode of ``config`` over :func:`stiffness_grid` (range + exact k_e)."""
    grid = stiffness_grid(stiffness_range, stiffnesses, points=points)
    if isinstance(config, AdaptiveVariableImpedance) and config.schedule:
        margins = []
        for k in grid:
            margins += analyze_loop(
                scheduled_avic_loops(config, period, stiffness=k, sensor=sensor),
                controller=config.name,
                period=period,
                sensor=sensor,
                stiffnesses=[k],
            )
        return margins
    return analyze_loop(
        controller_loops(config, period),
        controller=config.name,
        period=period,
        sensor=sensor,
        stiffnesses=grid,
    )


#: summary.py's settling band: a segment is "not settled" while its force is more than this
#: fraction of f_d away in its last 20 %.
SETTLING_BAND = 0.02
#: Points of the last 20 % of a segment at which :func:`step_remaining` looks.
_TAIL_POINTS = 50


def step_tail(
    controller: DiscreteController,
    *,
    stiffness: float,
    period: float,
    sensor: SensorParams | None = None,
    steps: int,
) -> tuple[float, bool, np.ndarray | None]:
    """(remaining, swings, A) of the loop's step response from rest over the last 20 % of
    ``steps`` samples: how far its true force still is from the final value, as a fraction
    of it (the linear loop of :func:`closed_loop_matrix` driven by e_f = y - f_d,
    z(k+1) = A z + b f_d, f = c z, so max |g A^n b| / |g b| with g = c (I - A)⁻¹, n in the
    last 20 %; it sees each mode's residue, not only the slowest pole), whether the error
    g A^n b changes sign there (the force swings about its final value: ringing, not a slow
    approach), and the closed-loop matrix. A stable loop with D = 0 ((nan, False, None)
    otherwise)."""
    if controller.D != 0 or steps < 1:
        return math.nan, False, None
    a, noise_input, c = closed_loop_system(
        controller, stiffness=stiffness, period=period, sensor=sensor
    )
    size, b = a.shape[0], -noise_input
    try:
        g = np.linalg.solve((np.eye(size) - a).T, c)
    except np.linalg.LinAlgError:
        return math.nan, False, None
    final = float(g @ b)
    if not (math.isfinite(final) and final != 0.0):
        return math.nan, False, None
    start = max(1, int(round(0.8 * steps)))
    stride = max(1, (steps - start) // _TAIL_POINTS)
    v = np.linalg.matrix_power(a, start) @ b
    hop = np.linalg.matrix_power(a, stride)
    tail = []
    for _ in range(start, steps + 1, stride):
        tail.append(float(g @ v))
        v = hop @ v
    tail = np.asarray(tail)
    swings = bool(np.any(tail[:-1] * tail[1:] < 0.0))
    return float(np.abs(tail).max()) / abs(final), swings, a


def step_remaining(
    controller: DiscreteController,
    *,
    stiffness: float,
    period: float,
    sensor: SensorParams | None = None,
    steps: int,
) -> float:
    """:func:`step_tail`'s remaining fraction alone (nan where it has none)."""
    remaining, _, _ = step_tail(
        controller, stiffness=stiffness, period=period, sensor=sensor, steps=steps
    )
    return remaining


def _swinging_pole(a: np.ndarray, period: float) -> complex:
    """The least-decaying oscillatory pole of A (Im z != 0, or z < 0), upper half plane."""
    poles = [complex(z) for z in np.linalg.eigvals(a)]
    swinging = [z for z in poles if _oscillatory(z)]
    z = max(swinging or poles, key=abs)
    return z if z.imag >= 0 else z.conjugate()


class SettlingLine(typing.NamedTuple):
    """One line of :func:`settling_lines`: refused at load, a tail that swings about f_d
    (``run`` prints the ones that load), and the text."""

    refused: bool
    swings: bool
    text: str


def settling_lines(
    config,
    *,
    period: float,
    sensor: SensorParams | None = None,
    cases: Iterable[tuple[float, float, float]],
) -> list[SettlingLine]:
    """At most one :class:`SettlingLine`: a controller whose loop runs from the first sample (IC,
    Duan, Jung: one linear mode, no fuzzy family, no transient) and whose step response is
    still outside SETTLING_BAND in the last 20 % of a segment (:func:`step_tail`), on the
    case where it is furthest. ``cases`` are (k_e [N/m], segment [s], excitation): each
    segment of the run on its k_e, and the grid of a declared stiffness range on the
    shortest segment. The margins pass it (it is stable); a slow approach is a note (the
    run will not settle), and so is a swing of a better damped pole. A tail that swings
    about f_d by more than RINGING_TAIL_FACTOR bands on a pole of ζ < RINGING_DAMPING_RATIO
    is a refusal: it rings through the segment, a limit cycle to whoever reads the run (an
    audit: IC, Duan2018 and Jung2004 with poles at ζ 0.01-0.1 decaying at 1.0-1.5 1/s,
    above the ringing floor's 1 1/s, still swung 3-24 % of f_d in the last second of 3-4
    s); a smaller one a note. The excitation scales the step: the change of the force a
    segment starts with, as a fraction of its f_d (1 for the first press; 3 for f_d 1 ->
    0.25, whose swing about 0.25 N is four times that of a press to it;
    ``Scenario._settling_cases``). AVIC's modes start elsewhere than from rest (the fuzzy
    press, then PI near f_d) and Seraji's frozen-estimate loop is not its first press, so
    they get none."""
    if not isinstance(config, ConstantImpedance | DuanAdaptiveImpedance | JungAdaptiveReference):
        return []
    loops = [loop for loop in controller_loops(config, period) if loop.damping is None]
    if len(loops) != 1 or loops[0].transient:
        return []
    (loop,) = loops
    worst = None
    for k, segment, excitation in cases:
        steps = int(round(segment / period))
        remaining, swings, a = step_tail(
            loop.controller, stiffness=k, period=period, sensor=sensor, steps=steps
        )
        remaining *= excitation
        if math.isfinite(remaining) and (worst is None or remaining > worst[0]):
            worst = (remaining, k, swings, a, segment, excitation)
    if worst is None or worst[0] <= SETTLING_BAND:
        return []
    remaining, k, swings, a, segment, excitation = worst
    band = f"outside the +-{100 * SETTLING_BAND:g} % settling band"
    if swings:
        z = _swinging_pole(a, period)
        decay, zeta = pole_decay_and_damping(z, period)
        light = zeta < RINGING_DAMPING_RATIO
        refused = light and remaining > RINGING_TAIL_FACTOR * SETTLING_BAND
        if refused:
            why = ""
        elif light:
            why = (
                f" (refused above {100 * RINGING_TAIL_FACTOR * SETTLING_BAND:g} %: the linear "
                "loop leaves out the clamps and contact loss that shrink a swing)"
            )
        else:
            why = f" (zeta >= {RINGING_DAMPING_RATIO:g}: slow for the segment, not ringing)"
        return [
            SettlingLine(
                refused,
                True,
                f"{config.name}: {loop.mode} mode {'rings' if refused else 'may ring'} at "
                f"k_e = {k:.6g} N/m, T = {period:g} s: {_step_text(excitation)} still swings "
                f"{100 * remaining:.3g} % about its final force in the last 20 % of a "
                f"{segment:g} s segment (the sampled loop's step response), {band}; sampled "
                f"pole z = {z.real:.6g}{z.imag:+.6g}j, zeta = {zeta:.3g}, period "
                f"{_period_text(z, period)}, decay {decay:.4g} 1/s{why}",
            )
        ]
    return [
        SettlingLine(
            False,
            False,
            f"{config.name}: {loop.mode} mode is stable but slow: "
            f"{_step_text(excitation)} is still {100 * remaining:.3g} % from its final force "
            f"in the last 20 % of a {segment:g} s segment on k_e = {k:.4g} N/m (the sampled "
            f"loop's step response), {band}",
        )
    ]


def _step_text(excitation: float) -> str:
    """The step a settling line names: a press to f_d, or a larger change of force."""
    if excitation == 1.0:
        return "a step of f_d"
    return f"the step a segment starts with ({excitation:.3g} x its f_d)"


def _oscillation_frequency(z: complex, period: float) -> float:
    """|Im s| of s = ln z / T [rad/s]: the pole's oscillation frequency."""
    return abs(complex(np.log(complex(z))).imag) / period


def _period_text(z: complex, period: float) -> str:
    """2π / |Im s| of s = ln z / T, as text [s]."""
    frequency = _oscillation_frequency(z, period)
    return f"{2.0 * math.pi / frequency:.3g} s" if frequency > 0 else "inf"


def _failure_line(failing: list[StabilityMargin], min_decay_rate: float) -> str:
    # Unstable before slow before ringing; within each, the slowest.
    worst = min(
        failing,
        key=lambda m: (m.stable, m.stable and m.decay_rate >= min_decay_rate, m.decay_rate),
    )
    ks = sorted(m.stiffness for m in failing if m.mode == worst.mode)
    where = f"k_e = {worst.stiffness:.6g} N/m"
    if len(ks) > 1:
        where += f" (fails on {len(ks)} grid points, k_e {ks[0]:.6g}..{ks[-1]:.6g} N/m)"
    z = worst.dominant_pole
    damping = f", frozen b = {worst.damping:.4g} N s/m" if worst.damping is not None else ""
    if worst.stable and worst.decay_rate >= min_decay_rate and not worst.transient:
        z = worst.ringing_pole
        decay, zeta = pole_decay_and_damping(z, worst.period)
        return (
            f"{worst.controller}: {worst.mode} mode rings at {where}, T = {worst.period:g} s"
            f"{damping}: sampled pole z = {z.real:.6g}{z.imag:+.6g}j, zeta = {zeta:.3g}, "
            f"period {_period_text(z, worst.period)}, decay {decay:.4g} 1/s (floor: decay >= "
            f"{RINGING_DECAY_RATE:g} 1/s, or zeta >= {RINGING_DAMPING_RATIO:g} and a period "
            f"above {RINGING_PERIOD:g} s)"
        )
    what = (
        "unstable" if not worst.stable else f"decays slower than the floor {min_decay_rate:g} 1/s"
    )
    return (
        f"{worst.controller}: {worst.mode} mode {what} at {where}, T = {worst.period:g} s"
        f"{damping}: sampled pole z = {z.real:.6g}{z.imag:+.6g}j, |z| = "
        f"{worst.spectral_radius:.6g}, decay {worst.decay_rate:.4g} 1/s"
    )


def check_margins(
    margins: Sequence[StabilityMargin], min_decay_rate: float = MIN_DECAY_RATE
) -> None:
    """Raise SampledStabilityError (one line, the worst failing margin) if any fails."""
    failing = [m for m in margins if not m.passes(min_decay_rate)]
    if failing:
        raise SampledStabilityError(_failure_line(failing, min_decay_rate))


def check_controller(
    config,
    *,
    period: float = 1e-3,
    sensor: SensorParams | None = None,
    stiffness_range: tuple[float, float] | None = None,
    stiffnesses: Iterable[float] = (),
    points: int = DEFAULT_POINTS,
    min_decay_rate: float = MIN_DECAY_RATE,
) -> list[StabilityMargin]:
    """:func:`analyze_controller`, raising SampledStabilityError below the floor.

    Returns the margins when every one passes (for the ``check`` table).
    """
    margins = analyze_controller(
        config,
        period=period,
        sensor=sensor,
        stiffness_range=stiffness_range,
        stiffnesses=stiffnesses,
        points=points,
    )
    check_margins(margins, min_decay_rate)
    return margins


def hidden_pole_notes(margins: Sequence[StabilityMargin]) -> list[str]:
    """One line per (controller, mode) whose margins left out a slow pole
    (``hidden_pole``), on the k_e where its share is largest: what ``check`` says about
    the poles the decay floor did not count."""
    worst: dict[tuple[str, str], StabilityMargin] = {}
    for m in margins:
        if m.hidden_pole is None:
            continue
        key = (m.controller, m.mode)
        if key not in worst or m.hidden_share > worst[key].hidden_share:
            worst[key] = m
    lines = []
    for (controller, mode), m in worst.items():
        z = m.hidden_pole
        decay = -math.log(abs(z)) / m.period
        lines.append(
            f"{controller}: {mode} mode's pole z = {z.real:.8g} (decay {decay:.4g} 1/s, below "
            f"the floor {MIN_DECAY_RATE:g} 1/s) on k_e = {m.stiffness:.6g} N/m carries "
            f"{100 * m.hidden_share:.2g} % of the force (a step of f_d, a 1 N entry error), at "
            f"most {100 * HIDDEN_MODE_SHARE:g} %: the loop's zero nearly cancels it (a slow "
            "integral state: the PI integral, reset on entry, or a baseline's adaptation), so "
            "the floor does not count it"
        )
    return lines


def format_margins(
    margins: Sequence[StabilityMargin],
    *,
    min_decay_rate: float = MIN_DECAY_RATE,
    worst_only: bool = False,
) -> str:
    """A plain-text table, one row per margin (or per controller and mode if worst_only)."""
    rows = list(margins)
    if worst_only:
        worst: dict[tuple[str, str], StabilityMargin] = {}
        for m in rows:
            key = (m.controller, m.mode)
            if key not in worst or m.decay_rate < worst[key].decay_rate:
                worst[key] = m
        rows = list(worst.values())
    header = (
        "controller",
        "mode",
        "k_e [N/m]",
        "T [s]",
        "b [N s/m]",
        "max|z|",
        "dominant z",
        "s = ln z/T [1/s]",
        "decay [1/s]",
        "zeta",
        "status",
    )
    table = [header]
    for m in rows:
        z, s = m.dominant_pole, m.continuous_pole
        status = (
            "ok"
            if m.passes(min_decay_rate)
            else (
                "UNSTABLE"
                if not m.stable
                else ("SLOW" if m.transient or m.decay_rate < min_decay_rate else "RINGING")
            )
        )
        table.append(
            (
                m.controller,
                m.mode,
                f"{m.stiffness:.4g}",
                f"{m.period:g}",
                "-" if m.damping is None else f"{m.damping:.4g}",
                f"{m.spectral_radius:.6f}",
                f"{z.real:.5f}{z.imag:+.5f}j",
                f"{s.real:.4g}{s.imag:+.4g}j",
                f"{m.decay_rate:.4g}",
                f"{m.damping_ratio:.3f}",
                status,
            )
        )
    widths = [max(len(row[i]) for row in table) for i in range(len(header))]
    lines = [
        "  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip()
        for row in table
    ]
    lines.insert(1, "  ".join("-" * w for w in widths))
    lines.append(
        f"floor: stable and decay >= {min_decay_rate:g} 1/s (|z| <= exp(-floor T)); no "
        f"oscillatory pole decaying slower than {RINGING_DECAY_RATE:g} 1/s with zeta < "
        f"{RINGING_DAMPING_RATIO:g} or a period of at most {RINGING_PERIOD:g} s (RINGING)"
    )
    return "\n".join(lines)
