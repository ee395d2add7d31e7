"""The sweep-spec findings of the bad-input audit (C2: keys that shape nothing, a path both
fixed and varied; F1: a long sweep that started without a word).

A refusal is exit 2 and one line naming the key or path, before any run (the ``no_runs``
fixture fails the test if the executor is asked to run anything).
"""

import pathlib

import pytest
from cli_helpers import refused

from avic_drake import cli, executor, sweep_spec
from avic_drake.sweep_spec import SweepSpecError, load_sweep_spec

GRID = """
scenario: paper_6_1
duration: 0.05
parameters:
  - path: sensor.noise_std
    range: [0.0, 0.3]
    count: 2
"""

RANDOM = """
scenario: paper_6_1
mode: random
samples: 2
duration: 0.05
parameters:
  - path: sensor.noise_std
    range: [0.0, 0.3]
"""


def _spec(tmp_path: pathlib.Path, text: str) -> pathlib.Path:
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    return path


def _sweep(tmp_path, capsys, text: str, *needles: str) -> str:
    spec = _spec(tmp_path, text)
    argv = ["sweep", spec, "--output", tmp_path / "out", "--workers", "1"]
    return refused(capsys, argv, *needles)


# --- 1. a key the mode ignores -------------------------------------------------------------


@pytest.mark.parametrize("samples", [50, 20])  # 20 is the default: written, still ignored
def test_samples_in_grid_mode_is_refused(tmp_path, capsys, no_runs, samples):
    text = GRID.replace("duration:", f"samples: {samples}\nduration:")
    line = _sweep(tmp_path, capsys, text, "samples", "mode: grid", "mode: random")
    assert str(samples) in line


def test_samples_in_explicit_grid_mode_is_refused(tmp_path, capsys, no_runs):
    text = GRID.replace("duration:", "mode: grid\nsamples: 50\nduration:")
    _sweep(tmp_path, capsys, text, "samples", "mode: grid")


@pytest.mark.parametrize("count", [40, 5])  # 5 is the default: written, still ignored
def test_count_in_random_mode_is_refused(tmp_path, capsys, no_runs, count):
    text = RANDOM.replace("range: [0.0, 0.3]", f"range: [0.0, 0.3]\n    count: {count}")
    line = _sweep(tmp_path, capsys, text, "parameters[0].count", "mode: random", "mode: grid")
    assert str(count) in line


def test_count_of_a_later_parameter_in_random_mode_is_named(tmp_path, capsys, no_runs):
    text = RANDOM + "  - {path: sensor.delay, range: [0.0, 0.002], count: 3}\n"
    _sweep(tmp_path, capsys, text, "parameters[1].count", "mode: random")


def test_each_mode_keeps_its_own_keys(tmp_path):
    spec, _ = load_sweep_spec(_spec(tmp_path, GRID))
    assert spec.mode == "grid" and spec.parameters[0].count == 2
    spec, _ = load_sweep_spec(_spec(tmp_path, RANDOM + "seed: 3\n"))
    assert spec.mode == "random" and spec.samples == 2


def test_validate_without_a_document_compares_with_the_defaults(tmp_path):
    spec, _ = load_sweep_spec(_spec(tmp_path, GRID))
    spec.samples = 50
    with pytest.raises(SweepSpecError, match="samples: 50 applies to mode: random only"):
        spec.validate()


# --- 2. a path both fixed by `set` and varied ----------------------------------------------


def test_set_and_varied_path_is_refused(tmp_path, capsys, no_runs):
    text = GRID.replace("parameters:", "set: ['sensor.noise_std=0.5']\nparameters:")
    _sweep(tmp_path, capsys, text, "set[0]", "'sensor.noise_std'", "parameters[0]")


