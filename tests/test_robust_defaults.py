"""Robust AVIC defaults (issue 11 part 2): relative rules and the online estimators."""

import dataclasses
import itertools

import numpy as np
import pytest

from avic_drake.control.dwell_switch import FUZZY, switch_step
from avic_drake.control.errors import ControllerConfigError
from avic_drake.control.gain_schedule import (
    RobustDefaults,
    damping_ceiling,
    damping_floor,
    effective_damping,
    fuzzy_ranges,
    loop_dead_time,
    nominal_damping,
    pi_damping,
    pi_gains,
    switch_band,
)
from avic_drake.control.impedance import ImpedanceParams
from avic_drake.control.pi import PiParams
from avic_drake.control.sampled_loop import closed_loop_matrix, impedance_controller, pi_controller
from avic_drake.control.sampled_stability import MIN_DECAY_RATE
from avic_drake.control.stiffness_estimator import (
    StiffnessEstimatorParams,
    StiffnessEstimatorState,
    estimator_step,
)
from avic_drake.systems.sensor import SensorParams

RULES = RobustDefaults()
T = 1e-3


def _decay(a: np.ndarray) -> float:
    return -np.log(np.abs(np.linalg.eigvals(a)).max()) / T


@pytest.mark.parametrize("rho", [0.5, 1.0, 2.0])
def test_scheduled_pi_loop_holds_over_the_unknown_range(rho) -> None:
    """b_d 10..1000, k_e 50..1e5, delay 0..5 ms, lag 0/3 ms, k̂_e = k_e / rho: every
    sampled PI loop decays >= 1 1/s (20x the check's floor) - the paper's fixed gains
    fail from 5.3e4 N/m (b_d = 400) and from 945 N/m (b_d = 10)."""
    worst = np.inf
    for bd, ke, delay, lag in itertools.product(
        [10.0, 100.0, 400.0, 1000.0], np.geomspace(50, 1e5, 9), [0.0, 5e-3], [0.0, 3e-3]
    ):
        td = loop_dead_time(T, delay, lag)
        khat = ke / rho
        b = float(effective_damping(RULES, damping=bd, stiffness=khat, dead_time=td))
        kp, ki = pi_gains(RULES, mass=1.0, damping=b, stiffness=khat, dead_time=td, period=T)
        assert kp > -1 and b * (1 + kp) > ki  # Routh R3, R4
        loop = pi_controller(
            ImpedanceParams(mass=1.0, damping=b), PiParams(kp=float(kp), ki=float(ki)), T
        )
        sensor = SensorParams(delay=delay, lag_time_constant=lag)
        worst = min(worst, _decay(closed_loop_matrix(loop, stiffness=ke, period=T, sensor=sensor)))
    assert worst > 1.0
    # The paper's fixed gains on the same range fail (control: the test can fail).
    paper = pi_controller(ImpedanceParams(), PiParams(kp=20.0, ki=2.0), T)
    assert _decay(closed_loop_matrix(paper, stiffness=1e5, period=T)) < 0


def test_fuzzy_frozen_damping_interval_holds_with_the_estimate() -> None:
    """[floor, ceiling] from k̂_e = k_e: every frozen IC loop is at or above the floor
    (b_d = 1000 on 50 N/m is IC's own k_e / b_d = 0.05 1/s, the limit)."""
    for bd, ke, delay in itertools.product(
        [10.0, 100.0, 400.0, 1000.0], np.geomspace(50, 1e5, 9), [0.0, 5e-3]
    ):
        td = loop_dead_time(T, delay)
        b_eff = float(effective_damping(RULES, damping=bd, stiffness=ke, dead_time=td))
        low = float(damping_floor(RULES, damping=b_eff, stiffness=ke, dead_time=td))
        high = max(
            min(
                b_eff * (1 + RULES.output_fraction),
                float(damping_ceiling(RULES, damping=b_eff, stiffness=ke)),
            ),
            low,
        )
        sensor = SensorParams(delay=delay)
        for b in np.linspace(low, high, 6):
            a = closed_loop_matrix(
                impedance_controller(1.0, b, T), stiffness=ke, period=T, sensor=sensor
            )
            assert _decay(a) >= MIN_DECAY_RATE * (1 - 1e-6), (bd, ke, delay, b)
    # Without the k̂_e floor, the paper's floor (10 N s/m) fails on 1e5 N/m.
    a = closed_loop_matrix(impedance_controller(1.0, 20.0, T), stiffness=1e5, period=T)
    assert _decay(a) < 0


