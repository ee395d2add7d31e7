"""Each controller's linear mode loops, by config type: what the sampled-loop check
(:mod:`avic_drake.control.sampled_stability`) analyses.

IC is one impedance loop (b_d). The paper's AVIC is its PI loop plus the fuzzy mode as a
family of frozen-damping loops over [b_min, b_max], the damping its rule table and scale
factors can output (:func:`fuzzy_damping_interval`): necessary, not sufficient, for a
time-varying b. The scheduled (robust) AVIC's gains depend on the estimate k̂_e, so its
loops are built per true k_e (:func:`scheduled_avic_loops`). Other controller types
register a builder with :func:`register_loops`; the literature baselines do so in
:mod:`avic_drake.control.baseline_loops`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
from avic_drake.control.fuzzy import DOMAIN, FuzzyDampingInference
from avic_drake.control.gain_schedule import (
    crossover_limit,
    identified_pi,
    scheduled_fuzzy_interval,
    scheduled_pi,
    scheduled_pi_damping,
)
from avic_drake.control.ripple_filter import prefiltered, require_resolved_window
from avic_drake.control.sampled_loop import ModeLoop, impedance_controller, pi_controller
from avic_drake.control.stiffness_estimator import bounded_relative_error
from avic_drake.systems.sensor import SensorParams

__all__ = [
    "ESTIMATE_RATIOS",
    "FUZZY_DAMPING_POINTS",
    "controller_loops",
    "fuzzy_damping_interval",
    "register_loops",
    "scheduled_avic_loops",
]

#: Frozen-damping points over the fuzzy mode's [b_min, b_max].
FUZZY_DAMPING_POINTS = 64
#: Frozen dampings per estimate case of the scheduled AVIC's fuzzy family.
SCHEDULED_FUZZY_POINTS = 16


def _rule_extremes(config: AdaptiveVariableImpedance) -> tuple[float, float]:
    """(min, max) of the rule table's Δb* over the fuzzy domain (nodes and quarter points)."""
    inference = FuzzyDampingInference(config.fuzzy)
    axis = np.linspace(-DOMAIN, DOMAIN, 25)
    values = [inference.normalised(e, c) for e in axis for c in axis]
    return min(values), max(values)


#: Estimate errors k̂_e = k_e / ρ the scheduled AVIC's loops are checked at.
ESTIMATE_RATIOS = (0.5, 1.0, 2.0)


def scheduled_avic_loops(
    config: AdaptiveVariableImpedance,
    period: float,
    *,
    stiffness: float,
    sensor: SensorParams | None = None,
) -> list[ModeLoop]:
    """The scheduled (robust) AVIC's loops on a true k_e = ``stiffness``.

    Its gains and dampings depend on the estimate k̂_e, so the loops are built per k_e:
    for k̂_e = k_e / ρ, ρ in :data:`ESTIMATE_RATIOS` (clipped to the estimator's range),
    the PI loop at b_PI with the scheduled k_p, k_i (σ̂ = 0: the highest-bandwidth
    schedule; noise only lowers ω_c) and the fuzzy frozen-damping family over
    [b_min, b_max] of ``gain_schedule.scheduled_fuzzy_interval``; and the start, k̂_e =
    k_max on any k_e <= k_max ("PI start", "fuzzy start"), which is ``transient``:
    stability is required, the decay floor is not (on 50 N/m the start PI loop decays at
    0.04 1/s, but the estimator's upper-bound rule leaves k̂_e = k_max within tens of
    samples of the first press).

    With the identified PI mode (``estimator.identified_tolerance`` > 0, iteration 4) each
    estimate case (not the start: k̂_e = k_max is never identified on a softer surface)
    adds "PI fast", the P-only loop that runs outside ε, and "PI decay", the P-only in-band
    loops at ω_free, / 2, / 4, / 8 and / 16 under noise (the noise cap is a floor).
    """
    imp = config.impedance
    sensor = sensor or SensorParams()
    dead_time = config.dead_time(period, sensor.delay, sensor.lag_time_constant)
    low_range, high_range = (float(v) for v in config.estimator.stiffness_range)
    rule_low, rule_high = _rule_extremes(config)
    cases = [
        (min(max(stiffness / rho, low_range), high_range), "", False) for rho in ESTIMATE_RATIOS
    ]
    if stiffness <= high_range:
        cases.append((high_range, " start", True))
    loops = []
    for k_hat, suffix, transient in cases:
        gain_args = _gain_args(imp, k_hat, dead_time, period)
        b_pi, kp, ki = scheduled_pi(config.robust, noise_std=0.0, **gain_args)
        pi = dataclasses.replace(config.pi, kp=float(kp), ki=float(ki))
        pi_imp = dataclasses.replace(imp, damping=float(b_pi), damping_floor=float(b_pi))
        loops.append(
            ModeLoop("PI" + suffix, pi_controller(pi_imp, pi, period), transient=transient)
        )
        if not transient and config.estimator.identified_tolerance > 0:
            loops += _identified_loops(config, gain_args, pi_imp)
        low, high = scheduled_fuzzy_interval(
            config.robust,
            low=rule_low,
            high=rule_high,
            mass=imp.mass,
            damping=imp.damping,
            stiffness=k_hat,
            dead_time=dead_time,
        )
        for b in np.unique(np.linspace(low, high, SCHEDULED_FUZZY_POINTS)):
            loops.append(
                ModeLoop(
                    "fuzzy" + suffix,
                    impedance_controller(imp.mass, float(b), period),
                    damping=float(b),
                    transient=transient,
                )
            )
    ratio = bounded_ratio(config.estimator)
    if config.estimator.identified_tolerance > 0 and ratio > 1 and stiffness < high_range:
        loops += _bounded_loops(config, period, stiffness * ratio, dead_time)
    return _with_force_filter(config, loops)


