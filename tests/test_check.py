"""The sampled-loop check at load and ``avic-drake check`` (issue 11, part 1).

The loops themselves are tested in ``tests/test_sampled_stability.py``; here: the
baselines' registered loops, the environments' declared stiffnesses, the refusal at load
and the CLI.
"""

import re
import subprocess
import sys

import numpy as np
import pytest

from avic_drake.cell.config import TrimmingCell
from avic_drake.cli import main
from avic_drake.control import sampled_stability as ss
from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance
from avic_drake.control.duan import DuanAdaptiveImpedance, duan_closed_loop_matrix
from avic_drake.control.impedance import ImpedanceParams
from avic_drake.control.jung import JungAdaptiveReference, jung_closed_loop_matrix
from avic_drake.control.seraji import (
    SerajiImpedanceParams,
    SerajiIndirectAdaptive,
    seraji_closed_loop_matrix,
)
from avic_drake.plants.reduced import ReducedEnvironment
from avic_drake.scenario import Scenario, ScenarioError, builtin_scenarios, load_scenario
from avic_drake.schedule import Schedule

KP_2000 = "controllers[1].pi.kp=2000"
STIFF_IC = [
    "environment.stiffness={times: [0.0], values: [1000000.0]}",
    "controllers=[!ConstantImpedance {name: IC}]",
]


def _same_spectrum(a: np.ndarray, b: np.ndarray, tol: float = 1e-9) -> bool:
    ea, eb = list(np.linalg.eigvals(a)), list(np.linalg.eigvals(b))
    if len(ea) != len(eb):
        return False
    for z in ea:  # greedy nearest match, each eigenvalue used once
        distances = [abs(z - w) for w in eb]
        i = int(np.argmin(distances))
        if distances[i] > tol:
            return False
        eb.pop(i)
    return True


@pytest.mark.parametrize(
    ("config", "reference"),
    [
        (DuanAdaptiveImpedance(), duan_closed_loop_matrix),
        (
            DuanAdaptiveImpedance(sigma=0.02, impedance=ImpedanceParams(damping=50.0)),
            duan_closed_loop_matrix,
        ),
        (JungAdaptiveReference(eta=0.01), jung_closed_loop_matrix),
        (
            JungAdaptiveReference(eta=0.2, impedance=ImpedanceParams(damping=10.0)),
            jung_closed_loop_matrix,
        ),
        (SerajiIndirectAdaptive(), seraji_closed_loop_matrix),
        (
            SerajiIndirectAdaptive(impedance=SerajiImpedanceParams(damping=30.0, stiffness=500.0)),
            seraji_closed_loop_matrix,
        ),
    ],
    ids=["duan", "duan-low-b", "jung", "jung-low-b", "seraji", "seraji-low-b"],
)
@pytest.mark.parametrize("period", [1e-3, 2e-4])
def test_registered_baseline_loop_equals_its_closed_loop_matrix(config, reference, period):
    (loop,) = ss.controller_loops(config, period)
    for k in (50.0, 800.0, 2e4, 1e5):
        registered = ss.closed_loop_matrix(loop.controller, stiffness=k, period=period)
        assert _same_spectrum(registered, reference(config, k, period)), (config.name, k)


def test_every_controller_type_has_registered_loops():
    modes = {
        type(c).__name__: {m.mode for m in ss.analyze_controller(c, stiffnesses=[500.0])}
        for c in (
            ConstantImpedance(),
            AdaptiveVariableImpedance(),
            DuanAdaptiveImpedance(),
            JungAdaptiveReference(),
            SerajiIndirectAdaptive(),
        )
    }
    assert modes == {
        "ConstantImpedance": {"IC"},
        "AdaptiveVariableImpedance": {
            "PI",
            "PI fast",
            "PI decay",
            "PI bounded fast",
            "PI bounded decay",
            "fuzzy",
            "PI start",
            "fuzzy start",
        },
        "DuanAdaptiveImpedance": {"adaptive-damping"},
        "JungAdaptiveReference": {"adaptive-reference"},
        "SerajiIndirectAdaptive": {"impedance"},
    }


