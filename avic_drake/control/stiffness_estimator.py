"""Online estimates of the environment stiffness k̂_e and the force-sensor noise σ̂.

Robust AVIC (issue 11 part 2, ``docs/robust_avic.md``) schedules its damping, its PI gains
and its switch band from what it measures in contact. This module holds the two
estimators in plain numpy, vectorised over independent runs (every argument broadcasts;
a scalar run is an array of shape ()). The step itself (``step_columns``) is written once
with the ``control/_array.py`` primitives, so ``estimator_state.advance_packed`` runs one sample on
Python floats (the LeafSystem, ~9 µs) or on (N,) arrays (the batch engine) bit-identically
(the packed state and its step: :mod:`avic_drake.control.estimator_state`).

**Noise** (model-free, so it does not depend on k̂_e being right): the second difference
d2_k = y_k - 2 y_{k-1} + y_{k-2} of the measured force removes a smooth force trajectory
(the contact force at 1 kHz moves on the loop's time scale, ≥ 10 samples) and keeps the
noise. For noise that is white and then passed through the sensor's first-order lag
(AR(1) with coefficient ρ = exp(-T/τ_lag), ``noise_correlation``), E[d2²] = σ_y² (6 - 8ρ
+ 2ρ²), where σ_y is the noise std *as measured* (what the switch band sees). σ̂² is an
EWMA of d2² divided by that factor; the first samples use the running mean (warm-up).
After the warm-up the EWMA is robust: one sample of d2² counts at most max(100 σ̂²-power,
(``relative_excitation`` · y)²), so a force step (a stiffness jump, an f_d step) is not
read as noise (it was: 1.8 N of "noise" after a 45 N step on an ideal sensor, which capped
the PI crossover), while noise that starts later is still followed within ~0.4 s
(``tests/test_robust_defaults.py``).

**Stiffness**: scalar recursive least squares with forgetting on *increments from an
anchor* (x_a, y_a), the last sample the estimator used:

    Δy_k = y_k - y_a = k_e Δx,   Δx = x_c(k - n) - x_a,

where n (``latency``) is the number of samples from the command x_c to the measured force
(0 on the reduced plant with an ideal sensor: the plant reads the command the controller
output; the sensor delay and lag add to it). Differencing removes the unknown surface
position, so a ±10 mm offset does not bias k̂_e. Where the plant's reference tracks the
surface (the reduced plant, x_r = x̂_e(t) + δx_e) the position is e_x = x_c - x_r instead,
so the known motion of the surface drops out too: on x_c, a pad that follows a known
receding surface at constant force looked like a deep press with no force, and the
un-excited bound below cut k̂_e from 1e4 to 157 N/m on a 5e4 N/m surface in one sample
(README "Iteration 7: the press measured against the surface"). Three additions make it robust:

- **Persistent-excitation gate.** An update is made only once the force has moved from
  the anchor by more than max(``excitation`` · √2 σ̂, ``relative_excitation`` · |y|),
  in the direction of the commanded motion (Δx Δy > 0), in contact throughout; the anchor
  then moves to the current sample. The window is therefore as long as the motion needs
  to rise above the noise (a slow approach on a soft surface still identifies k_e), and
  in a noisy steady state nothing is updated: the estimate *and its information* are
  held (no forgetting without data). Phase 1's ungated RLS was driven by the closed
  loop's noise correlation to the clip value or ×10 the true value. A force change
  against the motion (the surface moved) re-anchors without an update, and so does, once
  k̂_e is identified, a retraction whose force fell more than ``RETRACTION_RATIO_LIMIT``
  times less than k̂_e Δx (an unknown surface coming back at the pad's speed; iteration
  10). After a jump of an identified k̂_e the increments wait ``LEVEL_JUMP_WAIT`` · n
  samples, and at least ``JUMP_LAG_SETTLE`` lag time constants τ / T (``jump_settle``,
  :func:`jump_wait`; iteration 11): behind a lag the step is still arriving, also where a
  lag shorter than half a sample rounds n to 0.
- **Conservative start and a bounded decrease.** k̂_e(0) is the top of the declared
  ``stiffness_range`` (the stiffest environment the loop must hold: slow but stable); an
  update may lower it by at most the factor exp(-``max_decrease`` · samples since the
  anchor) and raise it without bound.
- **Upper bound from an un-excited press** (phase 1c). Starting at k_max makes the
  first motion slow (the damping is scheduled for k_max), so under noise the force takes
  long to cross the gate and k̂_e stays high for 50 to 300 ms. While the command has
  pressed Δx > 0 into the surface since the anchor, in contact, and the force has *not*
  crossed the gate, k_e Δx <= |Δy| + gate with high probability, so k̂_e is lowered to
  ``upper_bound_margin`` · (|Δy| + gate) / Δx (margin 4: the bound stays above k_e when
  a lag makes Δy lag behind, or the surface retreats by up to 3/4 of the press; margin 2
  under-estimated k_e = 5000 N/m by 15× on the unknown 1 mm, 0.5 Hz curved surface). It only
  lowers k̂_e; the RLS may raise it again. It waits ``upper_bound_warmup`` noise samples
  so that σ̂ (hence the gate) is not under-estimated.
- **Identified.** :func:`identified` says when k̂_e is known well enough for the PI
  mode to act on large errors too (iteration 4, ``docs/robust_avic.md``): more information
  than the prior (an excited update since the start or the last jump), σ̂ warmed up
  (``identified_warmup`` samples in contact), and a relative standard error of the
  increment RLS, sqrt(2 σ̂_n² / P⁻¹) / k̂_e (each increment carries the noise of two
  samples), of at most ``identified_tolerance``. σ̂_n = σ̂ (1 + 1.5 / sqrt(n) + 8 / n²) is
  an upper confidence bound on the noise from its n samples (about the 95 % χ² bound:
  10.5x at n = 1, 2x at 5, 1.1x at 200; iteration 5), so a warm-up of 1 sample does not
  identify on a σ̂ of a few samples. An ideal sensor identifies k_e within
  the first samples of motion.
- **Level least squares for the first identification** (iteration 4). Under noise the
  gated increments are too few: 0.3 N on 500 N/m gives about 4 updates in a press to 5 N,
  against about 44 for a 5 % standard error. So from the first sample that looks like
  contact (the mean of the last three forces 3 σ̂ / √3 above ``contact_force``) an
  ordinary least squares on levels,
  f = k̃ (x - x_0) + c̃ over every sample pressed at least as deep as x_0 (a force gate
  would censor the noise and bias k̃ low), runs for ``level_window`` samples. Its standard
  error is s sqrt(P00) with P = (Σ φ φᵀ)⁻¹ and s = max(σ̂, the fit's own residual
  standard deviation) (:func:`level_noise`): σ̂ counts only samples whose three forces are
  above the gate, which censors the noise near zero force (0.11 N measured for 0.3 N of
  free-space noise), so a start on noise alone is common (iteration 5 measured 150 of 200
  one-second free-space approaches at 0.3 N) and must be harmless. The residuals are not
  censored. The fit is unbiased for white noise, because the command x_c(k - n) depends
  only on earlier samples. Once past ``level_min_samples`` and only while k̃ is
  ``LEVEL_CONTACT_SIGMAS`` (3) standard errors above 0 (the data show a spring, not
  free-space noise) k̂_e <= k̃ + ``level_upper_bound`` standard errors (it only lowers the
  conservative start; without that condition a noise start dragged k̂_e to k_min in 147
  of the 200 approaches, with it 5 of 200 go below 1000 N/m). Once its
  standard error is below half of ``identified_tolerance`` (the margin keeps the result
  identified through the increment RLS's forgetting), k̂_e and the information are set to
  its result (P⁻¹ = 2 σ̂² / (s² P00): the increment form then carries the fit's standard
  error) unless the increments are already more precise, and it stops; an identification
  by the increments alone does not stop it (iteration 5). A jump restarts it.
  Iteration 6: it counts only while its intercept c̃ is not 1.5 standard errors below 0
  and restarts at 3 (a window begun on free-space noise that then met the surface is a
  convex hinge, whose line passes below zero at x_0), it waits 3 latencies after a jump,
  and past ``level_window`` it runs on (to 10 windows) while its mean force shows contact
  and the press still deepens. Iteration 9: a fit that ends so without a result while
  k̂_e is still unidentified waits for the next start instead of stopping for good
  (``LEVEL_RETRY``): a slow noisy press is seen by a later window whose force has risen
  (85 N/m, 0.3 N noise, 2 ms delay + 5 ms lag: identified at 2.9 s, where k̂_e stayed at
  k_max for the whole 4 s; ``tests/test_identified_pi.py``).
  Bias it does not remove: a surface that moves during the press (1 mm at 0.5 Hz moves
  about 0.3 mm in a 200 ms press), and a lag modelled as a pure delay (exact on a ramp).
- **Bounded** (iteration 5, :func:`level_bounded`). While the level fit still runs, past
  ``level_min_samples``, with a relative standard error s sqrt(P00) / k̃ of at most
  ``bounded_tolerance`` and 1 / ``LEVEL_CONTACT_SIGMAS``, k̂_e is set to its upper bound
  k̃ + ``level_upper_bound`` SE (it may raise k̂_e) and the estimator reports it as
  identified
  (``estimator_state.packed_identified``): the identified PI law schedules its gain on
  k̂_e >= k_e w.h.p., so its crossover on the true surface is at most the designed one.
  This ends the mass-limited fuzzy approach long before the 5 % identification.
- **Stiffness jumps.** A one-sample force change larger than both ``jump_noise`` · √2 σ̂
  and ``jump_fraction`` · y_{k-1} that the commanded motion does not explain (|k̂ Δx| <
  half of it) is a step of the environment at a fixed penetration. With the surface
  position unchanged the stiffness ratio is the force ratio, so k̂_e ← k̂_e y_k / y_{k-1}
  (ratio clipped to [0.1, 10]) and the information is reset to the prior so that the RLS
  re-identifies quickly. The same test over two samples (twice the relative threshold,
  iteration 6) sees a step that a sensor lag spreads over several samples. Seraji &
  Colbaugh 1997 estimate (k_e, x_e) jointly by RLS on f = k_e (x - x_e); this
  one-parameter increment form with the gate and the jump rule is a deviation, chosen
  because AVIC never needs x̂_e.
"""

