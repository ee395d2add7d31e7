"""Seraji's RLS memory against the loop dead time (``baseline_loops.seraji_memory_line``).

The audit case: T = 0.7 ms behind a 4.59 ms delay, forgetting 0.913 (memory 11.5 samples
against a loop dead time of 8.06), ζ = 0.062 on k_e = 1418 N/m. The frozen-estimate check
passes it (|z| = 0.9986); the run limit-cycles 0 <-> 2.2 N with contact loss. Forgetting
0.995 settles.
"""

import dataclasses
import functools
import itertools
import pathlib
import sys

import pytest

from avic_drake.comparison import load_gains, load_matrix
from avic_drake.control.seraji import SerajiImpedanceParams, SerajiIndirectAdaptive
from avic_drake.errors import DivergenceError
from avic_drake.plants.reduced import ReducedEnvironment
from avic_drake.scenario import Scenario, ScenarioError, apply_overrides
from avic_drake.schedule import Schedule
from avic_drake.simulation import simulate_controller
from avic_drake.summary import summarize_run
from avic_drake.sweep import replace_path
from avic_drake.systems.sensor import SensorParams
from avic_drake.tasks import expand_wildcards

AUDIT_LINE = (
    "Seraji1997: estimator mode at k_e = 1418.12 N/m, T = 0.0007 s: RLS memory 1 / (1 - "
    "forgetting) = 11.5 samples < 2 x loop dead time 8.06 samples, impedance zeta = 0.062 "
    "< 0.1 (forgetting = 0.913032)"
)


def _audit(forgetting: float = 0.9130323225284109, damping: float = 44.4209438361865):
    seraji = SerajiIndirectAdaptive(
        impedance=SerajiImpedanceParams(
            mass=9.473012988522337, damping=damping, stiffness=12144.66993370528
        ),
        forgetting=forgetting,
        initial_stiffness=45234.75508603357,
    )
    environment = ReducedEnvironment(
        control_period=0.0007,
        desired_force=Schedule.constant(1.0),
        stiffness=Schedule.constant(1418.1245972109039),
    )
    return Scenario(
        duration=3.0,
        environment=environment,
        sensor=SensorParams(delay=0.004590435093749157),
        controllers=[seraji],
    )


def test_audit_case_is_refused_with_one_line() -> None:
    scenario = _audit()
    scenario.validate(check_stability=False)
    assert scenario.refusals()[0].startswith(AUDIT_LINE)
    with pytest.raises(ScenarioError) as raised:
        scenario.validate()
    message = str(raised.value)
    assert message.startswith(AUDIT_LINE) and "\n" not in message
    assert "48 of 52" in message


def test_check_cli_refuses_the_audit_case_with_exit_2(tmp_path, capsys, monkeypatch) -> None:
    from avic_drake.cli import main

    path = tmp_path / "seraji_a30.yaml"
    path.write_text(
        "duration: 3.0\n"
        "environment:\n"
        "  control_period: 0.0007\n"
        "  desired_force: {times: [0.0], values: [1.0]}\n"
        "  stiffness: {times: [0.0], values: [1418.1245972109039]}\n"
        "sensor: {delay: 0.004590435093749157}\n"
        "controllers:\n"
        "  - !SerajiIndirectAdaptive\n"
        "    impedance: {mass: 9.473012988522337, damping: 44.4209438361865,"
        " stiffness: 12144.66993370528}\n"
        "    forgetting: 0.9130323225284109\n"
        "    initial_stiffness: 45234.75508603357\n"
    )
    monkeypatch.setattr(sys, "argv", ["avic-drake", "check", str(path)])
    with pytest.raises(SystemExit) as raised:
        sys.exit(main())
    assert raised.value.code == 2
    out, err = capsys.readouterr()
    assert "1/1 margins pass" in out and out.rstrip().endswith("REFUSED")
    (line,) = err.strip().splitlines()
    assert AUDIT_LINE in line


def test_long_memory_variant_passes_without_a_note() -> None:
    scenario = _audit(forgetting=0.995)  # 200 samples, 25 dead times
    scenario.validate()
    # The memory rule is quiet; the RLS pairing note (rls_latency 0 behind 7 samples) is not
    # this rule's (tests below).
    assert scenario.refusals() == [] and _memory_notes(scenario) == []


def _memory_notes(scenario: Scenario) -> list[str]:
    return [n for n in scenario.notes() if "set rls_latency:" not in n]


