"""Why AVIC's IAE stays above 1.1x Seraji1997's on the matrix's noisy stiff press (issue 11).

Eq. 12 with k_d = 0 drives the virtual mass by the force error alone: m_d ẍ + b ẋ = e_f,
b = b_d + Δb >= 0. Until the PI mode acts (and it may amplify e_f only once k̂_e is known),
e_f <= f_d, so the press from rest is at most x(t) <= f_d t² / (2 m_d) whatever the fuzzy
Δb does, and on a spring k_e the force is at most k_e f_d t² / (2 m_d). Contact shows
through sensor noise σ only once that force exceeds about 3 σ, at t_p >= sqrt(6 m_d σ /
(k_e f_d)), by when the error has cost at least f_d t_p - k_e f_d t_p³ / (6 m_d) = t_p (f_d
- σ). Seraji1997's target impedance (k_d = 2.1e4 N/m, x_r = x̂_e + f_d / k̂_e from a soft
prior) drives the same mass with k_d (x_r - x), many times f_d: its press is not bound by
f_d / m_d. docs/robust_avic.md, "Stop 26", gives the budget on noise_0.1_ke_5000; these
tests check each step of it on the diagram.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest

from avic_drake.scenario import load_scenario
from avic_drake.simulation import simulate_controller

SCENARIO = pathlib.Path(__file__).parents[1] / "docs" / "noise_0.1_ke_5000.yaml"
T = 1e-3
F_D, K_E, M_D, SIGMA = 5.0, 5000.0, 1.0, 0.1
# AVIC told k_e to ±0.2 % and run with the most aggressive PI the sampled check accepts
# here (README "Robust AVIC defaults": delay_limit 0.3 -> 0.8 rad, fast crossover at the
# noise-free limit, the damping-ratio rules lowered): the best case of Eq. 12.
KNOWN_AGGRESSIVE = (
    "controllers[1].estimator.stiffness_range=[4990.0, 5010.0]",
    "controllers[1].robust.delay_limit=0.8",
    "controllers[1].robust.fast_crossover_fraction=1.0",
    "controllers[1].robust.min_damping_ratio=0.1",
    "controllers[1].robust.damping_ratio_limit=1.0",
)


def _runs(sets: tuple[str, ...] = ()) -> dict[str, dict[str, np.ndarray]]:
    _, scenario = load_scenario(str(SCENARIO), sets=sets)
    return {c.name: simulate_controller(scenario, c).columns for c in scenario.controllers}


def _iae(columns: dict[str, np.ndarray]) -> float:
    """The comparison's IAE: |f_d - f_e| on the true contact force, by rectangles here."""
    return float(np.abs(columns["desired_force"] - columns["contact_force"]).sum() * T)


@pytest.fixture(scope="module")
def default_runs() -> dict[str, dict[str, np.ndarray]]:
    return _runs()


@pytest.fixture(scope="module")
def known_runs() -> dict[str, dict[str, np.ndarray]]:
    return _runs(KNOWN_AGGRESSIVE)


def _press(columns: dict[str, np.ndarray]) -> np.ndarray:
    return columns["commanded_position"] - columns["commanded_position"][0]


def _mass_bound(columns: dict[str, np.ndarray]) -> np.ndarray:
    # f_d t² / (2 m_d), one sample later (the discrete integrator moves on the next sample).
    return F_D * (columns["time"] + T) ** 2 / (2.0 * M_D)


@pytest.mark.parametrize("which", ["default_runs", "known_runs"])
def test_the_press_before_pi_is_bounded_by_the_virtual_mass(which, request) -> None:
    """Before its first PI sample AVIC's press stays under f_d t² / (2 m_d), with its
    defaults and with k_e known; Seraji1997's is 5x that bound and more by 4 ms."""
    runs = request.getfixturevalue(which)
    avic = runs["AVIC"]
    first_pi = int(np.flatnonzero(avic["mode"] == 2)[0])
    assert first_pi >= 5, first_pi  # contact has to show through the noise first
    press, bound = _press(avic)[1:first_pi], _mass_bound(avic)[1:first_pi]
    assert np.all(press <= bound), (press / bound).max()
    seraji = runs["Seraji1997"]
    assert _press(seraji)[4] > 5.0 * _mass_bound(seraji)[4]


def test_the_mass_bound_costs_what_the_budget_says(known_runs) -> None:
    """The lower bound t_p (f_d - σ) on the error before contact shows (3 σ of force under
    the mass bound) is below what AVIC spends there even with k_e known, and with AVIC's
    steady-state noise tail (IC's, by design) it already takes most of the 10 % bar."""
    t_p = math.sqrt(6.0 * M_D * SIGMA / (K_E * F_D))
    assert t_p == pytest.approx(4.9e-3, abs=1e-4)
    avic, seraji = known_runs["AVIC"], known_runs["Seraji1997"]
    error = np.abs(avic["desired_force"] - avic["contact_force"])
    spent = error[: round(t_p / T)].sum() * T
    lower = t_p * (F_D - SIGMA)
    assert lower == pytest.approx(0.024, abs=1e-3)
    assert spent >= lower
    tail = error[30:].sum() * T  # after 30 ms: the noise the loop passes
    bar = 1.1 * _iae(seraji)
    assert lower + tail > 0.8 * bar, (lower, tail, bar)


def test_avic_stays_above_the_bar_even_with_the_stiffness_known(default_runs, known_runs) -> None:
    """The README's statement: AVIC's IAE is more than 1.1x Seraji1997's on this row with
    its defaults (2.1x) and also when told k_e and run with the most aggressive PI the check
    accepts (1.39x, with a 0.64 N overshoot Seraji1997 does not have)."""
    seraji = _iae(default_runs["Seraji1997"])
    assert seraji == pytest.approx(_iae(known_runs["Seraji1997"]))  # the override is AVIC's
    default, known = _iae(default_runs["AVIC"]), _iae(known_runs["AVIC"])
    assert default / seraji == pytest.approx(2.12, abs=0.05)
    assert 1.1 < known / seraji < default / seraji
    assert known / seraji == pytest.approx(1.39, abs=0.05)
    overshoot = known_runs["AVIC"]["contact_force"].max() - F_D
    assert overshoot > 0.4 > default_runs["Seraji1997"]["contact_force"].max() - F_D
