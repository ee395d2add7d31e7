"""The compare-matrix findings of the bad-input audit: a scenario ``set`` against the tuned or
given gains, index paths and ``controllers[*].`` in a matrix, a huge integer in a gains file.

Every refusal here happens at load, before a single simulation: the ``no_runs`` fixture makes
any executor ``map`` call fail the test.
"""

import pathlib

import pytest
from cli_helpers import refused as _refused

from avic_drake import comparison
from avic_drake.comparison import MatrixError, _tasks, load_gains, load_matrix
from avic_drake.tasks import task_scenario

MATRIX = """
base: paper_6_1
duration: 0.1
controllers:
  - !ConstantImpedance {name: IC}
  - !DuanAdaptiveImpedance {name: Duan2018}
  - !JungAdaptiveReference {name: Jung2004}
tuning:
  - controller: Duan2018
    parameters:
      - {path: adaptation_limit, values: [1.0, 50.0]}
scenarios:
  - {name: a, set: ['SET']}
  - {name: b, set: ['sensor.noise_std=0.01']}
"""


def _matrix(tmp_path: pathlib.Path, assignment: str, text: str = MATRIX) -> pathlib.Path:
    path = tmp_path / "matrix.yaml"
    path.write_text(text.replace("SET", assignment))
    return path


def _compare(tmp_path, assignment: str, *options) -> list:
    matrix = _matrix(tmp_path, assignment)
    return ["compare", matrix, "--workers", "1", "--output", tmp_path / "out", *options]


# 1. A scenario's `set` may not override a gain the matrix tunes or --gains gives.


@pytest.mark.parametrize(
    "assignment, gain",
    [
        ("controllers[*].adaptation_limit=5.0", "adaptation_limit"),
        # A group's mapping that names the tuned field sets it too.
        ("controllers[*].impedance={stiffness: 300.0}", "impedance.stiffness"),
    ],
)
def test_a_set_of_a_tuned_gain_is_refused_at_load(tmp_path, capsys, no_runs, assignment, gain):
    text = MATRIX
    if gain == "impedance.stiffness":
        text = text.replace(
            "!JungAdaptiveReference {name: Jung2004}", "!SerajiIndirectAdaptive {name: Seraji1997}"
        )
        text = text.replace("controller: Duan2018", "controller: Seraji1997")
        text = text.replace("path: adaptation_limit", "path: impedance.stiffness")
        text = text.replace("[1.0, 50.0]", "[200.0, 2000.0]")
    matrix = _matrix(tmp_path, assignment, text)
    path = assignment.partition("=")[0]
    tuned = "Seraji1997" if gain == "impedance.stiffness" else "Duan2018"
    _refused(
        capsys,
        ["compare", matrix, "--workers", "1", "--output", tmp_path / "out"],
        "scenarios[0] (a).set[0]",
        path,
        f"{tuned}'s {gain}",
        "tuning[0] tunes",
    )


def test_the_audit_case_set_overrides_tuned_is_refused(tmp_path, capsys, no_runs):
    # cases/mx_set_overrides_tuned3.yaml: Duan2018.adaptation_limit tuned over [1, 50], and
    # every scenario sets controllers[*].adaptation_limit=5.0.
    text = MATRIX.replace("!ConstantImpedance {name: IC}\n  - ", "").replace(
        "['sensor.noise_std=0.01']", "['controllers[*].adaptation_limit=5.0']"
    )
    matrix = _matrix(tmp_path, "controllers[*].adaptation_limit=5.0", text)
    with pytest.raises(MatrixError, match=r"scenarios\[0\] \(a\)\.set\[0\]: controllers\[\*\]"):
        load_matrix(str(matrix))


def test_a_set_of_a_group_without_the_tuned_field_and_a_base_value_are_fine(tmp_path):
    # Only Seraji's impedance.stiffness is tuned; a set of its damping (the target impedance
    # every controller shares) keeps the tuned stiffness, and so does the base's own value.
    text = (
        MATRIX.replace(
            "!JungAdaptiveReference {name: Jung2004}",
            "!SerajiIndirectAdaptive {name: Seraji1997, impedance: {stiffness: 900.0}}",
        )
        .replace("controller: Duan2018", "controller: Seraji1997")
        .replace("path: adaptation_limit", "path: impedance.stiffness")
        .replace("[1.0, 50.0]", "[200.0, 2000.0]")
    )
    matrix, base = load_matrix(
        str(_matrix(tmp_path, "controllers[*].impedance={damping: 100.0}", text))
    )
    gained = comparison.apply_gains(base, {"Seraji1997": {"impedance.stiffness": 2000.0}})
    (task,) = [t for t in _tasks(matrix, gained, [0]) if t.controller == "Seraji1997"]
    seraji = task_scenario(task, check_stability=False).controllers[0]
    assert seraji.impedance.damping == 100.0 and seraji.impedance.stiffness == 2000.0


