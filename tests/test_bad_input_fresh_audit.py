"""A fresh audit's bad inputs (stop 25): each reached a traceback, a run-time divergence after
``check`` passed, or replaced a user's file. Now each is one line and exit 2 at load, or the
run completes."""

import json

import pytest
from cli_helpers import refused

from avic_drake import cli
from avic_drake.yaml_strict import MAX_NESTING, parse

HUGE = "1" + "0" * 400  # a 401-digit integer: float() overflows


def _nested(levels: int) -> str:
    return "[" * levels + "]" * levels


@pytest.mark.parametrize("levels", [MAX_NESTING + 1, 500, 2000])
def test_a_deeply_nested_scenario_is_one_line_not_a_recursion_error(tmp_path, capsys, levels):
    """500 levels (a 1 kB file) ended in RecursionError from PyYAML's composer, ~3000 lines."""
    path = tmp_path / "deep.yaml"
    path.write_text(f"description: x\nextra: {_nested(levels)}\n")
    refused(capsys, ["check", path], "deep.yaml", f"nested more than {MAX_NESTING} levels")


def test_deep_nesting_through_set_and_override_yaml_is_one_line(capsys) -> None:
    text = _nested(600)
    refused(capsys, ["check", "paper_6_1", "--set", f"description={text}"], "--set description")
    refused(capsys, ["check", "paper_6_1", "--override-yaml", f"{{description: {text}}}"])


def test_the_built_in_files_are_far_below_the_nesting_limit() -> None:
    import pathlib

    import avic_drake
    from avic_drake.yaml_strict import _nesting_depth

    package = pathlib.Path(avic_drake.__file__).parent
    files = [*package.rglob("*.yaml"), *(package.parent / "models").glob("*.yaml")]
    assert len(files) >= 10
    depths = [_nesting_depth(parse(f.read_text(), str(f)))[0] for f in files]
    assert max(depths) <= 8 < MAX_NESTING


@pytest.mark.parametrize(
    ("yaml_line", "where"),
    [
        (f"duration: {HUGE}", "duration"),
        (f"random_seed: {HUGE}", "random_seed"),
        (
            f"controllers:\n  - !AdaptiveVariableImpedance {{switch: {{min_dwell: {HUGE}}}}}",
            "controllers[0].switch.min_dwell",
        ),
    ],
)
def test_an_integer_too_large_for_a_float_is_named(tmp_path, capsys, yaml_line, where) -> None:
    """These ended in OverflowError ("int too large to convert to float") from the field
    rules, or named no field."""
    path = tmp_path / "huge.yaml"
    path.write_text(yaml_line + "\n")
    refused(capsys, ["check", path], f"{where}: the integer 100000... (401 digits) is too large")


def test_a_huge_integer_through_set_is_named(capsys) -> None:
    refused(
        capsys,
        ["check", "paper_6_2", "--set", f"controllers[1].estimator.latency={HUGE}"],
        "--set controllers[1].estimator.latency",
        "(401 digits) is too large",
    )


def test_an_int64_still_reaches_the_field_rule(tmp_path, capsys) -> None:
    """2**63 - 1 is not refused as too large: the field's own rule names it."""
    path = tmp_path / "seed.yaml"
    path.write_text(f"random_seed: {2**63 - 1}\n")
    refused(capsys, ["check", path], "random_seed must be an integer in [0, 4294967295]")


@pytest.mark.parametrize("description", ["cost $x^$", r"$\frac{a$", "$a_{$", "50 $ and 60 $"])
def test_a_description_matplotlib_cannot_parse_still_writes_the_run(tmp_path, description):
    """``cost $x^$`` made matplotlib's mathtext raise at savefig, after the run had
    simulated: the whole run was lost. Text is now drawn as written."""
    path = tmp_path / "s.yaml"
    path.write_text(json.dumps({"description": description, "duration": 0.05}) + "\n")
    out = tmp_path / "out"
    assert cli.main(["run", str(path), "--output", str(out)]) == 0
    assert (out / "force.png").stat().st_size > 0


