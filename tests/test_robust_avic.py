"""The robust (scheduled) AVIC on the Drake diagram: each part of the design, issue 11.

Every test here can fail on the paper's law: the paper law is run beside it where the claim
is "robust holds where the paper does not".
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import Simulator

import avic_drake.control.stiffness_estimator as stiffness_estimator
from avic_drake.batch import simulate_batch
from avic_drake.batch_inputs import BatchRun
from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
from avic_drake.control.errors import ControllerConfigError
from avic_drake.control.impedance import ImpedanceParams
from avic_drake.control.pi import PiParams
from avic_drake.control.sampled_stability import SampledStabilityError, check_controller
from avic_drake.control.switching import SwitchParams
from avic_drake.plants.reduced import MakeReducedSimulation, ReducedEnvironment
from avic_drake.scenario import Scenario
from avic_drake.schedule import Schedule
from avic_drake.simulation import simulate_controller
from avic_drake.systems.sensor import SensorParams

PAPER_SWITCH = SwitchParams(threshold=0.8, hysteresis=0.0, min_dwell=0)


def _paper(damping: float) -> AdaptiveVariableImpedance:
    return AdaptiveVariableImpedance(
        name="paper",
        schedule=False,
        impedance=ImpedanceParams(mass=1.0, damping=damping),
        pi=PiParams(kp=20.0, ki=2.0),
        switch=PAPER_SWITCH,
    )


def _robust(damping: float) -> AdaptiveVariableImpedance:
    return AdaptiveVariableImpedance(name="robust", impedance=ImpedanceParams(damping=damping))


def _switches(mode: np.ndarray) -> int:
    return int(np.sum(np.diff(mode) != 0))


def test_estimator_on_the_diagram_finds_stiffness_and_noise() -> None:
    """The StiffnessNoiseEstimator inside the controller diagram: k̂_e from 1e5 to the true
    2000 N/m within 10 %, σ̂ to the sensor's 0.1 N within 15 %, after 1 s."""
    environment = ReducedEnvironment(stiffness=Schedule.constant(2000.0))
    sensor = SensorParams(noise_std=0.1, delay=0.002)
    handle = MakeReducedSimulation(environment=environment, sensor=sensor, controller=_robust(400))
    simulator = Simulator(handle.diagram)
    context = simulator.get_mutable_context()
    handle.diagram.SetRandomContext(context, RandomGenerator(3))
    handle.SetInitialConditions(context, environment)
    simulator.Initialize()
    controller = handle.diagram.GetSubsystemByName("force_controller")
    estimator = controller.GetSubsystemByName("stiffness_noise_estimator")
    sub = estimator.GetMyContextFromRoot(context)
    assert estimator.GetOutputPort("stiffness_estimate").Eval(sub)[0] == 1e5
    assert estimator.params.latency == 2  # the sensor's 2 ms delay at 1 kHz
    simulator.AdvanceTo(1.0)
    k_hat = estimator.GetOutputPort("stiffness_estimate").Eval(sub)[0]
    sigma = estimator.GetOutputPort("noise_std_estimate").Eval(sub)[0]
    assert k_hat == pytest.approx(2000.0, rel=0.1)
    assert sigma == pytest.approx(0.1, rel=0.15)


def test_low_damping_plane_case_settles_where_the_paper_gains_limit_cycle() -> None:
    """Issue 11: m_d 1, b_d 10, f_d 5 N, k_e 800 -> 950 -> 1100 N/m at 1 kHz, 10 s. The
    paper's gains chatter (> 100 mode switches, late peak-to-peak > 1 N); the robust
    default switches <= 10 times and settles (late |e| < 1 mN)."""
    scenario = Scenario(
        duration=10.0,
        environment=ReducedEnvironment(
            stiffness=Schedule(times=[0.0, 10 / 3, 20 / 3], values=[800.0, 950.0, 1100.0])
        ),
        controllers=[_robust(10.0)],
    )
    late = slice(8000, None)
    robust = simulate_controller(scenario, _robust(10.0)).columns
    assert _switches(robust["mode"]) <= 10
    assert np.abs(robust["contact_force"][late] - 5.0).max() < 1e-3
    paper = simulate_controller(scenario, _paper(10.0)).columns
    assert _switches(paper["mode"]) > 100
    assert np.ptp(paper["contact_force"][late]) > 1.0


def test_dwell_and_noise_hysteresis_stop_chatter_on_the_diagram() -> None:
    """0.2 N noise and 5 ms delay on 500 N/m: the paper's switch (ε = 0.8 N, h = 0, no
    dwell) changes mode > 5 times in 10 s; the robust one (ε, h from σ̂, 50-sample dwell)
    at most twice. With the dwell alone (paper ε, h), the count is bounded by 10 s / 50 ms."""
    scenario = Scenario(
        duration=10.0,
        sensor=SensorParams(noise_std=0.2, delay=0.005),
        controllers=[_robust(400.0)],
        random_seed=1,
    )
    paper = _switches(simulate_controller(scenario, _paper(400.0)).columns["mode"])
    robust = _switches(simulate_controller(scenario, _robust(400.0)).columns["mode"])
    assert paper > 5
    assert robust <= 2


