"""Seraji's RLS memory against the loop dead time: random draws in the Drake diagram.

    python docs/seraji_memory_draws.py [--family broad|damped|corner|confirm] [--seed S] [--draws N]

The evidence for ``baseline_loops.seraji_memory_line`` (README "Seraji's estimator
memory"). Each draw is a Seraji1997 scenario that the frozen-estimate check passes without
the servo note (the check of before the memory rule: margins pass, ω_n T_d < 1): T in
{0.1, 0.2, 0.5, 0.7, 1, 2, 5} ms, m_d log-uniform 0.1..10 kg, k_d 10..1e6 N/m, k_e
50..1e5 N/m, f_d in {1, 5, 20} N, delay 0 or uniform 0..10 ms (1 in 5 zero), lag 0 or
uniform 0..5 ms (2 in 3 zero), the prior k̂_e log-uniform 0.03..30 k_e, and the RLS memory
1 / (1 - λ_f) [samples] drawn as a multiple of the loop dead time T_d / T (``loop_dead_time``)
and kept in 5..1e4 samples (λ_f 0.8..0.9999). Families (the default seed and count are
those measured):

- ``broad`` (seed 2, 220): b_d log-uniform 5..2000 N s/m, memory 0.3..300 T_d;
- ``damped`` (seed 3, 110): ζ = b_d / (2 sqrt((k_d + k_e) m_d)) log-uniform 0.01..0.5;
- ``corner`` (seed 4, 50): ζ 0.01..0.2, memory 0.3..3 T_d;
- ``confirm`` (seed 5, 30): ζ 0.01..0.1, memory 0.3..2 T_d (drawn after the rule was
  chosen, to test it).

A run lasts min(8 s, 40000 T). It fails if summary.py's rule says it is not stable
(diverged, above the force bound, or contact lost in the last 20 %) or its true force
still swings by more than 10 % of f_d peak to peak in the last 20 % (a limit cycle in
contact); a run that is steady but more than 10 % off f_d there is counted apart ("off":
slow adaptation, or a force held under the 0.2 N contact threshold, not the loop). Prints
each draw and the failure rate per bin of ζ and memory / T_d. About 2 s a draw, one core.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from avic_drake.control.baseline_loops import seraji_memory, seraji_servo_note
from avic_drake.control.gain_schedule import loop_dead_time
from avic_drake.control.sampled_stability import check_margins
from avic_drake.control.seraji import SerajiImpedanceParams, SerajiIndirectAdaptive
from avic_drake.errors import ConfigError, DivergenceError
from avic_drake.plants.reduced import ReducedEnvironment
from avic_drake.scenario import Scenario
from avic_drake.schedule import Schedule
from avic_drake.simulation import simulate_controller
from avic_drake.summary import summarize_run
from avic_drake.systems.sensor import SensorParams

PERIODS = [1e-4, 2e-4, 5e-4, 7e-4, 1e-3, 2e-3, 5e-3]
#: family: (seed, draws, ζ range or None (b_d drawn), memory / T_d range)
FAMILIES = {
    "broad": (2, 220, None, (0.3, 300.0)),
    "damped": (3, 110, (0.01, 0.5), (0.3, 300.0)),
    "corner": (4, 50, (0.01, 0.2), (0.3, 3.0)),
    "confirm": (5, 30, (0.01, 0.1), (0.3, 2.0)),
}
ZETA_BINS = [0.0, 0.05, 0.1, 0.2, 0.5, math.inf]
RATIO_BINS = [0.0, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0, math.inf]


def _logu(rng, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _draw(rng, zeta_range, ratio_range) -> dict | None:
    """One draw's parameters (the module docstring), or None if out of range."""
    p = {"period": float(rng.choice(PERIODS)), "mass": _logu(rng, 0.1, 10.0)}
    p["damping"] = _logu(rng, 5.0, 2000.0)
    p["kd"] = _logu(rng, 10.0, 1e6)
    p["ke"] = _logu(rng, 50.0, 1e5)
    if zeta_range is not None:
        p["zeta"] = _logu(rng, *zeta_range)
    delays = [0.0] + [rng.uniform(0, 10e-3) for _ in range(4)]
    p["delay"] = float(rng.choice(delays))
    p["lag"] = float(rng.choice([0.0, 0.0, rng.uniform(0, 5e-3)]))
    p["fd"] = float(rng.choice([1.0, 5.0, 20.0]))
    if zeta_range is not None:
        p["damping"] = 2 * p["zeta"] * math.sqrt((p["kd"] + p["ke"]) * p["mass"])
        if not 1.0 <= p["damping"] <= 5000.0:
            return None
    dead = loop_dead_time(p["period"], p["delay"], p["lag"]) / p["period"]
    memory = _logu(rng, *ratio_range) * dead
    if not 5.0 <= memory <= 1e4:
        return None
    p["forgetting"] = 1.0 - 1.0 / memory
    p["prior"] = p["ke"] * _logu(rng, 0.03, 30.0)
    return p


