"""Bad input to `sweep` and `compare`: exit 2 and one line naming what is wrong, before any run.

Every refusal here happens before a single simulation: the ``no_runs`` fixture makes any
executor ``map`` call fail the test.
"""

import pathlib
import socket

import pytest
from cli_helpers import refused as _refused

from avic_drake import cli, executor
from avic_drake.comparison import ComparisonMatrix, ComparisonResult, load_gains
from avic_drake.comparison_report import format_markdown
from avic_drake.scenario import load_scenario
from avic_drake.tasks import RunTask, simulate_tasks

SPEC = """
scenario: paper_6_1
duration: 0.2
parameters:
  - path: sensor.noise_std
    values: [0.0]
"""

MATRIX = """
base: paper_6_1
duration: 0.2
controllers:
  - !ConstantImpedance {name: IC}
  - !DuanAdaptiveImpedance {name: Duan2018}
tuning:
  - controller: Duan2018
    parameters:
      - {path: sigma, values: [1.0e-4, 1.0e-3]}
scenarios:
  - {name: a, set: ['sensor.noise_std=0.0']}
  - {name: b, set: ['sensor.noise_std=0.01']}
"""


def _write(tmp_path: pathlib.Path, name: str, text: str | bytes) -> pathlib.Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


def _sweep(tmp_path, text: str, *options) -> list:
    spec = _write(tmp_path, "spec.yaml", text)
    return ["sweep", spec, "--workers", "1", "--output", tmp_path / "out", *options]


def _compare(tmp_path, text: str = MATRIX, *options) -> list:
    matrix = _write(tmp_path, "matrix.yaml", text)
    return ["compare", matrix, "--workers", "1", "--output", tmp_path / "out", *options]


# 1. The cost of a whole sweep or comparison is bounded at load.


@pytest.mark.parametrize(
    "change, needles",
    [
        (
            ("values: [0.0]", "range: [0.0, 0.1]\n    count: 2000000"),
            ("parameters[0].count = 2000000", "4e+06 runs", "limit is 1e+05 runs"),
        ),
        (
            ("values: [0.0]", "range: [0.0, 0.1]\n    count: 1000000000"),
            ("parameters[0].count = 1000000000", "limit is 1e+05 runs"),
        ),
        (("duration: 0.2", "duration: 0.2\nrepeats: 100000000"), ("repeats = 100000000",)),
        (
            ("duration: 0.2", "duration: 0.2\nmode: random\nsamples: 10000000"),
            ("samples = 10000000",),
        ),
        (
            ("duration: 0.2\n", "duration: 1000.0\n"),
            ("202 runs take 2.02e+08 control steps", "limit is 2e+08 steps"),
        ),
    ],
)
def test_sweep_cost_is_bounded_at_load(tmp_path, capsys, no_runs, change, needles):
    text = SPEC.replace(*change)
    if "1000.0" in change[1]:
        text = text.replace("values: [0.0]", "range: [0.0, 0.1]\n    count: 101")
    _refused(capsys, _sweep(tmp_path, text), *needles)


def test_compare_cost_is_bounded_at_load(tmp_path, capsys, no_runs):
    text = MATRIX.replace("values: [1.0e-4, 1.0e-3]", "range: [1.0e-5, 1.0e-3], count: 1000000")
    _refused(capsys, _compare(tmp_path, text), "tuning[0]: 1000000 candidate(s)", "1e+05 runs")


# 2. The output folder is checked as `run` checks it, before anything runs.


@pytest.mark.parametrize("command", ["sweep", "compare"])
def test_a_foreign_or_unwritable_output_is_refused_before_the_runs(
    tmp_path, capsys, no_runs, command
):
    argv = _sweep(tmp_path, SPEC) if command == "sweep" else _compare(tmp_path)
    what = "sweep" if command == "sweep" else "comparison"
    out = tmp_path / "out"
    out.mkdir()
    marker = out / ("sweep.png" if command == "sweep" else "comparison.md")
    marker.write_text("an earlier table")
    # Without its table (sweep.csv, comparison.csv), a folder is not the command's own.
    _refused(capsys, argv, "--output", f"holds no {what}.csv", f"not a {what} folder")
    (out / f"{what}.csv").write_text("an earlier table")
    (out / "notes.txt").write_text("mine")
    _refused(capsys, argv, "--output", "'notes.txt'", f"its {what} did not write")
    assert (out / "notes.txt").read_text() == "mine"
    assert marker.read_text() == (out / f"{what}.csv").read_text() == "an earlier table"
    afile = _write(tmp_path, "afile", "x")
    for target, needle in (
        (afile, "is an existing file"),
        (afile / "sub", "is a file, so no folder can be made under it"),
        (pathlib.Path("/proc/nope"), "cannot write in /proc"),
    ):
        argv[argv.index("--output") + 1] = target
        _refused(capsys, argv, f"--output {target}", needle)