def test_scheduled_pi_is_stable_where_the_paper_gains_are_not() -> None:
    """Sampled check over the unknown range 50..1e5 N/m at 1 kHz: the paper's k_p = 20,
    k_i = 2 fail (above ~4.1e4 N/m), and so does its PI at b_d = 10; the scheduled design
    passes at b_d 10, 400 and 1000, ideal sensor and 5 ms delay + 3 ms lag."""
    with pytest.raises(SampledStabilityError, match="PI mode unstable"):
        check_controller(_paper(400.0), stiffness_range=(50.0, 1e5))
    with pytest.raises(SampledStabilityError, match="PI mode"):
        check_controller(_paper(10.0), stiffnesses=[950.0, 1100.0])
    for damping in (10.0, 400.0, 1000.0):
        for sensor in (SensorParams(), SensorParams(delay=0.005, lag_time_constant=0.003)):
            margins = check_controller(_robust(damping), sensor=sensor, stiffness_range=(50, 1e5))
            modes = {m.mode for m in margins}
            assert modes == {
                "PI",
                "PI fast",
                "PI decay",
                "PI bounded fast",
                "PI bounded decay",
                "fuzzy",
                "PI start",
                "fuzzy start",
            }


def test_scheduled_start_case_is_stable_but_exempt_from_the_decay_floor() -> None:
    """With the PI integral on (``robust.integral_ratio`` 5), the start k̂_e = k_max on a
    soft surface is slow (decay < 0.05 1/s) but stable; a steady case (k̂_e = k_e) must meet
    the floor."""
    config = _robust(400.0)
    config = dataclasses.replace(
        config, robust=dataclasses.replace(config.robust, integral_ratio=5.0)
    )
    margins = check_controller(config, stiffnesses=[50.0])
    start = [m for m in margins if m.mode == "PI start"][0]
    steady = [m for m in margins if m.mode == "PI"][0]
    assert start.transient and start.stable and start.decay_rate < 0.05
    assert steady.decay_rate > 1.0 and not steady.transient


def _late_error(noise: float, lag: float, seed: int, config, stiffness: float = 500.0) -> float:
    """Mean |f - f_d| of the TRUE force over the last 0.8 s of 4 s (f_d 5 N)."""
    scenario = Scenario(
        duration=4.0,
        environment=ReducedEnvironment(stiffness=Schedule.constant(stiffness)),
        sensor=SensorParams(noise_std=noise, lag_time_constant=lag),
        controllers=[config],
        random_seed=seed,
    )
    force = simulate_controller(scenario, config).columns["contact_force"]
    return float(np.mean(np.abs(force[3200:] - 5.0)))


def test_noise_on_a_stiff_surface_keeps_true_force_error_near_ic() -> None:
    """k_e 5000 N/m, 0.1 N noise: the paper's PI passes the noise to the pad (true-force
    ss error > 3x IC's); the scheduled PI keeps it within 0.2 % f_d of IC's."""
    ic = _late_error(0.1, 0.0, 1, ConstantImpedance(), stiffness=5000.0)
    assert _late_error(0.1, 0.0, 1, _paper(400.0), stiffness=5000.0) > 3 * ic
    assert _late_error(0.1, 0.0, 1, _robust(400.0), stiffness=5000.0) <= ic + 0.002 * 5.0


def test_scheduled_config_fields_are_validated() -> None:
    bad = dataclasses.replace(_robust(400.0), schedule="yes")
    with pytest.raises(ControllerConfigError, match=r"robust\.schedule"):
        bad.validate()
    bad = _robust(400.0)
    bad.robust.delay_limit = 0.0
    with pytest.raises(ControllerConfigError, match=r"robust\.robust\.delay_limit"):
        bad.validate()
    bad = _robust(400.0)
    bad.estimator.stiffness_range = [10.0]
    with pytest.raises(ControllerConfigError, match=r"estimator\.stiffness_range"):
        bad.validate()
    with pytest.raises(ControllerConfigError, match=r"switch\.min_dwell"):
        dataclasses.replace(_robust(400.0), switch=SwitchParams(min_dwell=-1)).validate()


