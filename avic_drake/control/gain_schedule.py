"""Robust AVIC defaults: every free parameter relative to what it acts on (issue 11 part 2).

The paper's numbers (X_e = 2 N, X_ec = 2000 N/s, Y_b = 380 N s/m, floor 10 N s/m,
k_p = 20, k_i = 2 1/s, ε = 0.8 N) are absolute and tuned for m_d = 1, b_d = 400,
k_e ~ 500 N/m, f_d = 5 N at 1 kHz with an ideal sensor. This module replaces each by a
rule in the quantities it acts on; ``docs/robust_avic.md`` gives the measurements.

* **Loop dead time.** T_d = 1.5 T + delay + τ_lag: the one-sample computation delay plus
  half a sample of zero-order hold (``sampled_stability`` docstring), plus the sensor.
* **PI gains (Eq. 20) from k̂_e.** In PI mode the loop is m_d s³ + b_d s² + κ s + κ ω_i
  with κ = (1 + k_p) k_e and k_i k_e = κ ω_i. The schedule sets κ = ω_c b_d, i.e.
  1 + k_p = ω_c b_d / k̂_e and k_i = (1 + k_p) ω_i, ω_i = ω_c / integral_ratio, so the
  crossover ω_c does not depend on k_e. Where noise caps ω_c (below) ω_i = ω_c /
  ``noise_integral_ratio`` (20): the k_d = 0 impedance already integrates e_f (zero
  steady-state error to a force step without k_i), and with ω_c capped near IC's k̂_e / b_d
  (below) an integral zero at ω_c / 5 left a slow overshooting tail, true-force
  steady-state error 2-3x IC's after 4 s (``tests/test_robust_avic.py``). **No integral
  before identification** (iteration 8, the default ``integral_ratio`` 0): the scheduled
  zero is relative to ω_c, but until k̂_e is identified the true crossover is ω_c k_e / k̂_e,
  which a stale k̂_e puts near or below the zero: after a 10x step down (7.8e4 -> 7.8e3
  N/m, f_d 1.06 N, 0.3 N noise, 10 ms lag, b_d 1000) the integral wound up and the force
  overshot to 1.78 N, true-force steady-state error 0.354 N against IC's 0.044
  (``tests/test_robust_avic.py::test_no_integral_before_identification``). Random draws
  that miss a bar (``docs/random_draws.py``): 18 -> 11 of 960 flat, 5 -> 4 of 300 known
  moving surfaces; the matrix does not move (its runs reach the identified mode, P only
  already). A ratio > 1 restores
  the integral with the rules here. ω_c is the smallest of
    - ``damping_ratio_limit`` · b_d / m_d (the impedance pair m s² + b s + κ keeps
      ζ = 1 / (2 sqrt(that fraction)), 0.5 -> ζ = 0.71),
    - ``delay_limit`` / T_d (phase lost to the dead time at ω_c),
    - with noise σ̂ > 0, max(ω_noise, k̂_e / b_d): ω_noise keeps the extra true-force
      noise the PI loop lets through near ``noise_budget`` · f_d (it passes roughly
      σ sqrt(ω_c T / 2)), and k̂_e / b_d is IC's own bandwidth (k_p = 0), so noise never
      makes AVIC slower than IC. k_p < 0 (down to -1 + ``min_gain_fraction``) is allowed:
      on a stiff surface with a light impedance the PI loop must be *softer* than IC.
* **Fuzzy ranges (Eqs. 13, 18).** X_e = ``error_fraction`` f_d, X_ec = ``rate_fraction``
  f_d [N/s], Y_b = ``output_fraction`` b_d (paper: 2/5, 2000/5, 380/400).
* **Damping floor.** b ≥ max(``floor_fraction`` b_d, k̂_e T_d / ``ic_gain_limit``): the
  frozen-damping fuzzy loop keeps its loop gain k_e T_d / b below the limit, where the
  sampled IC loop is well damped (it becomes unstable near k_e T_d / b ≈ 3), and
  b ≤ max(b_d, k̂_e / ``ceiling_rate``) so a high Δb on a soft surface still decays.
* **Effective impedance.** Both modes run around b_eff = max(b_d, the floor's k_e terms
  above): the PI schedule uses b_eff for b_d, and the fuzzy Δb is added to b_eff. With
  b_d = 10 on 5000 N/m the user's impedance is itself an oscillator (ζ = 0.07) and
  close to the sampled limit; AVIC raises it (a deviation from Eq. 12's fixed b_d).
* **Switch (Eq. 21).** ε = max(``threshold_fraction`` f_d, ``threshold_noise`` σ̂),
  hysteresis h = max(``hysteresis_fraction`` f_d, ``hysteresis_noise`` σ̂), so noise
  (or ripple) of σ̂ crosses ε + h with probability ~1e-5 per sample. PI is entered at
  |e_f| <= ε - h and left at |e_f| > ε + h (:func:`switch_thresholds`, iteration 6).
* **PI-mode damping floor (cell).** b_PI ≥ ``pi_damping_fraction`` · b_d (0 = off, the
  default): with κ = ω_c b_PI scheduled a heavier b does not slow the loop, and it absorbs
  the momentum of a velocity-clamped approach (:func:`pi_damping`).
* **Position lag (cell).** ``position_lag`` τ_p joins T_d (and the estimator latency) as
  a sensor lag would, for a position loop that lags x_c (the cell's pad, ~10 ms in
  contact); 0, the default, is the reduced plant's perfect position loop.
* **Identified PI mode (iteration 4).** Once the estimator says k̂_e is identified
  (``stiffness_estimator.identified``) the switch holds PI for every |e_f|: the fuzzy
  mode, model-free, only bridges the identification. The PI branch then runs with k_i = 0
  and J = 0: the k_d = 0 impedance (Eq. 12) integrates e_f itself, so the loop
  m s² + b s + (1 + k_p) k_e is type 1 in force and settles on e_f = 0 without an integral
  (measured: an integral running outside ε wound up on a large step and overshot f_d by
  22 %; one held there left e_f = -J / (1 + k_p) outside ε for good; one inside ε, slowed
  with the decaying crossover, left 0.1-0.2 N tails under noise for seconds; with k_i = 0
  the matrix and the random sweeps of ``docs/robust_avic.md`` do as well or better).
  Outside ε ω_c = ``fast_crossover_fraction`` · ω_free (0.7: an f_d step overshoots 3.7 %,
  not 8 %). Inside ε ω_c starts at ω_free and decays as ω_free n0 / (n0 + n) (n samples in
  band, n0 = ``identified_decay`` / (ω_free T)) down to the noise cap, so a noisy steady
  state passes no more noise than IC while the transient is fast. In both, never weaker
  than IC (1 + k_p >= 1: ke_1e5 1.10x -> 1.05x IC's IAE) (:func:`identified_pi`). A
  deviation from Eq. 21, which switches on |e_f| alone, and from Eq. 20's integral.
* **Integral across excursions** (with ``integral_ratio`` > 1; the default 0 has none).
  The PI integral is kept as a force J = k_i ∫e_f
  (J(k+1) = J + T k_i(k) e_f(k)), so a change of the scheduled k_i does not bump u, and
  it is carried through fuzzy excursions (``PiParams.integral_on_entry = "carry"``).
"""

