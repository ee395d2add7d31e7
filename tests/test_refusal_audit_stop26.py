"""A fresh refusal audit (stop 26, about 400 scenarios the check passed or refused): what it
found that the load did not see, now seen.

- A settled loop met by a large step up of k_e at a fixed penetration carries the step's
  force at once (50 -> 5000 N/m on 5 N: 500 N); the watchdog's envelope, 100 x the largest
  f_d, called that "diverged" (exit 3) although the run settles 0.1 s later.
- Seraji1997's first-press rules ignored the reduced plant's ``reference_offset``: a
  surface given 20 mm too deep made 731 N where the rule predicted 34.9 N (exit 3 after
  ``check`` passed), and one given 20 mm short never pressed with no word.
"""

from __future__ import annotations

import numpy as np
import pytest

from avic_drake import cli
from avic_drake.control.baseline_loops import seraji_prior_force
from avic_drake.control.config import (
    AdaptiveVariableImpedance,
    SerajiIndirectAdaptive,
)
from avic_drake.control.seraji import SerajiImpedanceParams
from avic_drake.errors import DivergenceError
from avic_drake.plants.reduced import ReducedEnvironment
from avic_drake.scenario import Scenario, ScenarioError, load_scenario
from avic_drake.schedule import Schedule
from avic_drake.simulation import simulate_controller
from avic_drake.summary import summarize_run
from avic_drake.systems.watchdog import force_envelope

F_D = 5.0


def _step_scenario(ratio: float) -> Scenario:
    environment = ReducedEnvironment(
        desired_force=Schedule.constant(F_D),
        stiffness=Schedule(times=[0.0, 1.0], values=[50.0, 50.0 * ratio]),
    )
    scenario = Scenario(
        duration=2.0, environment=environment, controllers=[AdaptiveVariableImpedance(name="AVIC")]
    )
    scenario.validate()
    return scenario


def test_the_force_scale_is_the_largest_fd_times_the_largest_step_up() -> None:
    environment = ReducedEnvironment(
        desired_force=Schedule(times=[0.0, 1.0], values=[2.0, 8.0]),
        stiffness=Schedule(times=[0.0, 1.0, 2.0, 3.0], values=[1e3, 1e5, 50.0, 500.0]),
    )
    assert environment.force_scale() == pytest.approx(8.0 * 100.0)  # 1e3 -> 1e5, not 50 -> 500
    assert ReducedEnvironment().force_scale() == 5.0  # no step: the largest f_d
    down = ReducedEnvironment(stiffness=Schedule(times=[0.0, 1.0], values=[1e4, 1e3]))
    assert down.force_scale() == 5.0  # a step down lowers the force


@pytest.mark.parametrize("ratio", [100.0, 200.0])
def test_a_large_stiffness_step_on_a_settled_press_is_not_a_divergence(ratio) -> None:
    """The robust AVIC settled on 50 N/m, then k_e x100 / x200 at 1 s: the force jumps to
    about ratio x f_d (above the old envelope of 500 N at x200) and the run settles again;
    the summary calls it stable (its bound scales the same way)."""
    scenario = _step_scenario(ratio)
    run = simulate_controller(scenario, scenario.controllers[0])
    force = run.columns["contact_force"]
    t = run.columns["time"]
    before = force[(t > 0.9) & (t < 1.0)]
    assert np.abs(before - F_D).max() < 0.05 * F_D  # settled before the step
    assert force.max() > 0.9 * ratio * F_D
    if ratio == 200.0:
        assert force.max() > force_envelope(F_D)  # what the old envelope stopped
    assert np.abs(force[t > 1.8] - F_D).max() < 0.02 * F_D  # settled again
    summary = summarize_run(run, force_scale=scenario.environment.force_scale())
    assert summary.stable, summary.instability


def test_the_scaled_envelope_still_stops_a_force_beyond_it() -> None:
    """The scale moves the envelope, not the watchdog: 100 x (f_d x the step) is the limit
    of both force columns, and a logged sample beyond it is the violation named."""
    from avic_drake.systems.watchdog import first_violation_in_log, log_envelope

    environment = _step_scenario(200.0).environment
    names = ("measured_force", "contact_force", "commanded_position")
    envelope = log_envelope(names, environment.force_scale())
    limit = 100.0 * F_D * 200.0
    assert envelope.element_limits[:2] == (limit, limit)
    t = np.arange(4) * 1e-3
    rows = np.zeros((3, 4))
    rows[1, 2] = 0.99 * limit
    assert first_violation_in_log(t, rows, envelope) is None
    rows[1, 3] = 1.01 * limit
    violation = first_violation_in_log(t, rows, envelope)
    assert violation is not None and violation.signal.endswith("contact_force")
    assert violation.time == pytest.approx(3e-3)


