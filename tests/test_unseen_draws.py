"""Iteration 6 of the robust defaults (docs/robust_avic.md): random unseen draws that broke
iteration 5, each pinned with the mechanism that fixed it.

The draws come from the random sweep of docs/robust_avic.md (b_d, k_e with a 10x step at
2 s, f_d with a step at 2 s, noise, delay, lag; 4 s on the batch engine). A draw is bad if
AVIC switches more than 10 times, is not bounded, or its true-force steady-state error (the
mean |f - f_d| over the last 20 % of each 2 s segment) is above IC's + 0.2 % of f_d. Each
closed-loop draw below was bad on iteration 5's code (measured: the value in its comment).
"""

import dataclasses

import numpy as np
import pytest

import avic_drake.control.stiffness_estimator as stiffness_estimator
import avic_drake.control.switching as switching
from avic_drake.batch import simulate_batch
from avic_drake.batch_inputs import BatchRun
from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
from avic_drake.control.gain_schedule import (
    RobustDefaults,
    identified_pi,
    scheduled_pi_damping,
    switch_band,
    switch_thresholds,
)
from avic_drake.control.impedance import ImpedanceParams
from avic_drake.control.stiffness_estimator import (
    StiffnessEstimatorParams,
    StiffnessEstimatorState,
    estimator_step,
)
from avic_drake.control.switching import Mode, backoff_dwell, chatter_exits
from avic_drake.plants.reduced import ReducedEnvironment
from avic_drake.schedule import Schedule
from avic_drake.systems.sensor import SensorParams

RULES = RobustDefaults()
T = 1e-3

#: (b_d, k_e before and after 2 s, f_d before and after 2 s, noise [N], delay [s], lag [s],
#: seed): one draw per iteration-6 mechanism.
DRAWS = {
    # PI floor min(1, b_PI / b_d): ss 0.0426 N against IC's 0.0207 (floor 1).
    "floor": (400.0, 4106.473, 4106.473, 2.112, 6.336, 0.3, 0.005, 0.0, 73),
    # Entry band ε - h: 69 switches.
    "switch": (1000.0, 59.9553, 59.9553, 1.2924, 1.2924, 0.3, 0.0, 0.005, 58),
    # Two-sample jump rule: a 10x step up behind a 10 ms lag, 1.68 N peak-to-peak at the end.
    "lagged_jump": (400.0, 7326.66, 73266.6002, 2.2111, 0.6633, 0.3, 0.002, 0.01, 109),
    # The level fit waits after a jump: ss 69.7 N against IC's 3.24 (k̂_e = k_max).
    "jump_wait": (100.0, 86.0446, 860.4462, 15.4678, 15.4678, 0.02, 0.005, 0.005, 15),
    # Chatter backoff: f_d 1.05 N within ~4 σ of the force, 20 switches with a fixed dwell.
    "backoff": (100.0, 85.5396, 85.5396, 1.0497, 1.0497, 0.3, 0.005, 0.01, 78),
    # The level fit runs past its window while its mean force shows contact and the press
    # deepens: a slow noisy press of 113 N/m, ss 4.23 N against IC's 0.012 when it stopped
    # at the window.
    "long_fit": (10.0, 113.1715, 50.0, 4.6379, 1.3914, 0.3, 0.0, 0.01, 13),
}


def _pair(draw, **robust) -> list[BatchRun]:
    """IC and AVIC (defaults, or with the ``robust`` rules overridden) on one draw."""
    bd, k1, k2, fd1, fd2, noise, delay, lag, seed = draw
    env = ReducedEnvironment(
        stiffness=Schedule(times=[0.0, 2.0], values=[k1, k2]),
        desired_force=Schedule(times=[0.0, 2.0], values=[fd1, fd2]),
    )
    sensor = SensorParams(noise_std=noise, delay=delay, lag_time_constant=lag)
    impedance = ImpedanceParams(mass=1.0, damping=bd)
    return [
        BatchRun(controller=c, environment=env, sensor=sensor, random_seed=seed)
        for c in (
            ConstantImpedance(name="IC", impedance=impedance),
            AdaptiveVariableImpedance(
                name="AVIC", impedance=impedance, robust=RobustDefaults(**robust)
            ),
        )
    ]


