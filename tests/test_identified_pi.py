"""Iteration 4 of the robust AVIC: the identified PI mode (``docs/robust_avic.md``).

Once the estimator reports k̂_e identified (by its gated increments or, under noise, by a
level least-squares fit of the first press), the switch holds PI for every |e_f|, with
k_i = 0 and J = 0: 0.7 of the noise-free crossover outside ε, a crossover decaying to the
noise cap inside.
Each part is tested on its pure function, then closed-loop on the batch engine (the same
laws as the diagram, checked against it here too), against the same AVIC with the
identified mode off (``estimator.identified_tolerance: 0``, the iteration-3 behaviour).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import avic_drake.control.stiffness_estimator as stiffness_estimator
from avic_drake.batch import simulate_batch
from avic_drake.batch_inputs import BatchRun
from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
from avic_drake.control.errors import ControllerConfigError
from avic_drake.control.gain_schedule import (
    RobustDefaults,
    crossover_limit,
    identified_pi,
    scheduled_pi,
    settled_samples,
)
from avic_drake.control.impedance import ImpedanceParams
from avic_drake.control.stiffness_estimator import (
    StiffnessEstimatorParams,
    StiffnessEstimatorState,
    estimator_step,
    identified,
)
from avic_drake.control.switching import Mode, backoff_dwell, dwell_step, identified_switch
from avic_drake.plants.reduced import ReducedEnvironment
from avic_drake.scenario import Scenario
from avic_drake.schedule import Schedule
from avic_drake.simulation import simulate_controller
from avic_drake.systems.sensor import SensorParams

T = 1e-3
RULES = RobustDefaults()
GAIN_ARGS = dict(mass=1.0, damping=400.0, dead_time=1.5 * T, period=T, desired_force=5.0)


def _press(stiffness: float, noise: float, steps: int, seed: int = 0):
    """A slow press (1 mm over ``steps`` samples) on a spring at 0; the identified flag."""
    params = StiffnessEstimatorParams()
    rng = np.random.default_rng(seed)
    state = StiffnessEstimatorState.initial(params)
    flags = []
    for i in range(steps):
        x = 1e-3 * (i + 1) / steps
        f = stiffness * x + noise * rng.standard_normal()
        state = estimator_step(params, state, f, x)
        sigma = state.noise_std(params)
        flags.append(
            bool(identified(params, state.stiffness, state.information, state.noise_samples, sigma))
        )
    return state, np.array(flags)


def test_identified_needs_information_warmup_and_a_small_standard_error() -> None:
    params = StiffnessEstimatorParams()
    prior = params.prior_information
    # No excited update yet (prior information): not identified even with σ̂ = 0.
    assert not identified(params, 500.0, prior, 100.0, 0.0)
    # Warm-up not reached.
    assert not identified(params, 500.0, 1e-6, params.identified_warmup - 1, 0.0)
    assert identified(params, 500.0, 1e-6, params.identified_warmup, 0.0)
    # Standard error sqrt(2 σ_n² / P⁻¹) / k̂ against the 5 % tolerance, σ_n the confidence
    # bound σ̂ (1 + 1.5 / sqrt(n) + 8 / n²): 0.1 N from n = 100 samples is 0.11508 N, so
    # 500 N/m needs P⁻¹ >= 2 (0.11508)² / (0.05 500)² = 4.238e-5 m²; from n = 1 sample the
    # bound is 1.05 N and needs 3.53e-3 m².
    assert not identified(params, 500.0, 4.22e-5, 100.0, 0.1)
    assert identified(params, 500.0, 4.26e-5, 100.0, 0.1)
    assert not identified(params, 500.0, 3.5e-3, 1.0, 0.1)
    assert identified(params, 500.0, 3.6e-3, 1.0, 0.1)
    off = dataclasses.replace(params, identified_tolerance=0.0)
    assert not identified(off, 500.0, 1.0, 100.0, 0.0)


def test_an_ideal_press_identifies_within_tens_of_samples_and_noise_does_not() -> None:
    """Ideal sensor: identified within 30 samples of a 1 mm press, k̂_e within 10 %.
    0.3 N of noise on 500 N/m: the same press (0.5 N of force) never identifies."""
    state, flags = _press(500.0, 0.0, 200)
    assert flags.any() and int(np.argmax(flags)) < 30
    # The bounded decrease leaves a small overestimate, the safe side for the PI gain.
    assert 500.0 <= state.stiffness <= 550.0
    _, noisy = _press(500.0, 0.3, 200, seed=1)
    assert not noisy.any()


def test_identified_pi_fast_is_p_only_below_the_noise_free_crossover() -> None:
    b_pi, kp, ki = identified_pi(
        RULES, stiffness=2000.0, noise_std=0.3, fast=True, settled=0.0, **GAIN_ARGS
    )
    free = crossover_limit(RULES, mass=1.0, damping=b_pi, dead_time=1.5 * T)
    assert ki == 0.0
    assert (1.0 + kp) * 2000.0 / b_pi == pytest.approx(RULES.fast_crossover_fraction * free)
    # On 1e5 N/m, k̂_e / b_PI = 250 1/s is above ω_free: never weaker than IC (k_p >= 0).
    _, kp, _ = identified_pi(
        RULES, stiffness=1e5, noise_std=0.0, fast=True, settled=0.0, **GAIN_ARGS
    )
    assert kp == 0.0
    with pytest.raises(ControllerConfigError, match="robust.fast_crossover_fraction"):
        RobustDefaults(fast_crossover_fraction=1.5).validate()


def test_identified_pi_in_band_decays_to_the_capped_gains() -> None:
    """k_i = 0 throughout (the k_d = 0 impedance integrates e_f). Without noise the in-band
    k_p is the scheduled PI's (floored at 0: never weaker than IC); under noise the
    crossover starts at ω_free, falls monotonically with the samples in band, and ends on
    the noise-capped k_p."""
    for k in (100.0, 5000.0):
        b, kp, ki = identified_pi(
            RULES, stiffness=k, noise_std=0.0, fast=False, settled=7.0, **GAIN_ARGS
        )
        reference = scheduled_pi(RULES, stiffness=k, noise_std=0.0, **GAIN_ARGS)
        assert b == reference[0] and kp == max(reference[1], 0.0) and ki == 0.0
    capped = scheduled_pi(RULES, stiffness=2000.0, noise_std=0.2, **GAIN_ARGS)
    gains = [
        identified_pi(RULES, stiffness=2000.0, noise_std=0.2, fast=False, settled=n, **GAIN_ARGS)
        for n in (0.0, 10.0, 100.0, 1e4, 1e9)
    ]
    crossovers = [(1.0 + kp) * 2000.0 / b for b, kp, _ in gains]
    assert all(a >= b for a, b in zip(crossovers[:-1], crossovers[1:], strict=True))
    assert crossovers[0] > 10.0 * crossovers[-1]
    assert gains[-1][1] == pytest.approx(capped[1]) and all(g[2] == 0.0 for g in gains)
    assert crossovers[0] == pytest.approx(
        crossover_limit(RULES, mass=1.0, damping=gains[0][0], dead_time=1.5 * T)
    )


def test_settled_samples_reset_outside_the_band_only() -> None:
    assert settled_samples(41.0, force_error=0.5, threshold=0.8, hysteresis=0.1) == 42.0
    assert settled_samples(41.0, force_error=-0.85, threshold=0.8, hysteresis=0.1) == 42.0
    assert settled_samples(41.0, force_error=0.95, threshold=0.8, hysteresis=0.1) == 0.0


def test_identified_switch_holds_pi_for_every_error_and_skips_the_dwell() -> None:
    fuzzy, pi = float(Mode.FUZZY), float(Mode.PI)
    band, dwell = identified_switch(0.8, 50, True, fuzzy, 50)
    assert band == np.inf and dwell == 0.0
    # A 10 N error, 3 samples into the fuzzy mode: PI at once.
    assert dwell_step(band, 0.1, dwell, 10.0, fuzzy, 3.0)[0] == pi
    # Not identified: Eq. 21 with the dwell, as before.
    band, dwell = identified_switch(0.8, 50, False, fuzzy, 50)
    assert dwell_step(band, 0.1, dwell, 0.5, fuzzy, 3.0)[0] == fuzzy
    # Leaving PI keeps its dwell.
    assert identified_switch(0.8, 50, True, pi, 50)[1] == 50.0


def test_an_identified_entry_still_waits_out_the_chatter_backoff() -> None:
    """Iteration 12: the identified entry skips the base dwell, not what the chatter backoff
    added after short PI stints (two exits: 50 * 4**2 = 800 samples, 750 of them still held)."""
    fuzzy, pi = float(Mode.FUZZY), float(Mode.PI)
    backed_off = float(backoff_dwell(50.0, fuzzy, 2.0))
    band, dwell = identified_switch(0.8, backed_off, True, fuzzy, 50.0)
    assert band == np.inf and dwell == backed_off - 50.0
    assert dwell_step(band, 0.1, dwell, 10.0, fuzzy, dwell - 1.0)[0] == fuzzy
    assert dwell_step(band, 0.1, dwell, 10.0, fuzzy, dwell)[0] == pi
    arrays = identified_switch(
        np.full(3, 0.8),
        np.array([50.0, backed_off, backed_off]),
        np.array([True, True, False]),
        np.array([fuzzy, fuzzy, fuzzy]),
        np.full(3, 50.0),
    )
    np.testing.assert_array_equal(arrays[1], [0.0, backed_off - 50.0, backed_off])
    with pytest.raises(ControllerConfigError, match="estimator.identified_tolerance"):
        dataclasses.replace(StiffnessEstimatorParams(), identified_tolerance=-1.0).validate()


def _avic(**estimator) -> AdaptiveVariableImpedance:
    return AdaptiveVariableImpedance(
        name="AVIC",
        impedance=ImpedanceParams(mass=1.0, damping=400.0),
        estimator=dataclasses.replace(StiffnessEstimatorParams(), **estimator),
    )


def _run(config, stiffness, desired, noise=0.0, duration=4.0):
    environment = ReducedEnvironment(
        stiffness=Schedule(times=[0.0], values=[stiffness])
        if np.isscalar(stiffness)
        else stiffness,
        desired_force=desired,
    )
    run = BatchRun(controller=config, environment=environment, sensor=SensorParams(noise_std=noise))
    columns = simulate_batch([run], duration=duration).columns
    force = columns["contact_force"][0]
    f_d = columns["desired_force"][0]
    return force, f_d, columns["mode"][0]


ITERATION_3 = dict(contact_force=0.05, max_decrease=0.2, identified_tolerance=0.0)


@pytest.mark.parametrize("stiffness", [100.0, 5000.0])
def test_identified_mode_settles_faster_on_ideal_surfaces(stiffness) -> None:
    """f_d 5 -> 20 N at 2 s on an ideal sensor: IAE at most half of iteration 3's, the step
    taken in PI (one mode switch in the whole run), overshoot below 5 % of the step, no
    steady-state error."""
    desired = Schedule(times=[0.0, 2.0], values=[5.0, 20.0])
    iae = {}
    for name, config in (("new", _avic()), ("old", _avic(**ITERATION_3))):
        force, f_d, mode = _run(config, stiffness, desired)
        iae[name] = np.abs(force - f_d).sum() * T
        if name == "new":
            assert int(np.sum(np.diff(mode) != 0)) == 1
            after = force[2000:]
            assert after.max() - 20.0 < 0.05 * 15.0
            assert np.abs(force[-800:] - 20.0).mean() < 1e-6
    assert iae["new"] < 0.5 * iae["old"]


@pytest.mark.parametrize("noise, stiffness", [(0.3, 500.0), (0.1, 5000.0)])
def test_level_fit_identifies_a_noisy_press(noise, stiffness) -> None:
    """The matrix's noise_0.3 and noise_0.1_ke_5000: the gated increments alone never reach
    a 5 % standard error in the press (level_window 0); the level fit does, which cuts
    the IAE by a quarter or more; the true-force steady-state error stays within IC's +
    0.2 % f_d."""
    ic_force, _, _ = _run(ConstantImpedance(name="IC"), stiffness, Schedule.constant(5.0), noise)
    ic_ss = np.abs(ic_force[-800:] - 5.0).mean()
    iae = {}
    for window in (300.0, 0.0):
        force, f_d, mode = _run(
            _avic(level_window=window), stiffness, Schedule.constant(5.0), noise
        )
        iae[window] = np.abs(force - f_d).sum() * T
        assert np.abs(force[-800:] - 5.0).mean() <= ic_ss + 0.002 * 5.0
        assert int(np.sum(np.diff(mode) != 0)) <= 3
    assert iae[300.0] < 0.75 * iae[0.0]  # measured 0.52x and 0.65x


def test_level_fit_estimate_and_its_upper_bound_on_a_noisy_ramp() -> None:
    """Open loop, 0.3 N of noise, a 10 mm press on 500 N/m from a 1 N preload over 200
    samples: the level fit hands over k̂_e within 10 % and identified; while it runs its
    bound k̃ + 3 standard errors pulls k̂_e down from k_max without going below k_e / 1.3.
    Without the fit (level_window 0) k̂_e is never identified."""
    results = {}
    for window in (300.0, 0.0):
        params = StiffnessEstimatorParams(level_window=window)
        rng = np.random.default_rng(5)
        state = StiffnessEstimatorState.initial(params, position=0.002)
        flags, lowest = [], np.inf
        for i in range(200):
            x = 0.002 + 0.01 * i / 200
            f = 500.0 * x + 0.3 * rng.standard_normal()
            state = estimator_step(params, state, f, x)
            lowest = min(lowest, float(state.stiffness))
            sigma = state.noise_std(params)
            flags.append(
                bool(
                    identified(
                        params, state.stiffness, state.information, state.noise_samples, sigma
                    )
                )
            )
        results[window] = (float(state.stiffness), any(flags), lowest)
    k_hat, was_identified, lowest = results[300.0]
    assert was_identified and k_hat == pytest.approx(500.0, rel=0.1)
    assert lowest > 500.0 / 1.3
    assert not results[0.0][1]


def test_diagram_equals_the_batch_engine_in_the_identified_mode() -> None:
    """The LeafSystems (estimator's ``stiffness_identified`` port, the switch and the PI
    law's samples-in-band state) against the batch engine, through an f_d step."""
    environment = ReducedEnvironment(
        stiffness=Schedule.constant(100.0),
        desired_force=Schedule(times=[0.0, 0.5], values=[5.0, 15.0]),
    )
    scenario = Scenario(duration=1.0, environment=environment, controllers=[_avic()])
    diagram = simulate_controller(scenario, scenario.controllers[0]).columns
    batch = simulate_batch(
        [BatchRun(controller=scenario.controllers[0], environment=environment)], duration=1.0
    ).columns
    np.testing.assert_allclose(diagram["contact_force"], batch["contact_force"][0], atol=1e-9)
    np.testing.assert_array_equal(diagram["mode"], batch["mode"][0])
    assert int(np.sum(np.diff(diagram["mode"]) != 0)) == 1


def test_an_expired_level_fit_starts_again_until_the_press_is_identified(monkeypatch) -> None:
    """Iteration 9 (``LEVEL_RETRY``): a slow noisy press of a soft surface (b_d 30, 85 N/m,
    f_d 1.42 N, 0.3 N noise, 2 ms delay + 5 ms lag; a random draw of docs/random_draws.py).
    The conservative start moves at 0.8 mm/s; the first level window saw 0.02 N of the
    spring under 0.3 N of noise and ended without a result, and k̂_e stayed at k_max: 0.26 N
    after 4 s. Started again, a later fit identifies the surface (at 2.9 s) and the press
    ends: mean |f - f_d| over the last 0.8 s below 2 % of f_d (measured 0.023 N; IC's
    0.009: the draw still misses the steady-state bar, late)."""
    impedance = ImpedanceParams(mass=1.0, damping=30.0)
    environment = ReducedEnvironment(
        stiffness=Schedule.constant(84.5354), desired_force=Schedule.constant(1.4216)
    )
    sensor = SensorParams(noise_std=0.3, delay=0.002, lag_time_constant=0.005)

    def run() -> np.ndarray:
        runs = [
            BatchRun(controller=c, environment=environment, sensor=sensor, random_seed=112)
            for c in (
                ConstantImpedance(name="IC", impedance=impedance),
                AdaptiveVariableImpedance(name="AVIC", impedance=impedance),
            )
        ]
        return simulate_batch(runs, duration=4.0).columns

    columns = run()
    force, mode = columns["contact_force"], columns["mode"]
    assert float(np.abs(force[1, 3200:] - 1.4216).mean()) < 0.02 * 1.4216
    assert (mode[1] == 2).any()
    monkeypatch.setattr(stiffness_estimator, "LEVEL_RETRY", False)
    assert run()["contact_force"][1, -1] < 0.3


JUMP_LAG_CASES = [(2e-3, 1e-3), (1e-3, 0.4e-3), (1e-3, 1.4e-3)]


def _jump_behind_a_short_lag(period: float, lag: float, damping: float) -> np.ndarray:
    """IC and AVIC: k_e 96.57 -> 50 N/m and f_d 10.86 -> 2.172 N at 2 s behind a lag τ of
    under 1.5 samples (an audit draw: m_d 1.5, b_d 985, T 2 ms, τ 1 ms); the true force."""
    environment = ReducedEnvironment(
        stiffness=Schedule(times=[0.0, 2.0], values=[96.57, 50.0]),
        desired_force=Schedule(times=[0.0, 2.0], values=[10.86, 2.172]),
        control_period=period,
    )
    impedance = ImpedanceParams(mass=1.5, damping=damping)
    runs = [
        BatchRun(controller=c, environment=environment, sensor=SensorParams(lag_time_constant=lag))
        for c in (
            ConstantImpedance(name="IC", impedance=impedance),
            AdaptiveVariableImpedance(name="AVIC", impedance=impedance),
        )
    ]
    return simulate_batch(runs, duration=4.0, columns=("contact_force",)).columns


@pytest.mark.parametrize("damping", [100.0, 985.0])
@pytest.mark.parametrize(("period", "lag"), JUMP_LAG_CASES)
def test_a_jump_behind_a_lag_shorter_than_a_sample_is_waited_out(period, lag, damping) -> None:
    """Iteration 11 (``JUMP_LAG_SETTLE``): behind a lag τ < T / 2 the latency rounds to
    n = 0, so the jump's wait of 3 n samples was none, yet 1 - α = exp(-T / τ) of the step
    (14 % at T = 2 τ) arrives in the next sample. Over the tiny Δx of that sample it read as
    k̂_e = k_max, which the slow IC-like motion it then commanded never excited again: the
    audit draw held 5.3 N for f_d = 2.17 N at 4 s (IC 1.07 N off). Waiting 5 τ / T samples too,
    AVIC ends the segment on f_d: its true-force error over the last 0.4 s is within 0.2 %
    of max f_d of IC's and below 0.1 % of f_d."""
    force = _jump_behind_a_short_lag(period, lag, damping)["contact_force"]
    window = force[:, -int(round(0.4 / period)) :]
    ic, avic = np.abs(window - 2.172).mean(axis=1)
    assert avic <= ic + 0.002 * 10.86
    assert avic < 1e-3 * 2.172


def test_without_the_lag_wait_the_jump_is_read_as_k_max(monkeypatch) -> None:
    """The same draw with ``JUMP_LAG_SETTLE`` = 0 (iteration 10's wait of 3 n samples alone):
    more than 1 N off f_d at the end, and worse than IC (measured 3.1 N against 1.07 N)."""
    monkeypatch.setattr(stiffness_estimator, "JUMP_LAG_SETTLE", 0.0)
    force = _jump_behind_a_short_lag(2e-3, 1e-3, 985.0)["contact_force"]
    ic, avic = np.abs(force[:, -200:] - 2.172).mean(axis=1)
    assert avic > 1.0
    assert avic > ic