import dataclasses
import math

import numpy as np

from avic_drake.bounds import MAX_DELAY_SAMPLES
from avic_drake.control._array import (
    Real,
    clip,
    exp,
    logical_not,
    maximum,
    minimum,
    sqrt,
    where,
)
from avic_drake.control.errors import ControllerConfigError

__all__ = [
    "PRIMED",
    "SCALAR_FIELDS",
    "StiffnessEstimatorParams",
    "StiffnessEstimatorState",
    "bounded_relative_error",
    "estimator_step",
    "identified",
    "lag_correlation",
    "level_bounded",
    "level_noise",
    "noise_factor",
    "step_columns",
    "unpack_state",
]


def lag_correlation(period: float, lag_time_constant: float) -> float:
    """ρ = exp(-T / τ_lag) of a first-order sensor lag sampled at T (0 for no lag)."""
    if not period > 0:
        raise ValueError(f"period must be > 0 [s], got {period}")
    return math.exp(-period / lag_time_constant) if lag_time_constant > 0 else 0.0


@dataclasses.dataclass(kw_only=True)
class StiffnessEstimatorParams:
    """Gated increment RLS for k̂_e and the model-free noise estimate σ̂ (module doc)."""

    # Declared range of k_e [N/m], (k_min, k_max), 0 < k_min <= k_max < inf: k̂_e is clipped
    # to it and starts at k_max (the "I don't know the stiffness" range by default).
    stiffness_range: list[float] = dataclasses.field(default_factory=lambda: [50.0, 1e5])
    # Forgetting factor λ per *excited* sample [-], in (0, 1].
    forgetting: float = 0.98
    # Samples from command to measured force n [samples], >= 0. In a controller config this
    # is the latency *beyond* the sensor's: the builder adds round(delay / T) + round(τ / T).
    latency: int = 0
    # The force's first-order lag τ / T [samples], >= 0: how long a step of the surface
    # keeps arriving after a jump (``JUMP_LAG_SETTLE``). In a controller config it is the
    # lag *beyond* the sensor's: the builder adds (τ_lag + robust.position_lag) / T.
    lag_samples: float = 0.0
    # Prior information P⁻¹(0) [m²], > 0: the weight of the current k̂_e at a (re)start.
    prior_information: float = 1e-12
    # Contact gate: update only while the measured force exceeds this [N]; >= 0 (0.05 until
    # iteration 4; 0.005 lets a slow first press on a soft surface identify k_e sooner).
    contact_force: float = 0.005
    # Excitation gate: |y - y_a| > this · √2 σ̂ [-]; >= 0.
    excitation: float = 3.0
    # Excitation gate: |y - y_a| > this · |y| [-]; >= 0 (the ideal-sensor floor).
    relative_excitation: float = 0.01
    # Largest decrease of k̂_e per sample, as a log [-]; > 0 (0.5: ×0.007 in 10 samples;
    # 0.2 until iteration 4).
    max_decrease: float = 0.5
    # Jump rule: one-sample |Δy| > this · √2 σ̂ [-]; > 0.
    jump_noise: float = 6.0
    # Jump rule: one-sample |Δy| > this · y_{k-1} [-]; > 0.
    jump_fraction: float = 0.2
    # Upper-bound rule: while pressing (Δx > 0) in contact below the gate, k̂_e <=
    # this · (|Δy| + gate) / Δx [-]; >= 0, 0 disables (module doc).
    upper_bound_margin: float = 4.0
    # Upper-bound rule only after this many noise samples (σ̂ warmed up) [samples]; >= 0.
    upper_bound_warmup: float = 20.0
    # Time constant of the noise EWMA [samples]; >= 1.
    noise_window: float = 200.0
    # AR(1) coefficient ρ of the measured noise (sensor lag), in [0, 1); see lag_correlation.
    noise_correlation: float = 0.0
    # k̂_e counts as identified once its relative standard error sqrt(2 σ̂² / P⁻¹) / k̂_e is
    # at most this [-]; >= 0, 0 never (module doc, :func:`identified`).
    identified_tolerance: float = 0.05
    # ... and only after this many noise samples in contact [samples]; >= 0 (5 until
    # iteration 5; the level fit has its own ``level_min_samples`` and noise estimate).
    identified_warmup: float = 1.0
    # Level least squares on f = k (x - x_0) + c for the first identification: it runs this
    # many contact samples from the first contact (and from each jump) [samples]; >= 0, 0
    # off (module doc).
    level_window: float = 300.0
    # While it runs, k̂_e <= k̃ + this · its standard error [-]; >= 0, 0 off.
    level_upper_bound: float = 3.0
    # The fit's result (and its bound) is used only after this many samples [samples]; >= 0.
    level_min_samples: float = 5.0
    # Bounded PI (iteration 5): while the level fit runs with a relative standard error of
    # at most this [-] (and 1 / LEVEL_CONTACT_SIGMAS = 1/3), k̂_e is its upper bound k̃ +
    # ``level_upper_bound`` SE and counts as identified, so the PI law acts on the bound
    # (module doc, :func:`level_bounded`); >= 0, 0 off.
    bounded_tolerance: float = 0.3

    def validate(self, prefix: str = "estimator") -> None:
        """Raise ControllerConfigError naming the first field that breaks its rule."""
        values = list(self.stiffness_range)
        low, high = (float(v) for v in values) if len(values) == 2 else (0.0, 0.0)
        if not (0 < low <= high and math.isfinite(high)):
            raise ControllerConfigError(
                f"{prefix}.stiffness_range must satisfy 0 < k_min <= k_max < inf, "
                f"got {self.stiffness_range}"
            )
        if not 0 < self.forgetting <= 1:
            raise ControllerConfigError(
                f"{prefix}.forgetting must be in (0, 1], got {self.forgetting}"
            )
        # The position history holds latency + 2 samples (allocated at load): bounded like the
        # sensor's delay line (bounds.MAX_DELAY_SAMPLES), which the builder adds on top.
        value = self.latency
        if not (
            isinstance(value, int | float)
            and math.isfinite(value)
            and int(value) == value
            and 0 <= value <= MAX_DELAY_SAMPLES
        ):
            raise ControllerConfigError(
                f"{prefix}.latency must be an integer in [0, {MAX_DELAY_SAMPLES}] [samples], "
                f"got {value}"
            )
        for name in ("prior_information", "max_decrease", "jump_noise", "jump_fraction"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ControllerConfigError(
                    f"{prefix}.{name} must be a finite number > 0, got {value}"
                )
        if not (math.isfinite(self.relative_excitation) and 0 <= self.relative_excitation <= 1):
            raise ControllerConfigError(
                f"{prefix}.relative_excitation must be in [0, 1] (a fraction of |y|), "
                f"got {self.relative_excitation}"
            )
        if not (math.isfinite(self.lag_samples) and self.lag_samples >= 0):
            raise ControllerConfigError(
                f"{prefix}.lag_samples must be a finite number >= 0 [samples], "
                f"got {self.lag_samples}"
            )
        for name in (
            "contact_force",
            "excitation",
            "upper_bound_margin",
            "upper_bound_warmup",
            "identified_tolerance",
            "identified_warmup",
            "level_window",
            "level_upper_bound",
            "level_min_samples",
            "bounded_tolerance",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ControllerConfigError(
                    f"{prefix}.{name} must be a finite number >= 0, got {value}"
                )
        if not self.noise_window >= 1:
            raise ControllerConfigError(
                f"{prefix}.noise_window must be >= 1 [samples], got {self.noise_window}"
            )
        if not 0 <= self.noise_correlation < 1:
            raise ControllerConfigError(
                f"{prefix}.noise_correlation must be in [0, 1), got {self.noise_correlation}"
            )


#: The level least squares' fields of the state, in packed order (after ``jumps``).
LEVEL_FIELDS = (
    "level_phase",
    "level_samples",
    "level_anchor",
    "level_stiffness",
    "level_offset",
    "level_p00",
    "level_p01",
    "level_p11",
    "level_rss",
)
#: Its prior covariance (P00 [1/m²], P11 [-]): weak against any contact data.
LEVEL_PRIOR = (1e12, 1e6)
#: The level estimate is handed over at this fraction of ``identified_tolerance``.
LEVEL_MARGIN = 0.5
#: The fit's bound acts only where k̃ is this many standard errors above 0 (a spring).
LEVEL_CONTACT_SIGMAS = 3.0
#: Its start: the mean of the last three forces this many σ̂ / √3 above the contact gate.
LEVEL_START_SIGMAS = 3.0
#: The fit's result counts while its intercept c̃ >= -this SE(c̃); it restarts below
#: -LEVEL_INTERCEPT_RESTART SE(c̃) (a window that began in free space, iteration 6).
LEVEL_INTERCEPT_USE = 1.5
LEVEL_INTERCEPT_RESTART = 3.0
#: A fit in contact may run this many level windows (iteration 6) ...
LEVEL_WINDOW_LIMIT = 10.0
#: ... while the press deepens: depth now >= this x the samples' mean depth (a ramp: 2).
LEVEL_PRESS_DEPTH = 1.5
#: After a jump the level fit restarts only this many latencies n later (iteration 6).
LEVEL_JUMP_WAIT = 3.0
#: A fit that expires without a result while k̂_e is unidentified starts again (iteration 9).
LEVEL_RETRY = True
#: After a jump the increments wait as the level fit does (iteration 10).
INCREMENT_JUMP_WAIT = True
#: ... and at least this many lag time constants τ / T (``lag_samples``), so the step's
#: remainder behind a first-order lag is below exp(-5) = 0.7 % of it (iteration 11; the
#: level fit's own wait stays LEVEL_JUMP_WAIT · n).
JUMP_LAG_SETTLE = 5.0
#: An identified k̂_e takes no retraction increment that says the surface is more than this
#: many times softer (iteration 10; 0 turns the rule off).
RETRACTION_RATIO_LIMIT = 10.0
#: An increment updates k̂_e only where k_max |Δx| is at least this fraction of the gate:
#: the motion, not the noise, must have moved the force (iteration 6).
EXCITATION_MOTION = 0.5


@dataclasses.dataclass
class StiffnessEstimatorState:
    """State of :func:`estimator_step` (arrays of one shape, one entry per run)."""

    # k̂_e [N/m].
    stiffness: np.ndarray
    # Information P⁻¹ = Σ λ^j Δx² over excited samples [m²].
    information: np.ndarray
    # Running mean of d2² [N²].
    curvature_power: np.ndarray
    # Contact samples seen by the noise estimate (warm-up count).
    noise_samples: np.ndarray
    # Last latency + 2 commanded positions, oldest first [m] (shape (..., n + 2)).
    positions: np.ndarray
    # Last 3 measured forces, oldest first [N] (shape (..., 3)).
    forces: np.ndarray
    # Anchor (x_a, y_a) of the next increment [m], [N], and whether it is set.
    anchor_position: np.ndarray
    anchor_force: np.ndarray
    anchored: np.ndarray
    # Samples since the anchor was set (the decrease bound is per sample, not per update).
    anchor_age: np.ndarray
    # Samples in which the excitation gate was open (diagnostic).
    excited_samples: np.ndarray
    # Number of stiffness jumps detected (diagnostic).
    jumps: np.ndarray
    # Level least squares (first identification): phase 0 waiting for contact, 1 running,
    # 2 done; its samples, anchor x_0 [m], estimate (k̃ [N/m], c̃ [N]) and unscaled
    # covariance P = (Σ φ φᵀ)⁻¹ (P00 [1/m²], P01 [1/m], P11 [-]).
    level_phase: np.ndarray
    level_samples: np.ndarray
    level_anchor: np.ndarray
    level_stiffness: np.ndarray
    level_offset: np.ndarray
    level_p00: np.ndarray
    level_p01: np.ndarray
    level_p11: np.ndarray
    # The fit's residual sum of squares [N²]: its own noise estimate (:func:`level_noise`).
    level_rss: np.ndarray
    # Samples the increments still wait after a jump of an identified k̂_e (iteration 10).
    jump_settle: np.ndarray

    @classmethod
    def initial(
        cls,
        params: StiffnessEstimatorParams,
        shape: tuple[int, ...] = (),
        position=0.0,
        force=0.0,
    ) -> "StiffnessEstimatorState":
        """k̂_e = k_max, prior information, histories filled with the first sample, no anchor."""
        n = int(params.latency)
        return cls(
            stiffness=np.full(shape, float(params.stiffness_range[1])),
            information=np.full(shape, float(params.prior_information)),
            curvature_power=np.zeros(shape),
            noise_samples=np.zeros(shape),
            positions=np.broadcast_to(
                np.asarray(position, float)[..., None], (*shape, n + 2)
            ).copy(),
            forces=np.broadcast_to(np.asarray(force, float)[..., None], (*shape, 3)).copy(),
            anchor_position=np.zeros(shape),
            anchor_force=np.zeros(shape),
            anchored=np.zeros(shape, bool),
            anchor_age=np.zeros(shape),
            excited_samples=np.zeros(shape, int),
            jumps=np.zeros(shape, int),
            **{name: np.zeros(shape) for name in LEVEL_FIELDS},
            jump_settle=np.zeros(shape),
        )

    def noise_std(self, params: StiffnessEstimatorParams) -> np.ndarray:
        """σ̂ of the measured noise [N] (module docstring)."""
        rho = params.noise_correlation
        return np.sqrt(self.curvature_power / (6.0 - 8.0 * rho + 2.0 * rho * rho))


def estimator_step(
    params: StiffnessEstimatorParams,
    state: StiffnessEstimatorState,
    measured_force,
    commanded_position,
) -> StiffnessEstimatorState:
    """One sample: push (y_k, x_c(k)), update σ̂ and (gated) k̂_e; returns the new state.

    ``commanded_position`` is x_c(k), the command the plant holds at t_k (it reaches the
    measured force ``latency`` samples later). The math is :func:`step_columns`.
    """
    y = np.asarray(measured_force, dtype=float)
    x = np.asarray(commanded_position, dtype=float)
    columns = [np.asarray(getattr(state, name), float) for name in SCALAR_FIELDS]
    columns.append(np.ones(np.shape(columns[0])))
    columns += [state.positions[..., i] for i in range(state.positions.shape[-1])]
    columns += [state.forces[..., i] for i in range(state.forces.shape[-1])]
    new = step_columns(params, columns, y, x)
    return unpack_state(params, np.stack(np.broadcast_arrays(*new), axis=-1))


def step_columns(params: StiffnessEstimatorParams, columns: list, y: Real, x: Real) -> list:
    """:func:`estimator_step` on the packed state as a list of columns (module doc).

    Each column is a float (one run: the LeafSystem, at plain-Python speed) or an (N,)
    array (the batch engine); the same code serves both (``control/_array.py``).
    """
    n = int(params.latency)
    (
        stiffness,
        information,
        curvature_power,
        noise_samples,
        anchor_position,
        anchor_force,
        was_anchored,
        anchor_age,
        excited_samples,
        jumps,
        level_phase,
        level_samples,
        level_anchor,
        level_stiffness,
        level_offset,
        level_p00,
        level_p01,
        level_p11,
        level_rss,
        jump_settle,
        _primed,
    ) = columns[: PRIMED + 1]
    start = PRIMED + 1
    positions = [*columns[start + 1 : start + n + 2], x]
    forces = [*columns[start + n + 3 : start + n + 5], y]
    low, high = params.stiffness_range
    contact_force = params.contact_force

    # Noise: EWMA of the second difference over three samples in contact.
    near = (forces[0] > contact_force) & (forces[1] > contact_force) & (forces[2] > contact_force)
    d2 = forces[2] - 2.0 * forces[1] + forces[0]
    count = noise_samples + near
    a = maximum(1.0 / params.noise_window, 1.0 / maximum(count, 1.0))
    # Robust EWMA (an addition to the plain mean): after the warm-up one sample counts at
    # most 100x the current power (10 σ̂) or (relative_excitation · y)², whichever is
    # larger, so a force step (a stiffness or f_d change) is not read as noise, while noise
    # that starts later still raises σ̂² by up to ~50 % per sample.
    cap = maximum(100.0 * curvature_power, (params.relative_excitation * forces[2]) ** 2)
    sample = where(count > params.upper_bound_warmup, minimum(d2 * d2, cap), d2 * d2)
    power = where(near, curvature_power + a * (sample - curvature_power), curvature_power)
    sigma = sqrt(power / (6.0 - 8.0 * params.noise_correlation + 2.0 * params.noise_correlation**2))
    noise = math.sqrt(2.0) * sigma
    # Whether k̂_e was identified before this sample (the jump rule below resets P⁻¹).
    known_before = identified(params, stiffness, information, count, sigma)

    # Jump of the environment at a fixed penetration (uses the previous estimate).
    k = stiffness
    dy1 = forces[2] - forces[1]
    dx1 = positions[-1 - n] - positions[-2 - n]
    previous = forces[1]
    jump = near & _jump_sized(params, dy1, previous, noise) & (abs(k * dx1) < 0.5 * abs(dy1))
    # The same test over two samples (iteration 6): behind a sensor lag τ a step arrives
    # spread over ~τ / T samples, and its one-sample share (1 - exp(-T / τ), 10 % at 10 ms)
    # can stay below the noise threshold while the two-sample share (18 %) is above it.
    # Its relative threshold is twice the one-sample rule's (two samples of noise change
    # as much as one, and σ̂ may still be warming up). Not right after a one-sample change
    # that was itself a jump (the step already seen). The ratio is still the one-sample
    # y_k / y_{k-1}, so consecutive detections chain to the ratio the lagged force has
    # shown. x(k - n - 2) and y_{k-2} are the histories' oldest entries (the step drops
    # x(k - n - 2)).
    dy2 = forces[2] - forces[0]
    dx2 = positions[-1 - n] - columns[start]
    prev1 = forces[1] - forces[0]
    after_jump = _jump_sized(params, prev1, forces[0], noise)
    jump = jump | (
        near
        & logical_not(after_jump)
        & _jump_sized(params, dy2, forces[0], noise, scale=2.0)
        & (abs(dy1) > 0.25 * abs(dy2))
        & (dy1 * dy2 > 0)
        & (abs(k * dx2) < 0.5 * abs(dy2))
    )
    # A jump needs previous > contact_force >= 0, so the divisor is never 0.
    ratio = clip(where(jump, y / where(jump, previous, 1.0), 1.0), 0.1, 10.0)
    k = clip(k * ratio, low, high)
    information = where(jump, params.prior_information, information)

    # Gated RLS on the increments from the anchor.
    x_now = positions[-1 - n]
    contact = y > contact_force
    # Iteration 10: after a jump of an identified k̂_e the increments wait as the level fit
    # does (LEVEL_JUMP_WAIT · n samples from the chain's last jump): behind a lag the step is
    # still arriving, and its remainder over a tiny Δx read as k_max (a 10x step behind
    # 10 ms). Not after the first contact's jump (nothing identified yet): a wait there only
    # delayed the first press (lag_5ms 0.23 -> 0.29 N s).
    settle = where(
        jump & (known_before | (jump_settle > 0.5)) & INCREMENT_JUMP_WAIT,
        jump_wait(params),
        maximum(jump_settle - 1.0, 0.0),
    )
    settling = settle > 0.5
    anchored = (was_anchored > 0.5) & contact & logical_not(jump | settling)
    dx = x_now - anchor_position
    dy = y - anchor_force
    gate = maximum(params.excitation * noise, params.relative_excitation * abs(y))
    moved = anchored & (abs(dy) > gate)
    # Iteration 6: the motion must explain part of the gate on the stiffest surface
    # (k_max |Δx| >= EXCITATION_MOTION gate). In a noisy steady state Δx is the loop's
    # micro-motion and Δy the noise that crossed the gate; with Δx Δy > 0 required, each
    # such update raised k̂_e (Δy / Δx >> k̂_e) and the forgetting grew the next gain:
    # 2.6e4 -> 7e4 N/m in 2 s at 0.3 N. (k_max, not k̂_e: an under-estimate must stay free
    # to rise.)
    excited = moved & (dx * dy > 0) & (high * abs(dx) >= EXCITATION_MOTION * gate)
    # Iteration 10: once k̂_e is identified, a retraction (Δx < 0) whose force fell more than
    # RETRACTION_RATIO_LIMIT times less than k̂_e Δx is an unknown surface coming back onto
    # the pad at the pad's own speed, not a softer spring (that shows first as a force drop
    # at a fixed penetration: the jump rule). It re-anchors without an update, as a force
    # change against the motion does. The traced draw (9.6e4 N/m, 2 mm at 0.25 Hz drifting
    # 1 mm/s, unknown): 1.4 mm for 0.05 N gave k̂_e 9.6e4 -> 92 N/m in one update, then a
    # 434 N impact on the returning surface.
    known = identified(params, k, information, count, sigma)
    soft = (
        excited
        & known
        & (dx < 0)
        & (RETRACTION_RATIO_LIMIT > 0)
        & (RETRACTION_RATIO_LIMIT * abs(dy) < k * abs(dx))
    )
    excited = excited & logical_not(soft)
    lam = params.forgetting
    information = where(excited, lam * information + dx * dx, information)
    # excited needs dx * dy > 0, so dx != 0 and information >= dx² > 0.
    gain = where(excited, dx / where(excited, information, 1.0), 0.0)
    updated = k + gain * (dy - k * dx)
    age = anchor_age + 1.0
    updated = maximum(updated, k * exp(-params.max_decrease * age))
    # Upper bound from an un-excited press: k_e Δx <= |Δy| + gate w.h.p.
    pressing = (
        (params.upper_bound_margin > 0)
        & anchored
        & logical_not(moved)
        & (dx > 0)
        & (count >= params.upper_bound_warmup)
    )
    bound = where(
        pressing,
        params.upper_bound_margin * (abs(dy) + gate) / where(pressing, dx, 1.0),
        math.inf,
    )
    updated = minimum(updated, bound)
    k = clip(updated, low, high)
    reanchor = contact & (logical_not(anchored) | moved)

    # Level least squares for the first identification (module doc): f = k̃ φ0 + c̃ with
    # φ = (x - x_0, 1), from the first contact sample (the anchor), for level_window samples.
    phase = where(jump, 0.0, level_phase)
    # After a jump the fit waits LEVEL_JUMP_WAIT · n samples (iteration 6; the sample count
    # counts up from -that in phase 0): behind a sensor lag the step is still arriving, and a
    # fit restarted at once read the lagged rise at a fixed penetration as stiffness (a 10x
    # step up behind 5 ms delay + 5 ms lag: k̂_e = k_max in the bounded mode, the force then
    # relaxing at k_e / b = 0.4 1/s).
    waiting = where(jump, -LEVEL_JUMP_WAIT * n, level_samples)
    # It starts once the force looks like contact (the mean of the last three samples
    # 3 σ̂ / √3 above the gate; a start on noise is harmless, module doc) and then takes
    # every sample pressed at least as deep as the start, whatever its measured force: a
    # force gate would censor the noise and bias k̃ low.
    recent = (forces[0] + forces[1] + forces[2]) / 3.0
    start = (
        (phase < 0.5)
        & (waiting > -0.5)
        & (recent > contact_force + LEVEL_START_SIGMAS * sigma / math.sqrt(3.0))
        & (count >= params.identified_warmup)
        & (params.level_window > 0)
    )
    running = (phase > 0.5) & (phase < 1.5) & (x_now >= level_anchor)
    x0 = where(start, x_now, level_anchor)
    lk = where(start, k, level_stiffness)
    lc = where(start, y, level_offset)
    p00 = where(start, LEVEL_PRIOR[0], level_p00)
    p01 = where(start, 0.0, level_p01)
    p11 = where(start, LEVEL_PRIOR[1], level_p11)
    samples = where(start, 0.0, where((phase < 0.5) & (waiting < -0.5), waiting + 1.0, waiting))
    phi = x_now - x0
    pp0 = p00 * phi + p01
    pp1 = p01 * phi + p11
    den = 1.0 + phi * pp0 + pp1
    g0 = pp0 / den
    g1 = pp1 / den
    residual = y - (lk * phi + lc)
    rss = where(start, 0.0, level_rss)
    rss = where(running, rss + residual * residual / den, rss)
    lk = where(running, lk + g0 * residual, lk)
    lc = where(running, lc + g1 * residual, lc)
    p00, p01, p11 = (
        where(running, p00 - g0 * pp0, p00),
        where(running, p01 - g0 * pp1, p01),
        where(running, p11 - g1 * pp1, p11),
    )
    samples = where(running, samples + 1.0, samples)
    # The fit's standard errors use its own residual noise (never below σ̂): σ̂ counts only
    # samples whose three forces are above the contact gate, which censors the noise near
    # zero force (measured: 0.11 N for 0.3 N of free-space noise).
    fit_sigma = level_noise(sigma, rss, samples)
    # A line from contact, not a hinge (iteration 6): a window that began in free space and
    # then met the surface sees max(0, x - x_e), whose least-squares slope is far below k_e
    # (0.5 k_e for contact halfway, 0.03 k_e in the last 10 %) while k̃ already looks
    # significant. The hinge is convex, so its line passes below zero at x_0: c̃ < 0, where
    # a fit that started in contact has c̃ = f(x_0) >= 0. The fit's result, its bound and
    # the bounded mode count only while c̃ >= -LEVEL_INTERCEPT_USE SE(c̃) (1.5: 1 cost
    # noise_0.3 1.04x -> 1.11x the best baseline, 2 left more hinges) and it restarts once
    # c̃ < -LEVEL_INTERCEPT_RESTART SE(c̃) (measured: a re-contact from free space
    # behind a 10 ms lag gave k̂_e = 5.8e3 on 7.3e4 N/m; docs/robust_avic.md).
    se_c = fit_sigma * sqrt(maximum(p11, 0.0))
    line = lc >= -LEVEL_INTERCEPT_USE * se_c
    hinge = lc < -LEVEL_INTERCEPT_RESTART * se_c
    # Half the tolerance: the increment RLS's forgetting and σ̂'s fluctuation then keep the
    # transferred estimate identified (at the tolerance itself it was lost within samples).
    tolerance = LEVEL_MARGIN * params.identified_tolerance * lk
    level_ok = (
        running
        & (params.identified_tolerance > 0)
        & (samples >= params.level_min_samples)
        & (count >= params.identified_warmup)
        & (lk > 0)
        & line
        & (fit_sigma * fit_sigma * p00 <= tolerance * tolerance)
    )
    # While it runs, k̃ + level_upper_bound standard errors bounds k̂_e from above (it only
    # lowers it): the conservative start then ends as soon as the press has information.
    # ... and only once the fit shows a spring: k̃ at least LEVEL_CONTACT_SIGMAS standard
    # errors above 0. On free-space noise k̃ is 0 +- SE, and k̃ + 3 SE would be a bound on
    # the stiffness *seen*, not on the surface ahead (measured: a noise start dragged k̂_e
    # to k_min in 147 of 200 one-second approaches at 0.3 N).
    significant = fit_sigma * fit_sigma * p00 * LEVEL_CONTACT_SIGMAS**2 <= lk * lk
    bound_ok = (
        running
        & (params.level_upper_bound > 0)
        & (samples >= params.level_min_samples)
        & (lk > 0)
        & line
        & significant
    )
    upper = lk + params.level_upper_bound * fit_sigma * sqrt(maximum(p00, 0.0))
    k = clip(where(bound_ok, minimum(k, upper), k), low, high)
    increment_ok = identified(params, k, information, count, sigma)
    # The fit hands over whenever its variance s² P00 is below the increments' 2 σ̂² / P⁻¹
    # (an early increment identification on a few-sample σ̂ must not end the fit); the
    # information is set so that the increment form carries the fit's standard error.
    fit_variance = fit_sigma * fit_sigma * p00
    transfer = level_ok & (
        logical_not(increment_ok) | (fit_variance * information < 2.0 * sigma * sigma)
    )
    k = where(transfer, clip(lk, low, high), k)
    # (At least twice the prior, so that the hand-over counts as information even where
    # σ̂ is 0; with no scatter at all, 2 / P00 as before.)
    handed = maximum(
        2.0 * sigma * sigma / where(transfer & (fit_variance > 0), fit_variance, 1.0),
        4.0 * params.prior_information,
    )
    handed = where(fit_variance > 0, handed, 2.0 / maximum(p00, 1e-300))
    information = where(transfer, handed, information)
    # It ends once handed over or past its window (below); a hinge restarts it (iteration 6).
    fitting = (phase > 0.5) & (phase < 1.5)
    done = fitting & level_ok
    restart = fitting & logical_not(level_ok) & (samples >= params.level_min_samples) & hinge
    # Past level_window it goes on (to LEVEL_WINDOW_LIMIT windows) only while a slow press
    # goes on (iteration 6): its samples' mean force ȳ = c̃ + k̃ φ̄ is LEVEL_START_SIGMAS
    # s / sqrt(n) above 0 (φ̄ = -P01 / P00 their mean depth: in contact, not free-space
    # noise) and the press still deepens (depth now >= LEVEL_PRESS_DEPTH φ̄; a ramp has
    # 2 φ̄). A slow press of a soft surface under noise needs more samples than one window
    # (85 N/m at 0.3 N and 1 mm/s: ~550); a fit running on into a steady state read the
    # loop's micro-motion behind a 5 ms lag as a 24x softer surface.
    mean_depth = -p01 / where(p00 > 0, p00, 1.0)
    mean_force = lc + lk * mean_depth
    in_contact = mean_force * sqrt(maximum(samples, 0.0)) >= LEVEL_START_SIGMAS * fit_sigma
    pressing_on = in_contact & (phi >= LEVEL_PRESS_DEPTH * mean_depth)
    expired = (samples >= params.level_window) & (
        logical_not(pressing_on) | (samples >= LEVEL_WINDOW_LIMIT * params.level_window)
    )
    done = done | (fitting & expired)
    # A fit that expires without a result while k̂_e is still unidentified starts again
    # (iteration 9, LEVEL_RETRY): under heavy noise a slow press's first window sees too
    # little of the spring, and k̂_e stayed at k_max for the whole press (85 N/m at 0.3 N:
    # 0.26 N of 1.42 after 4 s). Not where identification is off (identified_tolerance 0).
    retry = (
        fitting
        & expired
        & logical_not(level_ok)
        & logical_not(increment_ok)
        & (params.identified_tolerance > 0)
        & LEVEL_RETRY
    )
    restart = restart | retry
    done = done & logical_not(retry)
    phase = where(start, 1.0, where(done, 2.0, where(restart, 0.0, phase)))
    # Bounded PI: while the fit still runs its upper bound is k̂_e (it may raise k̂_e).
    bounded = level_bounded(params, phase, samples, lk, p00, count, fit_sigma, lc, p11)
    k = where(bounded, clip(upper, low, high), k)
    return [
        k,
        information,
        power,
        count,
        where(reanchor, x_now, anchor_position),
        where(reanchor, y, anchor_force),
        where(contact, 1.0, 0.0),
        where(reanchor, 0.0, age),
        excited_samples + where(excited, 1.0, 0.0),
        jumps + where(jump, 1.0, 0.0),
        phase,
        samples,
        x0,
        lk,
        lc,
        p00,
        p01,
        p11,
        rss,
        settle,
        1.0,
        *positions,
        *forces,
    ]


def jump_wait(params: StiffnessEstimatorParams) -> float:
    """Samples the estimates wait after a jump of an identified k̂_e: ``LEVEL_JUMP_WAIT`` n
    latencies, and at least ``JUMP_LAG_SETTLE`` lag time constants (iteration 11: a lag of
    1 ms at T = 2 ms rounds to n = 0, yet puts 14 % of a step into the next sample)."""
    return max(
        LEVEL_JUMP_WAIT * int(params.latency), math.ceil(JUMP_LAG_SETTLE * params.lag_samples)
    )


def _jump_sized(params: StiffnessEstimatorParams, change, base, noise, scale: float = 1.0):
    """A force change as large as the jump rule asks: above ``jump_noise`` · √2 σ̂ (``noise``)
    and above ``scale`` · ``jump_fraction`` · ``base`` (floats or arrays)."""
    return (abs(change) > params.jump_noise * noise) & (
        abs(change) > scale * params.jump_fraction * base
    )


def level_noise(noise_std: Real, rss: Real, samples: Real) -> Real:
    """The level fit's noise: max(σ̂, sqrt(RSS / (n - 2))), the residual standard deviation
    of its n samples once it has more than 2 (floats or arrays)."""
    dof = maximum(samples - 2.0, 1.0)
    return maximum(noise_std, where(samples > 2.5, sqrt(maximum(rss, 0.0) / dof), 0.0))


def bounded_relative_error(params: StiffnessEstimatorParams) -> float:
    """The largest relative standard error the bounded mode acts on: ``bounded_tolerance``,
    never above 1 / ``LEVEL_CONTACT_SIGMAS`` (k̃ must show a spring, module doc)."""
    return min(float(params.bounded_tolerance), 1.0 / LEVEL_CONTACT_SIGMAS)


def level_bounded(
    params: StiffnessEstimatorParams,
    phase: Real,
    samples: Real,
    stiffness: Real,
    p00: Real,
    noise_samples: Real,
    noise_std: Real,
    offset: Real = 0.0,
    p11: Real = 0.0,
) -> Real:
    """True while the level fit runs (``phase`` 1) past ``level_min_samples`` with a
    relative standard error s sqrt(P00) / k̃ of at most :func:`bounded_relative_error`
    (``noise_std`` is the fit's s, :func:`level_noise`) and an intercept c̃ (``offset``) of
    at least -LEVEL_INTERCEPT_USE s sqrt(P11) (a fit from contact, not a hinge; iteration
    6): k̂_e is then the fit's upper bound and the PI law may act on it (module doc).
    Floats or (N,) arrays."""
    tolerance = bounded_relative_error(params) * stiffness
    return (
        (offset >= -LEVEL_INTERCEPT_USE * noise_std * sqrt(maximum(p11, 0.0)))
        & (params.bounded_tolerance > 0)
        & (params.level_upper_bound > 0)
        & (phase > 0.5)
        & (phase < 1.5)
        & (samples >= params.level_min_samples)
        & (noise_samples >= params.identified_warmup)
        & (stiffness > 0)
        & (noise_std * noise_std * p00 <= tolerance * tolerance)
    )


def identified(
    params: StiffnessEstimatorParams,
    stiffness: Real,
    information: Real,
    noise_samples: Real,
    noise_std: Real,
) -> Real:
    """True where k̂_e counts as identified (module doc): P⁻¹ > 2 P⁻¹(0), at least
    ``identified_warmup`` noise samples, and sqrt(2 σ̂_n² / P⁻¹) <= ``identified_tolerance``
    k̂_e, σ̂_n the upper confidence bound on σ̂ from its ``noise_samples``.

    Floats (one run) or (N,) arrays; never true with ``identified_tolerance`` = 0.
    """
    tolerance = params.identified_tolerance * stiffness
    # σ̂ from n samples, raised to an upper confidence bound (χ² with n dof, ~95 %).
    n = maximum(noise_samples, 1.0)
    bound = noise_std * (1.0 + 1.5 / sqrt(n) + 8.0 / (n * n))
    return (
        (params.identified_tolerance > 0)
        & (information > 2.0 * params.prior_information)
        & (noise_samples >= params.identified_warmup)
        & (2.0 * bound * bound <= tolerance * tolerance * information)
    )


#: Scalar fields of the packed state, in order (then the position and force histories).
SCALAR_FIELDS = (
    "stiffness",
    "information",
    "curvature_power",
    "noise_samples",
    "anchor_position",
    "anchor_force",
    "anchored",
    "anchor_age",
    "excited_samples",
    "jumps",
    *LEVEL_FIELDS,
    "jump_settle",
)
#: Index of the "primed" flag (0 until the first sample has filled the histories).
PRIMED = len(SCALAR_FIELDS)


def noise_factor(params: StiffnessEstimatorParams) -> float:
    """E[d2²] / σ_y² = 6 - 8ρ + 2ρ² (module doc)."""
    rho = params.noise_correlation
    return 6.0 - 8.0 * rho + 2.0 * rho * rho


def unpack_state(params: StiffnessEstimatorParams, vector: np.ndarray) -> StiffnessEstimatorState:
    """Inverse of ``estimator_state.pack_state`` (the primed flag is dropped)."""
    v = np.asarray(vector, float)
    n = int(params.latency)
    values = {name: v[..., i] for i, name in enumerate(SCALAR_FIELDS)}
    values["anchored"] = values["anchored"] > 0.5
    values["excited_samples"] = values["excited_samples"].astype(int)
    values["jumps"] = values["jumps"].astype(int)
    start = PRIMED + 1
    return StiffnessEstimatorState(
        positions=v[..., start : start + n + 2].copy(),
        forces=v[..., start + n + 2 : start + n + 5].copy(),
        **values,
    )
