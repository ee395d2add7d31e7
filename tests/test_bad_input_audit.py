"""The defects of this round's bad-input audit (helper-33): each now ends with exit 2 and one
``avic-drake: error:`` line before anything runs, or, where the input is valid, without a
warning beside the output."""

import pathlib

import pytest
from cli_helpers import refused

from avic_drake import cli
from avic_drake.bounds import MAX_SCHEDULE_POINTS

ALL5 = """
controllers:
  - !ConstantImpedance {name: IC}
  - !SerajiIndirectAdaptive {name: Seraji1997}
"""


def _duan_matrix(grids: list[list[float]], *, duration: float) -> str:
    """A two-scenario matrix (IC, Duan2018) with one tuning grid of σ per list."""
    tuning = "".join(
        f"  - controller: Duan2018\n    parameters:\n      - {{path: sigma, values: {g}}}\n"
        for g in grids
    )
    return (
        f"base: paper_6_1\nduration: {duration}\ncontrollers:\n"
        "  - !ConstantImpedance {name: IC}\n  - !DuanAdaptiveImpedance {name: Duan2018}\n"
        f"tuning:\n{tuning}scenarios:\n"
        "  - {name: a, set: ['sensor.noise_std=0.0']}\n"
        "  - {name: b, set: ['sensor.noise_std=0.01']}\n"
    )


def _write(tmp_path: pathlib.Path, name: str, text: str) -> pathlib.Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "argv, needles",
    [
        (["run", "paper_6_1", "--duration", "abc"], ["run: argument --duration: invalid float"]),
        (["compare", "--seed", "1.5"], ["compare: argument --seed: invalid int value: '1.5'"]),
        (["probe", "--force", "x"], ["probe: argument --force"]),
        (["bogus"], ["invalid choice: 'bogus'", "(see avic-drake --help)"]),
        (["run"], ["run: the following arguments are required: scenario"]),
    ],
)
def test_a_usage_error_is_one_line(capsys, argv, needles) -> None:
    """argparse printed its usage block and its own `avic-drake run: error:` line."""
    refused(capsys, argv, *needles)


def test_check_on_a_very_stiff_surface_prints_no_numpy_warning(capfd) -> None:
    """1e7 N/m overflowed a matmul in the notes outside the check's errstate: two warning
    lines before the error."""
    code = cli.main(
        ["check", "paper_6_1", "--set", "environment.stiffness={times: [0.0], values: [1e7]}"]
    )
    err = capfd.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith("avic-drake: error: AVIC: PI mode unstable at k_e = 1e+07")


@pytest.mark.parametrize(
    "assignment, needle",
    [
        (
            "controllers[1].forgetting=5e-324",
            "Seraji1997.forgetting must be finite and in [0.5, 1]",
        ),
        ("controllers[1].initial_stiffness=1e-10", "Seraji1997.initial_stiffness must be"),
        ("controllers[1].minimum_stiffness=5e-324", "Seraji1997.minimum_stiffness must be"),
        ("controllers[1].contact_threshold=1e300", "Seraji1997.contact_threshold must be"),
        ("sensor.noise_std=1e10", "sensor.noise_std must be finite and in [0, 100000] [N]"),
    ],
)
def test_values_the_arithmetic_cannot_hold_are_refused_at_load(
    capsys, tmp_path, assignment, needle
) -> None:
    """They ran into overflow warnings and a divergence (exit 3, three lines)."""
    path = _write(tmp_path, "s.yaml", ALL5)
    refused(capsys, ["run", path, "--output", tmp_path / "o", "--set", assignment], needle)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("field, value", [("standoff", "1e300"), ("reach_depth", "2.0")])
def test_cell_lengths_are_bounded(capsys, tmp_path, field, value) -> None:
    """1e300 m of standoff printed an overflow warning and a 300-digit length."""
    refused(
        capsys,
        [
            "check",
            "trimming_cell",
            "--set",
            f"environment.supervisor.{field}={value}",
        ],
        f"environment.supervisor.{field} must be finite and in (0, 1] [m]",
    )


@pytest.mark.parametrize("schedule", ["stiffness", "desired_force"])
def test_a_schedule_has_at_most_max_schedule_points_breakpoints(capsys, schedule) -> None:
    """30 000 stiffness breakpoints hung a 0.05 s run's load check; 2000 of f_d took 115 s of
    metrics and plots."""
    n = MAX_SCHEDULE_POINTS + 1
    times = ", ".join(f"{i * 1e-3:.3f}" for i in range(n))
    values = ", ".join("500.0" for _ in range(n))
    refused(
        capsys,
        [
            "check",
            "paper_6_1",
            "--set",
            f"environment.{schedule}={{times: [{times}], values: [{values}]}}",
        ],
        f"environment.{schedule}: at most {MAX_SCHEDULE_POINTS} breakpoints",
        f"got {n}",
    )