import dataclasses
import math

from avic_drake.control._array import clip, maximum, minimum, sqrt, where
from avic_drake.control.errors import ControllerConfigError

__all__ = [
    "RobustDefaults",
    "ScheduleContext",
    "damping_ceiling",
    "damping_floor",
    "effective_damping",
    "fuzzy_ranges",
    "loop_dead_time",
    "nominal_damping",
    "pi_damping",
    "pi_gains",
    "scheduled_fuzzy_damping",
    "scheduled_fuzzy_interval",
    "scheduled_pi",
    "scheduled_pi_damping",
    "switch_band",
    "switch_thresholds",
    "identified_pi",
    "settled_samples",
]


@dataclasses.dataclass(kw_only=True)
class RobustDefaults:
    """Relative rules for AVIC's free parameters (module docstring); all > 0."""

    # ω_c ≤ this · b_d / m_d [-]; 0.5 keeps the PI-mode impedance pair at ζ ≈ 0.71.
    damping_ratio_limit: float = 0.5
    # ω_c ≤ this / T_d [rad]: phase lost to the loop's dead time at crossover.
    delay_limit: float = 0.3
    # ω_i = ω_c / this [-]: integral zero below crossover (also keeps Routh R4); > 1, or
    # 0 (the default since iteration 8): no integral in PI mode (k_i = 0, J = 0; the
    # k_d = 0 impedance integrates e_f itself, type 1 in force). Before identification
    # k̂_e may be wrong by the prior's range, and the true crossover ω_c k_e / k̂_e then
    # sits near the zero ω_c / r: a stale k̂_e after a 10x step down overshot f_d by 68 %
    # (module docstring, "No integral before identification").
    integral_ratio: float = 0.0
    # ω_i = ω_c / this where the noise cap lowers ω_c [-] (> 1): the integral zero then
    # sits further down (module docstring).
    noise_integral_ratio: float = 20.0
    # Extra true-force noise the PI loop may add, as a fraction of f_d [-].
    noise_budget: float = 5e-4
    # 1 + k_p ≥ this [-] (k_p > -1, Routh R3).
    min_gain_fraction: float = 1e-4
    # X_e = this · f_d [-] (paper 2 N / 5 N).
    error_fraction: float = 0.4
    # X_ec = this · f_d [1/s] (paper 2000 N/s / 5 N).
    rate_fraction: float = 400.0
    # Y_b = this · b_d [-] (paper 380 / 400).
    output_fraction: float = 0.95
    # Damping floor ≥ this · b_d [-] (paper 10 / 400; b_min = 0.05 b_d with Y_b above).
    floor_fraction: float = 0.025
    # Damping floor ≥ 2 · this · sqrt(m_d k̂_e) [-]: damping ratio of m s² + b s + k̂_e.
    min_damping_ratio: float = 0.5
    # Damping floor ≥ k̂_e T_d / this [-]: frozen fuzzy loop gain limit.
    ic_gain_limit: float = 0.5
    # Damping ceiling b ≤ max(b_d, k̂_e / this) [1/s]: the frozen fuzzy loop decays at
    # least this fast (twice the sampled check's floor of 0.05 1/s).
    ceiling_rate: float = 0.1
    # ε ≥ this · f_d [-] (paper 0.8 N / 5 N).
    threshold_fraction: float = 0.16
    # ε ≥ this · σ̂ [-].
    threshold_noise: float = 4.0
    # h ≥ this · f_d [-].
    hysteresis_fraction: float = 0.02
    # h ≥ this · σ̂ [-].
    hysteresis_noise: float = 3.0
    # PI-mode damping b_PI ≥ this · b_d [-]; >= 0. 0 (default) leaves b_PI to b_n and the
    # dead time. 1 keeps the user's b_d in PI mode (the cell, behind a velocity clamp).
    pi_damping_fraction: float = 0.0
    # Lag of the position loop between the commanded x_c and the contact, as a first-order
    # time constant [s], >= 0, that T_d and the estimator latency allow for (``dead_time``).
    # 0 (default): the reduced plant's perfect position loop. The cell's pad lags x_c by
    # ~10 ms in contact (trimming_cell_heavy_cut sets 0.01; README "The pad lags x_c").
    position_lag: float = 0.0
    # Identified PI mode (iteration 4): in band, ω_c decays as ω_free n0 / (n0 + n) towards
    # the noise cap, n the samples in band, n0 = this / (ω_free T) [rad] (ω_free T n0: the
    # phase the noise-free crossover turns through before the decay halves it).
    identified_decay: float = 10.0
    # Identified PI mode outside ε: ω_c = this · ω_free [-], in (0, 1] (1 overshot an f_d
    # step by 8 %, 0.7 by 3.7 %; docs/robust_avic.md).
    fast_crossover_fraction: float = 0.7

    def validate(self, prefix: str = "robust") -> None:
        """Raise ControllerConfigError naming the first field that breaks its rule."""
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            zero_ok = field.name in _MAY_BE_ZERO
            if not (
                isinstance(value, (int, float))
                and math.isfinite(value)
                and (value >= 0 if zero_ok else value > 0)
            ):
                bound = ">= 0" if zero_ok else "> 0"
                raise ControllerConfigError(
                    f"{prefix}.{field.name} must be a finite number {bound}, got {value!r}"
                )
        if self.min_gain_fraction >= 1:
            raise ControllerConfigError(
                f"{prefix}.min_gain_fraction must be < 1, got {self.min_gain_fraction}"
            )
        if self.fast_crossover_fraction > 1:
            raise ControllerConfigError(
                f"{prefix}.fast_crossover_fraction must be in (0, 1], "
                f"got {self.fast_crossover_fraction}"
            )
        if self.position_lag > MAX_POSITION_LAG:
            raise ControllerConfigError(
                f"{prefix}.position_lag must be <= {MAX_POSITION_LAG:g} s (a position loop "
                f"slower than that is not one a force loop runs behind), got {self.position_lag}"
            )
        for name in ("integral_ratio", "noise_integral_ratio"):
            value = getattr(self, name)
            if value <= 1 and not (name == "integral_ratio" and value == 0):
                off = " or 0 (no integral)" if name == "integral_ratio" else ""
                raise ControllerConfigError(f"{prefix}.{name} must be > 1{off}, got {value}")