def test_a_sweep_replaces_its_own_earlier_folder(tmp_path, capsys):
    argv = _sweep(tmp_path, SPEC)
    assert cli.main([str(a) for a in argv]) == 0
    first = (tmp_path / "out" / "sweep.csv").read_text()
    assert cli.main([str(a) for a in argv]) == 0
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["sweep.csv", "sweep.png"]
    assert (tmp_path / "out" / "sweep.csv").read_text().splitlines()[0] == first.splitlines()[0]
    capsys.readouterr()


# 3. --workers.


@pytest.mark.parametrize("workers", ["0", "-1", "100000"])
@pytest.mark.parametrize("command", ["sweep", "compare"])
def test_workers_out_of_range_is_one_line(tmp_path, capsys, no_runs, command, workers):
    argv = _sweep(tmp_path, SPEC) if command == "sweep" else _compare(tmp_path)
    argv[argv.index("--workers") + 1] = workers
    _refused(capsys, argv, "--workers must be an integer in [1, ", f"got {workers}")


# 4. Seeds are Drake seeds (uint32), the last repeat's and scenario's included.


@pytest.mark.parametrize(
    "extra, needles",
    [
        ("mode: random\nsamples: 1\nseed: -1\n", ("seed must be an integer", "got -1")),
        ("seed: -1\n", ("seed must be an integer", "got -1")),
        ("seed: 4294967295\nrepeats: 2\n", ("seed + repeats - 1", "got 4294967296")),
    ],
)
def test_sweep_seeds_are_uint32(tmp_path, capsys, no_runs, extra, needles):
    _refused(capsys, _sweep(tmp_path, SPEC + extra), *needles)


@pytest.mark.parametrize(
    "seed, needles", [("-5", ("seed must be an integer", "got -5")), ("4294967295", ("seed + 1",))]
)
def test_compare_seeds_are_uint32(tmp_path, capsys, no_runs, seed, needles):
    _refused(capsys, _compare(tmp_path, MATRIX + f"seed: {seed}\n"), *needles)


@pytest.mark.parametrize(
    "seed, needles",
    [("-5", ("--seed must be an integer", "got -5")), ("4294967295", ("--seed + 1", "4294967296"))],
)
def test_compare_seed_option_is_a_uint32_seed_too(tmp_path, capsys, no_runs, seed, needles):
    _refused(capsys, _compare(tmp_path, MATRIX, "--seed", seed), *needles)


# 5. and 6. Weights and tuning paths of a matrix.


@pytest.mark.parametrize("weight", [".nan", "-1"])
def test_compare_weights_are_checked_as_sweep_checks_them(tmp_path, capsys, no_runs, weight):
    text = MATRIX + f"weights: {{overshoot: {weight}}}\n"
    _refused(capsys, _compare(tmp_path, text), "weights: CostWeights.overshoot must be finite")


@pytest.mark.parametrize("path", ["impedance.damping", "impedance.mass"])
def test_compare_tuning_grid_may_not_tune_the_shared_impedance(tmp_path, capsys, no_runs, path):
    text = MATRIX.replace("{path: sigma,", "{path: " + path + ",")
    _refused(capsys, _compare(tmp_path, text), "tuning[0].parameters[0].path", path, "shares")


def test_compare_tuning_path_that_names_no_field(tmp_path, capsys, no_runs):
    text = MATRIX.replace("{path: sigma,", "{path: sigmaa,")
    _refused(capsys, _compare(tmp_path, text), "tuning[0]", "no field 'sigmaa'")


# 7. Gains files are read strictly.