def test_between_the_damping_floors_it_is_a_note() -> None:
    scenario = _audit(damping=100.0)  # zeta = 0.139: 13 of 26 failed
    scenario.validate()
    (note,) = _memory_notes(scenario)
    assert note.startswith("Seraji1997: estimator mode at k_e = 1418.12 N/m")
    assert "zeta = 0.139 < 0.2" in note and "13 of 26" in note


def test_the_refused_side_fails_in_drake_and_the_long_memory_side_settles() -> None:
    """3 s Drake runs (about 0.3 s each): the refused memory loses contact in the last
    20 %, summary.py's rule; forgetting 0.995 is stable and within 1 % of f_d there."""
    refused = _audit()
    run = summarize_run(simulate_controller(refused, refused.controllers[0]))
    assert not run.stable and "contact lost" in run.instability
    kept = _audit(forgetting=0.995)
    run = summarize_run(simulate_controller(kept, kept.controllers[0]))
    assert run.stable and run.steady_state_error < 0.01


def test_tuned_matrix_seraji_is_neither_refused_nor_noted() -> None:
    """forgetting 0.98 (50 samples) behind the matrix's worst dead time (10 ms lag, 11.5
    samples) on b_d = 10 (zeta = 0.034): memory 4.3 dead times, above the factor 2."""
    tuned = SerajiIndirectAdaptive(
        impedance=SerajiImpedanceParams(mass=1.0, damping=10.0, stiffness=21147.0),
        forgetting=0.98,
    )
    scenario = Scenario(
        environment=ReducedEnvironment(stiffness=Schedule.constant(500.0)),
        sensor=SensorParams(lag_time_constant=0.01),
        controllers=[tuned],
    )
    assert scenario.refusals() == []
    assert not [n for n in scenario.notes() if "estimator mode" in n]
    shorter = dataclasses.replace(
        scenario, controllers=[dataclasses.replace(tuned, forgetting=0.95)]
    )
    assert shorter.refusals()  # 20 samples < 2 x 11.5


def test_a_prior_that_holds_the_force_below_the_contact_threshold_gets_a_note() -> None:
    """An audit's draw: k̂_0 = 10260 N/m on 51.6 N/m holds 0.026 N for f_d = 4.35 N, below the
    0.2 N gate, for the whole run (the RLS never starts). The note's force is the run's."""
    from avic_drake.control.baseline_loops import seraji_prior_force

    config = SerajiIndirectAdaptive(
        impedance=SerajiImpedanceParams(mass=0.2654, damping=57.5, stiffness=52130.0),
        forgetting=0.98,
        initial_stiffness=10260.0,
    )
    environment = ReducedEnvironment(
        stiffness=Schedule(times=[0.0], values=[51.58]),
        desired_force=Schedule(times=[0.0], values=[4.352]),
        control_period=5e-4,
    )
    scenario = Scenario(duration=1.0, environment=environment, controllers=[config])
    scenario.validate()
    (note,) = scenario.notes()
    assert "holds the force at 0.0262 N" in note and "never starts" in note
    run = simulate_controller(scenario, config)
    force = run.columns["contact_force"][-1]
    predicted = seraji_prior_force(config, stiffness=51.58, desired_force=4.352)
    assert force == pytest.approx(predicted, rel=0.01)
    # The matrix's tuned Seraji on its softest surface (50 N/m, f_d 5 N) is above the gate.
    tuned = SerajiIndirectAdaptive(
        impedance=SerajiImpedanceParams(mass=1.0, damping=400.0, stiffness=21147.4)
    )
    assert seraji_prior_force(tuned, stiffness=50.0, desired_force=5.0) > tuned.contact_threshold


# ----------------------------------------------------------------------------- prior peak


def _prior_peak(initial_stiffness: float) -> Scenario:
    """The audit's point seraji_3_030: 5 ms period, 1 ms delay + 1 ms lag, k_e = 79780 N/m,
    k_d = 498500 N/m and a prior of 206.5 N/m (f_d / k̂_0 = 14 mm into the surface)."""
    seraji = SerajiIndirectAdaptive(
        impedance=SerajiImpedanceParams(mass=0.4711, damping=21.07, stiffness=498500.0),
        forgetting=0.999,
        initial_stiffness=initial_stiffness,
    )
    environment = ReducedEnvironment(
        control_period=0.005,
        desired_force=Schedule.constant(2.896),
        stiffness=Schedule.constant(79780.0),
    )
    return Scenario(
        duration=1.0,
        environment=environment,
        sensor=SensorParams(delay=0.001, lag_time_constant=0.001, noise_std=0.05),
        controllers=[seraji],
    )


