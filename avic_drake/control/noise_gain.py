"""How much sensor noise a loop passes to the true contact force (what a stability check
cannot see).

The sampled-loop check (:mod:`avic_drake.control.sampled_stability`) asks whether a loop's
poles are inside the floor; a stable loop can still amplify noise. ``ForceSensorModel``
adds white Gaussian noise n_k (``sensor.noise_std`` = σ_n) to the measured force after its
lag and delay, so the controller sees e_f = y + n - f_d, and n enters the closed loop of
:func:`~avic_drake.control.sampled_loop.closed_loop_system` through the controller's input
vector B, like y. The true force is f = k_e C x_c. In steady state the state covariance
P solves the discrete Lyapunov equation P = A P Aᵀ + B_n B_nᵀ σ_n², and

    σ_f = σ_n sqrt(c P₁ cᵀ),    P₁ = A P₁ Aᵀ + B_n B_nᵀ,

which :func:`noise_gain` returns as σ_f / σ_n. The loop is linear only while its gains are
fixed: IC (Eq. 9), the paper's AVIC in PI mode (its steady state, Eqs. 12 and 20), Duan's
and Jung's integral loops. :func:`noise_notes` reports those whose ±3 σ_f leaves the ±2 %
settling band of the smallest f_d. The scheduled (robust) AVIC lowers its own gains with
the measured noise (the noise cap, docs/robust_avic.md), and Seraji's RLS estimates carry
noise into its reference, which its frozen-estimate loop does not: neither gets a note.
``tests/test_noise_gain.py`` compares σ_f with the ensemble spread of seeded runs.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import scipy.linalg

from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
from avic_drake.control.controller_loops import controller_loops
from avic_drake.control.duan import DuanAdaptiveImpedance
from avic_drake.control.jung import JungAdaptiveReference
from avic_drake.control.sampled_loop import DiscreteController, closed_loop_system
from avic_drake.control.sampled_stability import SETTLING_BAND, stiffness_grid
from avic_drake.systems.sensor import SensorParams

__all__ = ["NOISE_SIGMAS", "noise_gain", "noise_notes", "steady_loop"]

#: The note's spread: ±NOISE_SIGMAS σ_f (99.7 % of the samples of a Gaussian force).
NOISE_SIGMAS = 3.0


def noise_gain(
    controller: DiscreteController,
    *,
    stiffness: float,
    period: float,
    sensor: SensorParams | None = None,
) -> float:
    """σ_f / σ_n: the steady-state standard deviation of the true contact force per unit
    standard deviation of white sensor noise, for the loop of ``closed_loop_system`` on
    k_e = ``stiffness``; inf for a loop that is not stable, nan for D != 0."""
    if controller.D != 0:
        return math.nan
    a, b, c = closed_loop_system(controller, stiffness=stiffness, period=period, sensor=sensor)
    if not np.all(np.isfinite(a)) or max(abs(np.linalg.eigvals(a))) >= 1.0:
        return math.inf
    # "bilinear": the direct (Kronecker) solve warns of ill-conditioning on the badly
    # scaled [position, force] states; both agree with the impulse-response sum.
    covariance = scipy.linalg.solve_discrete_lyapunov(a, np.outer(b, b), method="bilinear")
    return math.sqrt(max(float(c @ covariance @ c), 0.0))


def steady_loop(config, period: float) -> tuple[str, DiscreteController] | None:
    """(mode, controller) of the loop ``config`` holds f_d with, when it is linear with fixed
    gains: IC's, the paper's AVIC PI mode, Duan's, Jung's; None for the others."""
    if isinstance(config, AdaptiveVariableImpedance):
        if config.schedule:
            return None
        loops = [loop for loop in controller_loops(config, period) if loop.mode == "PI"]
    elif isinstance(config, ConstantImpedance | DuanAdaptiveImpedance | JungAdaptiveReference):
        loops = controller_loops(config, period)
    else:
        return None
    if len(loops) != 1:
        return None
    return loops[0].mode, loops[0].controller


def noise_notes(
    config,
    *,
    period: float,
    sensor: SensorParams,
    desired_force: float,
    stiffness_range: tuple[float, float] | None = None,
    stiffnesses: Iterable[float] = (),
) -> list[str]:
    """At most one line: the steady loop (:func:`steady_loop`) on the k_e of the check's
    grid where it passes the most noise, when ±NOISE_SIGMAS σ_f is wider than the
    ±SETTLING_BAND band of ``desired_force`` (the smallest f_d > 0 of the run)."""
    if not (sensor.noise_std > 0 and desired_force > 0):
        return []
    loop = steady_loop(config, period)
    if loop is None:
        return []
    mode, controller = loop
    worst = None
    for k in stiffness_grid(stiffness_range, stiffnesses):
        gain = noise_gain(controller, stiffness=k, period=period, sensor=sensor)
        if math.isfinite(gain) and (worst is None or gain > worst[0]):
            worst = (gain, k)
    if worst is None:
        return []
    gain, stiffness = worst
    spread = NOISE_SIGMAS * gain * sensor.noise_std
    band = SETTLING_BAND * desired_force
    if spread <= band:
        return []
    return [
        f"{config.name}: {mode} mode passes sensor noise to the true force: σ_f = "
        f"{gain * sensor.noise_std:.3g} N ({gain:.3g} x sensor.noise_std {sensor.noise_std:g} "
        f"N) on k_e = {stiffness:.4g} N/m, so ±{NOISE_SIGMAS:g} σ_f = ±{spread:.3g} N is wider "
        f"than the ±{100 * SETTLING_BAND:g} % settling band of f_d = {desired_force:g} N "
        "(steady state of the sampled loop; lower its gain or filter the force)"
    ]