@pytest.mark.parametrize(
    "content, needles",
    [
        ("gains: {Duan2018: {impedance: 3}}\n", ("--gains", "Duan2018.impedance", "not a number")),
        ("gains: {3: {sigma: 0.001}}\n", ("--gains", "controller names are strings, got 3")),
        ("gains: {Nobody: {sigma: 0.001}}\n", ("--gains", "'Nobody' is not one of")),
        (
            "gains: {Duan2018: {impedance.damping: 1.0e300}}\n",
            ("--gains", "Duan2018.impedance.damping", "target impedance every controller shares"),
        ),
        (b"\xff\xfe\x00bad", ("--gains", "not UTF-8 text")),
        (
            "gains:\n  Duan2018:\n    sigma: 0.001\n    sigma: 0.5\n",
            ("the key 'sigma' appears twice",),
        ),
        ("gains:\n  Duan2018: {sigma: 0.001}\nextra: 1\n", ("unknown key 'extra'",)),
    ],
)
def test_bad_gains_files_are_one_line(tmp_path, capsys, no_runs, content, needles):
    gains = _write(tmp_path, "gains.yaml", content)
    _refused(capsys, _compare(tmp_path, MATRIX, "--gains", gains), *needles)


def test_gains_take_yaml_1_2_floats_as_scenarios_do(tmp_path):
    gains = _write(tmp_path, "gains.yaml", "gains:\n  Duan2018:\n    sigma: 1e-3\n")
    assert load_gains(gains) == {"Duan2018": {"sigma": 0.001}}


# 8. --dask.


def test_dask_address_form_and_connection_are_one_line(tmp_path, capsys, no_runs, monkeypatch):
    argv = _sweep(tmp_path, SPEC, "--dask", "not an address")
    _refused(capsys, argv, "--dask 'not an address'", "tcp://HOST:PORT")
    with socket.socket() as probe:  # a port nothing listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    monkeypatch.setattr(executor, "DASK_CONNECT_TIMEOUT", 1.0)
    argv[-1] = f"tcp://127.0.0.1:{port}"
    _refused(capsys, argv, f"--dask tcp://127.0.0.1:{port}", "cannot connect to the scheduler")


# 9. Every variant (and every matrix task) is validated before anything runs.


@pytest.mark.parametrize(
    "parameter, needles",
    [
        (
            "values: [0.0, -1.0, .nan]",
            ("variant 1 (sensor.noise_std=-1)", "must be finite and in [0, 100000]", "got -1"),
        ),
        ("values: [0.0, .nan]", ("variant 1 (sensor.noise_std=.nan)", "got nan")),
        ('choices: ["0.0", "abc"]', ("variant 1 (sensor.noise_std=abc)", "'abc'")),
    ],
)
def test_every_sweep_variant_is_validated_before_the_runs(
    tmp_path, capsys, no_runs, parameter, needles
):
    _refused(capsys, _sweep(tmp_path, SPEC.replace("values: [0.0]", parameter)), *needles)


def test_a_sweep_duration_beyond_the_run_bound_is_refused(tmp_path, capsys, no_runs):
    text = SPEC.replace("duration: 0.2", "duration: 1.0e+9")
    _refused(capsys, _sweep(tmp_path, text), "duration = 1e+09 s", "limit is 2e+06 steps")


def test_every_matrix_task_is_validated_before_the_runs(tmp_path, capsys, no_runs):
    text = MATRIX.replace("sensor.noise_std=0.01", "sensor.noise_std=-1")
    _refused(capsys, _compare(tmp_path, text), "scenarios[1] (b)", "sensor.noise_std", "-1")


def test_a_refused_task_keeps_its_whole_message():
    _, scenario = load_scenario("paper_6_1")
    task = RunTask(scenario=scenario, overrides=("sensor.noise_std=abc",), duration=0.01)
    (result, *_) = simulate_tasks([task])
    assert result.error.endswith("got the string 'abc'")


# 10. A path is varied once.


def test_a_path_listed_twice_is_refused(tmp_path, capsys, no_runs):
    text = SPEC + "  - path: sensor.noise_std\n    values: [0.2]\n"
    _refused(capsys, _sweep(tmp_path, text), "parameters[1].path", "'sensor.noise_std'", "twice")


@pytest.mark.parametrize("key, extra", [("count", "count: -5"), ("log", "log: true")])
def test_count_or_log_beside_values_is_refused(tmp_path, capsys, no_runs, key, extra):
    """count and log shape a range; beside values they used to be silently ignored."""
    text = SPEC.replace("    values: [0.0]\n", f"    values: [0.0]\n    {extra}\n")
    assert extra in text
    _refused(capsys, _sweep(tmp_path, text), f"parameters[0].{key}", "range only")