#: Largest ``RobustDefaults.position_lag`` [s], the bound on the sensor delay
#: (bounds.MAX_DELAY_SAMPLES at 1 kHz).
MAX_POSITION_LAG = 0.1
#: RobustDefaults fields for which 0 is allowed (the rule is then off).
_MAY_BE_ZERO = frozenset({"pi_damping_fraction", "position_lag", "integral_ratio"})


@dataclasses.dataclass(frozen=True, kw_only=True)
class ScheduleContext:
    """What the scheduled laws need besides their inputs (built by the controller builder)."""

    # The relative rules.
    rules: RobustDefaults
    # Target mass m_d [N s²/m] and the user's damping b_d [N s/m].
    mass: float
    damping: float
    # Loop dead time T_d [s] (:func:`loop_dead_time` of the scenario's sensor).
    dead_time: float
    # Control period T [s].
    period: float


def loop_dead_time(period: float, delay: float = 0.0, lag_time_constant: float = 0.0) -> float:
    """T_d = 1.5 T + delay + τ_lag [s] (computation delay, ZOH, sensor)."""
    if not period > 0:
        raise ValueError(f"period must be > 0 [s], got {period}")
    return 1.5 * period + max(delay, 0.0) + max(lag_time_constant, 0.0)


def crossover_limit(rules: RobustDefaults, *, mass: float, damping, dead_time: float):
    """The noise-free ω_c [rad/s]: min(damping_ratio_limit · b / m_d, delay_limit / T_d)."""
    return minimum(rules.damping_ratio_limit * damping / mass, rules.delay_limit / dead_time)


