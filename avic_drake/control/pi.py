"""The PI law of Eq. 20, realised as a damping *force* so nothing divides by zero.

Eq. 20 sets Δb = (k_p e_f + k_i ∫e_f dτ) / ė_x, which is singular at steady
state (ė_x -> 0). Eq. 12 only ever uses the product Δb·ė_x, so this package
computes that product, u = k_p e_f + k_i ∫e_f dτ, directly (Eqs. 22-23 do the
same substitution). The integral is clamped (anti-windup) and advances only
while the PI branch of Eq. 21 is active; the scheduled branch's integral force J is also
held while the impedance law's velocity clamp saturates (:func:`velocity_saturated`), and
is 0 once the estimator has identified k̂_e (k_i = 0: ``gain_schedule.identified_pi``).
"""

import dataclasses

from avic_drake.control import _array as xp
from avic_drake.control._array import Real
from avic_drake.control.errors import ControllerConfigError
from avic_drake.validation import check_fields

#: How the integral is initialised each time the switch (Eq. 21) enters PI mode.
INTEGRAL_ON_ENTRY = ("reset", "carry", "bumpless")


@dataclasses.dataclass(kw_only=True)
class PiParams:
    """PI gains of Eq. 20 and the hand-over rule of the switch (Eq. 21)."""

    # Proportional gain k_p [-] (force error -> damping force); see stability.py for limits.
    kp: float = 20.0
    # Integral gain k_i [1/s]; >= 0.
    ki: float = 2.0
    # Anti-windup: |k_i ∫e_f| is clamped to this [N]; > 0.
    integral_limit: float = 20.0
    # Integral on entering PI: "reset" (to 0, default), "carry" (keep the last PI
    # episode's value) or "bumpless" (choose it so u equals the fuzzy Δb·ė_x).
    integral_on_entry: str = "reset"

    def validate(self, prefix: str = "pi") -> None:
        """Raise ControllerConfigError naming the first field that breaks its rule."""
        check_fields(self, prefix, error=ControllerConfigError)
        if self.ki < 0:
            raise ControllerConfigError(f"{prefix}.ki must be >= 0, got {self.ki}")
        if not self.integral_limit > 0:
            raise ControllerConfigError(
                f"{prefix}.integral_limit must be > 0 [N], got {self.integral_limit}"
            )
        if self.integral_on_entry not in INTEGRAL_ON_ENTRY:
            raise ControllerConfigError(
                f"{prefix}.integral_on_entry must be one of {list(INTEGRAL_ON_ENTRY)}, "
                f"got {self.integral_on_entry!r}"
            )


def clamp_integral(params: PiParams, integral: Real) -> Real:
    """Anti-windup: keep |k_i ∫e_f| <= integral_limit (0 when k_i = 0).

    Floats or (N,) arrays; ``params`` fields may be (N,) arrays (the batch engine).
    """
    positive = params.ki > 0
    bound = params.integral_limit / xp.where(positive, params.ki, 1.0)
    return xp.where(positive, xp.clip(integral, -bound, bound), 0.0)


def entry_integral(
    params: PiParams, previous_integral: Real, force_error: Real, handover_force: Real
) -> Real:
    """The integral ∫e_f the PI branch starts from when Eq. 21 switches to it.

    ``handover_force`` is the fuzzy branch's damping force Δb_fuzzy·ė_x at the
    switch; "bumpless" picks the integral that makes u continuous there (0 if k_i = 0).
    ``params.integral_on_entry`` may be a numpy array of strings (one per run).
    """
    on_entry = params.integral_on_entry
    ki = xp.where(params.ki > 0, params.ki, 1.0)
    bumpless = clamp_integral(params, (handover_force - params.kp * force_error) / ki)
    carried = clamp_integral(params, previous_integral)
    return xp.where(on_entry == "reset", 0.0, xp.where(on_entry == "carry", carried, bumpless))


def pi_damping_force(params: PiParams, force_error: Real, integral: Real) -> Real:
    """u = Δb·ė_x = k_p e_f + k_i ∫e_f dτ (Eq. 20 times ė_x); finite for finite input."""
    return params.kp * force_error + params.ki * integral


def clamp_force_integral(params: PiParams, integral_force: Real) -> Real:
    """Anti-windup of the scheduled PI branch: |J| <= integral_limit [N]."""
    return xp.clip(integral_force, -params.integral_limit, params.integral_limit)


def scheduled_entry_integral(
    params: PiParams,
    previous_integral_force: Real,
    proportional_gain: Real,
    force_error: Real,
    handover_force: Real,
) -> Real:
    """The integral force J the scheduled PI branch starts from (as :func:`entry_integral`).

    With scheduled gains the integral is stored as a force J = Σ T k_i(k) e_f(k) [N], so a
    change of the scheduled k_i does not bump u = k_p e_f + J (deviation from Eq. 20's
    k_i ∫e_f, equal for constant k_i). "bumpless" picks J = handover - k_p e_f.
    """
    on_entry = params.integral_on_entry
    bumpless = clamp_force_integral(params, handover_force - proportional_gain * force_error)
    carried = clamp_force_integral(params, previous_integral_force)
    return xp.where(on_entry == "reset", 0.0, xp.where(on_entry == "carry", carried, bumpless))


def velocity_saturated(velocity_error: Real, force_error: Real, max_velocity: Real) -> Real:
    """True where the impedance law's clamp (``ImpedanceParams.max_velocity`` > 0) holds
    |ė_x| at its limit in the direction the force error drives it (ė_x e_f < 0).

    The loop is then open: a larger |u| cannot move the tool faster, and integrating e_f
    only winds J up. In the cell, where a 50 mm/s clamp meets the robust schedule's
    crossover on the soft support point (ω_c e_f / k_e > v_max for e_f of the switch band),
    the J wound up during the approach overshot f_d by 0.66 N after contact (0.31 N held;
    README "A cutting force whose ripple is larger than ε").
    """
    limit = max_velocity
    at_limit = abs(velocity_error) >= limit * (1.0 - 1e-9)
    return (limit > 0) & at_limit & (velocity_error * force_error < 0)


def advance_force_integral(
    params: PiParams,
    integral_force: Real,
    integral_gain: Real,
    force_error: Real,
    period: float,
    saturated: Real = False,
) -> Real:
    """J(k + 1) = clamp(J + T k_i(k) e_f(k)) of the scheduled PI branch [N], held where
    ``saturated`` (:func:`velocity_saturated`: conditional-integration anti-windup, a
    deviation from Eq. 20, which has no actuator limit)."""
    advanced = clamp_force_integral(params, integral_force + period * integral_gain * force_error)
    return xp.where(saturated, integral_force, advanced)
