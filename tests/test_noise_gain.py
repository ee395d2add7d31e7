"""The noise a loop passes to the true force (control/noise_gain.py): the Lyapunov figure
against its impulse response, against the spread of seeded runs of the real loop, and the
note that ``check`` and ``run`` print."""

import dataclasses

import numpy as np
import pytest

from avic_drake import cli
from avic_drake.batch import simulate_batch
from avic_drake.batch_inputs import BatchRun
from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
from avic_drake.control.duan import DuanAdaptiveImpedance
from avic_drake.control.impedance import ImpedanceParams
from avic_drake.control.jung import JungAdaptiveReference
from avic_drake.control.noise_gain import noise_gain, noise_notes, steady_loop
from avic_drake.control.pi import PiParams
from avic_drake.control.sampled_loop import closed_loop_matrix
from avic_drake.control.switching import SwitchParams
from avic_drake.plants.reduced import ReducedEnvironment
from avic_drake.scenario import Scenario
from avic_drake.schedule import Schedule
from avic_drake.simulation import simulate_controller
from avic_drake.systems.sensor import SensorParams

T = 1e-3


def _ic(damping: float) -> ConstantImpedance:
    return ConstantImpedance(name="IC", impedance=ImpedanceParams(mass=1.0, damping=damping))


def _paper_avic(kp: float, ki: float) -> AdaptiveVariableImpedance:
    """The paper's law (schedule off) with a wide ε, so the steady state stays in PI mode."""
    return AdaptiveVariableImpedance(
        name="AVIC",
        schedule=False,
        impedance=ImpedanceParams(mass=1.0, damping=400.0),
        pi=PiParams(kp=kp, ki=ki),
        switch=SwitchParams(threshold=2.0),
    )


CASES = [
    # (controller, k_e [N/m], noise [N], delay [s], lag [s])
    (_ic(400.0), 5000.0, 0.1, 0.0, 0.0),
    (_ic(100.0), 2000.0, 0.3, 0.002, 0.005),
    (_paper_avic(20.0, 2.0), 5000.0, 0.1, 0.0, 0.0),
    (_paper_avic(100.0, 0.0), 500.0, 0.2, 0.0, 0.0),
    (_paper_avic(20.0, 2.0), 2000.0, 0.2, 0.001, 0.002),
]


def _loop(config):
    mode, controller = steady_loop(config, T)
    return controller


@pytest.mark.parametrize("case", CASES[:2] + CASES[3:4], ids=["ic", "ic_lagged", "pi_kp100"])
def test_the_lyapunov_figure_is_the_impulse_response_energy(case) -> None:
    """σ_f² / σ_n² = Σ_k (c A^k b)², summed directly over 20000 samples."""
    config, stiffness, _, delay, lag = case
    sensor = SensorParams(delay=delay, lag_time_constant=lag)
    controller = _loop(config)
    a = closed_loop_matrix(controller, stiffness=stiffness, period=T, sensor=sensor)
    nc = controller.A.shape[0]
    b, c = np.zeros(len(a)), np.zeros(len(a))
    b[:nc], c[:nc] = controller.B, stiffness * controller.C
    energy, v = 0.0, b
    for _ in range(20000):
        energy += float(c @ v) ** 2
        v = a @ v
    gain = noise_gain(controller, stiffness=stiffness, period=T, sensor=sensor)
    assert gain == pytest.approx(np.sqrt(energy), rel=1e-6)


@pytest.mark.parametrize("case", CASES, ids=["ic", "ic_lagged", "pi", "pi_kp100", "pi_lagged"])
def test_the_predicted_spread_is_the_spread_of_seeded_runs(case) -> None:
    """40 seeds of the batch engine (the diagram's twin): the standard deviation across
    seeds of the true contact force, over the last 1.5 s of 3 s, is σ_n x noise_gain
    within 10 % (the runs stay in the steady loop's mode over that window)."""
    config, stiffness, noise, delay, lag = case
    sensor = SensorParams(noise_std=noise, delay=delay, lag_time_constant=lag)
    environment = ReducedEnvironment(
        stiffness=Schedule.constant(stiffness), desired_force=Schedule.constant(5.0)
    )
    runs = [
        BatchRun(controller=config, environment=environment, sensor=sensor, random_seed=seed)
        for seed in range(40)
    ]
    columns = simulate_batch(runs, duration=3.0).columns
    window = slice(1500, 3000)
    force = columns["contact_force"][:, window]
    assert np.ptp(columns["mode"][:, window]) == 0  # one mode throughout
    measured = float(np.sqrt(np.mean(np.var(force, axis=0, ddof=1))))
    predicted = noise * noise_gain(_loop(config), stiffness=stiffness, period=T, sensor=sensor)
    print(f"measured {measured:.5f} N, predicted {predicted:.5f} N")
    assert measured == pytest.approx(predicted, rel=0.06), (measured, predicted)


