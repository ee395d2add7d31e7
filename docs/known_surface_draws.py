"""Random known moving surfaces: AVIC (robust defaults) against IC on the batch engine.

    python docs/known_surface_draws.py [--seeds 0 1 2] [--draws 100] [--unknown]

Each draw: b_d in {10, 30, 100, 400, 1000} N s/m, k_e log-uniform in [50, 1e5] N/m, f_d
log-uniform in [1, 50] N, sensor noise {0, 0, 0.02, 0.1, 0.3} N, delay {0, 0, 2, 5} ms,
lag {0, 0, 5, 10} ms, and a surface x_e(t) = A sin(2π f t) + v t with A in {0.5, 1, 2} mm,
f in {0.25, 0.5, 1} Hz, v in {0, 0, 1, -1} mm/s that the reference follows (README "The
press measured against the surface"). A draw is bad if, in the last 20 % of its 4 s, AVIC
loses contact, switches mode more than 10 times in all, or its true-force steady-state error
is more than 0.2 % of f_d above IC's. Prints the bad draws and the count per seed.
``--unknown``: the same draws with a reference that does not follow the surface (README
"Where it still fails"); it also counts the draws whose peak force is more than twice IC's.
"""

from __future__ import annotations

import argparse

import numpy as np

from avic_drake.batch import simulate_batch
from avic_drake.batch_inputs import runs_from_scenario
from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
from avic_drake.control.impedance import ImpedanceParams
from avic_drake.plants.reduced import ReducedEnvironment, SurfaceMotion
from avic_drake.scenario import Scenario
from avic_drake.schedule import Schedule
from avic_drake.systems.sensor import SensorParams

DURATION = 4.0


def draws(seed: int, count: int, *, known: bool = True) -> list[Scenario]:
    """``count`` scenarios of the draw above, each with IC and AVIC (defaults) on b_d."""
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
        impedance = ImpedanceParams(mass=1.0, damping=damping)
        scenarios.append(
            Scenario(
                duration=DURATION,
                environment=ReducedEnvironment(
                    stiffness=Schedule(times=[0.0], values=[stiffness]),
                    desired_force=Schedule(times=[0.0], values=[force]),
                    surface=motion,
                    reference_follows_surface=known,
                ),
                sensor=SensorParams(noise_std=noise, delay=delay, lag_time_constant=lag),
                controllers=[
                    ConstantImpedance(name="IC", impedance=impedance),
                    AdaptiveVariableImpedance(name="AVIC", impedance=impedance),
                ],
                random_seed=i,
            )
        )
    return scenarios


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--draws", type=int, default=100)
    parser.add_argument("--unknown", action="store_true", help="the reference does not follow")
    args = parser.parse_args()
    total_bad = total_peaks = 0
    for seed in args.seeds:
        cases = draws(seed, args.draws, known=not args.unknown)
        runs = [run for scenario in cases for run in runs_from_scenario(scenario)]
        columns = simulate_batch(runs, duration=DURATION).columns
        force, mode = columns["contact_force"], columns["mode"]
        late = slice(int(0.8 * DURATION / 1e-3), None)
        bad, peaks, iae = 0, 0, np.zeros(2)
        for i, scenario in enumerate(cases):
            environment, sensor = scenario.environment, scenario.sensor
            f_d = environment.desired_force.values[0]
            ic, avic = 2 * i, 2 * i + 1
            ss = [np.abs(force[j, late] - f_d).mean() for j in (ic, avic)]
            iae += [np.abs(force[j] - f_d).sum() * 1e-3 for j in (ic, avic)]
            switches = int(np.sum(np.diff(mode[avic]) != 0))
            lost = bool(np.any(force[avic, late] <= 0))
            peaks += bool(force[avic].max() > 2.0 * force[ic].max())
            if lost or switches > 10 or ss[1] > ss[0] + 0.002 * f_d:
                bad += 1
                print(
                    f"seed {seed} draw {i}: b_d {scenario.controllers[0].impedance.damping:g}"
                    f" k_e {environment.stiffness.values[0]:.0f} f_d {f_d:.3g}"
                    f" noise {sensor.noise_std:g} delay {sensor.delay:g}"
                    f" lag {sensor.lag_time_constant:g} surface {environment.surface}:"
                    f" ss IC {ss[0]:.3g} AVIC {ss[1]:.3g} N, switches {switches},"
                    f" contact lost {lost}"
                )
        total_bad += bad
        total_peaks += peaks
        print(
            f"seed {seed}: {bad} of {len(cases)} bad; IAE IC {iae[0]:.1f} AVIC {iae[1]:.1f} N s;"
            f" AVIC's peak above twice IC's in {peaks}"
        )
    count = len(args.seeds) * args.draws
    print(f"{total_bad} of {count} bad; AVIC's peak above twice IC's in {total_peaks} of {count}")


if __name__ == "__main__":
    main()
