"""Bad input at the limits: every case ends at load with exit 2 and one line naming the field,
before anything is simulated (the audit of sizes, costs, folders, directives and --set)."""

import json
import pathlib
import time

import pytest
from cli_helpers import refused as _refused

from avic_drake import cli
from avic_drake.errors import EXIT_BAD_INPUT

RUN_CELL = ["run", "trimming_cell", "--duration", "0.02"]
NO_RECORD = ["--set", "environment.visualization.record=false"]


@pytest.mark.parametrize(
    ("field", "value", "bound"),
    [
        ("axial_slices", 100_000_000, "[1, 500]"),
        ("samples_per_period", 100_000_000, "[1, 1000]"),
        ("number_of_teeth", 1_000_000_000, "[1, 36]"),
    ],
)
def test_milling_sizes_that_allocate_arrays_are_bounded(capsys, tmp_path, field, value, bound):
    line = _refused(
        capsys,
        [*RUN_CELL, "--set", f"environment.milling.{field}={value}", *NO_RECORD]
        + ["--output", str(tmp_path / "out")],
    )
    assert f"environment.milling.{field} must be an integer in {bound}" in line
    assert str(value) in line
    assert not (tmp_path / "out").exists()


def test_milling_evaluations_per_period_are_bounded() -> None:
    from avic_drake.cell.cutting import MillingConfigError, MillingParams

    MillingParams(number_of_teeth=36, axial_slices=50, samples_per_period=10).validate()
    with pytest.raises(MillingConfigError, match=r"36 × 500 × 1000 = 18000000 must be <= 20000"):
        MillingParams(number_of_teeth=36, axial_slices=500, samples_per_period=1000).validate()


def test_force_filter_window_is_bounded_so_the_load_stays_short(capsys) -> None:
    line = _refused(
        capsys, ["check", "paper_6_1", "--set", "controllers[1].force_filter_window=51"]
    )
    assert "AVIC.force_filter_window must be an integer in [0, 50]" in line and "51" in line
    start = time.perf_counter()  # the largest window loads in seconds, not minutes
    cli.main(["check", "paper_6_1", "--set", "controllers[1].force_filter_window=50"])
    assert time.perf_counter() - start < 30.0


def _project(folder: pathlib.Path, metrics: str) -> dict[str, str]:
    folder.mkdir()
    files = {"metrics.json": metrics, "train.py": "print('x')\n", "results.csv": "a,b\n"}
    for name, text in files.items():
        (folder / name).write_text(text)
    return files


@pytest.mark.parametrize("metrics", ['{"accuracy": 0.93}', "not json at all"])
def test_a_folder_with_a_foreign_metrics_json_is_not_replaced(capsys, tmp_path, metrics):
    project = tmp_path / "proj"
    files = _project(project, metrics)
    line = _refused(capsys, ["run", "paper_6_1", "--duration", "0.2", "--output", str(project)])
    assert f"--output {project}" in line and "not a run folder" in line
    assert {p.name: p.read_text() for p in project.iterdir()} == files


def test_an_earlier_run_is_replaced_and_a_symlink_is_written_through(tmp_path) -> None:
    from avic_drake.run_folder import RunFolder, check_output_folder

    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "linkdir"
    link.symlink_to(real)
    for text in ("first", "second"):
        with RunFolder(link) as folder:
            folder.path("IC.csv").write_text(text)
            folder.path("metrics.json").write_text(
                json.dumps({"manifest": ["IC.csv", "metrics.json"]})
            )
            folder.commit()
        assert link.is_symlink() and (real / "IC.csv").read_text() == text
    assert sorted(p.name for p in tmp_path.iterdir()) == [".real.lock", "linkdir", "real"]
    loop = tmp_path / "loop"
    loop.symlink_to(tmp_path / "loop2")
    (tmp_path / "loop2").symlink_to(loop)
    from avic_drake.errors import OutputFolderError

    with pytest.raises(OutputFolderError, match="symbolic link that never ends"):
        check_output_folder(loop)


def test_directives_without_the_cell_s_instances_are_refused_at_load(capsys, tmp_path) -> None:
    empty = tmp_path / "empty_directives.yaml"
    empty.write_text("directives: []\n")
    for command in (["check", "trimming_cell"], RUN_CELL):
        line = _refused(capsys, [*command, "--set", f"environment.directives={empty}"])
        assert f"environment.directives = {empty}" in line
        assert "no model instance named 'workpiece'" in line


def test_a_surface_frequency_at_or_above_nyquist_is_refused(capsys, tmp_path) -> None:
    for frequency, shown in (("500.0", "got 500.0"), ("1.0e+9", "got 1000000000.0")):
        line = _refused(
            capsys,
            ["run", "paper_6_1", "--duration", "0.2", "--output", str(tmp_path / "o")]
            + ["--set", f"environment.surface={{amplitude: 0.001, frequency: {frequency}}}"],
        )
        assert line.startswith("avic-drake: error: environment.surface.frequency must be")
        assert "in [0, 500) [Hz]" in line and "Nyquist" in line and shown in line


