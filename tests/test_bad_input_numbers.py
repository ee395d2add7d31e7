"""Bad numbers at the limits: schedule times and forces, the cell's milling settings, the cut
table's cost, the long-run note and the --duration override (the audit of magnitudes)."""

import math
import time

import numpy as np
import pytest
from cli_helpers import refused as _refused
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.tree import BodyIndex

from avic_drake import bounds, cli
from avic_drake.cell.cutting import MillingConfigError, MillingParams
from avic_drake.cell.milling import (
    TABLE_BLOCK_STEPS,
    TABLE_BLOCKS_KEPT,
    MakeTrimPath,
    MillingForceSource,
    PeriodMeanForces,
)
from avic_drake.errors import EXIT_BAD_INPUT
from avic_drake.plants.reduced import ReducedEnvironment
from avic_drake.scenario import BUILTIN_DIR, ScenarioError, load_scenario
from avic_drake.schedule import Schedule, ScheduleError
from avic_drake.systems.schedule_source import schedule_trajectory

# ----------------------------------------------------------------------------- schedules


@pytest.mark.parametrize(
    ("times", "needles"),
    [
        ([0, 1e300], ("times[1]", "1e+300", "[0, 20000] [s]")),
        ([0, 1e26], ("times[1]", "1e+26", "[0, 20000] [s]")),
        ([0, 1e-300], ("times[1]", "1e-300", "at least 1e-06 s after")),
        ([0, 1e-20], ("times[1]", "1e-20", "at least 1e-06 s after")),
        ([0, 1.0, 1.0 + 1e-9], ("times[2]", "at least 1e-06 s after times[1] = 1.0")),
    ],
)
def test_schedule_times_are_bounded_and_spaced(capsys, tmp_path, times, needles) -> None:
    schedule = f"{{times: {times}, values: {[5.0] * len(times)}}}"
    _refused(
        capsys,
        ["run", "paper_6_1", "--duration", "0.05", "--output", str(tmp_path / "out")]
        + ["--set", f"environment.desired_force={schedule}"],
        "environment.desired_force.",
        *needles,
    )
    assert not (tmp_path / "out").exists()
    with pytest.raises(ScheduleError, match=r"environment\.stiffness\.times"):
        ReducedEnvironment(stiffness=Schedule(times=times, values=[500.0] * len(times))).validate()


def test_schedules_at_the_limits_become_drake_trajectories() -> None:
    schedule = Schedule(times=[0.0, 1e-6, 1.0, bounds.MAX_RUN_TIME], values=[1.0, 2.0, 3.0, 4.0])
    schedule.validate("s")
    trajectory = schedule_trajectory(schedule)
    for t in (0.0, 1e-6, 0.5, 1.0, 1.5, bounds.MAX_RUN_TIME, 2 * bounds.MAX_RUN_TIME):
        assert trajectory.value(t)[0, 0] == schedule.value_at(t)
    with pytest.raises(ScheduleError, match="at least 1e-06 s apart"):
        schedule_trajectory(Schedule(times=[0.0, 1e-20], values=[1.0, 2.0]))


@pytest.mark.parametrize("force", [1e200, 1e300, 1.000001e5])
def test_desired_force_is_at_most_the_force_bound(capsys, tmp_path, force) -> None:
    _refused(
        capsys,
        ["run", "paper_6_1", "--duration", "0.05", "--output", str(tmp_path / "out")]
        + ["--set", f"environment.desired_force={{times: [0, 1], values: [5, {force!r}]}}"],
        "environment.desired_force.values[1] must be <= 100000 [N]",
        repr(force),
    )
    ReducedEnvironment(desired_force=Schedule(times=[0.0], values=[1e5])).validate()


def test_cell_forces_are_at_most_the_force_bound() -> None:
    from avic_drake.cell.panel_push import PanelPush
    from avic_drake.cell.sequencing import SupervisorParams

    for field in ("hold_force", "safety_force_limit"):
        with pytest.raises(ValueError, match=rf"supervisor\.{field} must be .*100000.*1e\+300"):
            SupervisorParams(**{field: 1e300}).validate()
    with pytest.raises(MillingConfigError, match=r"force\[2\] must be .*\[-100000, 100000\]"):
        PanelPush(force=[0.0, 0.0, -1e300]).validate()
    with pytest.raises(MillingConfigError, match=r"panel_pushes\.start must be .*20000"):
        PanelPush(start=1e300).validate()


# ----------------------------------------------------------------------------- milling


@pytest.mark.parametrize(
    ("field", "value", "rule"),
    [
        ("start_time", 1e300, "in [0, 20000] [s]"),
        ("spindle_speed", 1e300, "in [100, 60000] [rpm]"),
        ("spindle_speed", 1e-300, "in [100, 60000] [rpm]"),
        ("spindle_speed", 1.0, "in [100, 60000] [rpm]"),
        ("feed_per_tooth", 1e300, "in [0.001, 10] [mm]"),
        ("feed_per_tooth", 1e-300, "in [0.001, 10] [mm]"),
        ("approach_duration", 1e-300, "in [0.1, 20000] [s]"),
        ("approach_duration", 1e300, "in [0.1, 20000] [s]"),
        ("tool_diameter", 1e300, "in (0, 100] [mm]"),
        ("axial_depth", 1e300, "in (0, 100] [mm]"),
        ("k_tc", 1e300, "in [0, 10000] [N/mm²]"),
        ("k_ae", 1e300, "in [0, 1000] [N/mm]"),
    ],
)
def test_milling_settings_have_physical_ranges(field, value, rule) -> None:
    params = MillingParams(**{field: value})
    if field == "start_time":
        params.approach_duration = 1.0
    with pytest.raises(MillingConfigError) as refused:
        params.validate("environment.milling")
    assert f"environment.milling.{field} must be finite and {rule}" in str(refused.value)
    assert str(refused.value).endswith(f"got {value!r}")