def _gain_args(imp, k_hat: float, dead_time: float, period: float) -> dict:
    """The ``gain_schedule`` arguments of the loops at the estimate k̂_e (σ̂ = 0, f_d = 1)."""
    return dict(
        mass=imp.mass,
        damping=imp.damping,
        stiffness=k_hat,
        dead_time=dead_time,
        period=period,
        desired_force=1.0,
    )


def bounded_ratio(estimator) -> float:
    """k̂_e / k_e the bounded PI mode is designed around: its upper bound k̃ + L SE at the
    largest relative SE it acts on, 1 + ``level_upper_bound`` ·
    ``stiffness_estimator.bounded_relative_error`` (1.9 by default; 1 when it is off)."""
    if estimator.bounded_tolerance <= 0 or estimator.level_upper_bound <= 0:
        return 1.0
    return 1.0 + estimator.level_upper_bound * bounded_relative_error(estimator)


def _bounded_loops(config, period: float, k_hat: float, dead_time: float) -> list[ModeLoop]:
    """The bounded PI mode's "PI bounded" loops (iteration 5): the identified PI mode's
    fast and in-band loops with k̂_e the level fit's upper bound, :func:`bounded_ratio` times
    the true k_e (clipped to the declared range)."""
    imp = config.impedance
    k_hat = min(k_hat, float(config.estimator.stiffness_range[1]))
    b_pi = scheduled_pi_damping(
        config.robust, mass=imp.mass, damping=imp.damping, stiffness=k_hat, dead_time=dead_time
    )
    pi_imp = dataclasses.replace(imp, damping=float(b_pi), damping_floor=float(b_pi))
    loops = _identified_loops(config, _gain_args(imp, k_hat, dead_time, period), pi_imp)
    return [dataclasses.replace(m, mode=m.mode.replace("PI", "PI bounded")) for m in loops]


#: In-band crossovers of the identified PI mode the check covers, as ω_free / this.
DECAY_DIVISORS = (1.0, 2.0, 4.0, 8.0, 16.0)