def test_a_first_press_that_leaves_the_envelope_unseen_is_refused() -> None:
    """The check passed it and the run diverged at t = 0.005 s (717 N against the 289.6 N
    envelope). The prior's press peaks near 1870 N and ends within the dead time
    (omega_n T_d = 10.5), so the estimator cannot cut it short."""
    scenario = _prior_peak(206.5)
    scenario.validate(check_stability=False)
    (line,) = scenario.refusals()
    assert line.startswith("Seraji1997: first press from the prior k_e = 206.5 N/m peaks at ")
    assert "above the run's force envelope 289.6 N" in line
    with pytest.raises(DivergenceError):
        simulate_controller(scenario, scenario.controllers[0])
    # A prior at the true stiffness presses to f_d: no refusal.
    assert _prior_peak(79780.0).refusals() == []


def test_no_matrix_scenario_or_tuning_candidate_meets_the_prior_peak_rule() -> None:
    """The comparison is untouched: 36 scenarios x (15 tuning candidates + the tuned gains)."""
    matrix, base = load_matrix("default", tune=False)
    (grid,) = [g for g in matrix.tuning if g.controller == "Seraji1997"]
    (seraji,) = [c for c in base.controllers if c.name == "Seraji1997"]
    paths = [p.path for p in grid.parameters]
    grids = itertools.product(*(p.grid_values() for p in grid.parameters))
    configs = [
        functools.reduce(lambda c, pv: replace_path(c, *pv), zip(paths, v, strict=True), seraji)
        for v in grids
    ]
    tuned = load_gains(pathlib.Path(__file__).parent.parent / "docs/comparison_tuned_gains.yaml")
    configs.append(
        functools.reduce(lambda c, pv: replace_path(c, *pv), tuned["Seraji1997"].items(), seraji)
    )
    assert len(configs) == 16
    for entry in matrix.scenarios:
        for config in configs:
            scenario = dataclasses.replace(base, controllers=[config])
            sets = [a for s in entry.set for a in expand_wildcards(s, scenario)]
            scenario = apply_overrides(scenario, sets=sets)
            assert scenario._seraji_prior_peak_lines() == [], (entry.name, config)


# ----------------------------------------------------------------------------- RLS latency


def _behind_a_delay(rls_latency: int) -> Scenario:
    """The audit's point seraji_3_010: 0.5 ms period behind a 5 ms delay (10 samples)."""
    seraji = SerajiIndirectAdaptive(
        impedance=SerajiImpedanceParams(mass=0.3312, damping=30.7, stiffness=127300.0),
        forgetting=0.999,
        initial_stiffness=2985.0,
        rls_latency=rls_latency,
    )
    environment = ReducedEnvironment(
        control_period=0.0005,
        desired_force=Schedule.constant(28.55),
        stiffness=Schedule.constant(4837.0),
    )
    return Scenario(
        duration=1.0,
        environment=environment,
        sensor=SensorParams(delay=0.005),
        controllers=[seraji],
    )


def test_an_rls_aligned_with_the_sensor_settles_where_the_unaligned_one_diverged() -> None:
    """Unaligned (rls_latency 0), the RLS fits each force against a position 10 samples too new
    and the run diverges at 8 ms (4400 N); aligned it settles, and only the unaligned one
    gets the note."""
    unaligned, aligned = _behind_a_delay(0), _behind_a_delay(10)
    (note,) = [n for n in unaligned.notes() if "rls_latency" in n]
    assert "about 10 sample(s) behind the command" in note and "set rls_latency: 10" in note
    assert not [n for n in aligned.notes() if "rls_latency" in n]
    with pytest.raises(DivergenceError):
        simulate_controller(unaligned, unaligned.controllers[0])
    run = simulate_controller(aligned, aligned.controllers[0])
    (segment,) = summarize_run(run).segments
    assert segment.settled and segment.steady_state_error <= 0.002 * 28.55


@pytest.mark.parametrize("value", [-1, 1.5, 101, True, float("nan")])
def test_rls_latency_is_a_bounded_whole_number_of_samples(value) -> None:
    with pytest.raises(ScenarioError, match=r"Seraji1997\.rls_latency must be an integer"):
        _behind_a_delay(0).__class__(
            environment=ReducedEnvironment(),
            controllers=[SerajiIndirectAdaptive(rls_latency=value)],
        ).validate(check_stability=False)