def test_noise_capped_pi_leaves_no_tail_above_ic() -> None:
    """b_d 400, σ 0.3 N, k̂_e not identified: the noise caps the PI crossover near IC's own
    k_e / b_d. With the integral on (``integral_ratio`` 5) and its zero at ω_c / 5 there
    (before iteration 3) the loop left a slow overshooting tail, true-force ss error up to
    2x IC's at 4 s; with ω_c / 20 (``noise_integral_ratio``) it is within 0.2 % f_d of IC's
    on every seed, and so is the default without the integral (iteration 8). (Since
    iteration 6's entry band ε - h, ω_c / 5 misses the bar on 2 of the 3 seeds, not 3:
    measured 0.080, 0.089, 0.040 N against 0.073, 0.067, 0.061.)"""
    default = _robust(400.0)
    # The regime where the noise cap holds from the first PI entry: k̂_e never identified
    # (iteration 4 identifies this press, tests/test_identified_pi.py).
    default = dataclasses.replace(
        default,
        estimator=dataclasses.replace(default.estimator, identified_tolerance=0.0, level_window=0),
    )
    robust = dataclasses.replace(
        default, robust=dataclasses.replace(default.robust, integral_ratio=5.0)
    )
    before = dataclasses.replace(
        robust, robust=dataclasses.replace(robust.robust, noise_integral_ratio=5.0)
    )
    missed = 0
    for seed in (1, 2, 3):
        bar = _late_error(0.3, 0.0, seed, ConstantImpedance()) + 0.002 * 5.0
        assert _late_error(0.3, 0.0, seed, robust) <= bar, seed
        assert _late_error(0.3, 0.0, seed, default) <= bar, seed
        missed += _late_error(0.3, 0.0, seed, before) > bar
    assert missed >= 2


def test_no_integral_before_identification(monkeypatch) -> None:
    """Iteration 8's default ``integral_ratio`` 0. A random draw: b_d 1000, a 10x step down
    7.8e4 -> 7.8e3 N/m at 2 s, f_d 1.06 N, 0.3 N noise behind a 10 ms lag (never
    identified). With the integral (ratio 5) the stale k̂_e puts the true crossover near its
    zero: it winds up, the force overshoots to 1.78 N and the true-force steady-state error
    of the worst segment (summary.py: mean |f - f_d| over each segment's last 20 %) is
    0.354 N against IC's 0.044; without it 0.030 N, within 0.2 % f_d of IC's. (In the last
    segment alone IC's is 0.011: AVIC's loop on the stale k̂_e is still the slower there.)
    Measured without iteration 9's retry of an expired level fit, which identifies this
    draw in time; with it, another draw (b_d 400, 3599 N/m, f_d 2.44 -> 0.73 N at 2 s,
    0.3 N noise) still misses the bar with the integral (0.035 N, IC 0.019) and meets it
    without."""
    monkeypatch.setattr(stiffness_estimator, "LEVEL_RETRY", False)
    stiffness = Schedule(times=[0.0, 2.0], values=[78365.2261, 7836.5226])
    environment = ReducedEnvironment(stiffness=stiffness, desired_force=Schedule.constant(1.0592))
    sensor = SensorParams(noise_std=0.3, lag_time_constant=0.01)
    force, (ic, without, wound) = _integral_runs(environment, sensor, 1000.0, seed=18)
    assert without <= ic + 0.002 * 1.0592
    assert wound > 5.0 * ic
    assert force[2, 2000:].max() > 1.5 * 1.0592 > force[1, 2000:].max()

    monkeypatch.setattr(stiffness_estimator, "LEVEL_RETRY", True)
    desired = Schedule(times=[0.0, 2.0], values=[2.4447129845086053, 0.7334138953525816])
    environment = ReducedEnvironment(
        stiffness=Schedule.constant(3598.9045700417582), desired_force=desired
    )
    _, (ic, without, wound) = _integral_runs(environment, SensorParams(noise_std=0.3), 400.0, 68)
    assert without <= ic + 0.002 * 2.4447 < wound


def _integral_runs(environment, sensor, damping: float, seed: int):
    """IC, AVIC and AVIC with the integral (ratio 5) on one draw: the contact force and each
    run's worst-segment steady-state error (mean |f - f_d| over 1.6-2 s and 3.6-4 s)."""
    impedance = ImpedanceParams(mass=1.0, damping=damping)
    default = AdaptiveVariableImpedance(name="AVIC", impedance=impedance)
    integral = dataclasses.replace(
        default, robust=dataclasses.replace(default.robust, integral_ratio=5.0)
    )
    runs = [
        BatchRun(controller=c, environment=environment, sensor=sensor, random_seed=seed)
        for c in (ConstantImpedance(name="IC", impedance=impedance), default, integral)
    ]
    columns = simulate_batch(runs, duration=4.0).columns
    force, f_d = columns["contact_force"], columns["desired_force"]
    segments = (slice(1600, 2000), slice(3600, 4001))
    errors = [
        max(float(np.mean(np.abs(force[i, s] - f_d[i, s]))) for s in segments) for i in range(3)
    ]
    return force, errors


@pytest.mark.parametrize("seed", [1, 2])
def test_noise_behind_a_slow_sensor_keeps_ss_error_near_ic(seed: int) -> None:
    """σ 0.1 N behind a 10 ms lag (the matrix's lag_10ms_noise_0.1): within 0.2 % f_d of IC."""
    ic = _late_error(0.1, 0.01, seed, ConstantImpedance())
    assert _late_error(0.1, 0.01, seed, _robust(400.0)) <= ic + 0.002 * 5.0