def test_relative_rules_reproduce_the_paper_point_and_scale() -> None:
    x_e, x_ec, y_b = fuzzy_ranges(RULES, desired_force=5.0, damping=400.0)
    assert (x_e, x_ec, y_b) == pytest.approx((2.0, 2000.0, 380.0))
    eps, h = switch_band(RULES, desired_force=5.0, noise_std=0.0)
    assert eps == pytest.approx(0.8) and h == pytest.approx(0.1)
    assert damping_floor(RULES, damping=400.0, stiffness=1.0, dead_time=1.5e-3) == 10.0
    # Scale with f_d and b_d; noise widens the band.
    assert fuzzy_ranges(RULES, desired_force=50.0, damping=10.0) == pytest.approx(
        (20.0, 20000.0, 9.5)
    )
    eps, h = switch_band(RULES, desired_force=1.0, noise_std=0.3)
    assert eps == pytest.approx(1.2) and h == pytest.approx(0.9)
    # Noise makes the PI loop slower, never slower than IC's own k_e / b_d.
    quiet = pi_gains(
        RULES,
        mass=1.0,
        damping=400.0,
        stiffness=5000.0,
        dead_time=1.5e-3,
        period=T,
        desired_force=5.0,
    )
    noisy = pi_gains(
        RULES,
        mass=1.0,
        damping=400.0,
        stiffness=5000.0,
        dead_time=1.5e-3,
        period=T,
        desired_force=5.0,
        noise_std=0.1,
    )
    assert noisy[0] < quiet[0] and noisy[0] == pytest.approx(0.0)
    # A light impedance on a stiff surface is raised; otherwise b_d is kept.
    assert effective_damping(RULES, damping=10.0, stiffness=1e5, dead_time=1.5e-3) == pytest.approx(
        np.sqrt(1e5)
    )
    assert effective_damping(RULES, damping=400.0, stiffness=500.0, dead_time=1.5e-3) == 400.0


def test_validate_names_the_field() -> None:
    with pytest.raises(ControllerConfigError, match="robust.delay_limit"):
        RobustDefaults(delay_limit=0.0).validate()
    with pytest.raises(ControllerConfigError, match="robust.integral_ratio"):
        RobustDefaults(integral_ratio=1.0).validate()
    with pytest.raises(ControllerConfigError, match="robust.noise_integral_ratio"):
        RobustDefaults(noise_integral_ratio=0.5).validate()
    with pytest.raises(ControllerConfigError, match="est.forgetting"):
        StiffnessEstimatorParams(forgetting=1.5).validate("est")
    with pytest.raises(ControllerConfigError, match="est.stiffness_range"):
        StiffnessEstimatorParams(stiffness_range=(100.0, 10.0)).validate("est")
    with pytest.raises(ControllerConfigError, match="est.latency"):
        StiffnessEstimatorParams(latency=-1).validate("est")
    RobustDefaults().validate()
    StiffnessEstimatorParams().validate()


def _spring_run(stiffness, offset, noise, steps=3000, seed=0, params=None):
    """Excited commanded positions through a spring of unknown surface position."""
    params = params or StiffnessEstimatorParams()
    rng = np.random.default_rng(seed)
    k = np.asarray(stiffness, float)
    t = np.arange(steps) * T
    x = offset + (2.0 / k)[:, None] * (1.2 + 0.5 * np.sin(2 * np.pi * 3 * t))[None, :]
    state = StiffnessEstimatorState.initial(params, k.shape, position=x[:, 0])
    for i in range(steps):
        # latency 0: the force measured at t_i is that of the command held at t_i.
        f = k * np.maximum(x[:, i] - offset, 0.0) + noise * rng.standard_normal(k.size)
        state = estimator_step(params, state, f, x[:, i])
    return state