def test_a_probe_force_past_the_panel_s_joint_limits_is_refused(capsys) -> None:
    for force in ("10000", "1e12"):
        line = _refused(capsys, ["probe", "trimming_cell", "--force", force])
        assert "panel_hinge" in line and "beyond its limit [-0.2, 0.2] rad" in line
        assert "the largest valid force at support_point_1 is 90 N" in line
    capsys.readouterr()
    assert cli.main(["probe", "trimming_cell", "--force", "25"]) == 0
    assert "N/m" in capsys.readouterr().out


def test_bench_json_path_is_checked_before_anything_is_measured(tmp_path, monkeypatch) -> None:
    from avic_drake import bench
    from avic_drake.errors import OutputFolderError

    monkeypatch.setattr(bench, "measurements", lambda: pytest.fail("measured before the check"))
    (tmp_path / "afile").write_text("")
    with pytest.raises(OutputFolderError, match=r"^--json .*: is a folder"):
        bench.run_bench(only=["fuzzy_us_per_call"], quick=True, json_path=tmp_path)
    with pytest.raises(OutputFolderError, match=r"^--json .*afile is a file"):
        bench.run_bench(quick=True, json_path=tmp_path / "afile" / "x.json")


def test_a_set_value_that_sets_a_second_field_is_refused(capsys) -> None:
    line = _refused(capsys, ["check", "paper_6_1", "--set", "duration=0.2\nrandom_seed: 5"])
    assert "--set duration: the value must be one YAML value for duration" in line
    assert "'random_seed'" in line


# Values the field rules let through but the arithmetic cannot (an audit, helper-30).

_ALL_FIVE = """
duration: 0.05
environment:
  desired_force: {times: [0.0], values: [5.0]}
  stiffness: {times: [0.0], values: [500.0]}
controllers:
  - !ConstantImpedance {name: IC}
  - !AdaptiveVariableImpedance {name: AVIC}
  - !DuanAdaptiveImpedance {name: Duan2018}
  - !SerajiIndirectAdaptive {name: Seraji1997}
"""


@pytest.mark.parametrize(
    "assignment, needle",
    [
        ("controllers[1].robust.delay_limit=1e300", "AVIC: the sampled-loop check cannot"),
        ("controllers[1].robust.damping_ratio_limit=5e-324", "AVIC: the sampled-loop check"),
        ("controllers[3].impedance.stiffness=1e300", "Seraji1997: the sampled-loop check"),
        ("controllers[3].impedance.mass=5e-324", "Seraji1997: the sampled-loop check"),
        ("controllers[3].stiffness_std=1e200", "stiffness_std must be finite and in (0, 1e+09]"),
        ("controllers[1].estimator.relative_excitation=1e300", "must be in [0, 1]"),
    ],
)
def test_absurd_magnitudes_end_in_one_line_not_a_traceback(tmp_path, capsys, assignment, needle):
    """Each gave a traceback (exit 1), some after a RuntimeWarning; now exit 2 and only the
    error line on stderr. (A bug's own ArithmeticError still surfaces as a traceback:
    test_errors.py::test_a_bug_is_not_swallowed; the fields that overflowed are bounded.)"""
    path = tmp_path / "all.yaml"
    path.write_text(_ALL_FIVE)
    argv = ["run", str(path), "--set", assignment, "--output", str(tmp_path / "out")]
    code = cli.main(argv)
    err = [line for line in capsys.readouterr().err.splitlines() if "note:" not in line]
    assert code == EXIT_BAD_INPUT, err
    assert len(err) == 1 and err[0].startswith("avic-drake: error: ") and needle in err[0], err
    assert not (tmp_path / "out").exists()


def test_fuzzy_domains_are_bounded_so_the_gains_stay_finite(capsys):
    argv = ["check", "paper_6_1", "--set", "controllers[1].fuzzy.rate_range=5e-324"]
    assert cli.main(argv) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "fuzzy.rate_range (X_ec) must be in [1e-06, 1e+09]" in err


@pytest.mark.parametrize(
    "assignment, needle",
    [
        ("environment.stiffness.values[0]=1000.0", "a list item cannot be set on its own"),
        ("controllers[0]=!ConstantImpedance {name: Z}", "set the whole list (controllers=[...])"),
        ("controllers[0][0].name=X", "[0] indexes ConstantImpedance, not a list"),
    ],
)
def test_set_names_what_a_list_path_can_and_cannot_do(capsys, assignment, needle):
    """The audit saw "is not a mapping of fields" for a list item (it is a mapping's list)
    and "out of range (0 items)" for an index into a controller."""
    line = _refused(capsys, ["check", "paper_6_1", "--set", assignment])
    assert needle in line, line