@pytest.mark.parametrize(
    "config",
    [
        DuanAdaptiveImpedance(impedance=ImpedanceParams(mass=1.0, damping=100.0), sigma=2e-3),
        JungAdaptiveReference(impedance=ImpedanceParams(mass=1.0, damping=100.0), eta=2e-3),
    ],
    ids=["duan", "jung"],
)
def test_the_baselines_spread_on_the_drake_diagram(config) -> None:
    """Duan's and Jung's integral loops on the Drake diagram, 12 seeds on 2000 N/m under
    0.2 N of noise and a 2 ms delay: the spread over the last 2 s of 4 s within 12 %
    (fewer seeds than the batch engine's 40; over 1-2 s the integral's slow mode has not
    reached its spread yet: measured 9 % low there)."""
    sensor = SensorParams(noise_std=0.2, delay=0.002)
    environment = ReducedEnvironment(
        stiffness=Schedule.constant(2000.0), desired_force=Schedule.constant(5.0)
    )
    forces = []
    for seed in range(12):
        scenario = Scenario(
            duration=4.0,
            environment=environment,
            sensor=sensor,
            controllers=[config],
            random_seed=seed,
        )
        forces.append(simulate_controller(scenario, config).columns["contact_force"][2000:4000])
    measured = float(np.sqrt(np.mean(np.var(np.array(forces), axis=0, ddof=1))))
    predicted = 0.2 * noise_gain(_loop(config), stiffness=2000.0, period=T, sensor=sensor)
    print(f"measured {measured:.5f} N, predicted {predicted:.5f} N")
    assert measured == pytest.approx(predicted, rel=0.12), (measured, predicted)


def test_an_unstable_loop_has_no_finite_noise_gain() -> None:
    """IC on 1e6 N/m at 1 kHz is unstable (sampled_stability's example)."""
    assert noise_gain(_loop(_ic(400.0)), stiffness=1e6, period=T) == np.inf


def test_the_note_names_the_mode_the_spread_and_the_band() -> None:
    """k_p = 100 under 0.2 N of noise on 500 N/m: σ_f = 0.052 N, ±3 σ_f = ±0.155 N, wider
    than ±2 % of 5 N; the paper's k_p = 20 under 0.1 N is not (±0.035 N)."""
    sensor = SensorParams(noise_std=0.2)
    (note,) = noise_notes(
        _paper_avic(100.0, 0.0), period=T, sensor=sensor, desired_force=5.0, stiffnesses=[500.0]
    )
    assert note.startswith("AVIC: PI mode passes sensor noise to the true force: σ_f = 0.0518 N")
    assert "on k_e = 500 N/m" in note and "±2 % settling band of f_d = 5 N" in note
    quiet = SensorParams(noise_std=0.1)
    assert (
        noise_notes(
            _paper_avic(20.0, 2.0), period=T, sensor=quiet, desired_force=5.0, stiffnesses=[500.0]
        )
        == []
    )
    # No noise, or a loop whose gains move (the scheduled AVIC): no note.
    assert noise_notes(_ic(10.0), period=T, sensor=SensorParams(), desired_force=5.0) == []
    robust = dataclasses.replace(_paper_avic(100.0, 0.0), schedule=True)
    assert steady_loop(robust, T) is None


def test_check_prints_the_noise_note(capsys) -> None:
    code = cli.main(
        [
            "check",
            "paper_6_1",
            "--set",
            "sensor.noise_std=0.2",
            "--set",
            "controllers[1].pi.kp=100",
            "--set",
            "controllers[1].pi.ki=0",
        ]
    )
    out = capsys.readouterr().out
    assert code == 0, out
    (line,) = [n for n in out.splitlines() if "passes sensor noise" in n]
    assert line.startswith("note: AVIC: PI mode passes sensor noise to the true force")
