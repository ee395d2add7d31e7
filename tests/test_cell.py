"""The multibody trimming cell: build errors, supervisor logic, sensing, faults, smoke runs.

Simulations here are SHORT variants (a fast move, 10 mm standoff, sub-second holds), each
built once per module; the full-length acceptance check is marked slow.
"""

import csv
import dataclasses
import json
import pathlib

import numpy as np
import pytest
from pydrake.math import RigidTransform

from avic_drake import cli
from avic_drake.cell.builder import MakeTrimmingCell
from avic_drake.cell.config import CellConfigError, SupportElement, SupportVisit, TrimmingCell
from avic_drake.cell.models import MODELS_DIR, ModelError
from avic_drake.cell.panel_push import PanelPush
from avic_drake.cell.sequencing import (
    Phase,
    SupervisorParams,
    SupervisorState,
    SupportSequence,
    VisitPlan,
    supervisor_step,
)
from avic_drake.cell.supervisor import SupportSupervisor
from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
from avic_drake.control.impedance import ImpedanceParams
from avic_drake.control.pi import PiParams
from avic_drake.control.switching import SwitchParams
from avic_drake.scenario import Scenario, ScenarioError, load_scenario
from avic_drake.simulation import LOG_COLUMNS, simulate_controller
from avic_drake.systems.force_gate import ForceControlGate
from avic_drake.systems.sensor import SensorParams
from avic_drake.visualization import RecordingMeshcat

IMPEDANCE = ImpedanceParams(mass=1.0, damping=400.0, max_velocity=0.05)
IC = ConstantImpedance(name="IC", impedance=IMPEDANCE)
# The cell keeps the paper's absolute law (as trimming_cell*.yaml): no schedule, no dwell.
AVIC = AdaptiveVariableImpedance(
    name="AVIC",
    schedule=False,
    impedance=IMPEDANCE,
    pi=PiParams(kp=20.0, ki=2.0),
    switch=SwitchParams(min_dwell=0),
)


def QuickCell(*, hold: float = 0.8, pushes: list[PanelPush] | None = None) -> TrimmingCell:
    """support_robot_1 at support point 1 only: contact at ~1.2 s, then a ``hold`` s hold.

    (contact at 1.21 s with the default 3 mm surface error, so a 0.8 s hold ends by 2.3 s)
    """
    cell = TrimmingCell(
        support_elements=[
            SupportElement(
                robot="support_robot_1",
                visits=[SupportVisit(support_point="support_point_1", hold_duration=hold)],
            )
        ],
        supervisor=SupervisorParams(standoff=0.010, move_speed=0.5, min_move_duration=0.3),
        panel_pushes=pushes or [],
    )
    cell.visualization.record = False
    return cell


def QuickScenario(cell: TrimmingCell) -> Scenario:
    scenario = Scenario(duration=2.3, environment=cell, controllers=[IC])
    scenario.validate()
    return scenario


# ----------------------------------------------------------------------------- build errors


def test_missing_directives_file_is_named(tmp_path: pathlib.Path) -> None:
    cell = TrimmingCell(directives=str(tmp_path / "no_such_cell.dmd.yaml"))
    with pytest.raises(ModelError, match="no_such_cell.dmd.yaml"):
        MakeTrimmingCell(cell=cell, sensor=SensorParams(), controller=IC)


def test_invalid_model_file_is_named(tmp_path: pathlib.Path) -> None:
    broken = tmp_path / "broken_support.sdf"
    broken.write_text("<sdf version='1.9'><model name='x'><link name='a'></model></sdf>")
    text = (MODELS_DIR / "cell.dmd.yaml").read_text()
    text = text.replace("package://avic_drake_models/support_robot.sdf", f"file://{broken}", 1)
    directives = tmp_path / "cell_broken.dmd.yaml"
    directives.write_text(text)
    with pytest.raises(ModelError, match="broken_support.sdf"):
        MakeTrimmingCell(
            cell=TrimmingCell(directives=str(directives)), sensor=SensorParams(), controller=IC
        )