def test_a_baseline_gain_the_sampled_loop_cannot_hold_is_refused():
    # Jung's continuous loop is stable for every eta >= 0 and k_e > 0 (Routh,
    # control/jung.py); at b_d = 50, eta = 0.5 the sampled one grows on 2e4 N/m
    # (|z| = 1.0028) and holds on 500 N/m.
    jung = JungAdaptiveReference(eta=0.5, impedance=ImpedanceParams(damping=50.0))
    soft = ReducedEnvironment(stiffness=Schedule.constant(500.0))
    Scenario(environment=soft, controllers=[jung]).validate()
    stiff = ReducedEnvironment(stiffness=Schedule.constant(2e4))
    scenario = Scenario(environment=stiff, controllers=[jung])
    with pytest.raises(
        ScenarioError, match=r"^Jung2004: adaptive-reference mode unstable at k_e = 20000 N/m"
    ):
        scenario.validate()
    scenario.validate(check_stability=False)


def test_environments_declare_their_stiffnesses():
    env = ReducedEnvironment(stiffness=Schedule(times=[0.0, 1.0], values=[500.0, 1000.0]))
    assert env.stability_stiffnesses() == (None, [500.0, 1000.0])
    env.stiffness_range = [100.0, 2000.0]
    assert env.stability_stiffnesses() == ((100.0, 2000.0), [500.0, 1000.0])
    assert TrimmingCell().stability_stiffnesses() == ((200.0, 1e4), [])
    assert TrimmingCell(stiffness_range=[]).stability_stiffnesses() == (
        ss.DEFAULT_STIFFNESS_RANGE,
        [],
    )
    # A breakpoint at or after the run's end is never reached, so it is not checked.
    env.stiffness_range = []
    assert env.stability_stiffnesses(duration=1.0) == (None, [500.0])
    assert env.stability_stiffnesses(duration=1.001) == (None, [500.0, 1000.0])


def test_a_stiffness_the_run_never_reaches_is_not_refused(capsys):
    """A 1 s run of a schedule that steps to 1e7 N/m at 2 s (unstable there at 1 kHz) was
    refused; the full 3 s run still is."""
    step = "environment.stiffness={times: [0.0, 2.0], values: [500.0, 1e7]}"
    assert main(["check", "paper_6_1", "--set", "duration=1", "--set", step]) == 0
    assert main(["check", "paper_6_1", "--set", step]) == 2
    assert "PI mode unstable at k_e = 1e+07 N/m" in capsys.readouterr().err


def test_a_declared_range_is_checked():
    # The paper's PI gains hold only below ~4.1e4 N/m at 1 kHz: fine at 500 N/m, refused
    # once the declared range reaches 1e5.
    paper = [AdaptiveVariableImpedance(schedule=False)]
    env = ReducedEnvironment()
    Scenario(environment=env, controllers=paper).validate()
    env.stiffness_range = [50.0, 1e5]
    with pytest.raises(ScenarioError, match=r"AVIC: PI mode unstable at k_e = "):
        Scenario(environment=env, controllers=paper).validate()
    # The scheduled (robust default) PI holds the same range: its gains follow k̂_e.
    Scenario(environment=env, controllers=[AdaptiveVariableImpedance()]).validate()


@pytest.mark.parametrize("bad", [[5.0], [0.0, 10.0], [10.0, 5.0], [1.0, float("inf")]])
@pytest.mark.parametrize("environment", [ReducedEnvironment, TrimmingCell])
def test_bad_stiffness_range_names_the_field(environment, bad):
    scenario = Scenario(
        environment=environment(stiffness_range=bad),
        controllers=[ConstantImpedance(impedance=ImpedanceParams(max_velocity=0.05))],
    )
    with pytest.raises(ScenarioError, match=r"environment\.stiffness_range"):
        scenario.validate()


@pytest.mark.parametrize("name", sorted(builtin_scenarios()))
def test_every_builtin_passes_the_sampled_check(name):
    _, scenario = load_scenario(name)  # the check runs at load
    margins = scenario.stability_margins()
    assert margins and all(m.passes() for m in margins)