def test_a_cell_run_refuses_a_milling_setting_in_one_line(capsys, tmp_path) -> None:
    _refused(
        capsys,
        ["run", "trimming_cell", "--duration", "0.02", "--output", str(tmp_path / "out")]
        + ["--set", "environment.visualization.record=false"]
        + ["--set", "environment.milling.spindle_speed=1e-300"],
        "environment.milling.spindle_speed must be finite and in [100, 60000] [rpm]",
        "1e-300",
    )
    assert not (tmp_path / "out").exists()


def _source(**kwargs) -> tuple[MillingForceSource, object, MillingParams]:
    params = MillingParams(**kwargs)
    params.validate()
    R = RollPitchYaw(math.pi / 2, 0.0, 0.0).ToRotationMatrix()
    path = MakeTrimPath(
        RigidTransform(R, [0.04, 0.00125, 0.12]), RigidTransform(R, [0.36, 0.00125, 0.12]), params
    )
    return MillingForceSource(params, path, BodyIndex(3)), path, params


@pytest.mark.parametrize(
    "kwargs",
    [
        {"spindle_speed": 100.0},  # a 1920 s cut: 1.9e6 steps, 97 s and 1 GB when tabulated
        {"spindle_speed": 100.0, "feed_per_tooth": 1e-3, "number_of_teeth": 1},  # 1.9e8 steps
    ],
)
def test_the_cut_table_is_built_for_the_steps_run_not_the_whole_cut(kwargs) -> None:
    start = time.perf_counter()
    source, path, params = _source(**kwargs)
    assert time.perf_counter() - start < 1.0
    assert path.end_time - path.start_time > 1000.0
    context = source.CreateDefaultContext()
    for k in range(0, 3 * TABLE_BLOCK_STEPS, 250):  # three blocks
        t = path.start_time + k * 1e-3
        context.SetTime(t)
        source.GetOutputPort("spatial_forces").Eval(context)
        direct = -(path.R_WT.matrix() @ PeriodMeanForces(params, np.array([t]), 1e-3)[0])
        np.testing.assert_allclose(source.cutting_force_W(t), direct, atol=1e-9)
    assert len(source._blocks) <= TABLE_BLOCKS_KEPT
    assert time.perf_counter() - start < 4.0


# ----------------------------------------------------------------------------- long runs


def test_a_long_run_is_noted_with_its_estimate() -> None:
    cell = bounds.estimate_run_cost(2000.0, 1e-3, controllers=2, plant="cell")
    note = bounds.long_run_note(cell)
    assert "2e+06 control steps x 2 controller(s), about 107 min and 640 MB" in note
    assert "more than 10 min" in note
    assert bounds.long_run_note(bounds.estimate_run_cost(19.0, 1e-3, plant="cell")) is None


def test_run_prints_the_long_run_note_before_it_starts(capsys, monkeypatch, tmp_path) -> None:
    import avic_drake.simulation

    def stop(*args, **kwargs):
        raise ScenarioError("stopped before the run (test)")

    monkeypatch.setattr(avic_drake.simulation, "run_scenario", stop)
    out = ["--output", str(tmp_path / "out"), "--set", "environment.visualization.record=false"]
    capsys.readouterr()
    assert cli.main(["run", "trimming_cell", "--duration", "2000", *out]) == EXIT_BAD_INPUT
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[0] == (
        "avic-drake: note: a long run: 2e+06 control steps x 2 controller(s), about 107 min "
        "and 640 MB of log per controller (estimated; more than 10 min); Ctrl-C stops it, "
        "writing nothing"
    )
    assert lines[-1].endswith("(test)")
    # 2000 s of paper_6_1 is 8.3 min on the reduced plant: no note.
    assert cli.main(["run", "paper_6_1", "--duration", "2000", *out[:2]]) == EXIT_BAD_INPUT
    assert "note: a long run" not in capsys.readouterr().err


# ----------------------------------------------------------------------------- --duration


def test_duration_override_applies_before_the_cost_check(capsys, tmp_path) -> None:
    text = (BUILTIN_DIR / "paper_6_1.yaml").read_text()
    long = tmp_path / "long.yaml"
    long.write_text(text.replace("duration: 3.0", "duration: 1.0e+6"))
    assert "duration: 1.0e+6" in long.read_text()
    with pytest.raises(ScenarioError, match="shorten duration"):
        load_scenario(str(long))
    _, loaded = load_scenario(str(long), sets=["duration=0.2"])
    assert loaded.duration == 0.2
    assert cli.main(["check", str(long), "--set", "duration=0.2"]) == 0
    # What runs is still checked: an override that lengthens the run is refused.
    _refused(capsys, ["check", "paper_6_1", "--set", "duration=1e6"], "shorten duration")


@pytest.mark.parametrize(
    "assignment",
    [
        "environment.reference_offset=1e300",
        "environment.surface.amplitude=-2.0",
        "environment.surface.velocity=1e300",
    ],
)
def test_the_reduced_plants_travel_is_bounded(capsys, assignment):
    """1e300 of reference offset overflowed Seraji's run after RuntimeWarnings (an audit)."""
    from avic_drake import cli

    assert cli.main(["check", "paper_6_1", "--set", assignment]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "must be finite and in [-1, 1]" in err[0], err
