"""Seraji & Colbaugh 1997 (IJRR): indirect adaptive force tracking, plain numpy.

*Force tracking in impedance control* (Int. J. Robotics Research 16(1), 1997), the
indirect adaptive scheme. Reconstructed, not copied: the paper's text is not at hand. Its
standard form: an impedance with its own target stiffness k_d > 0,

    m_d ë + b_d ė + k_d (x - x_r) = f_d - f_e,

tracks f_d exactly on f_e = k_e (x - x_e) iff its reference is x_r = x_e + f_d / k_e; with
k_e, x_e unknown, both are estimated online and x_r = x̂_e + f_d / k̂_e (certainty
equivalence). The paper's estimator is a gradient/least-squares law; here it is recursive
least squares with exponential forgetting (the brief's choice) on the contact model,
written linear in θ = [k_e, c] about an anchor x_0 (the first position in contact):

    f_e = k_e (x - x_0) + c,     c = k_e (x_0 - x_e),     x̂_e = x_0 - ĉ / k̂_e,

updated only in contact (f_e > contact_threshold). Without excitation (a steady hold)
forgetting would blow the covariance up; it is therefore bounded by its initial value
(diagonal congruence scaling, which keeps it positive definite): an addition. The position
x is the commanded x_c (the controller has no other; on the reduced plant x = x_c).

Sign convention: the paper's x is along the contact normal into the surface too; our Eq. 12
form is m_d ë_x + b_d ė_x + u = -e_f with u = k_d (x_c - x_r) (the spring force, logged as
``damping_force``). While no force is commanded (f_d <= 0) the reference is the given one.
"""

import dataclasses

import numpy as np

from avic_drake.bounds import MAX_DELAY_SAMPLES, MAX_FORCE
from avic_drake.control.errors import ControllerConfigError
from avic_drake.control.impedance import ImpedanceParams
from avic_drake.control.sampled_impedance import zoh_impedance
from avic_drake.validation import (
    Rule,
    check_fields,
    check_file_name,
    check_int,
    check_positive,
)


@dataclasses.dataclass(kw_only=True)
class SerajiImpedanceParams(ImpedanceParams):
    """ImpedanceParams plus the target stiffness k_d > 0 of Seraji's impedance."""

    # Target stiffness k_d [N/m]; > 0.
    stiffness: float = 2000.0

    def validate(self, prefix: str = "impedance") -> None:
        super().validate(prefix)
        check_positive(
            self.stiffness, f"{prefix}.stiffness", unit="N/m", error=ControllerConfigError
        )


@dataclasses.dataclass(kw_only=True)
class SerajiIndirectAdaptive:
    """Seraji 1997: impedance with k_d > 0, x_r = x̂_e + f_d / k̂_e from RLS estimates."""

    # Name in logs, plots and file names.
    name: str = "Seraji1997"
    # Target impedance m_d, b_d and k_d (``stiffness``).
    impedance: SerajiImpedanceParams = dataclasses.field(default_factory=SerajiImpedanceParams)
    # RLS forgetting factor λ_f in [0.5, 1]; memory ≈ period / (1 - λ_f).
    forgetting: float = 0.995
    # k̂_e before any contact sample [N/m]; >= 1e-3.
    initial_stiffness: float = 1000.0
    # Prior standard deviation of k̂_e [N/m] (RLS covariance, unit force noise); > 0.
    stiffness_std: float = 1e5
    # Prior standard deviation of ĉ, the force at the anchor [N]; > 0. Small: x_0 is taken
    # at first contact, so c = k_e (x_0 - x_e) is about contact_threshold and a force jump
    # at fixed x (a stiffness step) is attributed to k_e, not to the surface moving.
    force_std: float = 0.01
    # A measured force above this means contact, and feeds the estimator [N]; > 0.
    contact_threshold: float = 0.2
    # Lower bound on k̂_e [N/m] (keeps f_d / k̂_e finite); >= 1e-3.
    minimum_stiffness: float = 10.0
    # Samples by which the RLS pairs each measured force with an earlier commanded position
    # [samples], in [0, MAX_DELAY_SAMPLES]: about round(delay / T) + round(lag / T) of the
    # sensor, whose force lags the command by that much. 0 (the default, the paper's form):
    # the same sample, right for an ideal sensor. An addition; ``check`` notes a sensor it
    # leaves unaligned. Unlike AVIC's ``estimator.latency`` it is the whole count: nothing
    # is added for the sensor.
    rls_latency: int = 0

    def validate(self, period: float | None = None) -> None:
        """Raise ControllerConfigError naming the first bad field."""
        check_file_name(self.name, "controller name", error=ControllerConfigError)
        self.impedance.validate(f"{self.name}.impedance")
        check_fields(
            self,
            self.name,
            {
                "forgetting": Rule(
                    lo=0.5, hi=1.0, why="an RLS memory 1 / (1 - forgetting) of >= 2 samples"
                ),
                "initial_stiffness": Rule(
                    lo=1e-3, unit="N/m", why="f_d / k̂_e must stay a position"
                ),
                "stiffness_std": Rule(
                    lo=0.0, lo_open=True, hi=1e9, unit="N/m", why="its square is the RLS prior"
                ),
                "force_std": Rule(
                    lo=0.0, lo_open=True, hi=1e6, unit="N", why="its square is the RLS prior"
                ),
                "contact_threshold": Rule(lo=0.0, lo_open=True, hi=MAX_FORCE, unit="N"),
                "minimum_stiffness": Rule(
                    lo=1e-3, unit="N/m", why="f_d / k̂_e must stay a position"
                ),
            },
            error=ControllerConfigError,
        )
        check_int(
            self.rls_latency,
            f"{self.name}.rls_latency",
            0,
            MAX_DELAY_SAMPLES,
            why="samples, bounded like the sensor's delay line",
            error=ControllerConfigError,
        )


