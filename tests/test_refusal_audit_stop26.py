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