def _MovedRobotDirectives(tmp_path: pathlib.Path) -> pathlib.Path:
    text = (MODELS_DIR / "cell.dmd.yaml").read_text()
    assert "translation: [0.0, -1.15, 0.0]" in text
    directives = tmp_path / "cell_far.dmd.yaml"
    directives.write_text(
        text.replace("translation: [0.0, -1.15, 0.0]", "translation: [0.0, -3.5, 0.0]")
    )
    return directives


def test_unreachable_support_point_fails_before_simulation(tmp_path: pathlib.Path) -> None:
    cell = QuickCell()
    cell.directives = str(_MovedRobotDirectives(tmp_path))
    with pytest.raises(CellConfigError, match="support_robot_1 cannot reach support_point_1"):
        MakeTrimmingCell(cell=cell, sensor=SensorParams(), controller=IC)


def test_unreachable_support_point_is_a_user_error_in_the_cli(
    tmp_path: pathlib.Path, capsys: pytest.CaptureFixture
) -> None:
    scenario = tmp_path / "far.yaml"
    scenario.write_text(
        "environment: !TrimmingCell\n"
        f"  directives: {_MovedRobotDirectives(tmp_path)}\n"
        "controllers:\n  - !ConstantImpedance\n    name: IC\n"
        "    impedance: {max_velocity: 0.05}\n"
    )
    assert cli.main(["run", str(scenario), "--output", str(tmp_path / "out")]) == 2
    assert "support_robot_1 cannot reach support_point_1" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_cell_validation_names_fields() -> None:
    with pytest.raises(CellConfigError, match=r"support_elements\[0\]\.robot"):
        TrimmingCell(support_elements=[SupportElement(robot="milling_robot")]).validate()
    bad_point = SupportElement(visits=[SupportVisit(support_point="trim_start")])
    with pytest.raises(CellConfigError, match="support_point"):
        TrimmingCell(support_elements=[bad_point]).validate()
    with pytest.raises(CellConfigError, match="surface_position_error"):
        TrimmingCell(
            support_elements=[SupportElement(visits=[SupportVisit(surface_position_error=0.05)])]
        ).validate()
    # The cell needs a bounded re-approach speed.
    with pytest.raises(ScenarioError, match="max_velocity"):
        Scenario(environment=TrimmingCell(), controllers=[ConstantImpedance()]).validate()
    # The plant's step is the control period: a coarse one is refused, a valid one used.
    coarse = TrimmingCell()
    coarse.plant_config.time_step = 0.02
    with pytest.raises(ScenarioError, match="time_step"):
        Scenario(environment=coarse, controllers=[IC]).validate()
    fine = TrimmingCell()
    fine.plant_config.time_step = 2e-3
    assert fine.control_period == 2e-3


def test_visits_after_the_run_ends_are_noted_and_a_run_with_none_is_refused() -> None:
    late = SupportElement(
        visits=[SupportVisit(start_time=0.0), SupportVisit(start_time=30.0, hold_duration=1.0)]
    )
    scenario = Scenario(
        duration=19.0, environment=TrimmingCell(support_elements=[late]), controllers=[IC]
    )
    scenario.validate(check_stability=False)
    (note,) = [n for n in scenario.notes() if "visits[1]" in n]
    assert "starts at t = 30 s, at or after the run's end (duration = 19 s)" in note
    assert "no row in the table" in note
    # Nothing before the end: the run would only park the robots.
    none = SupportElement(visits=[SupportVisit(start_time=19.0)])
    with pytest.raises(ScenarioError, match=r"no support visit starts before the run ends"):
        Scenario(
            duration=19.0, environment=TrimmingCell(support_elements=[none]), controllers=[IC]
        ).validate(check_stability=False)


# ----------------------------------------------------------------------------- supervisor


def _Supervisor(**kwargs) -> tuple[SupportSequence, SupervisorState]:
    params = SupervisorParams(**kwargs)
    visit = VisitPlan(
        support_point="support_point_1",
        point_index=0,
        X_WA=RigidTransform(),
        surface_estimate=0.003,
        hold_duration=1.0,
        start_time=0.0,
    )
    sequence = SupportSequence(params, [visit], RigidTransform([0, -0.3, 0.9]))
    state = dataclasses.replace(
        SupervisorState(), phase=Phase.APPROACH, nominal_reference=-params.standoff
    )
    return sequence, state


