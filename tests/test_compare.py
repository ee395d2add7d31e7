"""avic-drake compare: the files and columns, the fairness split, the stability verdict."""

import csv
import pathlib

import pytest
import yaml

from avic_drake import cli
from avic_drake.comparison import (
    COLUMNS,
    MatrixError,
    load_gains,
    load_matrix,
    run_comparison,
    tune_controllers,
)
from avic_drake.executor import SerialExecutor
from avic_drake.tasks import RunTask

TINY = """
description: two scenarios, one per half
base: paper_6_1
duration: 0.4
training: even
controllers:
  - !ConstantImpedance {name: IC}
  - !DuanAdaptiveImpedance {name: Duan2018}
tuning:
  - controller: Duan2018
    parameters:
      - {path: sigma, values: [1.0e-4, 2.0e-2]}
scenarios:
  - {name: train_bd_10, set: ['controllers[*].impedance.damping=10.0']}
  - {name: test_ke_2000, set: ['environment.stiffness={times: [0.0], values: [2000.0]}']}
"""


class RecordingExecutor(SerialExecutor):
    """A serial executor that remembers every task it was given, per map call."""

    def __init__(self):
        self.calls: list[list[str]] = []
        self.tasks: list = []

    def map(self, tasks, *args, **kwargs):
        tasks = list(tasks)
        self.calls.append([t.label for t in tasks])
        self.tasks += tasks
        return super().map(tasks, *args, **kwargs)


@pytest.fixture
def tiny(tmp_path) -> pathlib.Path:
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY)
    return path


def test_the_tuner_sees_only_the_training_half_and_keeps_stable_gains(tiny):
    matrix, base = load_matrix(str(tiny))
    executor = RecordingExecutor()
    result = run_comparison(matrix, base, executor=executor)
    tuning_calls, compare_calls = executor.calls[:-1], executor.calls[-1]
    assert tuning_calls and all(set(c) == {"train_bd_10"} for c in tuning_calls)
    assert set(compare_calls) == {"test_ke_2000"}
    # σ = 2e-2 is above b_d λ / m_d = 0.01 at b_d = 10: refused, so unstable on training.
    rows = result.tuning["Duan2018"].rows
    assert [r["stable"] for r in rows] == [True, False] and rows[1]["cost"] == float("inf")
    assert result.gains == {"Duan2018": {"sigma": 1.0e-4}}
    assert {r["scenario"] for r in result.rows} == {"test_ke_2000"}


def test_seed_option_replaces_the_matrix_seed(tiny):
    """``compare --seed N``: scenario i runs on noise seed N + i, as a matrix with seed N."""
    matrix, base = load_matrix(str(tiny), seed=1234)
    assert matrix.seed == 1234
    executor = RecordingExecutor()
    run_comparison(matrix, base, executor=executor, gains={"Duan2018": {"sigma": 1e-4}})
    assert {t.seed for t in executor.tasks} == {1234 + i for i in matrix.test_indices()}
    assert load_matrix(str(tiny))[0].seed != 1234


def test_odd_training_swaps_the_halves(tiny):
    matrix, base = load_matrix(str(tiny))
    matrix.training = "odd"
    executor = RecordingExecutor()
    tune_controllers(matrix, base, executor=executor)
    assert all(set(c) == {"test_ke_2000"} for c in executor.calls)


def test_compare_cli_writes_csv_md_png_and_gains_that_can_be_passed_back(tiny, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["compare", str(tiny), "--output", str(out), "--workers", "1"]) == 0
    with (out / "comparison.csv").open() as file:
        rows = list(csv.reader(file))
    assert tuple(rows[0]) == COLUMNS
    assert [r[:2] for r in rows[1:]] == [["test_ke_2000", "IC"], ["test_ke_2000", "Duan2018"]]
    assert all(r[7] in ("True", "False") for r in rows[1:])
    markdown = (out / "comparison.md").read_text()
    assert "| test_ke_2000 |" in markdown and "sigma = 0.0001" in markdown
    assert (out / "comparison.png").stat().st_size > 10_000
    gains = load_gains(out / "tuned_gains.yaml")
    assert gains == {"Duan2018": {"sigma": 1.0e-4}}
    assert "train_bd_10" in (out / "tuned_gains.yaml").read_text().splitlines()[0]
    # Passing the gains back skips tuning and gives the same table.
    again = tmp_path / "again"
    code = cli.main(
        ["compare", str(tiny), "--output", str(again), "--workers", "1"]
        + ["--gains", str(out / "tuned_gains.yaml")]
    )
    assert code == 0 and not (again / "tuning.csv").exists()
    assert (again / "comparison.csv").read_text() == (out / "comparison.csv").read_text()
    capsys.readouterr()


@pytest.mark.parametrize(
    "change, key",
    [
        (("base: paper_6_1", "base: paper_6_1\ncolour: red"), "colour"),
        (("training: even", "training: half"), "training"),
        (("controller: Duan2018", "controller: Duan"), r"tuning\[0\].controller"),
        (("damping=10.0", "dampin=10.0"), "dampin"),
        (("name: test_ke_2000", "name: train_bd_10"), r"scenarios\[1\].name"),
    ],
)
def test_matrix_errors_name_the_key(tmp_path, change, key):
    path = tmp_path / "bad.yaml"
    path.write_text(TINY.replace(*change))
    with pytest.raises(MatrixError, match=key):
        load_matrix(str(path))


