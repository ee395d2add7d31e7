"""Position-based impedance law with k_d = 0 (Eqs. 9, 10, 12).

Sign convention (used everywhere in this package): the contact normal n points
from the tool into the surface, positions x are measured along n, the pressing
force f_e = k_e max(x - x_e, 0) is >= 0, and e_f = f_e - f_d as in the paper.
A force *deficit* (e_f < 0) must drive the tool into the surface, so the target
dynamics are written with the force error on the right-hand side negated:

    m_d ë_x + (b_d + Δb) ė_x + u = -e_f,        e_x = x_c - x_r,        (Eq. 12)

where u is the PI "damping force" Δb·ė_x of Eq. 20 (zero outside PI mode) and
Δb = u = 0 gives the constant-impedance baseline of Eq. 9. As printed, Eq. 10
(m ë + b ė = +e_f with f_e = k_e (x - x_e)) is positive feedback: its closed loop
m s² + b s - k_e has a root in the right half-plane for every k_e > 0.
"""

import dataclasses

from avic_drake.bounds import IMPEDANCE_WHY, MAX_IMPEDANCE
from avic_drake.control import _array as xp
from avic_drake.control._array import Real
from avic_drake.control.errors import ControllerConfigError
from avic_drake.validation import Rule, check_fields


@dataclasses.dataclass(kw_only=True)
class ImpedanceParams:
    """Target impedance of Eq. 1 with k_d = 0 (Eq. 8); see Eqs. 9 and 12."""

    # Target mass m_d [N s²/m]; in (0, MAX_IMPEDANCE = 1e9].
    mass: float = 1.0
    # Target damping b_d (b_0 in Sect. 5) [N s/m]; in (0, MAX_IMPEDANCE = 1e9].
    damping: float = 400.0
    # Lowest total damping b_d + Δb the law will use [N s/m]; 0 < floor <= b_d.
    damping_floor: float = 10.0
    # Limit on |ė_x| [m/s] (a safety clamp on the commanded correction speed); 0 = none.
    max_velocity: float = 0.0

    def validate(self, prefix: str = "impedance") -> None:
        """Raise ControllerConfigError naming the first field that breaks its rule."""
        check_fields(
            self,
            prefix,
            {
                "mass": Rule(
                    lo=0.0, lo_open=True, hi=MAX_IMPEDANCE, unit="N s²/m", why=IMPEDANCE_WHY
                ),
                "damping": Rule(
                    lo=0.0, lo_open=True, hi=MAX_IMPEDANCE, unit="N s/m", why=IMPEDANCE_WHY
                ),
                "damping_floor": Rule(lo=0.0, lo_open=True, unit="N s/m"),
                "max_velocity": Rule(lo=0.0, unit="m/s", why="0 = no limit"),
            },
            error=ControllerConfigError,
        )
        if not 0 < self.damping_floor <= self.damping:
            raise ControllerConfigError(
                f"{prefix}.damping_floor must be in (0, damping={self.damping}], "
                f"got {self.damping_floor}"
            )
        if not self.max_velocity >= 0:
            raise ControllerConfigError(
                f"{prefix}.max_velocity must be >= 0 (0 = no limit), got {self.max_velocity}"
            )


def effective_damping(params: ImpedanceParams, damping_increment: Real) -> Real:
    """b_d + Δb with the damping floor applied (keeps Eq. 12 dissipative).

    Floats or (N,) arrays (``params`` fields may be arrays too: the batch engine).
    """
    return xp.maximum(params.damping + damping_increment, params.damping_floor)


def reference_drive(
    drive_force: float,
    damping: float,
    reference: float,
    previous_reference: float,
    active: bool,
    dt: float,
) -> float:
    """F - b ẋ_r: the drive of m ë + b (ė + ẋ_r) = F, the damping on the commanded velocity
    ẋ_c = ẋ_r + ė instead of on ė alone (``AdaptiveVariableImpedance.damp_reference_velocity``),
    ẋ_r = (x_r(k) - x_r(k-1)) / dt; ``drive_force`` itself where not ``active``.

    With k_d = 0 the reference sets no force, only the frame ė is damped in (Eq. 12): a
    reference that keeps moving at v_r after contact is a ramp the type-1 force loop
    absorbs with a force offset b v_r. Damping the commanded velocity removes it.
    """
    if not active:
        return drive_force
    return drive_force - damping * (reference - previous_reference) / dt


def impedance_step(
    position_error: Real,
    velocity_error: Real,
    drive_force: Real,
    damping: Real,
    params: ImpedanceParams,
    dt: float,
) -> tuple[Real, Real]:
    """Advance m ë + b ė = F by one period dt, exactly, with F and b held (ZOH).

    ``drive_force`` is F = -e_f - u (Eq. 12 under this package's convention);
    ``damping`` is the total b = b_d + Δb (already floored). Returns the new
    (e_x, ė_x). The exact solution keeps the fast pole -b/m stable for any
    b·dt/m, which explicit Euler would not at b = 2000, dt = 1 ms. Every argument
    (and ``params`` field) may be a float or an (N,) array.
    """
    m = params.mass
    v_ss = drive_force / damping
    decay = xp.exp(-damping * dt / m)
    new_velocity = v_ss + (velocity_error - v_ss) * decay
    new_position = (
        position_error + v_ss * dt + (velocity_error - v_ss) * (m / damping) * (1.0 - decay)
    )
    limit = params.max_velocity
    clamped = (limit > 0) & (abs(new_velocity) > limit)
    if xp.is_array(clamped):
        if clamped.any():
            limited = xp.copysign(limit, new_velocity)
            new_position = xp.where(
                clamped, position_error + 0.5 * (velocity_error + limited) * dt, new_position
            )
            new_velocity = xp.where(clamped, limited, new_velocity)
    elif clamped:
        new_velocity = xp.copysign(limit, new_velocity)
        new_position = position_error + 0.5 * (velocity_error + new_velocity) * dt
    return new_position, new_velocity