def test_supervisor_contact_hold_retract() -> None:
    supervisor, state = _Supervisor()
    state = supervisor_step(supervisor, state, 0.0, 0.0, -0.03)
    assert state.phase == Phase.APPROACH and state.desired_force == 0.0
    assert state.nominal_reference == pytest.approx(-0.03 + 0.020e-3)
    state = supervisor_step(supervisor, state, 0.5, 1.5, 0.0)  # contact
    assert state.phase == Phase.HOLD and state.desired_force == 15.0
    assert state.contact_time == 0.5
    state.nominal_reference = 0.0  # contact near the true surface
    for k in range(400):  # the reference keeps going to x̂_e = 3 mm and stops there
        state = supervisor_step(supervisor, state, 0.5 + k * 1e-3, 15.0, 0.003)
    assert state.nominal_reference == pytest.approx(0.003)
    state = supervisor_step(supervisor, state, 1.5, 15.0, 0.003)
    assert state.phase == Phase.RETRACT and state.desired_force == 0.0
    assert state.holds[0].complete and state.holds[0].end == 1.5


def test_supervisor_contact_loss_reapproaches() -> None:
    supervisor, state = _Supervisor()
    state = supervisor_step(supervisor, state, 0.1, 2.0, 0.0)
    for k in range(1, 52):
        state = supervisor_step(supervisor, state, 0.2 + k * 1e-3, 0.2, 0.0)  # force below 1 N
    assert state.phase == Phase.HOLD  # 50 ms is not yet "lost"
    state = supervisor_step(supervisor, state, 0.253, 0.2, 0.0)
    assert state.phase == Phase.REAPPROACH and state.desired_force == 15.0
    assert "contact lost" in state.events[-1].text
    state = supervisor_step(supervisor, state, 0.4, 5.0, 0.0)
    assert state.phase == Phase.HOLD and state.contact_time == 0.4
    assert "contact regained" in state.events[-1].text


def test_supervisor_reports_a_hold_still_running() -> None:
    """A run that stops mid-hold (e.g. --duration) still reports that hold, as incomplete."""
    supervisor, state = _Supervisor()
    state = supervisor_step(supervisor, state, 0.5, 1.5, 0.0)  # contact
    supervisor = SupportSupervisor(supervisor.params, supervisor.visits, supervisor.X_W_home)
    context = supervisor.CreateDefaultContext()
    context.SetTime(0.8)
    context.get_mutable_abstract_state(0).set_value(state)
    (record,) = supervisor.holds(context)
    assert (record.contact_time, record.end, record.complete) == (0.5, 0.8, False)


def test_forward_search_stops_at_the_reach_depth() -> None:
    """The surface is farther than told and never found: retract, do not drive on."""
    supervisor, state = _Supervisor()
    state.nominal_reference = 0.003  # at x̂_e, no contact: searching under force control
    state = supervisor_step(supervisor, state, 0.1, 0.0, 0.003)
    assert state.desired_force == 15.0 and state.phase == Phase.APPROACH
    state = supervisor_step(supervisor, state, 0.2, 0.0, 0.039)
    assert state.phase == Phase.APPROACH
    state = supervisor_step(supervisor, state, 0.3, 0.0, 0.041)  # past reach_depth = 40 mm
    assert state.phase == Phase.SAFETY_RETRACT and state.desired_force == 0.0
    assert "no contact within reach_depth = 40 mm" in state.events[-1].text


def test_force_control_gate_zeroes_the_error_while_no_force_is_commanded() -> None:
    gate = ForceControlGate()
    context = gate.CreateDefaultContext()
    gate.GetInputPort("measured_force").FixValue(context, [0.3])  # pad inertia in a move
    gate.GetInputPort("desired_force").FixValue(context, [0.0])
    assert gate.GetOutputPort("gated_force").Eval(context)[0] == 0.0  # e_f = 0
    gate.GetInputPort("desired_force").FixValue(context, [15.0])
    assert gate.GetOutputPort("gated_force").Eval(context)[0] == 0.3


def test_safety_limit_below_the_hold_force_is_refused() -> None:
    with pytest.raises(ValueError, match="safety_force_limit"):
        SupervisorParams(hold_force=15.0, safety_force_limit=10.0).validate()


