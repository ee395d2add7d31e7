"""The literature baselines' sampled loops, registered with ``sampled_stability``.

Each baseline's law, linearised in contact, as a :class:`DiscreteController` from the
sampled force error e_f(k) [N] to the commanded-position deviation x_c(k) - x_c* [m] at the
control period. The checker closes it around its own plant and sensor chain (zero-order
hold, one sample of computation delay, sensor lag and delay), so this module holds only the
controllers. For the ideal sensor each registered loop has the eigenvalues of the
baseline's own ``*_closed_loop_matrix`` (``tests/test_check.py``).

Not covered, as for IC and AVIC: the anti-windup clamp ``adaptation_limit``, the idle
branch while f_d <= 0, the velocity clamp and contact loss (all nonlinear).

Seraji's first press (:func:`seraji_servo_note`). With its estimates frozen Seraji's loop
is linear, and that is all the check sees. The press from the prior k̂_e is not: where the
impedance's natural frequency ω_n = sqrt((k_d + k_e) / m_d) times the loop dead time T_d
is 1 or more, the servo reaches x̂_e + f_d / k̂_e(prior) before the sensor reports the
contact. The RLS then anchors on a large force and can clip k̂_e to its minimum (one run
put x̂_e at -5.9 m, and the pad retreated for the rest of the run). Measured on 108 random
configurations that the check passes (k_d 1e4..1e8 N/m, b_d 10..1000, k_e 50..1e5, delay
0..3 ms, lag 0..2 ms, 3 s Drake runs; scratch sweep): 44 of the 86 with ω_n T_d >= 1
diverged, lost contact or settled off f_d, against 1 of the 22 below 1. The check does not
refuse these, since 42 of the 86 ran well, among them the tuned Seraji1997 on the matrix's
lag_10ms_noise_0.1 (ω_n T_d = 1.68). It names them in a note instead.

Seraji's estimator memory (:func:`seraji_memory_line`). Frozen estimates also assume the
RLS adapts slowly compared with the loop. With forgetting λ_f its memory is 1 / (1 - λ_f)
samples; where that is under a couple of loop dead times T_d / T, the estimates follow the
delayed force (regressed on the current position) within one swing of the impedance
m_d s² + b_d s + (k_d + k_e), and on a lightly damped one the reference they set pumps it:
the audit case (T = 0.7 ms, 4.59 ms delay, λ_f = 0.913: 11.5 samples against 8.06,
ζ = 0.062 at k_e = 1418 N/m) passes with |z| = 0.9986 and limit-cycles 0 <-> 2.2 N with
contact loss; λ_f = 0.995, or no delay, settles. Measured on 410 random configurations
that the check passed without the servo note (``python docs/seraji_memory_draws.py
--family broad|damped|corner|confirm``, 4-8 s Drake runs; failed = not stable by
summary.py, or swinging more than 10 % of f_d in the last 20 %), failed / drawn by ζ on the
stiffest k_e checked and memory / T_d:

    ζ, memory / T_d: <1    1-1.5   1.5-2   2-3    3-5    5-10   >=10
    < 0.05           12/12   6/6     5/5     2/3    1/3    2/3    1/12
    0.05-0.1         15/17   5/7     5/5     2/6    0/1    1/4    2/16
    0.1-0.2           7/11   6/9     0/6     0/13   0/3    0/6    2/22
    0.2-0.5           0/7    1/5     0/3     1/8    0/5    1/5    4/45
    >= 0.5            0/9    0/7     0/5     0/7    0/12   0/16   0/106

Memory / T_d alone does not separate them (below 2, 61 of 78 failed at ζ < 0.2, 1 of 36
at ζ >= 0.2); with ζ it does. So the check refuses memory < SERAJI_MEMORY_FACTOR = 2 T_d
at ζ < SERAJI_MEMORY_REFUSE_DAMPING = 0.1: 48 of 52 failed (20 of 22 in the draws the rule
was chosen on, 28 of 30 in the ``confirm`` family drawn after). Between ζ 0.1 and
SERAJI_MEMORY_NOTE_DAMPING = 0.2 it is a note (13 of 26 failed); 20 of the other 332
failed. ζ is taken on the stiffest k_e checked, where it is least. Not covered: the 16
runs steady but more than 10 % off f_d (slow adaptation; a force held under the 0.2 N
contact threshold, where the RLS does not update).
"""