def crossover(
    rules: RobustDefaults,
    *,
    mass: float,
    damping,
    dead_time: float,
    stiffness,
    desired_force,
    noise_std,
    period: float,
    reference_damping=None,
):
    """ω_c [rad/s] of the PI loop (module docstring), broadcast over arrays.

    Under noise ω_c is not raised above max(ω_noise, k̂_e / b_ref): b_ref
    (``reference_damping``, default ``damping``) is the user's b_d, whose IC loop sets
    the true-force noise AVIC must not exceed in steady state.
    """
    limit = crossover_limit(rules, mass=mass, damping=damping, dead_time=dead_time)
    sigma = maximum(noise_std, 0.0)
    f_d = maximum(abs(desired_force), 1e-9)
    noisy_sigma = sigma > 0
    # ω_noise is only used where σ̂ > 0 (the divisor 1 elsewhere keeps floats finite).
    ratio = rules.noise_budget * f_d / where(noisy_sigma, sigma, 1.0)
    noisy = (2.0 / period) * (ratio * ratio)
    ic = stiffness / (damping if reference_damping is None else reference_damping)
    return minimum(limit, where(noisy_sigma, maximum(noisy, ic), math.inf))


def pi_gains(
    rules: RobustDefaults,
    *,
    mass: float,
    damping,
    stiffness,
    dead_time: float,
    period: float,
    desired_force=1.0,
    noise_std=0.0,
    reference_damping=None,
):
    """(k_p, k_i) of Eq. 20 from k̂_e: 1 + k_p = ω_c b_d / k̂_e, k_i = (1 + k_p) ω_c / r,
    r = ``integral_ratio``, or ``noise_integral_ratio`` where the noise cap lowers ω_c;
    k_i = 0 where ``integral_ratio`` is 0."""
    w = crossover(
        rules,
        reference_damping=reference_damping,
        mass=mass,
        damping=damping,
        dead_time=dead_time,
        stiffness=stiffness,
        desired_force=desired_force,
        noise_std=noise_std,
        period=period,
    )
    gain = maximum(w * damping / stiffness, rules.min_gain_fraction)
    # The noise cap binds where ω_c is below the noise-free crossover.
    free = crossover_limit(rules, mass=mass, damping=damping, dead_time=dead_time)
    ratio = where(w < free, rules.noise_integral_ratio, rules.integral_ratio)
    off = rules.integral_ratio == 0  # no integral (k_i = 0); an array in the batch engine
    return gain - 1.0, where(off, 0.0, gain * w / where(off, 1.0, ratio))