def _one_line_refusal(err: str, controller: str, mode: str, stiffness: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    line = lines[0]
    assert line.startswith("avic-drake: error: ")
    assert f"{controller}: {mode} mode unstable" in line
    assert f"k_e = {stiffness} N/m" in line
    assert re.search(r"sampled pole z = [-0-9.]+[+-][0-9.]+j, \|z\| = 1\.02\d*", line), line


@pytest.mark.parametrize(
    ("sets", "controller", "mode", "stiffness"),
    [([KP_2000], "AVIC", "PI", "500"), (STIFF_IC, "IC", "IC", "1e+06")],
    ids=["kp2000-on-500", "IC-on-1e6"],
)
def test_done_when_cases_are_refused_at_load(tmp_path, capsys, sets, controller, mode, stiffness):
    argv = ["run", "paper_6_1", "--output", str(tmp_path / "out")]
    for assignment in sets:
        argv += ["--set", assignment]
    assert main(argv) == 2
    captured = capsys.readouterr()
    _one_line_refusal(captured.err, controller, mode, stiffness)
    assert not (tmp_path / "out").exists()  # refused before anything ran


def test_done_when_refusal_from_a_scenario_file_through_the_console(tmp_path):
    path = tmp_path / "stiff.yaml"
    path.write_text(
        "environment:\n  stiffness: {times: [0.0], values: [1000000.0]}\n"
        "controllers:\n  - !ConstantImpedance {name: IC}\n"
    )
    result = subprocess.run(
        [sys.executable, "-m", "avic_drake.cli", "run", str(path), "--output", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    _one_line_refusal(result.stderr, "IC", "IC", "1e+06")
    assert str(path) in result.stderr


def test_check_prints_the_table_and_exits_0(capsys):
    assert main(["check", "paper_6_1"]) == 0
    out = capsys.readouterr().out
    assert "max|z|" in out and "decay [1/s]" in out
    rows = [line.split() for line in out.splitlines() if line.startswith(("IC ", "AVIC "))]
    assert {(r[0], r[1]) for r in rows} == {("IC", "IC"), ("AVIC", "PI"), ("AVIC", "fuzzy")}
    assert all(r[-1] == "ok" for r in rows)
    assert out.strip().splitlines()[-1].endswith("; stable")


def test_check_prints_the_table_of_a_failing_scenario_and_exits_2(capsys):
    assert main(["check", "paper_6_1", "--set", KP_2000]) == 2
    captured = capsys.readouterr()
    assert re.search(r"^AVIC\s+PI\s+500\s.*UNSTABLE$", captured.out, re.MULTILINE)
    assert captured.out.strip().splitlines()[-1].endswith("REFUSED")
    _one_line_refusal(captured.err, "AVIC", "PI", "500")


def test_check_covers_the_cells_declared_range(capsys):
    assert main(["check", "trimming_cell"]) == 0
    stiffnesses = {
        float(line.split()[2])
        for line in capsys.readouterr().out.splitlines()
        if line.startswith(("IC ", "AVIC "))
    }
    assert min(stiffnesses) == 200.0 and max(stiffnesses) == 1e4
    assert len(stiffnesses) == ss.DEFAULT_POINTS


def test_the_readme_s_stability_limits_at_1khz():
    """IC (b_d = 400) holds below ~8.6e5 N/m, the paper's PI gains below ~4.1e4 N/m."""
    from scipy.optimize import brentq

    def radius(config, mode, k):
        (m,) = [m for m in ss.analyze_controller(config, stiffnesses=[k]) if m.mode == mode]
        return m.spectral_radius - 1.0

    ic = brentq(lambda k: radius(ConstantImpedance(), "IC", k), 1e5, 1e7)
    pi = brentq(lambda k: radius(AdaptiveVariableImpedance(schedule=False), "PI", k), 1e3, 1e6)
    assert ic == pytest.approx(8.6e5, rel=0.01)
    assert pi == pytest.approx(4.1e4, rel=0.01)


def test_a_stiffness_outside_the_estimators_range_is_named(tmp_path, capsys):
    """k̂_e is clipped to estimator.stiffness_range: a run on a stiffer surface gets a note
    from check (an audit's step to 1e6 N/m lost contact three times before it settled)."""
    path = tmp_path / "stiff.yaml"
    path.write_text(
        "duration: 1.0\nenvironment:\n  desired_force: {times: [0.0], values: [2.866]}\n"
        "  stiffness: {times: [0.0, 0.5], values: [1.045e5, 1.0e6]}\n"
        "  control_period: 0.002\nsensor: {lag_time_constant: 0.001}\n"
        "controllers:\n  - !AdaptiveVariableImpedance\n    name: AVIC\n"
        "    impedance: {mass: 0.269, damping: 15.25, damping_floor: 10.0}\n"
    )
    assert main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "note: AVIC: the environment runs k_e = 1.045e+05, 1e+06 N/m, outside" in out
    assert "[50, 100000] N/m" in out
    path.write_text(path.read_text().replace("1.045e5, 1.0e6", "1.0e4, 1.0e5"))
    assert main(["check", str(path)]) == 0
    assert "outside estimator.stiffness_range" not in capsys.readouterr().out