from __future__ import annotations

import math

import numpy as np

from avic_drake.control.controller_loops import register_loops
from avic_drake.control.duan import DuanAdaptiveImpedance
from avic_drake.control.gain_schedule import loop_dead_time
from avic_drake.control.jung import JungAdaptiveReference
from avic_drake.control.sampled_loop import DiscreteController, ModeLoop, impedance_zoh
from avic_drake.control.seraji import SerajiIndirectAdaptive, seraji_impedance_matrices

#: ω_n T_d at or above which Seraji's servo outruns its loop dead time (module docstring).
SERAJI_SERVO_LIMIT = 1.0

#: Seraji's estimator memory (module docstring): the RLS memory 1 / (1 - λ_f) below
#: SERAJI_MEMORY_FACTOR loop dead times (both in samples) on an impedance whose damping
#: ratio on the stiffest k_e checked is below SERAJI_MEMORY_REFUSE_DAMPING is refused; below
#: SERAJI_MEMORY_NOTE_DAMPING it is noted.
SERAJI_MEMORY_FACTOR = 2.0
SERAJI_MEMORY_REFUSE_DAMPING = 0.1
SERAJI_MEMORY_NOTE_DAMPING = 0.2
#: Measured by docs/seraji_memory_draws.py (module docstring), quoted in the lines.
SERAJI_MEMORY_REFUSE_RATE = "48 of 52 such random configurations diverged or limit-cycled"
SERAJI_MEMORY_NOTE_RATE = (
    "13 of 26 such random configurations diverged or limit-cycled, "
    "20 of 332 with more memory or damping"
)

#: Mode names in the margins table and in the one-line failure.
DUAN_MODE = "adaptive-damping"
JUNG_MODE = "adaptive-reference"
SERAJI_MODE = "impedance"
SERAJI_ESTIMATOR_MODE = "estimator"


def _constant_impedance(phi: np.ndarray, gamma: np.ndarray) -> DiscreteController:
    """The minimal realisation of Duan's or Jung's law at a zero adaptation gain: the
    adaptation state never leaves 0 (σ = 0, η = 0), so its pole at z = 1 is uncontrollable
    and is not a loop mode (``sampled_stability``: pass a minimal realisation). What is left
    is IC's impedance m_d ë + b_d ė = -e_f, states [e_x - e_x*, ė_x]."""
    return DiscreteController(phi, -gamma, np.array([1.0, 0.0]))


def duan_controller(config: DuanAdaptiveImpedance, period: float) -> DiscreteController:
    """Duan 2018 (``control/duan.py``): Eq. 12 with u = -b_d φ, φ+ = φ - σ e_f / b_d.

    States [e_x - e_x*, ė_x, φ - φ*]. The drive is F = -e_f + b_d φ, with φ from the
    errors up to the previous tick (``DuanDampingAdaptation`` outputs its state), so the
    integral-on-damping loop has the same one-sample structure as the diagram.
    """
    imp = config.impedance
    phi, gamma = impedance_zoh(imp.mass, imp.damping, period)
    if config.sigma == 0:
        return _constant_impedance(phi, gamma)
    a = np.zeros((3, 3))
    a[:2, :2] = phi
    a[:2, 2] = imp.damping * gamma
    a[2, 2] = 1.0
    b = np.concatenate([-gamma, [-config.sigma / imp.damping]])
    return DiscreteController(a, b, np.array([1.0, 0.0, 0.0]))


def jung_controller(config: JungAdaptiveReference, period: float) -> DiscreteController:
    """Jung 2004 (``control/jung.py``): Eq. 9 on the reference x_r + p, p+ = p + λ ψ+.

    Minimal states [z, ė_x, ψ] with z = e_x + p (x_c = x_r + z): e_x and p alone are not
    observable, and keeping both would add an unobservable pole at z = 1 that the diagram
    does not have as a loop mode. ψ+ = ψ - η e_f / b_d; z+ = z + g ė + λ ψ - (Γ_0 + λ η / b_d) e_f.
    """
    imp = config.impedance
    phi, gamma = impedance_zoh(imp.mass, imp.damping, period)
    if config.eta == 0:
        return _constant_impedance(phi, gamma)
    gain = config.eta / imp.damping
    a = np.zeros((3, 3))
    a[:2, :2] = phi
    a[0, 2] = period
    a[2, 2] = 1.0
    b = np.array([-gamma[0] - period * gain, -gamma[1], -gain])
    return DiscreteController(a, b, np.array([1.0, 0.0, 0.0]))


