"""Prints wall time and real-time factor of each paper scenario on the reduced plant.

Run: python benchmarks/reduced_speed.py   (no assertions: these machines are noisy)
"""

import time

from avic_drake.scenario import load_scenario
from avic_drake.simulation import simulate_controller


def main() -> None:
    print(f"{'scenario':<12} {'controller':<14} {'sim [s]':>8} {'wall [s]':>9} {'RTF':>7}")
    for name in ("paper_6_1", "paper_6_2", "paper_6_3", "paper_6_4"):
        _, scenario = load_scenario(name)
        for controller in scenario.controllers:
            start = time.perf_counter()
            run = simulate_controller(scenario, controller)
            total = time.perf_counter() - start
            print(
                f"{name:<12} {controller.name:<14} {scenario.duration:>8.1f} "
                f"{total:>9.2f} {run.real_time_factor:>7.2f}"
            )


if __name__ == "__main__":
    main()
