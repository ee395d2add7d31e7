"""The press measured against a reference that tracks the surface (README "Iteration 7:
the press measured against the surface").

On the reduced plant x_r = x̂_e(t) + δx_e: with ``reference_follows_surface`` it moves with
a known curved or drifting surface. The stiffness estimator used to read the commanded x_c,
so a pad that followed a receding surface at constant force looked like a deep press with no
force rise, and the un-excited bound cut k̂_e by orders of magnitude; the PI gains scheduled
on that k̂_e then threw the pad off the surface. The plant now says its reference tracks
the surface (``MakeForceController(reference_tracks_surface=True)``) and the estimator
reads e_x = x_c - x_r; the cell, whose reference is a path into a panel at rest, keeps x_c.

Iteration 10: on a surface the controller does not know, a retraction increment far softer
than the identified k̂_e is the surface following the pad, and after a jump the increments
wait for a lagged step to arrive.
"""

from __future__ import annotations

import numpy as np
import pytest

from avic_drake.batch import simulate_batch
from avic_drake.batch_inputs import BatchRun, runs_from_scenario
from avic_drake.control import stiffness_estimator
from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
from avic_drake.control.estimator_state import advance_packed, initial_packed
from avic_drake.control.impedance import ImpedanceParams
from avic_drake.plants.reduced import ReducedEnvironment, SurfaceMotion
from avic_drake.scenario import Scenario
from avic_drake.schedule import Schedule
from avic_drake.systems.controller import MakeForceController
from avic_drake.systems.sensor import SensorParams

T = 1e-3
DURATION = 4.0


def _known_surface(stiffness: float, force: float, motion: SurfaceMotion) -> ReducedEnvironment:
    return ReducedEnvironment(
        stiffness=Schedule(times=[0.0], values=[stiffness]),
        desired_force=Schedule(times=[0.0], values=[force]),
        surface=motion,
        reference_follows_surface=True,
    )


def _replay(config: AdaptiveVariableImpedance, sensor: SensorParams, forces, positions):
    """k̂_e of the scheduled AVIC's estimator fed the logged (y_k, p_k), one sample at a time."""
    params = config.resolved_estimator(T, sensor.delay, sensor.lag_time_constant)
    packed = initial_packed(params)
    k_hat = np.empty(len(forces))
    for k, (force, position) in enumerate(zip(forces, positions, strict=True)):
        packed, k_hat[k], _ = advance_packed(params, packed, float(force), float(position))
    return k_hat


def test_a_known_receding_surface_is_not_read_as_a_soft_one() -> None:
    """5e4 N/m under a reference that follows a 2 mm, 0.25 Hz surface drifting away at
    1 mm/s (0.02 N noise, 2 ms delay, 5 ms lag): AVIC holds 9 N without losing contact, as
    IC does, and its k̂_e stays within 3x of k_e. The same estimator fed x_c along the same
    run cuts k̂_e below k_e / 10 (the old wiring lost contact at 1.45 s, 41 N peak)."""
    k_e, f_d = 50554.0, 8.991
    environment = _known_surface(
        k_e, f_d, SurfaceMotion(amplitude=0.002, frequency=0.25, velocity=-0.001)
    )
    sensor = SensorParams(noise_std=0.02, delay=0.002, lag_time_constant=0.005)
    impedance = ImpedanceParams(mass=1.0, damping=400.0)
    avic = AdaptiveVariableImpedance(name="AVIC", impedance=impedance)
    runs = [
        BatchRun(controller=c, environment=environment, sensor=sensor, random_seed=8)
        for c in (ConstantImpedance(name="IC", impedance=impedance), avic)
    ]
    columns = simulate_batch(runs, duration=DURATION).columns
    force = columns["contact_force"]
    late = slice(int(2.0 / T), None)
    ic_ss, avic_ss = (np.abs(force[i, late] - f_d).mean() for i in (0, 1))
    assert np.all(force[1, int(0.3 / T) :] > 0.5 * f_d)
    assert avic_ss <= ic_ss + 0.002 * f_d
    assert force[1].max() < 1.5 * f_d

    measured = columns["measured_force"][1]
    commanded = columns["commanded_position"][1]
    press = commanded - columns["surface_position"][1]  # x_c - x_r, δx_e = 0
    settled = slice(int(0.3 / T), None)
    on_press = _replay(avic, sensor, measured, press)[settled]
    on_command = _replay(avic, sensor, measured, commanded)[settled]
    assert k_e / 3 < on_press.min() and on_press.max() < 3 * k_e
    assert on_command.min() < k_e / 10