def test_supervisor_safety_limit_on_desired_and_measured_force() -> None:
    # Below the hold force is refused at load (above); the supervisor still guards f_d.
    supervisor, state = _Supervisor(hold_force=15.0, safety_force_limit=10.0)
    state = supervisor_step(supervisor, state, 0.1, 2.0, 0.0)  # contact: f_d = 15 N > 10 N limit
    state = supervisor_step(supervisor, state, 0.101, 2.0, 0.0)
    assert state.phase == Phase.SAFETY_RETRACT and state.desired_force == 0.0
    assert "safety limit: desired force 15.00 N > 10.00 N" in state.events[-1].text
    supervisor, state = _Supervisor()
    state = supervisor_step(supervisor, state, 0.1, 2.0, 0.0)
    state = supervisor_step(supervisor, state, 0.2, 46.0, 0.0)  # measured > 3 x 15 N
    assert state.phase == Phase.SAFETY_RETRACT
    assert "measured force 46.00 N > 45.00 N" in state.events[-1].text
    for k in range(2000):
        state = supervisor_step(supervisor, state, 0.2 + k * 1e-3, 0.0, -0.031)
        if state.phase != Phase.SAFETY_RETRACT:
            break
    assert state.phase == Phase.MOVE and state.visit == 1  # remaining visits dropped: home


# ----------------------------------------------------------------------------- simulations


@pytest.fixture(scope="module")
def hold_run():
    scenario = QuickScenario(QuickCell(hold=0.8))
    return simulate_controller(scenario, IC, duration=2.3)


def test_short_hold_log_columns_and_phases(hold_run) -> None:
    columns = hold_run.columns
    assert list(columns)[: len(LOG_COLUMNS)] == list(LOG_COLUMNS)
    for name in ("phase", "reference_position", "pad_position", "tracking_error"):
        assert name in columns
    phases = set(np.unique(columns["phase"]).astype(int))
    assert {Phase.MOVE, Phase.APPROACH, Phase.HOLD} <= phases
    # f_d is 0 while no force is commanded, the hold force in the hold.
    hold = columns["phase"] == Phase.HOLD
    assert np.all(columns["desired_force"][columns["phase"] == Phase.APPROACH] == 0.0)
    assert np.all(columns["desired_force"][hold] == 15.0)
    (record,) = hold_run.holds
    assert record.support_point == "support_point_1" and record.complete
    assert 0.8 < record.segment.start < 1.6
    # The inner loop tracks the normal command to within a millimetre in contact.
    assert record.tracking_error_max < 1e-3
    assert any("contact at support_point_1" in e.text for e in hold_run.events)


def test_wrist_sensor_agrees_with_contact_results(hold_run) -> None:
    """F/T (weld reaction, sensor frame) vs hydroelastic contact force on the pad.

    During the hold's second half the pad barely accelerates along n (and gravity is normal
    to n), so they agree to within m_pad |a·n| + the cutting-force ripple's inertial share:
    0.05 N (measured: ~0.01 N).
    """
    c = hold_run.columns
    record = hold_run.holds[0]
    start, end = record.segment.start, record.segment.end
    window = (c["time"] > 0.5 * (start + end)) & (c["time"] < end)
    assert c["contact_force"][window].mean() > 10.0
    np.testing.assert_allclose(c["measured_force"][window], c["contact_force"][window], atol=0.05)
    # Out of contact both are ~0 (the pad's inertia alone reads a few 0.01 N while it moves).
    free = c["phase"] == Phase.MOVE
    assert np.all(np.abs(c["contact_force"][free]) < 1e-9)
    assert np.all(np.abs(c["measured_force"][free]) < 0.5)


def test_contact_lost_during_hold_reapproaches() -> None:
    # Pull the panel away from the pad (+y) faster than the bounded impedance speed.
    push = PanelPush(start=1.6, duration=0.15, force=[0.0, 40.0, 0.0], frame="support_point_1")
    scenario = QuickScenario(QuickCell(hold=1.5, pushes=[push]))
    run = simulate_controller(scenario, IC, duration=2.5)
    events = " | ".join(str(e) for e in run.events)
    assert "contact lost at support_point_1, re-approaching" in events
    assert "contact regained at support_point_1" in events
    phases = run.columns["phase"]
    reapproach = phases == Phase.REAPPROACH
    assert reapproach.any() and np.all(run.columns["desired_force"][reapproach] == 15.0)
    # The re-approach speed is bounded by max_velocity (0.05 m/s).
    dx = np.diff(run.columns["commanded_position"]) / 1e-3
    assert np.abs(dx[reapproach[1:]]).max() <= 0.05 + 0.021  # + the reference's own speed
    assert Phase.HOLD in set(phases[np.nonzero(reapproach)[0][-1] + 1 :].astype(int))
    assert not any("safety" in e.text for e in run.events)