def _seraji(tmp_path, offset: float, **fields) -> str:
    impedance = fields.pop("impedance")
    path = tmp_path / "seraji.yaml"
    path.write_text(
        "description: seraji\nduration: 4.0\nenvironment:\n"
        f"  desired_force: {{times: [0.0], values: [1.0]}}\n"
        f"  stiffness: {{times: [0.0], values: [{fields.pop('stiffness')}]}}\n"
        f"  reference_offset: {offset}\n"
        "controllers:\n"
        f"  - !SerajiIndirectAdaptive {{name: Seraji1997, impedance: {impedance}, "
        f"forgetting: {fields.pop('forgetting')}}}\n"
    )
    return str(path)


def test_a_surface_given_too_deep_is_refused_at_load(tmp_path) -> None:
    """The audit's case (f_d 1 N, k_d 6.6e5, k_e 3.7e4 N/m, the surface given 20 mm too
    deep): refused in one line that names the offset; with the check off it diverges."""
    path = _seraji(
        tmp_path,
        0.02,
        stiffness=36750.26,
        impedance="{mass: 1.138, damping: 833.671, stiffness: 660300.0}",
        forgetting=0.935625,
    )
    with pytest.raises(
        ScenarioError, match=r"first press .*20 mm off \(reference_offset\), above the run's"
    ):
        load_scenario(path)
    _, unchecked = load_scenario(path, check_stability=False)
    with pytest.raises(DivergenceError):
        simulate_controller(unchecked, unchecked.controllers[0])
    # The same surface given where it is loads (the press then stays in the envelope).
    load_scenario(path, sets=["environment.reference_offset=0.0"])


def test_a_surface_given_too_short_gets_the_never_presses_note(tmp_path) -> None:
    """20 mm short on 206 N/m: the impedance settles in free space, the RLS never starts;
    the note says so, and the run's force stays at 0 for its 4 s."""
    path = _seraji(
        tmp_path,
        -0.02,
        stiffness=206.47,
        impedance="{mass: 0.8215, damping: 51.678, stiffness: 5030.0}",
        forgetting=0.999023,
    )
    _, scenario = load_scenario(path)
    (note,) = [n for n in scenario.notes() if "never starts" in n]
    assert "holds the force at 0 N" in note and "-20 mm off (reference_offset)" in note
    run = simulate_controller(scenario, scenario.controllers[0])
    assert run.columns["contact_force"].max() == 0.0
    _, given = load_scenario(path, sets=["environment.reference_offset=0.0"])
    assert not [n for n in given.notes() if "never starts" in n]


def test_the_prior_force_with_an_offset_is_the_impedance_equilibrium() -> None:
    """f = k_e max(f_d (1 + k_d / k̂_0) + k_d δ, 0) / (k_d + k_e) against the static balance
    k_d (x - x_r) + k_e (x - x_e) = f_d solved directly."""
    config = SerajiIndirectAdaptive(
        name="S", impedance=SerajiImpedanceParams(mass=1.0, damping=400.0, stiffness=2e4)
    )
    k_d, k_0 = config.impedance.stiffness, config.initial_stiffness
    for k_e, f_d, offset in [(500.0, 5.0, 0.0), (500.0, 5.0, 0.01), (3e4, 2.0, 0.002)]:
        x_r = offset + f_d / k_0  # x_e = 0
        x = (f_d + k_d * x_r) / (k_d + k_e)
        expected = k_e * max(x, 0.0)
        got = seraji_prior_force(config, stiffness=k_e, desired_force=f_d, reference_offset=offset)
        assert got == pytest.approx(expected, rel=1e-12)
    # Short of the surface: free space, x = x_r + f_d / k_d < 0.
    assert (
        seraji_prior_force(config, stiffness=500.0, desired_force=5.0, reference_offset=-0.01) == 0
    )


# The ringing tail: the check's poles passed IC, Duan2018 and Jung2004 loops at ζ 0.01-0.1
# decaying at 1.0-1.5 1/s (the ringing floor is 1 1/s) whose runs still swung 2-24 % about
# f_d at the end of a 3-4 s segment. The sampled loop's step response, per segment, now
# refuses a swing above RINGING_TAIL_FACTOR settling bands and notes a smaller one.

DUAN = (
    "!DuanAdaptiveImpedance {name: Duan2018, impedance: {mass: 1.9543, damping: 283.201}, "
    "sigma: 0.094238}"
)
IC_LIGHT = "!ConstantImpedance {name: IC, impedance: {mass: 3.896, damping: 26.85}}"
JUNG = (
    "!JungAdaptiveReference {name: Jung2004, impedance: {mass: 5.3616, damping: 407.901}, "
    "eta: 0.469442}"
)