def _identified_loops(config, gain_args: dict, pi_imp) -> list[ModeLoop]:
    """The identified PI mode's "PI fast" and "PI decay" loops at the estimate k̂_e, from
    the scheduled PI loop's ``gain_args`` and impedance ``pi_imp`` (damping b_PI)."""
    rules, period = config.robust, gain_args["period"]
    free = crossover_limit(
        rules, mass=gain_args["mass"], damping=pi_imp.damping, dead_time=gain_args["dead_time"]
    )
    n0 = rules.identified_decay / (free * period)
    cases = [("PI fast", True, 0.0, 0.0)] + [
        ("PI decay", False, n0 * (d - 1.0), 1e6) for d in DECAY_DIVISORS
    ]
    loops = []
    for name, fast, settled, noise in cases:
        _, kp, ki = identified_pi(rules, fast=fast, settled=settled, noise_std=noise, **gain_args)
        pi = dataclasses.replace(config.pi, kp=float(kp), ki=float(ki))
        loops.append(ModeLoop(name, pi_controller(pi_imp, pi, period)))
    return loops


def _with_force_filter(config: AdaptiveVariableImpedance, loops: list[ModeLoop]) -> list[ModeLoop]:
    """Each loop acting on the moving average of the force (``force_filter_window``)."""
    window = require_resolved_window(config)
    if window <= 1:
        return loops
    return [dataclasses.replace(m, controller=prefiltered(m.controller, window)) for m in loops]


def fuzzy_damping_interval(config: AdaptiveVariableImpedance) -> tuple[float, float]:
    """[b_min, b_max]: floor-clipped b_d + Δb over everything the fuzzy law can output.

    Δb = K_b Δb*. Δb* is a convex combination of the rule table's consequent peaks
    (Eq. 17) or a centroid of them, so its extremes are sampled on the fuzzy domain's
    nodes and quarter points (exact for the weighted average).
    """
    inference = FuzzyDampingInference(config.fuzzy)
    axis = np.linspace(-DOMAIN, DOMAIN, 25)
    values = [inference.normalised(e, c) for e in axis for c in axis]
    low, high = inference.K_b * min(values), inference.K_b * max(values)
    imp = config.impedance
    return max(imp.damping + low, imp.damping_floor), max(imp.damping + high, imp.damping_floor)


_LoopBuilder = Callable[[object, float], list[ModeLoop]]


def _ic_loops(config: ConstantImpedance, period: float) -> list[ModeLoop]:
    imp = config.impedance
    return [ModeLoop("IC", impedance_controller(imp.mass, imp.damping, period))]


def _avic_loops(config: AdaptiveVariableImpedance, period: float) -> list[ModeLoop]:
    if config.schedule:
        raise ValueError(
            f"{config.name}: the scheduled AVIC's loops depend on k_e; "
            "use scheduled_avic_loops (analyze_controller does)"
        )
    imp = config.impedance
    low, high = fuzzy_damping_interval(config)
    dampings = np.unique(
        np.concatenate([np.linspace(low, high, FUZZY_DAMPING_POINTS), [imp.damping]])
    )
    fuzzy = [
        ModeLoop("fuzzy", impedance_controller(imp.mass, float(b), period), damping=float(b))
        for b in dampings
        if low <= b <= high
    ]
    # Entered with the integral reset (the default): the integral's slow pole may be exempt
    # from the decay floor (ModeLoop.entry_damping); carried, it is not.
    reset = config.pi.integral_on_entry == "reset"
    pi = ModeLoop(
        "PI", pi_controller(imp, config.pi, period), entry_damping=imp.damping if reset else None
    )
    return _with_force_filter(config, [pi, *fuzzy])


_REGISTRY: dict[type, _LoopBuilder] = {
    ConstantImpedance: _ic_loops,
    AdaptiveVariableImpedance: _avic_loops,
}


def register_loops(config_type: type, builder: _LoopBuilder) -> None:
    """Register ``builder(config, period) -> list[ModeLoop]`` for a controller config type."""
    if not callable(builder):
        raise TypeError("register_loops: builder must be callable")
    _REGISTRY[config_type] = builder


def controller_loops(config, period: float) -> list[ModeLoop]:
    """The linear loops of ``config`` (every mode), from the registry."""
    for config_type in type(config).__mro__:
        if config_type in _REGISTRY:
            return _REGISTRY[config_type](config, period)
    raise TypeError(
        f"no sampled loop model registered for {type(config).__name__}; "
        "see avic_drake.control.controller_loops.register_loops"
    )


# The literature baselines register their loops in their own module, which imports this one.
from avic_drake.control import baseline_loops  # noqa: E402, F401