def test_estimator_starts_at_the_stiff_end_of_the_declared_range() -> None:
    params = StiffnessEstimatorParams(stiffness_range=(50.0, 2e4))
    assert StiffnessEstimatorState.initial(params, (3,)).stiffness.tolist() == [2e4] * 3


def test_estimator_finds_the_stiffness_whatever_the_surface_offset() -> None:
    k = np.array([50.0, 500.0, 5000.0, 1e5])
    for offset in (-0.01, 0.0, 0.01):
        state = _spring_run(k, offset, 0.0)
        np.testing.assert_allclose(state.stiffness, k, rtol=1e-6)
        assert np.all(state.noise_std(StiffnessEstimatorParams()) < 1e-3)  # smooth force


def test_estimator_under_noise_and_noise_std() -> None:
    """0.1 N noise: k̂_e within 20 %, σ̂ within 15 % (the start is k_max = 1e5)."""
    k = np.array([500.0, 5000.0])
    state = _spring_run(k, 0.0, 0.1, seed=3)
    np.testing.assert_allclose(state.stiffness, k, rtol=0.2)
    np.testing.assert_allclose(state.noise_std(StiffnessEstimatorParams()), 0.1, rtol=0.15)


def test_estimator_holds_without_excitation() -> None:
    """A still command under 0.3 N noise for 4 s: the gate keeps k̂_e within 10 %;
    ungated (excitation 0, no relative floor) the same data drag it far off (phase 1)."""
    k = np.array([500.0, 5000.0])
    rng = np.random.default_rng(5)
    results = []
    for gate in (
        StiffnessEstimatorParams(),
        StiffnessEstimatorParams(excitation=0.0, relative_excitation=0.0),
    ):
        state = _spring_run(k, 0.0, 0.0, steps=500, params=gate)
        x = 5.0 / k  # hold at 5 N, the command dithered by noise-driven motion
        for _ in range(4000):
            xi = x + 1e-3 / k * rng.standard_normal(k.size)
            state = estimator_step(gate, state, k * x + 0.3 * rng.standard_normal(k.size), xi)
        results.append(state.stiffness)
    np.testing.assert_allclose(results[0], k, rtol=0.1)  # measured: within 6 %
    assert np.all(np.abs(results[1] / k - 1) > 0.5)


@pytest.mark.parametrize("noise", [0.0, 0.1])
def test_estimator_follows_a_stiffness_jump_at_fixed_penetration(noise) -> None:
    """k_e 500 -> 5000 N/m with x fixed: the force ratio gives k̂_e within 10 % in one
    sample (the RLS alone would wait for motion)."""
    params = StiffnessEstimatorParams()
    k = np.array([500.0])
    state = _spring_run(k, 0.0, 0.0, steps=500)
    rng = np.random.default_rng(2)
    x = 5.0 / 500.0
    for i in range(20):
        ke = 500.0 if i < 10 else 5000.0
        state = estimator_step(params, state, ke * x + noise * rng.standard_normal(1), [x])
        if i == 10:
            np.testing.assert_allclose(state.stiffness, [5000.0], rtol=0.1)
    assert state.jumps[0] == 1


def test_dwell_switch_bounds_chatter() -> None:
    """|e_f| alternating across ε every sample: plain Eq. 21 switches every sample; the
    hysteresis alone absorbs a small dither; the dwell bounds a large one to 1 per dwell."""
    mag = np.where(np.arange(1000) % 2 == 0, 0.5, 1.5)  # ε = 1
    counts = []
    for h, dwell in ((0.0, 0), (1.0, 0), (0.0, 50)):
        mode, held, switches = np.array(FUZZY), np.array(0), 0
        for value in mag:
            new, held = switch_step(mode, held, value, 1.0, h, dwell)
            switches += int(new != mode)
            mode = new
        counts.append(switches)
    assert counts[0] == 1000 and counts[1] == 1 and 1 <= counts[2] <= 1000 // 50