@pytest.mark.parametrize(
    "controller", ["AdaptiveVariableImpedance", "ConstantImpedance", "DuanAdaptiveImpedance"]
)
@pytest.mark.parametrize("field", ["damping", "mass"])
def test_an_absurd_impedance_is_refused_at_load(tmp_path, capsys, controller, field) -> None:
    """The default AVIC with damping 1e300 passed ``check`` and then diverged at its first
    step (damping = nan, exit 3); 1e20 did too. The impedance is now bounded (1e9)."""
    path = tmp_path / "s.yaml"
    path.write_text(
        f"duration: 0.2\ncontrollers:\n  - !{controller}\n    name: X\n"
        f"    impedance: {{{field}: 1.0e+20}}\n"
    )
    refused(capsys, ["check", path], f"X.impedance.{field} must be", "1e+09", "1e+20")


def test_a_folder_with_a_users_comparison_csv_is_not_replaced(tmp_path, capsys) -> None:
    """compare replaced a folder holding the user's own comparison.csv and comparison.md on
    the file names alone; the file's header must now be one compare writes."""
    out = tmp_path / "mine"
    out.mkdir()
    (out / "comparison.csv").write_text("my,precious,lab,data\n1,2,3,4\n")
    (out / "comparison.md").write_text("notes\n")
    refused(capsys, ["compare", "--output", out], "comparison.csv is not one", "'scenario'")
    assert (out / "comparison.csv").read_text() == "my,precious,lab,data\n1,2,3,4\n"


@pytest.mark.parametrize(
    ("text", "needles"),
    [
        ("random_seed: 010\n", ("'010' is a YAML 1.1 octal integer (8)",)),
        ("duration: 1:30\n", ("'1:30' is a YAML 1.1 base-60 integer (90)",)),
        (
            "sensor: {<<: {noise_std: 0.5}, <<: {noise_std: 0.1}}\n",
            ("the key '<<' appears twice",),
        ),
    ],
)
def test_yaml_1_1_surprises_are_refused_not_read(tmp_path, capsys, text, needles) -> None:
    """Loaded silently before: 010 as 8, 1:30 as 90 s, and the last of two merge keys."""
    path = tmp_path / "s.yaml"
    path.write_text(text)
    refused(capsys, ["check", path], "line 1", *needles)


def test_plain_and_quoted_numbers_still_load() -> None:
    assert parse("a: 0\nb: 10\nc: -7\nd: 0x10\ne: '010'\nf: 1.5\n", "x") == {
        "a": 0,
        "b": 10,
        "c": -7,
        "d": 16,
        "e": "010",
        "f": 1.5,
    }


def test_a_folder_with_a_users_sweep_csv_is_not_replaced(tmp_path, capsys) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "sweep.csv").write_text("my,precious,lab,data\n")
    spec = tmp_path / "spec.yaml"
    spec.write_text(
        "scenario: paper_6_1\nduration: 0.05\nparameters:\n"
        "  - {path: sensor.noise_std, values: [0.0, 0.1]}\n"
    )
    refused(capsys, ["sweep", spec, "--output", out], "sweep.csv is not one", "'seed'")
    assert (out / "sweep.csv").read_text() == "my,precious,lab,data\n"
    # ... while a sweep's own folder is replaced by the next sweep.
    fresh = tmp_path / "sweep"
    assert cli.main(["sweep", str(spec), "--output", str(fresh), "--workers", "1"]) == 0
    assert cli.main(["sweep", str(spec), "--output", str(fresh), "--workers", "1"]) == 0


def test_a_sweep_of_one_millisecond_runs_completes(tmp_path) -> None:
    """A 1 ms segment has no steady window (steady_state_error None): summarize_run raised
    TypeError and then ValueError (min of an empty window) after the runs. Its cost is now
    nan, not measured, and never the best."""
    spec = tmp_path / "spec.yaml"
    spec.write_text(
        "scenario: paper_6_1\nduration: 0.001\nparameters:\n"
        "  - {path: sensor.noise_std, values: [0.0, 0.3]}\n"
    )
    out = tmp_path / "out"
    assert cli.main(["sweep", str(spec), "--output", str(out), "--workers", "1"]) == 0
    rows = (out / "sweep.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 2 and all(",nan," in row for row in rows[1:])
