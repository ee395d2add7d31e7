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
"""

from __future__ import annotations

import numpy as np

from avic_drake.control.controller_loops import register_loops
from avic_drake.control.duan import DuanAdaptiveImpedance
from avic_drake.control.gain_schedule import loop_dead_time
from avic_drake.control.jung import JungAdaptiveReference
from avic_drake.control.sampled_loop import DiscreteController, ModeLoop, impedance_zoh
from avic_drake.control.seraji import SerajiIndirectAdaptive, seraji_impedance_matrices

#: ω_n T_d at or above which Seraji's servo outruns its loop dead time (module docstring).
SERAJI_SERVO_LIMIT = 1.0

#: Mode names in the margins table and in the one-line failure.
DUAN_MODE = "adaptive-damping"
JUNG_MODE = "adaptive-reference"
SERAJI_MODE = "impedance"


def duan_controller(config: DuanAdaptiveImpedance, period: float) -> DiscreteController:
    """Duan 2018 (``control/duan.py``): Eq. 12 with u = -b_d φ, φ+ = φ - σ e_f / b_d.

    States [e_x - e_x*, ė_x, φ - φ*]. The drive is F = -e_f + b_d φ, with φ from the
    errors up to the previous tick (``DuanDampingAdaptation`` outputs its state), so the
    integral-on-damping loop has the same one-sample structure as the diagram.
    """
    imp = config.impedance
    phi, gamma = impedance_zoh(imp.mass, imp.damping, period)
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
    imp = config.impedance
    natural = float(np.sqrt((imp.stiffness + stiffness) / imp.mass))
    dead_time = loop_dead_time(period, delay, lag_time_constant)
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


def duan_loops(config: DuanAdaptiveImpedance, period: float) -> list[ModeLoop]:
    return [ModeLoop(DUAN_MODE, duan_controller(config, period))]


def jung_loops(config: JungAdaptiveReference, period: float) -> list[ModeLoop]:
    return [ModeLoop(JUNG_MODE, jung_controller(config, period))]


def seraji_loops(config: SerajiIndirectAdaptive, period: float) -> list[ModeLoop]:
    return [ModeLoop(SERAJI_MODE, seraji_controller(config, period))]


register_loops(DuanAdaptiveImpedance, duan_loops)
register_loops(JungAdaptiveReference, jung_loops)
register_loops(SerajiIndirectAdaptive, seraji_loops)