def seraji_controller(config: SerajiIndirectAdaptive, period: float) -> DiscreteController:
    """Seraji 1997 (``control/seraji.py``): m_d ë + b_d ė + k_d e = -e_f, estimates frozen.

    States [e_x - e_x*, ė_x], the exact ZOH ``StiffImpedanceLaw`` steps. The reference
    x_r = x̂_e + f_d / k̂_e is held constant: the RLS estimator's own dynamics (k̂_e, x̂_e
    moving with the data) are nonlinear and **not covered**. This is the loop once the
    estimates have converged, or while they adapt slowly compared with the impedance.
    """
    phi, gamma = seraji_impedance_matrices(config, period)
    return DiscreteController(phi, -gamma, np.array([1.0, 0.0]))


def _servo(config, period: float, delay: float, lag_time_constant: float, stiffness: float):
    """(ω_n = sqrt((k_d + k_e) / m_d) [rad/s], loop dead time T_d [s]) of Seraji's servo."""
    imp = config.impedance
    natural = math.sqrt((imp.stiffness + stiffness) / imp.mass)
    return natural, loop_dead_time(period, delay, lag_time_constant)


def seraji_servo_note(
    config: SerajiIndirectAdaptive,
    period: float,
    *,
    delay: float = 0.0,
    lag_time_constant: float = 0.0,
    stiffness: float,
) -> str | None:
    """A note when Seraji's servo outruns the loop dead time on the stiffest k_e checked
    (ω_n T_d >= SERAJI_SERVO_LIMIT, module docstring); None otherwise."""
    natural, dead_time = _servo(config, period, delay, lag_time_constant, stiffness)
    if natural * dead_time < SERAJI_SERVO_LIMIT:
        return None
    return (
        f"{config.name}: omega_n T_d = {natural * dead_time:.3g} >= {SERAJI_SERVO_LIMIT:g} "
        f"(omega_n = sqrt((k_d + k_e) / m_d) = {natural:.4g} rad/s at k_e = {stiffness:.4g} "
        f"N/m, T_d = {dead_time:.4g} s): its first press from the prior k_e = "
        f"{config.initial_stiffness:g} N/m ends before the sensor reports it, a transient "
        "the frozen-estimate check does not cover (44 of 86 such random configurations "
        "failed in simulation, 1 of 22 below; control/baseline_loops.py)"
    )


def seraji_memory(
    config: SerajiIndirectAdaptive,
    period: float,
    *,
    delay: float = 0.0,
    lag_time_constant: float = 0.0,
    stiffness: float,
) -> tuple[float, float, float]:
    """(RLS memory 1 / (1 - λ_f) [samples], loop dead time T_d / T [samples], ζ of
    m_d s² + b_d s + (k_d + k_e) at ``stiffness``); the memory is inf at λ_f = 1."""
    imp = config.impedance
    memory = math.inf if config.forgetting >= 1.0 else 1.0 / (1.0 - config.forgetting)
    dead = loop_dead_time(period, delay, lag_time_constant) / period
    zeta = imp.damping / (2.0 * math.sqrt((imp.stiffness + stiffness) * imp.mass))
    return memory, dead, zeta


