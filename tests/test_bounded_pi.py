"""Iteration 5 of the robust AVIC: the bounded PI mode (``docs/robust_avic.md``).

While the level fit of the first press runs with a relative standard error of at most
``estimator.bounded_tolerance`` (0.5), k̂_e is the fit's upper bound k̃ + 3 SE and the
estimator reports it as identified, so the identified PI law (P only, crossover scheduled
on k̂_e) acts on an estimate that is at or above the true k_e: the loop is slower than
designed, never faster. Under noise this ends the mass-limited fuzzy approach tens of
milliseconds before the 5 % identification.
Each part is tested on its pure function, open loop on the estimator, closed loop on the
batch engine against the same AVIC with the mode off (``bounded_tolerance: 0``, the
iteration-4 behaviour), in the Drake diagram, and in the sampled-loop check.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from avic_drake.batch import simulate_batch
from avic_drake.batch_inputs import BatchRun
from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
from avic_drake.control.controller_loops import bounded_ratio, scheduled_avic_loops
from avic_drake.control.errors import ControllerConfigError
from avic_drake.control.estimator_state import advance_packed, initial_packed, packed_identified
from avic_drake.control.impedance import ImpedanceParams
from avic_drake.control.sampled_stability import analyze_loop
from avic_drake.control.stiffness_estimator import (
    SCALAR_FIELDS,
    StiffnessEstimatorParams,
    bounded_relative_error,
    identified,
    level_bounded,
    level_noise,
)
from avic_drake.plants.reduced import ReducedEnvironment
from avic_drake.scenario import Scenario
from avic_drake.schedule import Schedule
from avic_drake.simulation import simulate_controller
from avic_drake.systems.sensor import SensorParams

T = 1e-3
PARAMS = StiffnessEstimatorParams()
OFF = dict(bounded_tolerance=0.0)


def test_level_bounded_needs_a_running_fit_past_its_samples_and_a_loose_standard_error() -> None:
    """level_bounded is the fit's phase 1, past level_min_samples and identified_warmup
    noise samples, with s sqrt(P00) <= min(bounded_tolerance, 1/3) k̃ (1/3: k̃ three
    standard errors above 0, a spring); 0 turns it off; a bad value is refused naming the
    field."""
    # k̃ = 500, P00 = 0.01 -> SE = s * 0.1: with s = 1, SE = 0.1 N/m (relative 2e-4).
    good = dict(phase=1.0, samples=10.0, stiffness=500.0, p00=0.01, noise_samples=10.0)
    assert level_bounded(PARAMS, noise_std=1.0, **good)
    assert not level_bounded(dataclasses.replace(PARAMS, **OFF), noise_std=1.0, **good)
    assert not level_bounded(PARAMS, noise_std=1.0, **{**good, "phase": 2.0})
    assert not level_bounded(PARAMS, noise_std=1.0, **{**good, "phase": 0.0})
    assert not level_bounded(PARAMS, noise_std=1.0, **{**good, "samples": 4.0})
    assert not level_bounded(PARAMS, noise_std=1.0, **{**good, "noise_samples": 0.0})
    # The default tolerance 0.3 is the edge: s sqrt(P00) = 150 N/m.
    assert bounded_relative_error(PARAMS) == pytest.approx(0.3)
    assert level_bounded(PARAMS, noise_std=1490.0, **good)
    assert not level_bounded(PARAMS, noise_std=1510.0, **good)
    # A looser tolerance stops at 1/3: k̃ must stay three standard errors above 0.
    loose = dataclasses.replace(PARAMS, bounded_tolerance=0.9)
    assert bounded_relative_error(loose) == pytest.approx(1.0 / 3.0)
    assert level_bounded(loose, noise_std=1660.0, **good)
    assert not level_bounded(loose, noise_std=1680.0, **good)
    with pytest.raises(ControllerConfigError, match="estimator.bounded_tolerance"):
        dataclasses.replace(PARAMS, bounded_tolerance=-0.1).validate()


def test_level_noise_is_the_residual_deviation_never_below_sigma_hat() -> None:
    """level_noise = max(σ̂, sqrt(RSS / (n - 2))), and σ̂ alone up to 2 samples."""
    assert level_noise(0.1, 9.0, 11.0) == pytest.approx(1.0)
    assert level_noise(2.0, 9.0, 11.0) == pytest.approx(2.0)
    assert level_noise(0.1, 9.0, 2.0) == pytest.approx(0.1)


def test_a_free_space_approach_under_noise_keeps_the_conservative_start() -> None:
    """200 one-second approaches through free space (the measured force is 0.3 N of
    noise alone, the command advancing 10 µm per sample): the level fit may start on
    noise, but its bound and the bounded mode need k̃ three of its own standard errors
    above 0, so k̂_e stays above 1000 N/m in at least 97 % of them (measured 195/200;
    before this rule, with σ̂ censored near zero force, 53/200), and the identified flag
    (which the PI law acts on) is up with k̂_e below 1000 N/m in at most 2 % (measured
    1/200; up at a stiffer k̂_e it only slows the approach)."""
    runs, samples = 200, 1000
    rng = np.random.default_rng(0)
    vector = initial_packed(PARAMS, (runs,))
    forces = 0.3 * rng.standard_normal((samples, runs))
    lowest = np.full(runs, np.inf)
    soft_flag = np.zeros(runs, bool)
    for i in range(samples):
        vector, k_hat, sigma = advance_packed(PARAMS, vector, forces[i], np.full(runs, 1e-5 * i))
        lowest = np.minimum(lowest, k_hat)
        soft_flag |= np.asarray(packed_identified(PARAMS, vector, sigma), bool) & (k_hat < 1e3)
    assert np.mean(lowest >= 1000.0) >= 0.97
    assert np.mean(soft_flag) <= 0.02


def _noisy_press(params, stiffness: float, noise: float, seed: int, speed: float = 0.02):
    """Open loop: a press at ``speed`` [m/s] into a spring at 0 for 300 samples; per sample
    (k̂_e, bounded, identified)."""
    rng = np.random.default_rng(seed)
    vector = list(initial_packed(params))
    out = []
    for i in range(300):
        x = speed * T * i
        f = stiffness * x + noise * rng.standard_normal()
        vector, k_hat, sigma = advance_packed(params, vector, f, x)
        level = dict(zip(SCALAR_FIELDS, vector, strict=False))
        ident = bool(identified(params, k_hat, level["information"], level["noise_samples"], sigma))
        bounded = bool(packed_identified(params, vector, sigma)) and not ident
        out.append((float(k_hat), bounded, ident))
    return out


@pytest.mark.parametrize(
    "stiffness, noise, leads", [(500.0, 0.3, True), (2000.0, 0.3, True), (5000.0, 0.1, False)]
)
def test_the_bound_stays_above_k_e_and_comes_before_a_slow_identification(
    stiffness, noise, leads
) -> None:
    """Over 40 noise seeds of a 20 mm/s press: while the bounded flag is up, k̂_e (the
    bound) is at or above k_e in at least 98 % of the samples (3 SE on a short fit: measured
    99.77 % to 99.98 %) and never below 0.7 k_e (measured 0.95): at
    0.7 k_e the fast crossover 0.7 ω_free is ω_free on the true k_e, and the check covers
    k̂_e = k_e / 2.
    Where the force rises slowly against the noise (``leads``) the flag comes before an
    identification within 20 % of k_e in every seed, by a median of at least 10 samples;
    where it rises fast the gated increments may identify first and the fit is not
    needed."""
    bounded_k, lead = [], []
    for seed in range(40):
        samples = _noisy_press(PARAMS, stiffness, noise, seed)
        first_bounded = next((i for i, s in enumerate(samples) if s[1]), None)
        # The first identification near k_e (one on a k̂_e still far above k_e, from the
        # conservative start, only holds the PI law at IC's speed).
        first_identified = next(
            (i for i, s in enumerate(samples) if s[2] and abs(s[0] / stiffness - 1.0) <= 0.2),
            10**9,
        )
        assert first_bounded is not None or first_identified < 10**9, f"seed {seed}"
        if leads:
            assert first_bounded is not None and first_bounded < first_identified
            lead.append(min(first_identified, len(samples)) - first_bounded)
        bounded_k += [s[0] for s in samples if s[1]]
    ratio = np.array(bounded_k) / stiffness
    assert len(ratio) > 0
    assert np.mean(ratio >= 1.0) >= 0.98
    assert ratio.min() >= 0.7
    if leads:
        assert np.median(lead) >= 10


def _avic(**estimator) -> AdaptiveVariableImpedance:
    return AdaptiveVariableImpedance(
        name="AVIC",
        impedance=ImpedanceParams(mass=1.0, damping=400.0),
        estimator=dataclasses.replace(PARAMS, **estimator),
    )


def _runs(configs_and_seeds, stiffness: float, noise: float, duration: float = 4.0):
    """(contact force, mode) of each (controller, seed), all in one batch-engine call."""
    environment = ReducedEnvironment(
        stiffness=Schedule.constant(stiffness), desired_force=Schedule.constant(5.0)
    )
    runs = [
        BatchRun(
            controller=config,
            environment=environment,
            sensor=SensorParams(noise_std=noise),
            random_seed=seed,
        )
        for config, seed in configs_and_seeds
    ]
    columns = simulate_batch(runs, duration=duration).columns
    return [(columns["contact_force"][i], columns["mode"][i]) for i in range(len(runs))]


@pytest.mark.parametrize("stiffness, noise", [(500.0, 0.3), (2000.0, 0.2), (5000.0, 0.1)])
def test_bounded_pi_shortens_a_noisy_first_press(stiffness, noise) -> None:
    """f_d = 5 N, three seeds: the bounded mode cuts the mean IAE by at least 10 % against
    the same AVIC with it off; every run keeps the true-force steady-state error within
    IC's + 0.2 % f_d, overshoots by at most 10 % of f_d and switches at most 3 times."""
    seeds = range(3)
    cases = [(kind, seed) for seed in seeds for kind in ("IC", True, False)]
    configs = {"IC": ConstantImpedance(name="IC"), True: _avic(), False: _avic(**OFF)}
    results = dict(
        zip(cases, _runs([(configs[k], seed) for k, seed in cases], stiffness, noise), strict=True)
    )
    iae = {True: [], False: []}
    for seed in seeds:
        ic_force, _ = results["IC", seed]
        ic_ss = np.abs(ic_force[-800:] - 5.0).mean()
        for on in (True, False):
            force, mode = results[on, seed]
            iae[on].append(np.abs(force - 5.0).sum() * T)
            if on:
                assert np.abs(force[-800:] - 5.0).mean() <= ic_ss + 0.002 * 5.0
                assert force.max() - 5.0 <= 0.5
                assert int(np.sum(np.diff(mode) != 0)) <= 3
    assert np.mean(iae[True]) < 0.9 * np.mean(iae[False])