@pytest.mark.parametrize(
    "fixed, varied",
    [
        ("controllers[1].switch.threshold=1.0", "controllers[*].switch.threshold"),
        ("controllers[*].switch.threshold=1.0", "controllers[1].switch.threshold"),
        ("sensor={noise_std: 0.5}", "sensor.noise_std"),  # one inside the other
    ],
)
def test_set_and_varied_overlapping_paths_are_refused(tmp_path, capsys, no_runs, fixed, varied):
    text = f"""
scenario: paper_6_1
duration: 0.05
set: ['sensor.delay=0.0', '{fixed}']
parameters:
  - path: {varied}
    values: [0.5, 1.0]
"""
    _sweep(tmp_path, capsys, text, "set[1]", repr(fixed.partition("=")[0]), "parameters[0]")


def test_set_of_another_path_still_runs_with_its_value(tmp_path):
    text = GRID.replace("parameters:", "set: ['sensor.delay=0.002']\nparameters:")
    _, scenario = load_sweep_spec(_spec(tmp_path, text))
    assert scenario.sensor.delay == 0.002


# --- 3. the cost note of a long sweep ------------------------------------------------------


def test_a_huge_sweep_is_estimated_long_and_noted(tmp_path):
    # The audit's sw_huge_points.yaml (50 000 points of one 1 ms run each), sized after the
    # load so that no variant is built: 1e5 runs of one step, but each task costs its check.
    text = GRID.replace("duration: 0.05", "duration: 0.001")
    spec, scenario = load_sweep_spec(_spec(tmp_path, text))
    spec.parameters[0].count = 50_000
    seconds = sweep_spec.estimate_sweep_seconds(spec, scenario)
    assert seconds > sweep_spec.LONG_RUN_NOTE_SECONDS
    note = sweep_spec.sweep_cost_note(spec, scenario)
    assert note is not None and "\n" not in note
    assert "a long sweep" in note and "100000 runs of 0.001 s" in note and "Ctrl-C" in note


def test_a_small_sweep_gets_no_note(tmp_path):
    spec, scenario = load_sweep_spec(_spec(tmp_path, GRID))
    assert sweep_spec.estimate_sweep_seconds(spec, scenario) < 1.0
    assert sweep_spec.sweep_cost_note(spec, scenario) is None


def test_the_note_comes_before_the_first_run(tmp_path, monkeypatch):
    monkeypatch.setattr(sweep_spec, "LONG_RUN_NOTE_SECONDS", 0.0)
    spec, scenario = load_sweep_spec(_spec(tmp_path, GRID))
    notes: list[str] = []
    seen: list[int] = []

    def record(self, tasks, *args, **kwargs):
        seen.append(len(notes))
        return []

    monkeypatch.setattr(executor.Executor, "map", record)
    sweep_spec.run_sweep_spec(spec, scenario, note=notes.append)
    assert seen == [1] and notes[0].startswith("a long sweep: 2 variant(s)")


def test_a_refused_long_sweep_is_still_one_line(tmp_path, capsys, monkeypatch, no_runs):
    # Every sweep is "long" here: a refusal (a variant's value, the output folder) must not
    # be preceded by the note.
    monkeypatch.setattr(sweep_spec, "LONG_RUN_NOTE_SECONDS", 0.0)
    bad = GRID.replace("range: [0.0, 0.3]", "range: [0.0, 1.0e+6]")
    _sweep(tmp_path, capsys, bad, "variant 1", "sensor.noise_std")
    (tmp_path / "file").write_text("not a folder")
    spec = _spec(tmp_path, GRID)
    refused(capsys, ["sweep", spec, "--output", tmp_path / "file", "--workers", "1"], "--output")


def test_sweep_cli_prints_the_note_on_stderr(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sweep_spec, "LONG_RUN_NOTE_SECONDS", 0.0)
    spec = _spec(tmp_path, GRID.replace("count: 2", "count: 1"))
    capsys.readouterr()
    code = cli.main(["sweep", str(spec), "--output", str(tmp_path / "out"), "--workers", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 0, err
    notes = [line for line in err if line.startswith("avic-drake: note: a long sweep")]
    assert len(notes) == 1, err
    assert "1 variant(s) x 1 repeat(s) x 2 controller(s) = 2 runs of 0.05 s" in notes[0]