def seraji_memory_line(
    config: SerajiIndirectAdaptive,
    period: float,
    *,
    delay: float = 0.0,
    lag_time_constant: float = 0.0,
    stiffness: float,
) -> tuple[bool, str] | None:
    """(refused, one line) when Seraji's RLS forgets within SERAJI_MEMORY_FACTOR loop dead
    times on a lightly damped impedance (module docstring): refused below
    SERAJI_MEMORY_REFUSE_DAMPING, a note below SERAJI_MEMORY_NOTE_DAMPING; None otherwise."""
    memory, dead, zeta = seraji_memory(
        config, period, delay=delay, lag_time_constant=lag_time_constant, stiffness=stiffness
    )
    if not (zeta < SERAJI_MEMORY_NOTE_DAMPING and memory < SERAJI_MEMORY_FACTOR * dead):
        return None
    refused = zeta < SERAJI_MEMORY_REFUSE_DAMPING
    floor = SERAJI_MEMORY_REFUSE_DAMPING if refused else SERAJI_MEMORY_NOTE_DAMPING
    rate = SERAJI_MEMORY_REFUSE_RATE if refused else SERAJI_MEMORY_NOTE_RATE
    return refused, (
        f"{config.name}: {SERAJI_ESTIMATOR_MODE} mode at k_e = {stiffness:.6g} N/m, "
        f"T = {period:g} s: RLS memory 1 / (1 - forgetting) = {memory:.3g} samples < "
        f"{SERAJI_MEMORY_FACTOR:g} x loop dead time {dead:.3g} samples, impedance zeta = "
        f"{zeta:.3g} < {floor:g} (forgetting = {config.forgetting:g}): the estimates follow "
        "the delayed force within the impedance's ringing, which the frozen-estimate check "
        f"does not cover ({rate}; control/baseline_loops.py)"
    )


def seraji_prior_force(
    config: SerajiIndirectAdaptive,
    *,
    stiffness: float,
    desired_force: float,
    reference_offset: float = 0.0,
) -> float:
    """The force [N] Seraji's impedance settles at before its estimator starts, on a surface
    at rest given to it at x_e + δ (``reference_offset``, the reduced plant's): m_d ë +
    b_d ė + k_d (x - x_r) = f_d - k_e (x - x_e) with x_r = x_e + δ + f_d / k̂_e(prior) holds
    f = k_e max(f_d (1 + k_d / k̂_0) + k_d δ, 0) / (k_d + k_e) (0: it settles in free space
    short of the surface). A surface given 20 mm too deep made 731 N where δ = 0 predicted
    34.9 N (an audit: f_d 1 N, k_d 6.6e5, k_e 3.7e4 N/m)."""
    k_d, k_0 = config.impedance.stiffness, config.initial_stiffness
    press = desired_force * (1.0 + k_d / k_0) + k_d * reference_offset
    return stiffness * max(press, 0.0) / (k_d + stiffness)


def seraji_latency_note(
    config: SerajiIndirectAdaptive, period: float, *, delay: float, lag_time_constant: float
) -> str | None:
    """A note when the sensor puts its force n >= 1 samples behind the command (round(delay /
    T) + round(lag / T)) and Seraji's RLS pairs them with a different ``rls_latency``: it
    fits f_k against x_{k-rls_latency}, so while the pad moves the estimates are biased (a
    5 ms delay at 0.5 ms diverged at 8 ms unaligned, settled in 0.105 s with rls_latency
    10); None otherwise."""
    behind = int(round(delay / period)) + int(round(lag_time_constant / period))
    if behind < 1 or int(config.rls_latency) == behind:
        return None
    return (
        f"{config.name}: the sensor puts its force about {behind} sample(s) behind the "
        f"command (delay and lag), but its RLS pairs each force with the position "
        f"{int(config.rls_latency)} sample(s) earlier (rls_latency): set rls_latency: {behind} "
        "to align "
        "them, or the estimates are biased while the pad moves"
    )


def _prior_peak(
    config: SerajiIndirectAdaptive,
    *,
    stiffness: float,
    desired_force: float,
    reference_offset: float = 0.0,
):
    """:func:`seraji_prior_force` times 1 plus the step overshoot exp(-π ζ / sqrt(1 - ζ²))
    of m_d s² + b_d s + (k_d + k_e): the first press's peak [N]."""
    imp = config.impedance
    zeta = imp.damping / (2.0 * math.sqrt((imp.stiffness + stiffness) * imp.mass))
    overshoot = math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta**2)) if zeta < 1.0 else 0.0
    force = seraji_prior_force(
        config,
        stiffness=stiffness,
        desired_force=desired_force,
        reference_offset=reference_offset,
    )
    return force * (1.0 + overshoot)