def test_nominal_damping_gives_every_surface_the_same_bandwidth() -> None:
    """b_n puts the k_d = 0 force pole k̂_e / b_n at >= min(delay_limit / T_d, ζ-limited
    sqrt(k̂_e / m)/2) on every surface, and the sampled frozen loop at b_n and at the PI
    damping stays stable; with b_d fixed the pole falls to 0.125 1/s (400 on 50 N/m)."""
    td = loop_dead_time(T)
    for bd, ke in itertools.product([10.0, 100.0, 400.0, 1000.0], np.geomspace(50, 1e5, 9)):
        b = float(nominal_damping(RULES, damping=bd, stiffness=ke, dead_time=td))
        rate = _decay(closed_loop_matrix(impedance_controller(1.0, b, T), stiffness=ke, period=T))
        assert rate >= min(0.9 * RULES.delay_limit / td, 0.4 * np.sqrt(ke)), (bd, ke, b, rate)
        bp = float(pi_damping(RULES, nominal=b, dead_time=td))
        kp, ki = pi_gains(RULES, mass=1.0, damping=bp, stiffness=ke, dead_time=td, period=T)
        loop = pi_controller(
            ImpedanceParams(mass=1.0, damping=bp), PiParams(kp=float(kp), ki=float(ki)), T
        )
        assert _decay(closed_loop_matrix(loop, stiffness=ke, period=T)) > 1.0, (bd, ke)
    assert 50.0 / 400.0 < 0.2


def test_estimator_upper_bound_lowers_the_conservative_start_on_a_slow_noisy_press() -> None:
    """A press too slow to cross the 0.3 N noise gate for 300 samples (0.5 N/s):
    with the upper-bound rule k̂_e leaves k_max = 1e5 and stays above the true k_e;
    without it (margin 0) k̂_e is still at k_max."""
    k = np.array([500.0, 1000.0])
    rng = np.random.default_rng(7)
    finals = []
    for margin in (4.0, 0.0):
        # The increment rule alone (the level fit's own bound is off).
        params = StiffnessEstimatorParams(upper_bound_margin=margin, level_window=0)
        x0 = 1.0 / k  # 1 N preload, in contact
        state = StiffnessEstimatorState.initial(params, k.shape, position=x0)
        lowest = np.full(k.shape, np.inf)
        for i in range(300):
            x = x0 + 0.5e-3 * i / k  # force ramps 0.5 N/s
            y = k * x + 0.3 * rng.standard_normal(k.size)
            state = estimator_step(params, state, y, x)
            lowest = np.minimum(lowest, state.stiffness)
        finals.append(state.stiffness)
        if margin > 0:
            assert np.all(lowest >= k)  # never below the true stiffness
    assert np.all(finals[0] < 0.5 * 1e5)  # measured 1.7e4 and 3.5e4
    assert np.all(finals[1] == 1e5)


def test_noise_estimate_ignores_a_stiffness_jump_but_follows_late_noise() -> None:
    """Ideal sensor, k_e 500 -> 5000 N/m at a fixed penetration (a 45 N force step): σ̂
    stays below 0.05 N (the plain EWMA of d2² reads the step as 1.8 N of noise, which
    capped the PI crossover and left a slow tail). Noise of 0.3 N that starts after 500
    clean samples is still found within 10 % in 400 samples."""
    params = StiffnessEstimatorParams()
    x = 5.0 / 500.0

    def noise_after_jump(estimator: StiffnessEstimatorParams) -> float:
        state = _spring_run(np.array([500.0]), 0.0, 0.0, steps=500, params=estimator)
        for i in range(20):
            ke = 500.0 if i < 10 else 5000.0
            state = estimator_step(estimator, state, np.array([ke * x]), np.array([x]))
        return float(state.noise_std(estimator)[0])

    assert noise_after_jump(params) < 0.05
    # relative_excitation 1e3: the cap never binds (the plain EWMA).
    assert noise_after_jump(dataclasses.replace(params, relative_excitation=1e3)) > 0.2

    rng = np.random.default_rng(3)
    state = _spring_run(np.array([500.0]), 0.0, 0.0, steps=500)
    for _ in range(400):
        state = estimator_step(
            params, state, np.array([5.0 + 0.3 * rng.standard_normal()]), np.array([x])
        )
    np.testing.assert_allclose(state.noise_std(params)[0], 0.3, rtol=0.1)