def test_the_builtin_matrix_covers_the_issue_and_splits_in_pairs():
    matrix, base = load_matrix()
    names = [s.name for s in matrix.scenarios]
    assert [c.name for c in base.controllers] == [
        "IC",
        "AVIC",
        "Duan2018",
        "Jung2004",
        "Seraji1997",
    ]
    assert len(names) % 2 == 0 and len(names) >= 30
    train, test = matrix.training_indices(), matrix.test_indices()
    assert set(train).isdisjoint(test) and sorted(train + test) == list(range(len(names)))
    text = yaml.safe_dump([s.set for s in matrix.scenarios])
    for needed in ("values: [50.0]", "1.0e+5", "damping=10.0", "damping=100.0", "noise_std=0.3"):
        assert needed in text.replace("100000.0", "1.0e+5")
    for needed in ("delay=0.005", "lag_time_constant", "follows_surface=true", "offset=-0.01"):
        assert needed in text
    assert {g.controller for g in matrix.tuning} == {"Duan2018", "Jung2004", "Seraji1997"}


def test_the_holdout_matrix_shares_no_scenario_with_the_default_and_splits_in_pairs():
    """``compare holdout`` (docs/comparison.md, "A hold-out matrix"): the same kinds at
    values the robust defaults were never measured on, with the same controllers and grids."""
    default, _ = load_matrix(tune=False)
    holdout, base = load_matrix("holdout")
    assert [c.name for c in base.controllers] == [c.name for c in default.controllers]
    assert [g.controller for g in holdout.tuning] == [g.controller for g in default.tuning]
    seen = {tuple(s.set) for s in default.scenarios}
    assert not seen & {tuple(s.set) for s in holdout.scenarios}
    names = [s.name for s in holdout.scenarios]
    assert len(names) == 40 and not set(names) & {s.name for s in default.scenarios}
    # Each pair (training, test) is of one kind: the name before its first "_" value.
    for i in holdout.training_indices():
        assert names[i].split("_")[0] == names[i + 1].split("_")[0], names[i : i + 2]


def _run(overrides: tuple[str, ...], controller: str, duration: float):
    from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
    from avic_drake.control.switching import SwitchParams
    from avic_drake.scenario import load_scenario

    _, scenario = load_scenario("paper_6_1")
    # The paper's law (the limit cycle below is its own; the robust default settles there,
    # tests/test_robust_avic.py).
    paper = AdaptiveVariableImpedance(schedule=False, switch=SwitchParams(min_dwell=0))
    scenario.controllers = [ConstantImpedance(), paper]
    task = RunTask(scenario=scenario, overrides=overrides, controller=controller, duration=duration)
    (result,) = SerialExecutor().map([task])
    return result


def test_stability_verdict_sees_the_limit_cycle_and_the_chatter():
    # Issue 11: b_d = 10, k_e = 1100 N/m at 1 kHz: AVIC's ±ε limit cycle. (A load-time
    # sampled-loop check may refuse it instead: a refused run is not stable either.)
    cycle = _run(
        (
            "controllers[*].impedance.damping=10",
            "environment.stiffness={times: [0], values: [1100]}",
        ),
        "AVIC",
        3.0,
    )
    if cycle.error is None:
        summary = cycle.summary
        assert not summary.stable and "limit cycle" in summary.instability
        assert summary.mode_switches > 10
    # IC on a 1e6 N/m environment chatters in and out of contact.
    chatter = _run(("environment.stiffness={times: [0], values: [1.0e+6]}",), "IC", 0.5)
    if chatter.error is None:
        assert not chatter.summary.stable and "contact lost" in chatter.summary.instability
    # The paper's scenario is stable for both.
    assert _run((), "AVIC", 1.0).summary.stable and _run((), "IC", 1.0).summary.stable


def _synthetic(force, mode=None, desired=5.0):
    """A ControllerRun-shaped object: one element, one segment over [0, 1)."""
    import types

    import numpy as np

    from avic_drake.metrics import segment_metrics

    t = np.arange(len(force)) * 1e-3
    force = np.asarray(force, dtype=float)
    columns = {
        "time": t,
        "contact_force": force,
        "measured_force": force,
        "desired_force": np.full_like(t, desired),
        "mode": np.zeros_like(t) if mode is None else np.asarray(mode, dtype=float),
    }
    end = len(t) * 1e-3
    segment = segment_metrics(t, np.nan_to_num(force), desired, 0.0, end)
    element = types.SimpleNamespace(prefix="", segments=[segment])
    return types.SimpleNamespace(columns=columns, elements=[element])


def test_stability_verdict_rules_one_by_one():
    import numpy as np

    from avic_drake.summary import summarize_run

    n = 1000
    settled = np.full(n, 5.0)
    assert summarize_run(_synthetic(settled)).stable
    switching = np.where(np.arange(n) % 20 < 10, 1, 2)
    early = np.where(np.arange(n) < 500, switching, 2)
    assert summarize_run(_synthetic(settled, early)).stable  # switches end before the window
    late = summarize_run(_synthetic(settled, switching))
    assert not late.stable and "limit cycle" in late.instability and late.mode_switches == 99
    lost = settled.copy()
    lost[900:905] = 0.0
    assert "contact lost" in summarize_run(_synthetic(lost)).instability
    peak = settled.copy()
    peak[10] = 20 * 5.0 + 10.0 + 1.0
    assert "above the bound" in summarize_run(_synthetic(peak)).instability
    peak[10] = 20 * 5.0 + 10.0
    assert summarize_run(_synthetic(peak)).stable  # the bound itself is allowed
    broken = settled.copy()
    broken[300] = np.nan
    verdict = summarize_run(_synthetic(broken))
    assert not verdict.stable and "not finite" in verdict.instability
    assert verdict.iae == float("inf")
