"""Iteration 12 of the robust defaults (docs/robust_avic.md): the chatter backoff on a
surface that moves under the pad and that the controller does not know.

Two draws of ``python docs/random_draws.py --surface unknown`` that switched mode more than
10 times in 4 s on iteration 11's code (measured: the numbers in each comment). There the
estimator's identification comes and goes with the surface motion; a PI stint of 0.1-1 s
reset the chatter count (it counted stints of under 4 dwells), and each identified entry
skipped the backed-off dwell.
"""

import numpy as np
import pytest

from avic_drake.batch import simulate_batch
from avic_drake.batch_inputs import runs_from_scenario
from avic_drake.batched_runs import controller_run
from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
from avic_drake.control.impedance import ImpedanceParams
from avic_drake.plants.reduced import ReducedEnvironment, SurfaceMotion
from avic_drake.scenario import Scenario
from avic_drake.schedule import Schedule
from avic_drake.simulation import simulate_controller
from avic_drake.summary import summarize_run
from avic_drake.systems.sensor import SensorParams

#: (b_d, k_e, f_d, noise, lag, amplitude, frequency, seed).
DRAWS = {
    # 16 switches, true-force steady-state error 2.33 N (IC 3.28 N), IAE 8.55 N s.
    "heavy": (1000.0, 9005.76, 21.7397, 0.3, 0.005, 0.002, 0.5, 9),
    # 13 switches, steady-state error 1.16 N (IC 10.6 N, contact lost), IAE 3.94 N s.
    "light": (30.0, 19081.66, 6.69357, 0.1, 0.01, 0.0005, 1.0, 98),
}


def _scenario(draw) -> Scenario:
    b_d, k_e, f_d, noise, lag, amplitude, frequency, seed = draw
    impedance = ImpedanceParams(mass=1.0, damping=b_d)
    return Scenario(
        duration=4.0,
        environment=ReducedEnvironment(
            stiffness=Schedule(times=[0.0], values=[k_e]),
            desired_force=Schedule(times=[0.0], values=[f_d]),
            surface=SurfaceMotion(amplitude=amplitude, frequency=frequency),
            reference_follows_surface=False,
        ),
        sensor=SensorParams(noise_std=noise, lag_time_constant=lag),
        controllers=[
            ConstantImpedance(name="IC", impedance=impedance),
            AdaptiveVariableImpedance(name="AVIC", impedance=impedance),
        ],
        random_seed=seed,
    )


@pytest.mark.parametrize("name", list(DRAWS))
def test_an_unknown_moving_surface_no_longer_makes_the_switch_chatter(name) -> None:
    scenario = _scenario(DRAWS[name])
    batch = simulate_batch(runs_from_scenario(scenario), duration=scenario.duration)
    ic, avic = (summarize_run(controller_run(scenario, k, batch.run_columns(k))) for k in (0, 1))
    assert avic.mode_switches <= 10, avic
    assert np.isfinite(avic.iae) and avic.peak_force < 20 * avic.desired_force + 10
    # Not bought with the force: below IC's steady-state error and IAE, and below
    # iteration 11's own (2.33 / 1.16 N, 8.55 / 3.94 N s).
    assert avic.steady_state_error < min(ic.steady_state_error, 0.5), (ic, avic)
    assert avic.iae < 0.5 * ic.iae and avic.iae < {"heavy": 8.55, "light": 3.94}[name]


def test_the_diagram_switches_as_the_batch_engine_does_on_a_moving_surface() -> None:
    """The LeafSystem switch (``systems/mode_switch.py``) runs the same backoff."""
    scenario = _scenario(DRAWS["heavy"])
    batch = simulate_batch(runs_from_scenario(scenario), duration=scenario.duration)
    run = simulate_controller(scenario, scenario.controllers[1])
    np.testing.assert_array_equal(run.columns["mode"], batch.run_columns(1)["mode"])
    assert summarize_run(run).mode_switches <= 10