def _ringing(tmp_path, controller: str, forces: str, stiffness: str, period: float, duration):
    path = tmp_path / "ringing.yaml"
    path.write_text(
        f"description: ringing\nduration: {duration}\nenvironment:\n"
        f"  desired_force: {forces}\n  stiffness: {stiffness}\n  control_period: {period}\n"
        f"controllers:\n  - {controller}\n"
    )
    return str(path)


def _tails(scenario) -> list[float]:
    """Each segment's max |f - f_d| / f_d over its last 20 %, from a Drake run [%]."""
    columns = simulate_controller(scenario, scenario.controllers[0]).columns
    t, f, f_d = columns["time"], columns["contact_force"], columns["desired_force"]
    starts = scenario.environment.segment_times(scenario.duration)
    tails = []
    for start, end in zip(starts, [*starts[1:], scenario.duration], strict=True):
        window = (t >= start + 0.8 * (end - start)) & (t < end)
        tails.append(100 * float(np.abs(f[window] - f_d[window]).max() / f_d[window].max()))
    return tails


def _swing(line: str) -> float:
    import re

    return float(re.search(r"still swings ([0-9.]+) %", line).group(1))


def test_a_ringing_tail_beyond_twice_the_band_is_refused_in_one_line(tmp_path) -> None:
    """Duan2018 at σ = 0.094 on 2608 N/m (then 26078 N/m at 3 s): its first segment's tail
    swings 6.4 % about f_d, in the check's step response and in the Drake run alike; the
    line names the controller, the mode, the k_e and the pole."""
    path = _ringing(
        tmp_path,
        DUAN,
        "{times: [0.0], values: [1.0]}",
        "{times: [0.0, 3.0], values: [2607.8, 26078.0]}",
        0.001,
        6.0,
    )
    with pytest.raises(ScenarioError) as refused:
        load_scenario(path)
    line = str(refused.value)
    assert "Duan2018: adaptive-damping mode rings at k_e = 2607.8 N/m" in line
    assert "sampled pole z = " in line and "zeta = " in line and "\n" not in line
    _, unchecked = load_scenario(path, check_stability=False)
    first, second = _tails(unchecked)
    assert _swing(line) == pytest.approx(first, abs=0.1)
    assert first > 4.0 > 0.1 > second  # the stiff segment settles; the soft one rings


def test_a_swing_within_twice_the_band_loads_with_a_note(tmp_path, capsys) -> None:
    """IC at b_d = 26.85, m_d = 3.9 on 37566 N/m (ζ = 0.011, 1.04 1/s): the tail swings
    3.6 %, outside the ±2 % band but within twice it (where the linear loop may over-predict
    a clamped or contact-losing run): a note naming the swing, not a refusal."""
    path = _ringing(
        tmp_path,
        IC_LIGHT,
        "{times: [0.0], values: [5.0]}",
        "{times: [0.0], values: [37566.3]}",
        0.001,
        4.0,
    )
    _, scenario = load_scenario(path)
    (note,) = scenario.settling_notes()
    assert note.startswith("IC: IC mode may ring at k_e = 37566.3 N/m")
    (tail,) = _tails(scenario)
    assert _swing(note) == pytest.approx(tail, abs=0.15)
    assert 2.0 < tail < 4.0
    # `run` says it too (a slow approach it leaves to `check`).
    assert scenario.ringing_notes() == [note]
    assert cli.main(["run", path, "--output", str(tmp_path / "out")]) == 0
    assert f"avic-drake: note: {note}" in capsys.readouterr().err
    _, paper = load_scenario("paper_6_1")
    assert paper.settling_notes() and not paper.ringing_notes()  # IC's slow approach


def test_an_fd_step_down_is_checked_at_its_own_size(tmp_path) -> None:
    """Jung2004 on 1353 N/m: the first press to 1 N ends 2.8 % off (a note alone), but the
    step to 0.25 N swings three times its own f_d about it, and the run's tail there is
    14 %: refused; with f_d held at 1 N the same loop loads with its note."""
    stiffness = "{times: [0.0], values: [1353.08]}"
    path = _ringing(
        tmp_path, JUNG, "{times: [0.0, 3.0], values: [1.0, 0.25]}", stiffness, 0.002, 6.0
    )
    with pytest.raises(
        ScenarioError, match=r"the step a segment starts with \(3 x its f_d\) still swings"
    ):
        load_scenario(path)
    _, unchecked = load_scenario(path, check_stability=False)
    first, second = _tails(unchecked)
    assert 2.0 < first < 4.0 and second > 4.0
    held = _ringing(tmp_path, JUNG, "{times: [0.0], values: [1.0]}", stiffness, 0.002, 3.0)
    _, scenario = load_scenario(held)
    (note,) = scenario.settling_notes()
    assert "may ring" in note