# 11. and 12. The matrix runs the reduced plant; the report says when AVIC is absent.


def test_a_cell_base_is_refused(tmp_path, capsys, no_runs):
    text = MATRIX.replace("base: paper_6_1", "base: trimming_cell")
    _refused(capsys, _compare(tmp_path, text), "base: 'trimming_cell'", "reduced plant")


def test_the_report_says_avic_is_not_in_the_comparison():
    row = dict(
        scenario="b",
        controller="IC",
        iae=1.0,
        settling_time=0.5,
        steady_state_error=0.0,
        overshoot=0.0,
        mode_switches=0,
        stable=True,
        instability="",
        desired_force=5.0,
    )
    result = ComparisonResult(rows=[row], gains={}, tuning={}, matrix=ComparisonMatrix())
    markdown = format_markdown(result)
    assert "AVIC is not in this comparison" in markdown and "- nowhere" not in markdown


# 9. Fields the spec or the matrix sets for every run are not varied behind its back.


@pytest.mark.parametrize(
    "extra, needles",
    [
        (
            "  - path: duration\n    values: [0.5, 1.0]\n",
            ("parameters[1].path: duration", "spec's own duration (0.2 s)", "duration: 0"),
        ),
        (
            "  - path: random_seed\n    choices: ['1', '2']\n",
            ("parameters[1].path: random_seed", "seed and repeats"),
        ),
    ],
)
def test_sweep_refuses_to_vary_what_the_spec_sets(tmp_path, capsys, no_runs, extra, needles):
    """An audit's sweep over `duration` ran every variant for the spec's 0.2 s, and one over
    `random_seed` ran three bit-identical variants, both labelled as varied (exit 0)."""
    _refused(capsys, _sweep(tmp_path, SPEC + extra), *needles)


def test_sweep_set_may_not_set_the_seed_either(tmp_path, capsys, no_runs):
    spec = SPEC.replace("duration: 0.2\n", "duration: 0.2\nset: ['random_seed=7']\n")
    _refused(capsys, _sweep(tmp_path, spec), "set[0]: random_seed", "seed and repeats")


def test_sweep_may_vary_duration_when_the_spec_leaves_it(tmp_path):
    from avic_drake.sweep_spec import load_sweep_spec

    spec = SPEC.replace("duration: 0.2\n", "") + "  - path: duration\n    values: [0.1, 0.2]\n"
    path = _write(tmp_path, "spec.yaml", spec)
    loaded, _ = load_sweep_spec(path)
    assert [p.path for p in loaded.parameters] == ["sensor.noise_std", "duration"]


def test_matrix_scenarios_may_not_set_the_seed(tmp_path, capsys, no_runs):
    text = MATRIX.replace("'sensor.noise_std=0.01'", "'sensor.noise_std=0.01', 'random_seed=3'")
    _refused(capsys, _compare(tmp_path, text), "scenarios[1].set[1]: random_seed", "seed + i")


@pytest.mark.parametrize("name", ["c\\nd", "a|b"])
def test_matrix_scenario_names_fit_the_tables(tmp_path, capsys, no_runs, name):
    """A name with a newline or a '|' broke comparison.md's tables (an audit)."""
    text = MATRIX.replace("{name: b,", '{name: "' + name + '",')
    _refused(capsys, _compare(tmp_path, text), "scenarios[1].name", "without '|'")


def test_an_integer_field_can_be_swept_with_values(tmp_path):
    """Integral values are written as YAML ints ("1.0" was refused by an int field:
    `expected an integer, got the number 1.0`), and float fields take them too."""
    from avic_drake.sweep_spec import load_sweep_spec

    spec = SPEC + "  - path: controllers[1].switch.min_dwell\n    range: [0, 10]\n    count: 3\n"
    loaded, _ = load_sweep_spec(_write(tmp_path, "spec.yaml", spec))
    assert [p.assignment(v) for p in loaded.parameters for v in p.grid_values()] == [
        "sensor.noise_std=0",
        "controllers[1].switch.min_dwell=0",
        "controllers[1].switch.min_dwell=5",
        "controllers[1].switch.min_dwell=10",
    ]
