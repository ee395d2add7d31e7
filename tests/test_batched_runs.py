"""The batched run function gives simulate_tasks' results, falls back where it cannot batch,
and keeps the watchdog's promise (batched_runs.py)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from avic_drake import batched_runs
from avic_drake.batched_runs import batched_chunk_size, is_batchable, simulate_tasks_batched
from avic_drake.executor import ProcessExecutor, SerialExecutor
from avic_drake.scenario import load_scenario
from avic_drake.sweep import run_cost
from avic_drake.tasks import RunTask, simulate_tasks

NOISY = ("sensor.noise_std=0.2", "sensor.delay=0.002", "sensor.lag_time_constant=0.003")
#: A 1000x stiffness step: the force jumps past max(100 f_d, 100 N) = 500 N at t = 0.2 s;
#: the sampled-loop check accepts IC at 5e5 N/m, so only the watchdog catches it.
# The surface comes at the pad at 1 m/s (unknown to IC, b_d = 2000): the force needed to
# retract that fast, f_d + b_d v = 2005 N, leaves the envelope of 500 N. (A 1000x stiffness
# step, the earlier case, is now inside the envelope: it scales with the step.)
OUT_OF_ENVELOPE = (
    "environment.stiffness={times: [0.0], values: [5.0e+4]}",
    "environment.surface={velocity: -1.0}",
    "environment.reference_follows_surface=false",
    "controllers[0].impedance.damping=2000.0",
)


def _noisy_tasks() -> list[RunTask]:
    _, scenario = load_scenario("paper_6_2")  # IC and AVIC, f_d steps, k_e 1000 N/m
    return [
        RunTask(
            scenario=scenario,
            overrides=NOISY,
            seed=seed,
            duration=0.4,
            label=f"seed {seed}",
            parameters=(("seed_index", seed),),
        )
        for seed in (11, 12, 13)
    ]


def _assert_same_metrics(ours, theirs) -> None:
    assert (ours.label, ours.controller, ours.seed, ours.parameters) == (
        theirs.label,
        theirs.controller,
        theirs.seed,
        theirs.parameters,
    )
    assert ours.error is None and theirs.error is None
    a, b = ours.summary.as_dict(), theirs.summary.as_dict()
    assert a.keys() == b.keys()
    for name, value in a.items():
        if isinstance(value, float):
            assert value == pytest.approx(b[name], rel=1e-9, abs=1e-9), name
        else:
            assert value == b[name], name
    for mine, other in zip(
        ours.segments + ours.summary.segments,
        theirs.segments + theirs.summary.segments,
        strict=True,
    ):
        for field, value in mine.as_dict().items():
            if isinstance(value, float):
                assert value == pytest.approx(other.as_dict()[field], rel=1e-9, abs=1e-9)
            else:
                assert value == other.as_dict()[field], field


@pytest.fixture(scope="module")
def both():
    tasks = _noisy_tasks()
    return tasks, simulate_tasks(tasks), simulate_tasks_batched(tasks)


def test_batched_results_equal_the_diagrams_ic_bit_for_bit_avic_within_1e_9(both):
    _, drake, batched = both
    assert [r.controller for r in batched] == ["IC", "AVIC"] * 3
    for ours, theirs in zip(batched, drake, strict=True):
        _assert_same_metrics(ours, theirs)
        if ours.controller == "IC":
            # IC's batch arithmetic is the diagram's, operation for operation.
            assert ours.digest == theirs.digest
            assert ours.summary.as_dict() == theirs.summary.as_dict()
    # Noise is seeded per task: three seeds, three different AVIC logs.
    assert len({r.digest for r in batched if r.controller == "AVIC"}) == 3


def test_batched_logs_equal_the_diagrams_logs_with_noise_delay_and_lag(both):
    tasks, _, _ = both
    kept = [dataclasses.replace(t, keep_columns=True) for t in tasks[:1]]
    for ours, theirs in zip(simulate_tasks_batched(kept), simulate_tasks(kept), strict=True):
        np.testing.assert_array_equal(ours.columns["time"], theirs.columns["time"])
        np.testing.assert_array_equal(ours.columns["mode"], theirs.columns["mode"])
        for name in ("measured_force", "contact_force"):
            np.testing.assert_allclose(ours.columns[name], theirs.columns[name], rtol=0, atol=1e-9)


def test_a_result_does_not_depend_on_its_chunk_or_worker_count(both):
    tasks, _, batched = both
    alone = [r for t in tasks for r in simulate_tasks_batched([t])]
    assert [r.digest for r in alone] == [r.digest for r in batched]
    with ProcessExecutor(2) as executor:
        parallel = executor.map(tasks)  # the default run function is the batched one
    assert [(r.digest, r.summary.as_dict()) for r in parallel] == [
        (r.digest, r.summary.as_dict()) for r in batched
    ]


def test_a_mixed_chunk_falls_back_to_the_diagram_for_duan_and_the_cell_free_baseline():
    _, matrix_base = load_scenario("paper_6_1")
    from avic_drake.comparison import load_matrix

    _, base = load_matrix("default")  # IC, AVIC, Duan2018, Jung2004, Seraji1997
    tasks = [
        RunTask(scenario=base, controller="Duan2018", duration=0.2, seed=4, label="duan"),
        RunTask(scenario=base, controller="IC", duration=0.2, seed=4, label="ic"),
        RunTask(scenario=base, controller="Seraji1997", duration=0.2, seed=4, label="seraji"),
        RunTask(
            scenario=matrix_base,
            overrides=("controllers[*].impedance.dampin=3",),  # refused: an error result
            duration=0.2,
            label="bad",
        ),
        RunTask(scenario=base, controller="AVIC", duration=0.3, seed=4, label="avic"),
    ]
    calls = []
    original = batched_runs.simulate_batch

    def counting(runs, **kwargs):
        calls.append(([r.controller.name for r in runs], kwargs["duration"]))
        return original(runs, **kwargs)

    batched_runs.simulate_batch = counting
    try:
        ours = simulate_tasks_batched(tasks)
    finally:
        batched_runs.simulate_batch = original
    theirs = simulate_tasks(tasks)
    assert [r.label for r in ours] == ["duan", "ic", "seraji", "bad", "avic"]
    # Only IC and AVIC were batched, one simulate_batch per duration.
    assert sorted(calls) == [(["AVIC"], 0.3), (["IC"], 0.2)]
    for i in (0, 2):  # the baselines ran on the diagram: identical results
        assert ours[i].digest == theirs[i].digest
        assert ours[i].summary.as_dict() == theirs[i].summary.as_dict()
    assert ours[3].error == theirs[3].error and "dampin" in ours[3].error
    assert ours[3].summary is None
    assert ours[1].digest == theirs[1].digest
    _assert_same_metrics(ours[4], theirs[4])
    assert not is_batchable(dataclasses.replace(base, controllers=base.controllers[2:3]))
    _, cell = load_scenario("trimming_cell")
    assert not is_batchable(cell)


def test_an_out_of_envelope_run_is_reported_diverged_by_both_engines():
    _, scenario = load_scenario("paper_6_1")
    task = RunTask(scenario=scenario, controller="IC", overrides=OUT_OF_ENVELOPE, duration=0.4)
    (ours,) = simulate_tasks_batched([task])
    (theirs,) = simulate_tasks([task])  # the diagram's watchdog raises; simulate_tasks reports
    assert ours.diverged == theirs.diverged
    assert "t = 0.0120 s: measured_force" in ours.diverged
    assert ours.summary.as_dict() == theirs.summary.as_dict()
    assert not ours.summary.stable and ours.summary.instability.startswith("diverged")
    assert run_cost(ours) == math.inf and ours.error is None


def test_a_non_finite_batched_log_is_caught_by_the_watchdog_envelope(monkeypatch):
    # The batch engine has no watchdog: a NaN in its log must still fail the run.
    original = batched_runs.simulate_batch

    def poisoned(runs, **kwargs):
        result = original(runs, **kwargs)
        result.columns["damping"][0, 123] = math.nan
        return result

    monkeypatch.setattr(batched_runs, "simulate_batch", poisoned)
    _, scenario = load_scenario("paper_6_1")
    task = RunTask(scenario=scenario, controller="AVIC", duration=0.2)
    (result,) = simulate_tasks_batched([task])
    assert "t = 0.1230 s: damping = nan is not finite" in result.diverged
    assert not result.summary.stable


def test_the_executor_defaults_to_the_batched_function_with_one_chunk_per_worker():
    tasks = _noisy_tasks()
    assert batched_chunk_size(tasks, 2) == 2  # 3 batchable tasks, 2 workers
    from avic_drake.comparison import load_matrix

    _, matrix = load_matrix("default")
    duan = [RunTask(scenario=matrix, controller="Duan2018") for _ in range(16)]
    assert batched_chunk_size(duan, 2) == 2  # diagram runs: about four chunks per worker
    calls = []

    def spy(chunk):
        calls.append(len(chunk))
        return simulate_tasks_batched(chunk)

    spy.chunk_size = batched_chunk_size
    executor = SerialExecutor()
    executor.map(tasks, spy)
    assert calls == [3]  # one worker: one chunk
    executor.workers = 2  # as a 2-worker pool plans its chunks
    calls.clear()
    executor.map(tasks, spy)
    assert calls == [2, 1]
    assert SerialExecutor.run_function is None  # None = simulate_tasks_batched