def test_safety_limit_retracts_and_is_reported(tmp_path: pathlib.Path) -> None:
    # Push the panel onto the pad (-y): the measured force exceeds 3 x 15 N.
    push = PanelPush(start=1.6, duration=0.3, force=[0.0, -80.0, 0.0], frame="support_point_1")
    scenario = QuickScenario(QuickCell(hold=1.5, pushes=[push]))
    run = simulate_controller(scenario, IC, duration=2.2)
    (event,) = [e for e in run.events if "safety limit" in e.text]
    assert "measured force" in event.text and "> 45.00 N" in event.text
    assert event.source == "support_robot_1" and 1.6 <= event.time < 1.9
    after = run.columns["phase"] == Phase.SAFETY_RETRACT
    assert after.any() and np.all(run.columns["desired_force"][after] == 0.0)
    from avic_drake.outputs import metrics_document
    from avic_drake.simulation import ScenarioRun

    document = metrics_document(ScenarioRun(name="x", scenario=scenario, runs=[run]))
    assert any("safety limit" in e for e in document["controllers"]["IC"]["events"])


def test_recorded_runs_share_one_meshcat_server() -> None:
    """Every recorded run used to start its own Meshcat server, which stayed alive with its
    diagram (Drake keeps Python LeafSystems alive, drake#22515): a process that recorded
    100 cell runs ran out of ports. The recording server is one per process, cleared
    before each build, and each run still gets its own replay."""
    _, scenario = load_scenario("trimming_cell")
    assert scenario.environment.visualization.record
    first = simulate_controller(scenario, scenario.controllers[0], duration=0.05)
    second = simulate_controller(scenario, scenario.controllers[1], duration=0.05)
    assert first.replay_html and second.replay_html
    server = RecordingMeshcat()
    handle = scenario.environment.MakeSimulation(
        sensor=scenario.sensor, controller=scenario.controllers[1]
    )
    assert handle.meshcat is server and server.port() == RecordingMeshcat().port()


# ----------------------------------------------------------------------------- smoke runs


@pytest.mark.parametrize("name", ["trimming_cell", "trimming_cell_alternating"])
def test_cell_scenario_smoke_run(name: str, tmp_path: pathlib.Path) -> None:
    _, scenario = load_scenario(name)
    assert isinstance(scenario.environment, TrimmingCell)
    output = cli.run(name, output=tmp_path, duration=0.3)
    for controller in ("IC", "AVIC"):
        with open(output / f"{controller}.csv") as f:
            header = next(csv.reader(f))
        assert header[: len(LOG_COLUMNS)] == list(LOG_COLUMNS)
        assert {"phase", "reference_position", "tracking_error", "cutting_force_normal"} <= set(
            header
        )
    if name == "trimming_cell_alternating":
        assert "support_robot_2.measured_force" in header
    metrics = json.loads((output / "metrics.json").read_text())
    for controller in ("IC", "AVIC"):
        replay = output / f"replay_{controller}.html"
        assert replay.is_file() and replay.stat().st_size < 50e6
        assert "<html" in replay.read_text()[:2000].lower()
        assert metrics["controllers"][controller]["replay"] == replay.name
        # The run stopped at 0.3 s: the wall time and its factor agree with that.
        report = metrics["controllers"][controller]
        assert report["real_time_factor"] == pytest.approx(0.3 / report["wall_time_s"])
    assert not (output / "replay.html").exists()
    assert (output / "force.png").is_file()


# ----------------------------------------------------------------------------- acceptance


