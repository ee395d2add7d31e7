"""The discrete closed loop the diagram actually runs, as matrices (the model behind
:mod:`avic_drake.control.sampled_stability`).

Every system updates at t_k = k T; the controller acts on the force sampled at t_k and its
command reaches the plant at t_{k+1} (one sample of computation delay, which the ZOH form
x(k+1) = Φ x(k) + Γ e_f(k), x_c(k) = C x(k) already holds). A controller mode is a
:class:`DiscreteController` from e_f to the commanded-position deviation; the plant in
contact is the spring f = k_e (x_c - x_e) behind a perfect position loop (Sect. 3.2), seen
through the sensor's pure delay (round(delay / T) samples) and then its first-order lag;
:func:`closed_loop_matrix` closes the loop at one k_e. ``tests/test_sampled_stability.py``
shows these matrices reproduce the Drake diagram sample by sample.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.linalg

from avic_drake.control.impedance import ImpedanceParams
from avic_drake.control.pi import PiParams
from avic_drake.systems.sensor import SensorParams

__all__ = [
    "DiscreteController",
    "ModeLoop",
    "closed_loop_matrix",
    "closed_loop_system",
    "impedance_controller",
    "impedance_zoh",
    "pi_controller",
    "rate_filter_pole",
    "sensor_chain",
]


@dataclasses.dataclass(frozen=True)
class DiscreteController:
    """x(k+1) = A x + B e_f(k), x_c(k) - x_c* = C x + D e_f(k), at the control period.

    Input: the sampled force error e_f = y - f_d [N] (y the measured force). Output: the
    commanded position's deviation from its equilibrium [m]. The diagram's controllers
    have D = 0 (x_c is a state output).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float = 0.0

    def __post_init__(self) -> None:
        A = np.atleast_2d(np.asarray(self.A, dtype=float))
        n = A.shape[0]
        if A.shape != (n, n):
            raise ValueError(f"DiscreteController.A must be square, got shape {A.shape}")
        B = np.asarray(self.B, dtype=float).reshape(n)
        C = np.asarray(self.C, dtype=float).reshape(n)
        D = float(np.asarray(self.D, dtype=float).reshape(()))
        for name, value in (("A", A), ("B", B), ("C", C), ("D", D)):
            if not np.all(np.isfinite(value)):
                raise ValueError(f"DiscreteController.{name} must be finite")
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "C", C)
        object.__setattr__(self, "D", D)

    @classmethod
    def from_control(cls, system, *, period: float) -> DiscreteController:
        """From a SISO python-control StateSpace or TransferFunction with dt = period."""
        import control

        dt = getattr(system, "dt", None)
        if dt is None or dt is True or not math.isclose(float(dt), period, rel_tol=1e-9):
            raise ValueError(
                f"controller system must be discrete with dt = period = {period}, got dt = {dt}"
            )
        ss = control.ss(system)
        if ss.ninputs != 1 or ss.noutputs != 1:
            raise ValueError(f"controller system must be SISO, got {ss.ninputs}x{ss.noutputs}")
        return cls(np.asarray(ss.A), np.asarray(ss.B), np.asarray(ss.C), np.asarray(ss.D))


@dataclasses.dataclass(frozen=True)
class ModeLoop:
    """One linear loop of a controller: its mode name and discrete controller."""

    mode: str
    controller: DiscreteController
    # Frozen damping b [N s/m] of this member of a family (fuzzy mode), else None.
    damping: float | None = None
    # A transient case: stability required, the decay floor waived (StabilityMargin).
    transient: bool = False
    # For a loop entered with its extra states (the PI integral) at their equilibrium: the
    # damping b [N s/m] of the impedance whose e_x, ė_x are its states 0 and 1. Then a
    # stable real pole slower than the decay floor whose share of the force is below
    # ``sampled_stability.HIDDEN_MODE_SHARE`` does not count against the floor (the paper's
    # PI mode with the integral reset on entry: the integral's slow pole, nearly cancelled
    # by the loop's zero; Duan's and Jung's adaptation at a small gain, whose states start at
    # 0). None: every pole counts.
    entry_damping: float | None = None


def impedance_zoh(mass: float, damping: float, period: float) -> tuple[np.ndarray, np.ndarray]:
    """(Φ, Γ) of m ë + b ė = F over one period, F held: exactly ``impedance_step``.

    State [e, ė]; [e, ė](k+1) = Φ [e, ė](k) + Γ F(k).
    """
    m, b, T = mass, damping, period
    if not (m > 0 and b > 0 and T > 0):
        raise ValueError(f"impedance_zoh needs mass, damping, period > 0, got {m}, {b}, {T}")
    d = math.exp(-b * T / m)
    g = (m / b) * (1.0 - d)
    phi = np.array([[1.0, g], [0.0, d]])
    gamma = np.array([(T - g) / b, (1.0 - d) / b])
    return phi, gamma