def _run_all(draws: list) -> list[dict]:
    """The columns of each draw's (IC, AVIC) pair, rows 0 and 1; all in one batch call (a
    run's result depends only on its own inputs)."""
    runs = [run for draw in draws for run in _pair(draw)]
    columns = simulate_batch(runs, duration=4.0).columns
    return [
        {
            name: value[2 * i : 2 * i + 2]
            if np.ndim(value) == 2 and len(value) == len(runs)
            else value
            for name, value in columns.items()
        }
        for i in range(len(draws))
    ]


def _run(draw, **robust):
    """IC and AVIC (defaults, or with the ``robust`` rules overridden) on one draw."""
    return simulate_batch(_pair(draw, **robust), duration=4.0).columns


def _verdict(columns) -> dict:
    f, fd, mode = columns["contact_force"], columns["desired_force"], columns["mode"]
    segments = (slice(1600, 2000), slice(3600, 4001))

    def steady(j: int) -> float:
        return max(float(np.abs(f[j, s] - fd[j, s]).mean()) for s in segments)

    late = f[1, 3200:]
    return {
        "switches": int(np.sum(np.diff(mode[1]) != 0)),
        "bounded": bool(np.all(np.isfinite(f[1])) and f[1].max() < 20 * fd[1].max() + 10),
        "steady": steady(1),
        "steady_bar": steady(0) + 0.002 * float(fd[1].max()),
        "peak_to_peak": float(late.max() - late.min()),
    }


@pytest.fixture(scope="module")
def verdicts() -> dict:
    columns = _run_all(list(DRAWS.values()))
    return {name: _verdict(c) for name, c in zip(DRAWS, columns, strict=True)}


@pytest.mark.parametrize("name", ["floor", "lagged_jump", "jump_wait", "long_fit"])
def test_the_draws_that_broke_iteration_5_meet_the_steady_state_bar(verdicts, name) -> None:
    v = verdicts[name]
    assert v["bounded"] and v["switches"] <= 10, v
    assert v["steady"] <= v["steady_bar"], v


def test_a_soft_noisy_surface_no_longer_chatters(verdicts) -> None:
    """60 N/m, f_d 1.29 N, 0.3 N of noise, 5 ms lag, b_d 1000: f_d sits within ~4 σ of the
    force, and a single sample of 1.6 σ entered PI at |e_f| <= ε: 69 switches in 4 s. With
    entry at ε - h: 3 (its steady state is still IC's + 0.03 N: the slow first press of a
    soft surface under noise, docs/robust_avic.md)."""
    v = verdicts["switch"]
    assert v["bounded"] and v["switches"] <= 10, v


def test_the_chatter_backoff_bounds_the_switches_where_f_d_is_within_the_noise(
    verdicts, monkeypatch
) -> None:
    """85 N/m, f_d 1.05 N, 0.3 N of noise, 5 ms delay + 10 ms lag: the error crosses any
    entry band on noise alone. The fixed 50-sample dwell bounded it to 20 switches in 4 s;
    with the dwell before each PI entry x4 after every short PI stint: 6. (The draw's
    steady state is still the slow noisy press of a soft surface, docs/robust_avic.md.)"""
    assert verdicts["backoff"]["switches"] <= 10, verdicts["backoff"]
    monkeypatch.setattr(switching, "CHATTER_BACKOFF", 1.0)
    assert _verdict(_run(DRAWS["backoff"]))["switches"] > 10


def test_backoff_dwell_and_chatter_exits() -> None:
    fuzzy, pi = float(Mode.FUZZY), float(Mode.PI)
    assert backoff_dwell(50.0, fuzzy, 0.0) == 50.0
    assert backoff_dwell(50.0, fuzzy, 2.0) == 50.0 * switching.CHATTER_BACKOFF**2
    assert backoff_dwell(50.0, pi, 3.0) == 50.0  # leaving PI is never held longer
    assert backoff_dwell(0.0, fuzzy, 3.0) == 0.0  # the paper's law (no dwell) stays
    short, long = 60.0, 50.0 * switching.CHATTER_STINT + 1.0
    assert chatter_exits(50.0, pi, fuzzy, short, 1.0) == 2.0
    assert chatter_exits(50.0, pi, fuzzy, long, 3.0) == 0.0
    assert chatter_exits(50.0, pi, fuzzy, short, 4.0) == switching.CHATTER_MAX_EXITS
    assert chatter_exits(50.0, fuzzy, pi, short, 2.0) == 2.0  # entering PI counts nothing
    assert chatter_exits(50.0, pi, pi, short, 2.0) == 2.0
    arrays = chatter_exits(
        np.array([50.0, 50.0]),
        np.array([pi, pi]),
        np.array([fuzzy, fuzzy]),
        np.array([short, long]),
        np.array([0.0, 2.0]),
    )
    np.testing.assert_array_equal(arrays, [1.0, 0.0])