def test_a_controller_tuned_by_two_grids_is_refused(capsys, tmp_path) -> None:
    """The second grid silently replaced the first one's results (exit 0)."""
    matrix = _write(
        tmp_path,
        "m.yaml",
        _duan_matrix([[1.0e-4, 1.0e-3], [5.0e-3]], duration=0.1),
    )
    refused(
        capsys,
        ["compare", matrix, "--workers", "1", "--output", tmp_path / "o"],
        "tuning[1].controller: 'Duan2018' is tuned by tuning[0] already",
    )


@pytest.mark.parametrize(
    "first, second",
    [
        ("controllers[*].switch.threshold", "controllers[1].switch.threshold"),
        ("controllers[1].pi", "controllers[1].pi.kp"),
    ],
)
def test_a_sweep_may_not_vary_one_field_through_two_paths(capsys, tmp_path, first, second) -> None:
    """The AVIC row read `[*]=0.5` beside `[1]=0.6` and ran with 0.6."""
    spec = _write(
        tmp_path,
        "s.yaml",
        f"""
scenario: paper_6_1
duration: 0.1
parameters:
  - {{path: "{first}", values: [0.5]}}
  - {{path: "{second}", values: [0.6]}}
""",
    )
    refused(
        capsys,
        ["sweep", spec, "--workers", "1", "--output", tmp_path / "o"],
        f"parameters[1].path: '{second}' varies what parameters[0] ('{first}') varies too",
    )


def test_a_sweep_whose_every_run_fails_writes_its_plots_without_a_warning(capfd, tmp_path) -> None:
    """k_p = 1e300: every row refused, and the cost plot warned "No artists with labels"."""
    spec = _write(
        tmp_path,
        "s.yaml",
        """
scenario: paper_6_1
duration: 0.1
parameters:
  - {path: "controllers[*].pi.kp", values: [1.0e+300]}
""",
    )
    code = cli.main(["sweep", str(spec), "--workers", "1", "--output", str(tmp_path / "o")])
    err = capfd.readouterr().err
    assert code == 0 and "Warning" not in err, err


def test_compare_notes_a_tuned_gain_that_no_training_scenario_holds(capsys, tmp_path) -> None:
    """σ = 5e-3 is Duan's only candidate and it is not stable on the training scenario: the
    table's `stable` column said so, the command did not."""
    matrix = _write(
        tmp_path,
        "m.yaml",
        _duan_matrix([[5.0e-3]], duration=0.3),
    )
    code = cli.main(["compare", str(matrix), "--workers", "1", "--output", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 0
    assert (
        "avic-drake: note: Duan2018: no candidate of its tuning grid is stable on every "
        "training scenario; the least unstable one (sigma=0.005, unstable on 1 of 1) is used"
    ) in err


LONG_LAG = """
duration: 0.2
environment:
  desired_force: {times: [0.0], values: [5.0]}
  stiffness: {times: [0.0], values: [500.0]}
sensor: {lag_time_constant: 0.15}
controllers:
  - !AdaptiveVariableImpedance {name: AVIC%s}
"""


@pytest.mark.parametrize("command", ["check", "run"])
def test_a_sensor_lag_beyond_the_estimators_history_is_refused_at_load(
    capsys, tmp_path, command
) -> None:
    """A 0.15 s sensor lag at 1 kHz adds 150 samples to the robust AVIC estimator's latency
    (its position history holds 100). ``check`` said "stable" and ``run`` then failed
    building the diagram, naming only ``estimator.latency``, a field the scenario did not
    set. Both now refuse at load, naming the lag."""
    path = _write(tmp_path, "lag.yaml", LONG_LAG % "")
    argv = [command, path] + (["--output", tmp_path / "o"] if command == "run" else [])
    refused(
        capsys, argv, "AVIC: its estimator's latency is 150 samples", "sensor.lag_time_constant"
    )
    assert not (tmp_path / "o").exists()


def test_the_paper_law_builds_no_estimator_and_runs_behind_a_long_lag(capsys, tmp_path) -> None:
    """The paper's AVIC (``schedule: false``) has no estimator: the same lag is not refused."""
    path = _write(tmp_path, "lag.yaml", LONG_LAG % ", schedule: false")
    assert cli.main(["run", str(path), "--output", str(tmp_path / "o")]) == 0