def _zoh(a: np.ndarray, b: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    n = a.shape[0]
    block = np.zeros((n + 1, n + 1))
    block[:n, :n] = a
    block[:n, n] = b
    e = scipy.linalg.expm(block * period)
    return e[:n, :n], e[:n, n]


def impedance_controller(
    mass: float, damping: float, period: float, *, stiffness: float = 0.0, gain: float = 1.0
) -> DiscreteController:
    """The impedance law m ë + b ė + k_d e = -gain·e_f as a controller, exact ZOH.

    With k_d = 0 this is Eq. 9 (IC) or a frozen-damping fuzzy loop (Eq. 12, b = b_d + Δb),
    and uses the same closed form as the diagram. A k_d > 0 (e.g. Seraji 1997's target
    stiffness) uses the matrix exponential.
    """
    if stiffness == 0.0:
        phi, gamma = impedance_zoh(mass, damping, period)
    else:
        a = np.array([[0.0, 1.0], [-stiffness / mass, -damping / mass]])
        phi, gamma = _zoh(a, np.array([0.0, 1.0 / mass]), period)
    return DiscreteController(phi, -gain * gamma, np.array([1.0, 0.0]))


def pi_controller(impedance: ImpedanceParams, pi: PiParams, period: float) -> DiscreteController:
    """PI mode (Eqs. 12, 20) as ``PiDampingLaw`` and ``ImpedanceLaw`` run it.

    F = -e_f - u, u = k_p e_f + k_i I, I(k+1) = I(k) + T e_f(k), b = b_d. States
    [e_x - e_x*, ė_x, I]; with k_i = 0 the integral never feeds back and is dropped.
    """
    phi, gamma = impedance_zoh(impedance.mass, impedance.damping, period)
    if pi.ki == 0:
        return DiscreteController(phi, -(1.0 + pi.kp) * gamma, np.array([1.0, 0.0]))
    a = np.zeros((3, 3))
    a[:2, :2] = phi
    a[:2, 2] = -pi.ki * gamma
    a[2, 2] = 1.0
    b = np.concatenate([-(1.0 + pi.kp) * gamma, [period]])
    return DiscreteController(a, b, np.array([1.0, 0.0, 0.0]))


def sensor_chain(
    sensor: SensorParams | None, period: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(A, B, C, D) from the true force f_k to the measured force y_k (``ForceSensorModel``).

    States: [lag output y_{k-1} (only if τ > 0), delay line f_{k-n} .. f_{k-1}].
    """
    sensor = sensor or SensorParams()
    n = int(round(sensor.delay / period))
    tau = sensor.lag_time_constant
    alpha = 1.0 if tau <= 0 else 1.0 - math.exp(-period / tau)
    lag = tau > 0
    size = int(lag) + n
    a = np.zeros((size, size))
    b = np.zeros(size)
    c = np.zeros(size)
    # Delayed input f_{k-n} = c_in x + d_in f_k.
    c_in = np.zeros(size)
    d_in = 0.0
    if n:
        c_in[int(lag)] = 1.0
        for i in range(n - 1):
            a[int(lag) + i, int(lag) + i + 1] = 1.0
        b[size - 1] = 1.0
    else:
        d_in = 1.0
    # y_k = (1 - α) y_{k-1} + α f_{k-n}; the lag state takes y_k.
    c = alpha * c_in
    d = alpha * d_in
    if lag:
        c[0] += 1.0 - alpha
        a[0] += c
        b[0] += d
    return a, b, c, d


def rate_filter_pole(period: float, time_constant: float) -> float:
    """Pole 1 - α_r of ``ForceErrorEstimator``'s ec_f filter (0 for the raw difference).

    It only feeds the fuzzy Δb, so with b frozen it is outside the loop; it lies in
    [0, 1) for any τ_r >= 0.
    """
    if time_constant <= 0:
        return 0.0
    return math.exp(-period / time_constant)


def closed_loop_matrix(
    controller: DiscreteController,
    *,
    stiffness: float,
    period: float,
    sensor: SensorParams | None = None,
) -> np.ndarray:
    """A of the closed loop in contact, states [controller, sensor chain].

    Plant: f̃ = k_e x̃_c (perfect position loop, in contact), sensor chain to y, and
    e_f = y - f_d. The tick's algebraic loop through D and the sensor's feedthrough is
    solved; it is ill-posed only if 1 = D_c k_e D_s.
    """
    if not (stiffness > 0 and math.isfinite(stiffness)):
        raise ValueError(f"stiffness k_e must be > 0 [N/m], got {stiffness}")
    As, Bs, Cs, Ds = sensor_chain(sensor, period)
    Ac, Bc, Cc, Dc = controller.A, controller.B, controller.C, controller.D
    denominator = 1.0 - Ds * stiffness * Dc
    if abs(denominator) < 1e-12:
        raise ValueError("closed loop is ill-posed: D_controller k_e D_sensor = 1")
    nc, ns = Ac.shape[0], As.shape[0]
    # y = (Cs xs + Ds k_e Cc xc) / den ; x̃_c = Cc xc + Dc y.
    y_c = Ds * stiffness * Cc / denominator
    y_s = Cs / denominator
    xcmd_c = Cc + Dc * y_c
    xcmd_s = Dc * y_s
    a = np.zeros((nc + ns, nc + ns))
    a[:nc, :nc] = Ac + np.outer(Bc, y_c)
    a[:nc, nc:] = np.outer(Bc, y_s)
    a[nc:, :nc] = np.outer(Bs, stiffness * xcmd_c)
    a[nc:, nc:] = As + np.outer(Bs, stiffness * xcmd_s)
    return a


def closed_loop_system(
    controller: DiscreteController,
    *,
    stiffness: float,
    period: float,
    sensor: SensorParams | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, b, c) of the closed loop in contact, for a controller with D = 0: A of
    :func:`closed_loop_matrix`; b the input of a signal added to e_f (sensor noise on y;
    a desired force f_d enters as -b); c the true force f̃ = k_e C x_c."""
    if controller.D != 0:
        raise ValueError("closed_loop_system: the controller's D must be 0")
    a = closed_loop_matrix(controller, stiffness=stiffness, period=period, sensor=sensor)
    size, nc = a.shape[0], controller.A.shape[0]
    b = np.zeros(size)
    b[:nc] = controller.B
    c = np.zeros(size)
    c[:nc] = stiffness * controller.C
    return a, b, c