#: Layout of the estimator state vector.
ESTIMATOR_STATE = ("stiffness", "anchor_force", "p00", "p01", "p11", "anchor", "in_contact")


def initial_estimator_state(config: SerajiIndirectAdaptive) -> np.ndarray:
    """[k̂_e, ĉ, P00, P01, P11, x_0, anchored]: no contact seen yet."""
    return np.array(
        [config.initial_stiffness, 0.0, config.stiffness_std**2, 0.0, config.force_std**2, 0, 0]
    )


def rls_update(
    config: SerajiIndirectAdaptive, state: np.ndarray, position: float, force: float
) -> np.ndarray:
    """One RLS step with forgetting on f = k (x - x_0) + c; no change out of contact.

    The first contact sample sets the anchor x_0 = x and ĉ = f (k̂ keeps its prior).
    """
    state = np.array(state, dtype=float)
    if not force > config.contact_threshold:
        return state
    if not state[6]:
        state[1], state[5], state[6] = force, position, 1.0
        return state
    theta = state[:2]
    p = np.array([[state[2], state[3]], [state[3], state[4]]])
    phi = np.array([position - state[5], 1.0])
    lam = config.forgetting
    p_phi = p @ phi
    gain = p_phi / (lam + phi @ p_phi)
    theta = theta + gain * (force - phi @ theta)
    p = (p - np.outer(gain, p_phi)) / lam
    p = 0.5 * (p + p.T)
    bound = np.array([config.stiffness_std**2, config.force_std**2])
    scale = np.sqrt(np.minimum(1.0, bound / np.maximum(np.diag(p), 1e-300)))
    p = p * np.outer(scale, scale)
    theta[0] = max(theta[0], config.minimum_stiffness)
    state[:2] = theta
    state[2], state[3], state[4] = p[0, 0], p[0, 1], p[1, 1]
    return state


def surface_estimate(state: np.ndarray, given_reference: float) -> float:
    """x̂_e = x_0 - ĉ / k̂_e once in contact; the given reference before."""
    if not state[6]:
        return given_reference
    return state[5] - state[1] / state[0]


def seraji_reference(state: np.ndarray, desired_force: float, given_reference: float) -> float:
    """x_r = x̂_e + f_d / k̂_e while a force is commanded; the given reference otherwise."""
    if not desired_force > 0:
        return given_reference
    return surface_estimate(state, given_reference) + desired_force / state[0]


def seraji_impedance_matrices(
    config: SerajiIndirectAdaptive, period: float = 1e-3
) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH (A_d, B_d) of m_d ë + b_d ė + k_d e = F (the law the LeafSystem steps)."""
    imp = config.impedance
    return zoh_impedance(imp.mass, imp.damping, imp.stiffness, period)


def seraji_closed_loop_matrix(
    config: SerajiIndirectAdaptive, stiffness: float, period: float = 1e-3
) -> np.ndarray:
    """A of the sampled loop in contact on the reduced plant with frozen estimates.

    State [e_x, ė_x] (x_c = x_r,given + e_x). With the estimates held (converged, or
    adapting slowly) the drive F_k = -e_f,k + k_d (x_r - x_r,given) has e_f,k = k_e e_x,k
    + c, so [e, ė]_{k+1} = (A_d - B_d [k_e, 0]) [e, ė]_k + const, A_d, B_d those of
    m_d, b_d, k_d. The estimator's own dynamics are not linear and are not included.
    """
    ad, bd = seraji_impedance_matrices(config, period)
    return ad - np.outer(bd, [stiffness, 0.0])
