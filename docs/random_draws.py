"""Random unseen draws: AVIC (robust defaults) against IC on the batch engine.

    python docs/random_draws.py [--surface flat|known|unknown] [--seeds 0 1 2] [--draws N]

``flat`` (default 120 draws per seed): b_d in {10, 30, 100, 400, 1000} N s/m, k_e
log-uniform in [50, 1e5] N/m with a step at 2 s by x1, x1, x10 or x0.1 (kept in [50, 1e5]),
f_d log-uniform in [1, 50] N with a step at 2 s by x1, x1, x3 or x0.3, sensor noise
{0, 0, 0.02, 0.1, 0.3} N, delay {0, 0, 2, 5} ms, lag {0, 0, 5, 10} ms (README "Iteration 6").
``known`` / ``unknown`` (default 100): one k_e and f_d as above, and a surface
x_e(t) = A sin(2π f t) + v t with A in {0.5, 1, 2} mm, f in {0.25, 0.5, 1} Hz, v in
{0, 0, 1, -1} mm/s that the reference follows, or not (README "Iteration 7"). A draw is bad
if AVIC is not finite or above 20 max f_d + 10 N, switches mode more than 10 times, loses
contact in the last 20 % of its last segment, or its true-force steady-state error (the
worst segment's mean |f - f_d| over its last 20 %) is more than 0.2 % of max f_d above
IC's. Every figure is :func:`~avic_drake.summary.summarize_run`'s, on the segments a diagram
run has (``batched_runs.controller_run``). Prints the bad draws and the counts per seed,
and how many runs of each controller are not stable by summary.py's rule (bounded; in the
last 20 % of the last segment no mode switch and no contact loss).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from avic_drake.batch import simulate_batch
from avic_drake.batch_inputs import runs_from_scenario
from avic_drake.batched_runs import controller_run
from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
from avic_drake.control.impedance import ImpedanceParams
from avic_drake.plants.reduced import ReducedEnvironment, SurfaceMotion
from avic_drake.scenario import Scenario
from avic_drake.schedule import Schedule
from avic_drake.summary import FORCE_BOUND_FACTOR, FORCE_BOUND_OFFSET, summarize_run
from avic_drake.systems.sensor import SensorParams

DURATION = 4.0


def _scenario(damping, environment, sensor, seed: int) -> Scenario:
    impedance = ImpedanceParams(mass=1.0, damping=damping)
    return Scenario(
        duration=DURATION,
        environment=environment,
        sensor=sensor,
        controllers=[
            ConstantImpedance(name="IC", impedance=impedance),
            AdaptiveVariableImpedance(name="AVIC", impedance=impedance),
        ],
        random_seed=seed,
    )


def flat_draws(seed: int, count: int) -> list[Scenario]:
    """Flat surfaces with stiffness and force steps at 2 s (the module docstring)."""
    rng = np.random.default_rng(seed)
    scenarios = []
    for i in range(count):
        damping = float(rng.choice([10.0, 30.0, 100.0, 400.0, 1000.0]))
        k1 = float(10 ** rng.uniform(np.log10(50), 5))
        k2 = min(max(k1 * float(rng.choice([1.0, 1.0, 10.0, 0.1])), 50.0), 1e5)
        f1 = float(10 ** rng.uniform(0, np.log10(50)))
        f2 = f1 * float(rng.choice([1.0, 1.0, 3.0, 0.3]))
        noise = float(rng.choice([0.0, 0.0, 0.02, 0.1, 0.3]))
        delay = float(rng.choice([0.0, 0.0, 0.002, 0.005]))
        lag = float(rng.choice([0.0, 0.0, 0.005, 0.01]))
        environment = ReducedEnvironment(
            stiffness=Schedule(times=[0.0, 2.0], values=[k1, k2]),
            desired_force=Schedule(times=[0.0, 2.0], values=[f1, f2]),
        )
        sensor = SensorParams(noise_std=noise, delay=delay, lag_time_constant=lag)
        scenarios.append(_scenario(damping, environment, sensor, i))
    return scenarios


def surface_draws(seed: int, count: int, *, known: bool = True) -> list[Scenario]:
    """Moving surfaces, known to the reference or not (the module docstring)."""
    rng = np.random.default_rng(seed)
    scenarios = []
    for i in range(count):
        damping = float(rng.choice([10.0, 30.0, 100.0, 400.0, 1000.0]))
        stiffness = float(10 ** rng.uniform(np.log10(50), 5))
        force = float(10 ** rng.uniform(0, np.log10(50)))
        noise = float(rng.choice([0.0, 0.0, 0.02, 0.1, 0.3]))
        delay = float(rng.choice([0.0, 0.0, 0.002, 0.005]))
        lag = float(rng.choice([0.0, 0.0, 0.005, 0.01]))
        motion = SurfaceMotion(
            amplitude=float(rng.choice([0.0005, 0.001, 0.002])),
            frequency=float(rng.choice([0.25, 0.5, 1.0])),
            velocity=float(rng.choice([0.0, 0.0, 0.001, -0.001])),
        )
        environment = ReducedEnvironment(
            stiffness=Schedule(times=[0.0], values=[stiffness]),
            desired_force=Schedule(times=[0.0], values=[force]),
            surface=motion,
            reference_follows_surface=known,
        )
        sensor = SensorParams(noise_std=noise, delay=delay, lag_time_constant=lag)
        scenarios.append(_scenario(damping, environment, sensor, i))
    return scenarios


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--surface", choices=["flat", "known", "unknown"], default="flat")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--draws", type=int, default=None, help="per seed (120 flat, 100)")
    args = parser.parse_args()
    flat = args.surface == "flat"
    count = args.draws or (120 if flat else 100)
    total_bad = total_peaks = 0
    unstable = np.zeros(2, int)
    for seed in args.seeds:
        if flat:
            cases = flat_draws(seed, count)
        else:
            cases = surface_draws(seed, count, known=args.surface == "known")
        runs = [run for scenario in cases for run in runs_from_scenario(scenario)]
        batch = simulate_batch(runs, duration=DURATION)
        bad, peaks, iae = 0, 0, np.zeros(2)
        for i, scenario in enumerate(cases):
            environment, sensor = scenario.environment, scenario.sensor
            f_max = max(environment.desired_force.values)
            # IC is controller 0, AVIC controller 1 of each scenario (runs_from_scenario).
            ic, avic = (
                summarize_run(
                    controller_run(scenario, k, batch.run_columns(2 * i + k)),
                    force_scale=scenario.environment.force_scale(),
                )
                for k in (0, 1)
            )
            iae += [ic.iae, avic.iae]
            unstable += [not ic.stable, not avic.stable]
            bounded = math.isfinite(avic.iae) and (
                avic.peak_force <= FORCE_BOUND_FACTOR * f_max + FORCE_BOUND_OFFSET
            )
            lost = "contact lost" in avic.instability
            peaks += bool(avic.peak_force > 2.0 * ic.peak_force)
            ss = (ic.steady_state_error, avic.steady_state_error)
            if not bounded or lost or avic.mode_switches > 10 or ss[1] > ss[0] + 0.002 * f_max:
                bad += 1
                print(
                    f"seed {seed} draw {i}: b_d {scenario.controllers[0].impedance.damping:g}"
                    f" k_e {environment.stiffness.values} f_d {environment.desired_force.values}"
                    f" noise {sensor.noise_std:g} delay {sensor.delay:g}"
                    f" lag {sensor.lag_time_constant:g} surface {environment.surface}:"
                    f" ss IC {ss[0]:.3g} AVIC {ss[1]:.3g} N, switches {avic.mode_switches},"
                    f" bounded {bounded}, contact lost {lost}"
                )
        total_bad += bad
        total_peaks += peaks
        print(
            f"seed {seed}: {bad} of {len(cases)} bad; IAE IC {iae[0]:.1f} AVIC {iae[1]:.1f} N s;"
            f" AVIC's peak above twice IC's in {peaks}"
        )
    n = len(args.seeds) * count
    print(f"{total_bad} of {n} bad; AVIC's peak above twice IC's in {total_peaks} of {n}")
    print(f"not stable by summary.py's rule: IC {unstable[0]} of {n}, AVIC {unstable[1]} of {n}")


if __name__ == "__main__":
    main()