def _scenario(p: dict) -> Scenario:
    duration = float(round(min(8.0, 40000 * p["period"]) / p["period"]) * p["period"])
    seraji = SerajiIndirectAdaptive(
        impedance=SerajiImpedanceParams(mass=p["mass"], damping=p["damping"], stiffness=p["kd"]),
        forgetting=p["forgetting"],
        initial_stiffness=p["prior"],
    )
    environment = ReducedEnvironment(
        desired_force=Schedule.constant(p["fd"]),
        stiffness=Schedule.constant(p["ke"]),
        control_period=p["period"],
    )
    sensor = SensorParams(delay=p["delay"], lag_time_constant=p["lag"])
    return Scenario(duration=duration, environment=environment, sensor=sensor, controllers=[seraji])


def _passes_frozen_check(scenario: Scenario, p: dict) -> bool:
    """The check without the memory rule: margins pass and no servo note."""
    try:
        scenario.validate(check_stability=False)
        check_margins(scenario.stability_margins())
    except ConfigError:
        return False
    sensor = scenario.sensor
    note = seraji_servo_note(
        scenario.controllers[0],
        p["period"],
        delay=sensor.delay,
        lag_time_constant=sensor.lag_time_constant,
        stiffness=p["ke"],
    )
    return note is None


def verdict(scenario: Scenario) -> str:
    """ "fail", "off" or "ok" for one Drake run (the module docstring)."""
    fd = scenario.environment.desired_force.values[-1]
    try:
        run = simulate_controller(scenario, scenario.controllers[0])
    except DivergenceError:
        return "fail"
    if not summarize_run(run).stable:
        return "fail"
    t, f = run.columns["time"], np.asarray(run.columns["contact_force"], float)
    window = f[t >= 0.8 * t[-1]]
    if np.ptp(window) > 0.1 * fd:
        return "fail"
    return "off" if np.max(np.abs(window - fd)) > 0.1 * fd else "ok"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", choices=sorted(FAMILIES), default="broad")
    parser.add_argument("--seed", type=int, default=None)
    parser.add_argument("--draws", type=int, default=None)
    args = parser.parse_args()
    seed, count, zeta_range, ratio_range = FAMILIES[args.family]
    seed = seed if args.seed is None else args.seed
    count = count if args.draws is None else args.draws
    rng = np.random.default_rng(seed)
    rows = []
    while len(rows) < count:
        p = _draw(rng, zeta_range, ratio_range)
        if p is None:
            continue
        scenario = _scenario(p)
        if not _passes_frozen_check(scenario, p):
            continue
        memory, dead, zeta = seraji_memory(
            scenario.controllers[0],
            p["period"],
            delay=p["delay"],
            lag_time_constant=p["lag"],
            stiffness=p["ke"],
        )
        result = verdict(scenario)
        rows.append((zeta, memory / dead, result))
        print(
            f"{len(rows):4d} zeta {zeta:.3g} memory {memory:.4g} dead {dead:.3g} samples "
            f"(ratio {memory / dead:.3g}) T {p['period']:g} delay {p['delay']:.3g} lag "
            f"{p['lag']:.3g} forgetting {p['forgetting']:.5g}: {result}",
            flush=True,
        )
    print("\nfailed / draws: rows zeta, columns RLS memory / loop dead time (samples)")
    print(
        " " * 12
        + "".join(
            f"[{a:g},{b:g})".rjust(12) for a, b in zip(RATIO_BINS[:-1], RATIO_BINS[1:], strict=True)
        )
    )
    for a, b in zip(ZETA_BINS[:-1], ZETA_BINS[1:], strict=True):
        line = f"[{a:g},{b:g})".ljust(12)
        for c, d in zip(RATIO_BINS[:-1], RATIO_BINS[1:], strict=True):
            cell = [r for z, q, r in rows if a <= z < b and c <= q < d]
            line += f"{cell.count('fail')}/{len(cell)}".rjust(12)
        print(line)
    fails = sum(r == "fail" for _, _, r in rows)
    offs = sum(r == "off" for _, _, r in rows)
    print(f"{fails} of {len(rows)} failed, {offs} steady but off f_d")


if __name__ == "__main__":
    main()