def test_diagram_equals_the_batch_engine_in_the_bounded_mode() -> None:
    """The LeafSystems against the batch engine on a noisy press, where the bounded mode
    runs (checked by replaying the estimator on the diagram's own log)."""
    environment = ReducedEnvironment(
        stiffness=Schedule.constant(500.0), desired_force=Schedule.constant(5.0)
    )
    sensor = SensorParams(noise_std=0.3)
    scenario = Scenario(
        duration=0.4, environment=environment, sensor=sensor, controllers=[_avic()], random_seed=3
    )
    diagram = simulate_controller(scenario, scenario.controllers[0]).columns
    batch = simulate_batch(
        [BatchRun(controller=_avic(), environment=environment, sensor=sensor, random_seed=3)],
        duration=0.4,
    ).columns
    np.testing.assert_allclose(diagram["contact_force"], batch["contact_force"][0], atol=1e-9)
    np.testing.assert_array_equal(diagram["mode"], batch["mode"][0])
    vector, bounded = list(initial_packed(PARAMS)), []
    for y, x in zip(diagram["measured_force"], diagram["commanded_position"], strict=True):
        vector, k_hat, sigma = advance_packed(PARAMS, vector, y, x)
        level = dict(zip(SCALAR_FIELDS, vector, strict=False))
        ident = identified(PARAMS, k_hat, level["information"], level["noise_samples"], sigma)
        bounded.append(bool(packed_identified(PARAMS, vector, sigma)) and not bool(ident))
    assert any(bounded)


@pytest.mark.parametrize("stiffness", [50.0, 500.0, 5000.0, 5e4])
def test_the_check_covers_the_bounded_loops_and_they_hold(stiffness) -> None:
    """``avic-drake check`` gains "PI bounded fast" and "PI bounded decay" at k̂_e =
    bounded_ratio (1.9) k_e; they are stable with the decay floor; with the mode off they
    are not listed."""
    config = _avic()
    assert bounded_ratio(config.estimator) == pytest.approx(1.9)
    loops = scheduled_avic_loops(config, T, stiffness=stiffness)
    bounded = [m for m in loops if m.mode.startswith("PI bounded")]
    assert {m.mode for m in bounded} == {"PI bounded fast", "PI bounded decay"}
    margins = analyze_loop(bounded, controller="AVIC", period=T, stiffnesses=[stiffness])
    assert len(margins) == 2
    for margin in margins:
        assert margin.passes(), margin
    off = scheduled_avic_loops(_avic(**OFF), T, stiffness=stiffness)
    assert not any(m.mode.startswith("PI bounded") for m in off)