def test_a_lagged_tenfold_step_up_leaves_no_oscillation(verdicts) -> None:
    """Iteration 5 missed the step (its one-sample share is 10 % behind 10 ms of lag) and ran
    the PI gains of 7.3e3 N/m on 7.3e4: 1.68 N peak-to-peak in the last 0.8 s (f_d 0.66 N;
    IC's loop, unstable there, 1.39 N). Measured now: 0.64 N."""
    assert verdicts["lagged_jump"]["peak_to_peak"] < 1.0, verdicts["lagged_jump"]


def test_the_identified_floor_is_ic_bandwidth_where_b_pi_is_below_b_d() -> None:
    """1 + k_p >= min(1, b_PI / b_d): in a noisy steady state where b_PI < b_d the loop
    k̂_e (1 + k_p) / b_PI runs at IC's k̂_e / b_d, not at k̂_e / b_PI (4.3x faster, twice
    IC's true-force noise); where b_PI >= b_d (1e5 N/m) the floor is still 1."""
    common = dict(period=T, desired_force=2.1, noise_std=0.3, fast=False, settled=1e6)
    dead_time = 0.0065  # 1.5 ms + a 5 ms delay
    b_pi, kp, _ = identified_pi(
        RULES, mass=1.0, damping=400.0, stiffness=4323.0, dead_time=dead_time, **common
    )
    assert b_pi < 400.0
    np.testing.assert_allclose(4323.0 * (1.0 + kp) / b_pi, 4323.0 / 400.0, rtol=1e-12)
    b_pi, kp, _ = identified_pi(
        RULES, mass=1.0, damping=400.0, stiffness=1e5, dead_time=0.0015, **common
    )
    assert b_pi >= 400.0
    assert kp == pytest.approx(0.0, abs=1e-12)
    assert float(
        scheduled_pi_damping(RULES, mass=1.0, damping=400.0, stiffness=1e5, dead_time=0.0015)
    ) == pytest.approx(float(b_pi))


def test_switch_thresholds_enter_at_eps_minus_h_and_leave_at_eps_plus_h() -> None:
    for f_d, sigma in ((5.0, 0.0), (1.29, 0.2), (0.5, 0.3), (0.0, 0.1)):
        eps, h = switch_band(RULES, desired_force=f_d, noise_std=sigma)
        entry, hysteresis = switch_thresholds(eps, h)
        assert entry == pytest.approx(eps - h)
        assert entry + hysteresis == pytest.approx(eps + h)
        assert entry > 0  # ε > h: the band stays open wherever f_d > 0 or σ̂ > 0


def _steady_state_drift(monkeypatch, motion: float, level_window: float = 0.0) -> np.ndarray:
    """k̂_e / k_e after 2.3 s of a noisy steady state (0.3 N, 2.56e4 N/m, 2 samples of
    latency) held by an IC-like loop whose micro-motion follows the measured error; the
    level fit off by default, so that the increments alone act."""
    monkeypatch.setattr(stiffness_estimator, "EXCITATION_MOTION", motion)
    params = StiffnessEstimatorParams(latency=2, level_window=level_window)
    k, f_d, n = 2.56e4, 2.27, 200
    rng = np.random.default_rng(0)
    state = StiffnessEstimatorState.initial(params, (n,))
    x = np.zeros(n)
    history = [np.zeros(n)] * 3
    for i in range(2500):
        y = k * np.maximum(history[-3], 0.0) + 0.3 * rng.standard_normal(n)
        x = np.full(n, min(i / 200, 1.0) * f_d / k) if i < 200 else x + T * (f_d - y) / 400.0
        history.append(x.copy())
        state = estimator_step(params, state, y, x)
    return state.stiffness / k


def test_noise_crossing_the_gate_in_a_steady_state_does_not_raise_the_estimate(
    monkeypatch,
) -> None:
    """Each increment whose Δy is noise and whose Δx is the loop's micro-motion raised k̂_e
    (Δx Δy > 0 is required). The increments alone (level fit off): median k̂_e / k_e 2.28
    without the motion test, 1.55 with it (k_max |Δx| >= 0.5 gate). With the default
    estimator the level fit's bound holds it at k_e."""
    rule = stiffness_estimator.EXCITATION_MOTION
    assert np.median(_steady_state_drift(monkeypatch, rule)) <= 1.7
    assert np.median(_steady_state_drift(monkeypatch, 0.0)) >= 2.0
    default = _steady_state_drift(monkeypatch, rule, StiffnessEstimatorParams().level_window)
    assert np.median(default) == pytest.approx(1.0, abs=0.1)