def fuzzy_ranges(rules: RobustDefaults, *, desired_force, damping):
    """(X_e [N], X_ec [N/s], Y_b [N s/m]) of Eqs. 13, 18 relative to f_d and b_d."""
    f_d = maximum(abs(desired_force), 1e-9)
    return rules.error_fraction * f_d, rules.rate_fraction * f_d, rules.output_fraction * damping


def damping_floor(
    rules: RobustDefaults, *, damping, stiffness, dead_time: float, mass: float = 1.0
):
    """Lowest total damping [N s/m]: the largest of floor_fraction b_d,
    2 min_damping_ratio sqrt(m_d k̂_e) and k̂_e T_d / ic_gain_limit."""
    k = stiffness
    return maximum(
        maximum(
            rules.floor_fraction * damping + 0.0 * k,
            2.0 * rules.min_damping_ratio * sqrt(mass * k),
        ),
        k * dead_time / rules.ic_gain_limit,
    )


def effective_damping(
    rules: RobustDefaults, *, damping, stiffness, dead_time: float, mass: float = 1.0
):
    """The b both modes run around: b_d raised to :func:`damping_floor` where the
    environment needs it (a light impedance on a stiff surface), else b_d."""
    return maximum(
        damping,
        damping_floor(rules, damping=0.0, stiffness=stiffness, dead_time=dead_time, mass=mass),
    )


def damping_ceiling(rules: RobustDefaults, *, damping, stiffness):
    """Highest total damping [N s/m]: max(b_d, k̂_e / ceiling_rate)."""
    return maximum(damping, stiffness / rules.ceiling_rate)


def switch_band(rules: RobustDefaults, *, desired_force, noise_std):
    """(ε, h) [N] of Eq. 21: relative to f_d, widened by the measured noise σ̂."""
    f_d = abs(desired_force)
    sigma = maximum(noise_std, 0.0)
    eps = maximum(rules.threshold_fraction * f_d, rules.threshold_noise * sigma)
    h = maximum(rules.hysteresis_fraction * f_d, rules.hysteresis_noise * sigma)
    return eps, h


def switch_thresholds(eps, h):
    """(entry threshold, hysteresis) for ``switching.dwell_step`` from (ε, h) of
    :func:`switch_band`: enter PI at |e_f| <= ε - h, leave it at |e_f| > ε + h.

    Iteration 6 (a deviation from Eq. 21's single ε): entering at |e_f| <= ε let one noise
    sample of 1.6 σ enter PI where the true error sits near ε (f_d within a few σ of the
    force), and the dwell then left it again: 43-69 switches in 4 s on soft noisy surfaces.
    ε > h always (ε >= 4 σ̂ > 3 σ̂ and ε >= 0.16 f_d > 0.02 f_d), so the entry band is open
    wherever f_d > 0 or σ̂ > 0.
    """
    return maximum(eps - h, 0.0), 2.0 * h


def nominal_damping(
    rules: RobustDefaults, *, damping, stiffness, dead_time: float, mass: float = 1.0
):
    """The damping b_n both modes run around: b_d clipped to [b_low, b_high](k̂_e).

    b_low = max(2 ζ_min sqrt(m_d k̂_e), k̂_e T_d / ic_gain_limit) is what the sampled
    k_d = 0 loop needs to stay damped and stable; b_high = max(k̂_e T_d / delay_limit,
    b_low) puts the force pole k̂_e / b of that loop at the dead-time bandwidth
    delay_limit / T_d. So the force bandwidth no longer depends on the surface: a heavy
    impedance on a soft surface (b_d = 400 on 50 N/m, pole 0.125 1/s) is lightened to
    b_high, a light one on a stiff surface raised to b_low (deviation from Eq. 12, whose
    b_d is fixed; AVIC's adaptive damping is what makes the change legitimate).
    """
    k = stiffness
    low = maximum(
        2.0 * rules.min_damping_ratio * sqrt(mass * k), k * dead_time / rules.ic_gain_limit
    )
    high = maximum(k * dead_time / rules.delay_limit, low)
    return clip(damping, low, high)