def test_a_set_of_a_gain_given_by_gains_is_refused(tmp_path, capsys, no_runs):
    text = MATRIX.replace("tuning:\n  - controller: Duan2018\n    parameters:\n", "").replace(
        "      - {path: adaptation_limit, values: [1.0, 50.0]}\n", ""
    )
    matrix = _matrix(tmp_path, "controllers[*].adaptation_limit=5.0", text)
    gains = tmp_path / "gains.yaml"
    gains.write_text("gains: {Duan2018: {adaptation_limit: 2.0}}\n")
    argv = ["compare", matrix, "--gains", gains, "--workers", "1", "--output", tmp_path / "out"]
    _refused(
        capsys,
        argv,
        "scenarios[0] (a).set[0]: controllers[*].adaptation_limit",
        "Duan2018's adaptation_limit",
        "--gains gives",
    )
    # load_matrix refuses it too when it is given the gains (before the output folder).
    with pytest.raises(MatrixError, match="Duan2018's adaptation_limit, which --gains gives"):
        load_matrix(str(matrix), tune=False, gains=load_gains(gains))
    # Without the gains the same matrix loads: the set is the scenario's, nothing says otherwise.
    load_matrix(str(matrix), tune=False)


# 2. An index path into controllers never works in a matrix: refused at load, naming the
# scenario and the path and saying to use controllers[*].


@pytest.mark.parametrize(
    "assignment, needles",
    [
        ("controllers[1].sigma=5.0e-3", ("controllers[1].sigma", "write controllers[*].sigma")),
        ("controllers[0].impedance.damping=10.0", ("controllers[*].impedance.damping",)),
        ("controllers=[]", ("sets the whole controllers list",)),
        ("controllers[*].name=X", ("a controller's name is its row",)),
    ],
)
def test_an_index_path_into_controllers_is_refused_at_load(
    tmp_path, capsys, no_runs, assignment, needles
):
    _refused(capsys, _compare(tmp_path, assignment), "scenarios[0] (a).set[0]", *needles)


# 3. controllers[*]. applies to every controller that has the field, as the matrix docs say.


def test_a_wildcard_set_applies_only_to_the_controllers_with_the_field(tmp_path):
    matrix, base = load_matrix(str(_matrix(tmp_path, "controllers[*].sigma=5.0e-3")))
    runs = {
        t.controller: task_scenario(t, check_stability=False) for t in _tasks(matrix, base, [0])
    }
    assert runs["Duan2018"].controllers[0].sigma == 5.0e-3
    assert not hasattr(runs["IC"].controllers[0], "sigma")
    assert not hasattr(runs["Jung2004"].controllers[0], "sigma")
    # A field every controller has is still set for all of them.
    matrix, base = load_matrix(str(_matrix(tmp_path, "controllers[*].impedance.damping=100.0")))
    for task in _tasks(matrix, base, [0]):
        assert task_scenario(task, check_stability=False).controllers[0].impedance.damping == 100


def test_a_wildcard_set_of_a_field_no_controller_has_is_refused(tmp_path, capsys, no_runs):
    _refused(
        capsys,
        _compare(tmp_path, "controllers[*].sgima=5.0e-3"),
        "scenarios[0] (a).set[0]: controllers[*].sgima",
        "no controller of the matrix has the field 'sgima'",
    )


@pytest.mark.parametrize("name", ["default", "holdout"])
def test_the_builtin_matrices_load_and_every_run_keeps_every_set(name):
    matrix, base = load_matrix(name)
    for i, scenario in enumerate(matrix.scenarios):
        for task in _tasks(matrix, base, [i]):
            assert task.overrides == tuple(scenario.set), (scenario.name, task.controller)


# 4. A gains file with an integer too large for a float: one line naming the controller and
# the gain.


def test_a_huge_integer_gain_is_one_line_naming_the_controller_and_gain(tmp_path, capsys, no_runs):
    gains = tmp_path / "gains.yaml"
    gains.write_text("gains: {Duan2018: {sigma: 1" + "0" * 400 + "}}\n")
    with pytest.raises(MatrixError, match=r"Duan2018\.sigma") as caught:
        load_gains(gains)
    assert "\n" not in str(caught.value)
    matrix = _matrix(tmp_path, "sensor.noise_std=0.0")
    argv = ["compare", matrix, "--gains", gains, "--workers", "1", "--output", tmp_path / "out"]
    _refused(capsys, argv, "Duan2018.sigma")


def test_load_gains_refuses_a_huge_integer_whatever_the_parser_lets_through(tmp_path, monkeypatch):
    # load_gains' own guard, for a parser that reads any integer (PyYAML's does).
    gains = tmp_path / "gains.yaml"
    gains.write_text("gains: {Duan2018: {sigma: 1}}\n")
    monkeypatch.setattr(
        comparison, "parse", lambda *a, **k: {"gains": {"Duan2018": {"sigma": 10**400}}}
    )
    with pytest.raises(MatrixError) as caught:
        load_gains(gains)
    message = str(caught.value)
    assert "Duan2018.sigma" in message and "401 digits" in message, message
    assert "too large for a float" in message and "\n" not in message
