"""The decay floor no longer refuses a slow pole the force does not show (the paper's PI mode
with a small k_i, or a large k_p): control/sampled_stability.py, HIDDEN_MODE_SHARE.

With k_d = 0 the impedance already integrates the force error, so the PI integral adds a
pole near z = 1 at about k_i / (1 + k_p) 1/s and a zero beside it. The floor (0.05 1/s)
used to refuse k_p = 20 with 0 < k_i < 1.05 (k_i = 0 and k_i = 2 passed) and k_p = 100
with k_i = 2, runs that settle in 0.17 s.
"""

import numpy as np
import pytest

from avic_drake.batch import simulate_batch
from avic_drake.batch_inputs import BatchRun
from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
from avic_drake.control.controller_loops import controller_loops
from avic_drake.control.impedance import ImpedanceParams
from avic_drake.control.pi import PiParams
from avic_drake.control.sampled_loop import closed_loop_system
from avic_drake.control.sampled_stability import (
    HIDDEN_MODE_SHARE,
    MIN_DECAY_RATE,
    SampledStabilityError,
    analyze_controller,
    check_controller,
    hidden_pole_notes,
    slow_mode_share,
)
from avic_drake.plants.reduced import ReducedEnvironment
from avic_drake.schedule import Schedule

T = 1e-3
PAPER = ImpedanceParams(mass=1.0, damping=400.0)


def _avic(kp: float, ki: float, entry: str = "reset") -> AdaptiveVariableImpedance:
    return AdaptiveVariableImpedance(
        schedule=False, impedance=PAPER, pi=PiParams(kp=kp, ki=ki, integral_on_entry=entry)
    )


def test_the_step_share_is_the_slow_tail_of_the_step_response() -> None:
    """Independent of the eigenvectors: 2 s after a step of f_d the fast modes are gone
    (e^-57) and |f(k) - f(inf)| / f(inf) is the slow mode's share times z^k."""
    (loop,) = [m for m in controller_loops(_avic(20.0, 0.5), T) if m.mode == "PI"]
    a, noise_input, c = closed_loop_system(loop.controller, stiffness=500.0, period=T)
    poles, shares = slow_mode_share(a, -noise_input, c, stiffness=500.0, damping=400.0)
    slow = int(np.argmax(poles.real))
    state, k = np.zeros(len(a)), 2000
    for _ in range(k):
        state = a @ state - noise_input  # a unit step of f_d
    final = c @ np.linalg.solve(np.eye(len(a)) - a, -noise_input)
    tail = abs(c @ state - final) / abs(final)
    step_share = tail / abs(poles[slow].real) ** k
    assert step_share <= shares[slow] * (1 + 1e-9)  # the share is the larger of two
    assert step_share == pytest.approx(9.1e-4, rel=0.02)


@pytest.mark.parametrize("kp, ki", [(20.0, 0.01), (20.0, 0.5), (20.0, 1.0), (100.0, 2.0)])
def test_a_slow_pole_the_force_does_not_show_passes_and_the_run_settles(kp, ki) -> None:
    """Refused before (decay 0.0005-0.048 1/s); now it passes with a note, and the batch
    engine's run settles fast: within ±2 % of f_d after 0.4 s, no overshoot past 2 %."""
    config = _avic(kp, ki)
    margins = check_controller(config, stiffnesses=[500.0])
    (pi,) = [m for m in margins if m.mode == "PI"]
    assert pi.hidden_pole is not None and pi.hidden_share <= HIDDEN_MODE_SHARE
    assert -np.log(abs(pi.hidden_pole)) / T < MIN_DECAY_RATE  # the floor would refuse it
    (note,) = hidden_pole_notes(margins)
    assert note.startswith("AVIC: PI mode's pole z = 0.9999") and "not count it" in note
    environment = ReducedEnvironment(
        stiffness=Schedule.constant(500.0), desired_force=Schedule.constant(5.0)
    )
    force = simulate_batch([BatchRun(controller=config, environment=environment)], duration=3.0)
    force = force.columns["contact_force"][0]
    assert np.abs(force[400:] - 5.0).max() <= 0.02 * 5.0
    assert force.max() <= 5.0 * 1.02


def test_a_carried_integral_or_a_slow_mode_the_force_shows_is_still_refused() -> None:
    """With the integral carried into PI mode its slow mode is excited (k_i I ≈ 1 N leaves
    e_f ≈ 1 / (1 + k_p) N for tens of seconds): no exemption. IC with b_d = 1e4 on 200 N/m
    is one slow mode that is the whole response (share 1)."""
    with pytest.raises(SampledStabilityError, match="PI mode decays slower than the floor"):
        check_controller(_avic(20.0, 0.5, entry="carry"), stiffnesses=[500.0])
    slow_ic = ConstantImpedance(impedance=ImpedanceParams(mass=1.0, damping=1e4))
    (margin,) = analyze_controller(slow_ic, stiffnesses=[200.0])
    assert margin.hidden_pole is None and not margin.passes()
    with pytest.raises(SampledStabilityError, match="IC mode decays slower than the floor"):
        check_controller(slow_ic, stiffnesses=[200.0])