def seraji_prior_peak_line(
    config: SerajiIndirectAdaptive,
    period: float,
    *,
    delay: float = 0.0,
    lag_time_constant: float = 0.0,
    stiffness: float,
    desired_force: float,
    envelope: float,
    reference_offset: float = 0.0,
) -> str | None:
    """One line (a refusal) when Seraji's first press from its prior leaves the run's force
    ``envelope`` before the sensor can report it: its servo outruns the loop dead time
    (ω_n T_d >= SERAJI_SERVO_LIMIT, :func:`seraji_servo_note`) and the press's peak,
    :func:`seraji_prior_force` times 1 plus the step overshoot of m_d s² + b_d s +
    (k_d + k_e), is above the envelope, on the stiffest k_e and largest f_d (where it is
    largest). The estimator cannot cut such a press short; the run would end as
    "diverged" within milliseconds. None otherwise."""
    natural, dead_time = _servo(config, period, delay, lag_time_constant, stiffness)
    if natural * dead_time < SERAJI_SERVO_LIMIT or not desired_force > 0:
        return None
    peak = _prior_peak(
        config,
        stiffness=stiffness,
        desired_force=desired_force,
        reference_offset=reference_offset,
    )
    if not peak > envelope:
        return None
    return (
        f"{config.name}: first press from the prior k_e = {config.initial_stiffness:g} N/m "
        f"peaks at about {peak:.4g} N on k_e = {stiffness:.6g} N/m for f_d = "
        f"{desired_force:g} N{_offset_text(reference_offset)}, above the run's force "
        f"envelope {envelope:g} N, and ends before "
        f"the sensor reports it (omega_n T_d = {natural * dead_time:.3g} >= "
        f"{SERAJI_SERVO_LIMIT:g}): the run would diverge; raise initial_stiffness or "
        "impedance.damping, or lower impedance.stiffness"
    )


def seraji_prior_note(
    config: SerajiIndirectAdaptive,
    *,
    stiffness: float,
    desired_force: float,
    noise_std: float = 0.0,
    reference_offset: float = 0.0,
) -> str | None:
    """A note when even the first press's peak, :func:`seraji_prior_force` times 1 plus the
    step overshoot exp(-π ζ / sqrt(1 - ζ²)) of m_d s² + b_d s + (k_d + k_e), plus 3 σ of
    sensor noise, stays at or below the RLS ``contact_threshold`` on the softest k_e and
    smallest f_d > 0 a scenario runs: the estimator, which only updates above it, never
    starts, and the force stays there (an audit: 0.026 N for f_d = 4.35 N on 51.6 N/m with
    k̂_0 = 10260 N/m, for the whole 4 s); None otherwise."""
    press = dict(
        stiffness=stiffness, desired_force=desired_force, reference_offset=reference_offset
    )
    force = seraji_prior_force(config, **press)
    peak = _prior_peak(config, **press)
    if peak + 3.0 * noise_std > config.contact_threshold:
        return None
    return (
        f"{config.name}: on k_e = {stiffness:.4g} N/m its prior k_e = "
        f"{config.initial_stiffness:g} N/m holds the force at {force:.3g} N for f_d = "
        f"{desired_force:g} N{_offset_text(reference_offset)}, at or below its "
        f"contact_threshold {config.contact_threshold:g} "
        "N: the RLS, which updates only above it, never starts and the force stays there "
        "(lower initial_stiffness or contact_threshold; the surface at rest at its given "
        "position)"
    )


def _offset_text(reference_offset: float) -> str:
    """The surface error a Seraji prior line names: '' at 0."""
    if reference_offset == 0:
        return ""
    return f" with the surface given {1e3 * reference_offset:+.4g} mm off (reference_offset)"


def duan_loops(config: DuanAdaptiveImpedance, period: float) -> list[ModeLoop]:
    # entry_damping: the adaptation's slow pole is exempt from the decay floor where the
    # force does not show it (sampled_stability.HIDDEN_MODE_SHARE; module docstring).
    damping = config.impedance.damping
    return [ModeLoop(DUAN_MODE, duan_controller(config, period), entry_damping=damping)]


def jung_loops(config: JungAdaptiveReference, period: float) -> list[ModeLoop]:
    damping = config.impedance.damping
    return [ModeLoop(JUNG_MODE, jung_controller(config, period), entry_damping=damping)]


def seraji_loops(config: SerajiIndirectAdaptive, period: float) -> list[ModeLoop]:
    return [ModeLoop(SERAJI_MODE, seraji_controller(config, period))]


register_loops(DuanAdaptiveImpedance, duan_loops)
register_loops(JungAdaptiveReference, jung_loops)
register_loops(SerajiIndirectAdaptive, seraji_loops)