def pi_damping(rules: RobustDefaults, *, nominal, dead_time: float, mass: float = 1.0, damping=0.0):
    """Damping of the PI mode [N s/m]: max(b_n, 2 m_d delay_limit / T_d, f_PI b_d).

    :func:`pi_gains` keeps ω_c <= damping_ratio_limit · b / m_d; with b = b_n on a soft
    surface (b_n ≈ sqrt(m_d k̂_e), 7 N s/m at 50 N/m) that caps the PI loop at a few
    rad/s. Raising b to 2 m_d ω_d, ω_d = delay_limit / T_d, lets the scheduled κ = (1 +
    k_p) k̂_e = ω_c b reach the dead-time bandwidth on every surface.

    ``pi_damping_fraction`` f_PI > 0 also keeps b_PI ≥ f_PI b_d (``damping``, the user's
    b_d). Since κ = ω_c b_PI, a heavier b does not slow the loop: the plant sees
    κ / (b s (m s / b + 1)), an integrator crossing at ω_c with the impedance's own pole
    b / m far above it, so the momentum m v of a velocity-clamped approach is absorbed
    within m / b (2.5 ms at b_d = 400) instead of m / (2 m ω_d). Measured in the cell's
    soft support point (README, trimming cell, "ripple larger than ε").
    """
    b = maximum(nominal, 2.0 * mass * rules.delay_limit / dead_time)
    return maximum(b, rules.pi_damping_fraction * damping)


def scheduled_fuzzy_damping(
    rules: RobustDefaults,
    normalised,
    *,
    error,
    rate,
    mass: float,
    damping,
    stiffness,
    dead_time,
    desired_force,
):
    """Total damping of the scheduled fuzzy mode [N s/m] (Eqs. 13-19 made relative).

    b_f = clip(b_n + (Y_b / 3) Δb*(3 e_f / X_e, 3 ec_f / X_ec), floor, ceiling) with b_n =
    :func:`nominal_damping`, (X_e, X_ec, Y_b) = :func:`fuzzy_ranges` (f_d, b_n), floor =
    :func:`damping_floor` (b_n) and ceiling = max(:func:`damping_ceiling` (b_n), floor).
    ``normalised(E, C)`` is the rule table's Δb* in [-3, 3] (the fuzzy inference with unit
    ranges): ``FuzzyDampingInference.normalised`` for floats, the flat-table weighted
    average for the batch engine's arrays. Floats or (N,) arrays.
    """
    nominal = nominal_damping(
        rules, damping=damping, stiffness=stiffness, dead_time=dead_time, mass=mass
    )
    x_e, x_ec, y_b = fuzzy_ranges(rules, desired_force=desired_force, damping=nominal)
    big_e = clip(3.0 * error / x_e, -3.0, 3.0)
    big_c = clip(3.0 * rate / x_ec, -3.0, 3.0)
    delta = (y_b / 3.0) * normalised(big_e, big_c)
    floor = damping_floor(
        rules, damping=nominal, stiffness=stiffness, dead_time=dead_time, mass=mass
    )
    ceiling = maximum(damping_ceiling(rules, damping=nominal, stiffness=stiffness), floor)
    return clip(nominal + delta, floor, ceiling)


def scheduled_fuzzy_interval(
    rules: RobustDefaults,
    *,
    low: float,
    high: float,
    mass: float,
    damping: float,
    stiffness: float,
    dead_time: float,
) -> tuple[float, float]:
    """[b_min, b_max] the scheduled fuzzy mode can output at k̂_e = ``stiffness``, given the
    extremes ``low``, ``high`` of the rule table's Δb* (for the sampled-loop check)."""
    nominal = float(
        nominal_damping(rules, damping=damping, stiffness=stiffness, dead_time=dead_time, mass=mass)
    )
    y_b = rules.output_fraction * nominal
    floor = float(
        damping_floor(rules, damping=nominal, stiffness=stiffness, dead_time=dead_time, mass=mass)
    )
    ceiling = max(float(damping_ceiling(rules, damping=nominal, stiffness=stiffness)), floor)

    def clip(b: float) -> float:
        return min(max(b, floor), ceiling)

    return clip(nominal + y_b / 3.0 * low), clip(nominal + y_b / 3.0 * high)