def test_the_draws_use_the_robust_defaults() -> None:
    """The draws test the defaults as shipped, not a tuned variant."""
    config = AdaptiveVariableImpedance(name="AVIC", impedance=ImpedanceParams())
    assert config.schedule is True
    assert dataclasses.asdict(config.robust) == dataclasses.asdict(RobustDefaults())


def test_without_the_long_fit_the_slow_noisy_press_misses_the_bar(monkeypatch) -> None:
    """The mechanism the ``long_fit`` draw pins: with the fit stopped at its window
    (LEVEL_WINDOW_LIMIT 1, iteration 5's rule) the same draw misses the steady-state bar."""
    monkeypatch.setattr(stiffness_estimator, "LEVEL_WINDOW_LIMIT", 1.0)
    v = _verdict(_run(DRAWS["long_fit"]))
    assert v["steady"] > v["steady_bar"], v


def test_the_long_fit_stops_when_the_press_stops(monkeypatch) -> None:
    """Run on into a steady state (LEVEL_PRESS_DEPTH 0), the fit after a 10x step down
    behind 5 ms delay + 5 ms lag read the loop's micro-motion as a 24x softer surface
    (k̂_e 157 on 3822 N/m): contact lost, then 2.8 N on f_d 1.7 N, 2.29 N peak-to-peak in
    the last 0.8 s. Stopped when the press stops: 0.08 N (iteration 5: 0.06; IC, unstable
    there: 12.9). Measured with the PI integral of iteration 6 (``integral_ratio`` 5) and
    without iteration 9's retry of an expired fit; without the integral (the default since
    iteration 8) the fit running on cost 0.37 N."""
    draw = (10.0, 38225.6243, 3822.5624, 1.6992, 1.6992, 0.1, 0.005, 0.005, 99)
    assert _verdict(_run(draw))["peak_to_peak"] < 0.3
    assert _verdict(_run(draw, integral_ratio=5.0))["peak_to_peak"] < 0.3
    monkeypatch.setattr(stiffness_estimator, "LEVEL_PRESS_DEPTH", 0.0)
    monkeypatch.setattr(stiffness_estimator, "LEVEL_RETRY", False)  # iteration 6's estimator
    assert _verdict(_run(draw, integral_ratio=5.0))["peak_to_peak"] > 1.0


def _contact_after_free_space(monkeypatch, off: bool) -> float:
    """Open loop: 0.3 s of free space at 5 mm/s under 0.3 N of noise, then 0.2 s pressing a
    2e4 N/m surface; the fraction of 200 runs whose k̂_e falls below 0.8 k_e in contact."""
    if off:
        monkeypatch.setattr(stiffness_estimator, "LEVEL_INTERCEPT_USE", 1e9)
        monkeypatch.setattr(stiffness_estimator, "LEVEL_INTERCEPT_RESTART", 1e9)
    params = StiffnessEstimatorParams()
    rng = np.random.default_rng(1)
    n, k, v = 200, 2e4, 5e-3
    state = StiffnessEstimatorState.initial(params, (n,))
    worst = np.full(n, np.inf)
    for i in range(500):
        x = v * (i * T - 0.3)
        y = k * max(x, 0.0) + 0.3 * rng.standard_normal(n)
        state = estimator_step(params, state, y, np.full(n, x))
        if x > 0:
            worst = np.minimum(worst, state.stiffness / k)
    return float(np.mean(worst < 0.8))


def test_a_fit_that_began_in_free_space_is_not_trusted(monkeypatch) -> None:
    """A level fit started on free-space noise that then meets the surface sees a hinge: its
    slope is far below k_e while it looks significant, and its bound (or the bounded mode)
    took k̂_e below k_e. The intercept test (c̃ >= -1.5 SE to count, restart below -3 SE)
    cuts that: measured 0.22 of the runs below 0.8 k_e, against 0.64 without it (the rest
    is the increments' first update across the contact, which the RLS then corrects)."""
    assert _contact_after_free_space(monkeypatch, off=False) <= 0.3
    assert _contact_after_free_space(monkeypatch, off=True) >= 0.5