def _holds_from_csv(path: pathlib.Path) -> list[dict]:
    """Hold metrics recomputed from a CSV log alone: a hold is a run of desired_force > 0."""
    with open(path) as handle:
        rows = list(csv.reader(handle))
    data = np.array(rows[1:], dtype=float)
    column = {name: data[:, i] for i, name in enumerate(rows[0])}
    t, f, fd = column["time"], column["measured_force"], column["desired_force"]
    on = np.flatnonzero(np.diff((fd > 0).astype(int)))
    starts, ends = on[0::2] + 1, on[1::2] + 1
    holds = []
    for start, end in zip(starts, ends, strict=False):
        target = fd[start]
        window = slice(start, end)
        last = slice(end - (end - start) // 5, end)
        half = slice((start + end) // 2, end)
        holds.append(
            {
                "t0": t[start],
                "overshoot": max(f[window].max() - target, 0.0),
                "ss_percent": 100 * np.mean(np.abs(f[last] - target)) / target,
                "rms_percent": 100 * np.sqrt(np.mean((f[half] - target) ** 2)) / target,
            }
        )
    return holds


@pytest.mark.slow
def test_trimming_cell_acceptance(tmp_path: pathlib.Path) -> None:
    """Issue #3's done-when on the full scenario, measured from the CSV logs (~1-2 min)."""
    from avic_drake.outputs import write_outputs
    from avic_drake.simulation import run_scenario

    name, scenario = load_scenario("trimming_cell")
    scenario.environment.visualization.record = False
    write_outputs(run_scenario(name, scenario), tmp_path)
    ic, avic = (_holds_from_csv(tmp_path / f"{c}.csv") for c in ("IC", "AVIC"))
    assert len(ic) == len(avic) == 2
    for hold in avic:
        assert hold["ss_percent"] <= 2.0, hold
        assert hold["rms_percent"] <= 5.0, hold
    assert max(h["overshoot"] for h in avic) < max(h["overshoot"] for h in ic)
    # At the stiff point, where the 6 mm surface error makes the reference itself overshoot,
    # AVIC reacts faster than IC and overshoots far less.
    assert avic[0]["overshoot"] < 0.5 * ic[0]["overshoot"]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    for controller in ("IC", "AVIC"):
        report = metrics["controllers"][controller]
        assert [h["complete"] for h in report["holds"]] == [True, True]
        assert not any("safety" in event or "lost" in event for event in report["events"])
        assert report["real_time_factor"] == pytest.approx(
            scenario.duration / report["wall_time_s"]
        )


@pytest.mark.slow
def test_flexible_cell_acceptance_and_panel_quality(tmp_path: pathlib.Path) -> None:
    """Issue 10 on trimming_cell_flexible with 2.5 s holds (AVIC only; ~1 min): AVIC's force
    acceptance from the CSV log, and the vibration and deflection metrics in metrics.json."""
    from avic_drake.outputs import write_outputs
    from avic_drake.simulation import run_scenario

    name, scenario = load_scenario("trimming_cell_flexible")
    scenario.environment.visualization.record = False
    scenario.environment.compare_unsupported = False
    for visit in scenario.environment.support_elements[0].visits:
        visit.hold_duration = 2.5
    scenario.controllers = [c for c in scenario.controllers if c.name == "AVIC"]
    scenario.duration = 12.0
    write_outputs(run_scenario(name, scenario), tmp_path)
    avic = _holds_from_csv(tmp_path / "AVIC.csv")
    assert len(avic) == 2
    for hold in avic:
        assert hold["ss_percent"] <= 2.0, hold
        assert hold["rms_percent"] <= 5.0, hold
    # Below IC's 5.80 N at point 1 (measured: trimming_cell_flexible, IC, 5 s holds) and
    # within the 2 % band at point 2.
    assert avic[0]["overshoot"] < 5.80
    assert avic[1]["overshoot"] <= 0.02 * 15.0
    quality = json.loads((tmp_path / "metrics.json").read_text())["controllers"]["AVIC"]["quality"]
    deflection = [h["static_deflection_mm"] for h in quality["holds"]]
    # 15 N on ~13 kN/m and ~670 N/m (probe), plus the cut's own push.
    assert deflection[0] == pytest.approx(1.1, abs=0.3)
    assert deflection[1] == pytest.approx(22.0, rel=0.1)
    assert quality["trim"]["rms_um"] > 0