@pytest.mark.parametrize(
    "tracks, source", [(True, "position_error"), (False, "commanded_position")]
)
def test_the_estimator_reads_the_press_the_plant_says(tracks: bool, source: str) -> None:
    """MakeForceController connects the estimator's press_position to e_x where the plant's
    reference tracks the surface (the reduced plant) and to x_c elsewhere (the cell)."""
    diagram = MakeForceController(AdaptiveVariableImpedance(), reference_tracks_surface=tracks)
    estimator = diagram.GetSubsystemByName("stiffness_noise_estimator")
    target = (estimator, estimator.GetInputPort("press_position").get_index())
    system, port = diagram.connection_map()[target]
    assert system.get_name() == "impedance_law"
    assert system.get_output_port(port).get_name() == source


def test_known_moving_surfaces_hold_contact_and_the_steady_state_of_ic() -> None:
    """Seeded draws of known moving surfaces (curve 0.5-2 mm at 0.25-1 Hz, drift up to
    1 mm/s; k_e 500-1e5 N/m, b_d 10-1000, f_d 1-50 N, noise up to 0.1 N, delay up to 5 ms,
    lag up to 10 ms): AVIC never loses contact in the last 20 % and its true-force
    steady-state error is within 0.2 % of f_d of IC's in every draw; on x_c 10 of these 40
    missed. (``docs/random_draws.py --surface known``, noise up to 0.3 N and k_e from 50 N/m:
    37 of 300 on x_c, 5 now, all under 0.3 N of noise: README.)"""
    rng = np.random.default_rng(20261215)
    scenarios = []
    for seed in range(40):
        impedance = ImpedanceParams(
            mass=1.0, damping=float(rng.choice([10.0, 30.0, 100.0, 400.0, 1000.0]))
        )
        environment = _known_surface(
            float(10 ** rng.uniform(np.log10(500.0), 5.0)),
            float(10 ** rng.uniform(0.0, np.log10(50.0))),
            SurfaceMotion(
                amplitude=float(rng.choice([0.0005, 0.001, 0.002])),
                frequency=float(rng.choice([0.25, 0.5, 1.0])),
                velocity=float(rng.choice([0.0, 0.001, -0.001])),
            ),
        )
        sensor = SensorParams(
            noise_std=float(rng.choice([0.0, 0.02, 0.1])),
            delay=float(rng.choice([0.0, 0.002, 0.005])),
            lag_time_constant=float(rng.choice([0.0, 0.005, 0.01])),
        )
        controllers = [
            ConstantImpedance(name="IC", impedance=impedance),
            AdaptiveVariableImpedance(name="AVIC", impedance=impedance),
        ]
        scenarios.append(
            Scenario(
                environment=environment, sensor=sensor, controllers=controllers, random_seed=seed
            )
        )
    runs = [run for scenario in scenarios for run in runs_from_scenario(scenario)]
    forces = [scenario.environment.desired_force.values[0] for scenario in scenarios]
    force = simulate_batch(runs, duration=DURATION).columns["contact_force"]
    late = slice(int(0.8 * DURATION / T), None)
    failures = []
    for i, f_d in enumerate(forces):
        ic, avic = force[2 * i, late], force[2 * i + 1, late]
        ic_ss, avic_ss = np.abs(ic - f_d).mean(), np.abs(avic - f_d).mean()
        if not (np.all(avic > 0) and avic_ss <= ic_ss + 0.002 * f_d):
            failures.append((i, runs[2 * i + 1].environment.stiffness.values[0], ic_ss, avic_ss))
    assert not failures, failures


def _ic_and_avic(environment, sensor, damping: float, seed: int):
    impedance = ImpedanceParams(mass=1.0, damping=damping)
    runs = [
        BatchRun(controller=c, environment=environment, sensor=sensor, random_seed=seed)
        for c in (
            ConstantImpedance(name="IC", impedance=impedance),
            AdaptiveVariableImpedance(name="AVIC", impedance=impedance),
        )
    ]
    return simulate_batch(runs, duration=DURATION).columns