def scheduled_pi_damping(rules: RobustDefaults, *, mass: float, damping, stiffness, dead_time):
    """b_PI of the scheduled PI mode: :func:`pi_damping` of :func:`nominal_damping` at k̂_e."""
    nominal = nominal_damping(
        rules, damping=damping, stiffness=stiffness, dead_time=dead_time, mass=mass
    )
    return pi_damping(rules, nominal=nominal, dead_time=dead_time, mass=mass, damping=damping)


def scheduled_pi(
    rules: RobustDefaults,
    *,
    mass: float,
    damping,
    stiffness,
    dead_time,
    period: float,
    desired_force,
    noise_std,
):
    """(b_PI, k_p, k_i) of the scheduled PI mode: b_PI = :func:`pi_damping` (b_n) and the
    gains of :func:`pi_gains` at that damping, with the user's b_d as the noise reference.
    Floats or (N,) arrays."""
    b_pi = scheduled_pi_damping(
        rules, mass=mass, damping=damping, stiffness=stiffness, dead_time=dead_time
    )
    kp, ki = pi_gains(
        rules,
        mass=mass,
        damping=b_pi,
        stiffness=stiffness,
        dead_time=dead_time,
        period=period,
        desired_force=desired_force,
        noise_std=noise_std,
        reference_damping=damping,
    )
    return b_pi, kp, ki


def settled_samples(settled, *, force_error, threshold, hysteresis):
    """Samples in band after this one: 0 where |e_f| > ε + h, else ``settled`` + 1."""
    return where(abs(force_error) > threshold + hysteresis, 0.0, settled + 1.0)


def identified_pi(
    rules: RobustDefaults,
    *,
    mass: float,
    damping,
    stiffness,
    dead_time,
    period: float,
    desired_force,
    noise_std,
    fast,
    settled,
):
    """(b_PI, k_p, k_i = 0) of the identified PI mode (module docstring): ω_c =
    ``fast_crossover_fraction`` · ω_free where ``fast`` (|e_f| outside ε), else
    max(noise cap, ω_free n0 / (n0 + ``settled``)); 1 + k_p = ω_c b_PI / k̂_e as
    :func:`pi_gains`, never below 1. Floats or arrays."""
    b_pi = scheduled_pi_damping(
        rules, mass=mass, damping=damping, stiffness=stiffness, dead_time=dead_time
    )
    free = crossover_limit(rules, mass=mass, damping=b_pi, dead_time=dead_time)
    capped = crossover(
        rules,
        reference_damping=damping,
        mass=mass,
        damping=b_pi,
        dead_time=dead_time,
        stiffness=stiffness,
        desired_force=desired_force,
        noise_std=noise_std,
        period=period,
    )
    n0 = rules.identified_decay / (free * period)
    decayed = minimum(free * n0 / (n0 + settled), free)
    w = where(fast, rules.fast_crossover_fraction * free, maximum(capped, decayed))
    gain = maximum(w * b_pi / stiffness, rules.min_gain_fraction)
    # Never weaker than IC's own feedback: 1 + k_p >= min(1, b_PI / b_d), the gain whose
    # loop k̂_e (1 + k_p) / b_PI is IC's k̂_e / b_d where b_PI < b_d, and IC's gain at b_PI
    # (iteration 4's floor 1) where b_PI >= b_d. On the stiffest surfaces k̂_e / b_PI is
    # above ω_free (1e5 N/m: 250 1/s against 200), and b_PI >= b_low keeps that loop
    # damped and sampled-stable (nominal_damping). Floor 1 where b_PI < b_d (iteration 5)
    # ran the noisy steady state at k̂_e / b_PI, up to 4x IC's bandwidth: twice IC's
    # true-force noise (docs/robust_avic.md, iteration 6).
    gain = maximum(gain, minimum(1.0, b_pi / damping))
    return b_pi, gain - 1.0, 0.0 * gain