#: (k_e, f_d, b_d, delay, drift, amplitude, frequency, seed) of two ideal-sensor draws of
#: ``docs/random_draws.py --surface unknown``.
RETURNING = {
    # The iteration-10 trace: 2 mm at 0.25 Hz drifting -1 mm/s.
    "traced": (96210.4, 3.4417, 30.0, 0.0, -0.001, 0.002, 0.25, 0),
    # Seed 0, draw 25: 1 mm at 0.25 Hz drifting -1 mm/s, 2 ms delay.
    "delayed": (73267.955, 4.242355, 400.0, 0.002, -0.001, 0.001, 0.25, 25),
}


@pytest.mark.parametrize("limit", [stiffness_estimator.RETRACTION_RATIO_LIMIT, 0.0])
@pytest.mark.parametrize("name", list(RETURNING))
def test_an_unknown_surface_coming_back_onto_the_pad_is_not_a_soft_one(monkeypatch, name, limit):
    """Iteration 10 (README): a stiff surface that the controller does not know retracts and
    comes back. On the traced draw (b_d 30 on 9.6e4 N/m) the retracting pad kept f_d while the
    surface came back at its speed: 1.4 mm for 0.05 N, an increment that set k̂_e to 92 N/m,
    and the nearly undamped pad hit the returning surface at 434 N. With the retraction rule
    AVIC's peak stays below IC's and it keeps contact after the first press. Since iteration
    12 (an identified entry waits out the chatter backoff) that draw no longer reaches the
    retraction at all: its peak is 5.6 N with the rule off too. The delayed draw (b_d 400 on
    7.3e4 N/m) shows what the rule still prevents: 320 N without it, against IC's 5.3 N."""
    monkeypatch.setattr(stiffness_estimator, "RETRACTION_RATIO_LIMIT", limit)
    stiffness, force, damping, delay, drift, amplitude, frequency, seed = RETURNING[name]
    environment = ReducedEnvironment(
        stiffness=Schedule(times=[0.0], values=[stiffness]),
        desired_force=Schedule(times=[0.0], values=[force]),
        surface=SurfaceMotion(amplitude=amplitude, frequency=frequency, velocity=drift),
        reference_follows_surface=False,
    )
    force = _ic_and_avic(environment, SensorParams(delay=delay), damping, seed)["contact_force"]
    if limit or name == "traced":
        assert force[1].max() < force[0].max()
        assert force[1, int(0.3 / T) :].min() > 0.0
    else:
        assert force[1].max() > 20 * force[0].max()


@pytest.mark.parametrize("wait", [True, False])
def test_a_stiffness_step_behind_a_lag_is_not_read_as_k_max(monkeypatch, wait):
    """Iteration 10 (README): a 10x stiffness step (226 -> 2262 N/m) with f_d 9.4 -> 28.2 N
    at 2 s, behind a 10 ms lag, b_d 30 (a draw of ``docs/random_draws.py``). The jump rule
    saw the first three samples of the lagged step; its remainder over a tiny Δx read as
    k_max. The increments now wait after a jump as the level fit does: k̂_e stays within
    2x of k_e and the steady state is IC's; without the wait k̂_e reaches k_max and the
    force is still 35 % above f_d after 2 s (the pad damped for 1e5 N/m)."""
    monkeypatch.setattr(stiffness_estimator, "INCREMENT_JUMP_WAIT", wait)
    environment = ReducedEnvironment(
        stiffness=Schedule(times=[0.0, 2.0], values=[226.2, 2262.0]),
        desired_force=Schedule(times=[0.0, 2.0], values=[9.4017, 28.205]),
    )
    sensor = SensorParams(lag_time_constant=0.01)
    columns = _ic_and_avic(environment, sensor, 30.0, 0)
    force = columns["contact_force"]
    late = slice(int(3.6 / T), None)
    ic_ss, avic_ss = (np.abs(force[i, late] - 28.205).mean() for i in (0, 1))
    avic = AdaptiveVariableImpedance(impedance=ImpedanceParams(mass=1.0, damping=30.0))
    press = columns["commanded_position"][1] - columns["surface_position"][1]
    k_hat = _replay(avic, sensor, columns["measured_force"][1], press)[int(2.0 / T) :]
    if wait:
        assert k_hat.max() < 2 * 2262.0
        assert avic_ss <= ic_ss + 0.002 * 28.205
    else:
        assert k_hat.max() == pytest.approx(1e5)
        assert avic_ss > 0.2 * 28.205
