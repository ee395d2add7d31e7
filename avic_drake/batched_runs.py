"""The executor's default run function: reduced-plant IC/AVIC tasks through the batch engine.

:func:`simulate_tasks_batched` takes a chunk of :class:`~avic_drake.tasks.RunTask` (as
every run function does) and splits it:

- a task whose (overridden) scenario is the reduced plant, whose controllers are all in
  :data:`avic_drake.batch_inputs.BATCH_CONTROLLERS` (IC, AVIC) and whose duration is a whole
  number of control periods is *batched*: its runs join the group of their
  (duration, period), and each group is one :func:`~avic_drake.batch.simulate_batch` call
  (split into sub-batches of at most :data:`BATCH_MEMORY_BYTES` of logs; a run's result
  does not depend on the runs it is batched with, so the split, the chunking and the worker
  count do not change any bit);
- every other task (cells, the Duan / Jung / Seraji baselines, a configuration the
  validation refuses) runs through :func:`~avic_drake.tasks.simulate_tasks` (the Drake
  diagram), in the same chunk.

A batched run's :class:`~avic_drake.tasks.RunResult` is built as ``simulate_tasks``
builds it: the same seed (the batch draws the noise from ``context_noise_key(seed)``, the
key the diagram's ``SetRandomContext(RandomGenerator(seed))`` gives its sensor), the same
segments (``segments_metrics`` on the measured force over ``environment.segment_times``),
the same :func:`~avic_drake.summary.summarize_run` and digest. IC runs are bit-identical to
the diagram's; AVIC runs agree to a few ULPs (about 1e-15 N on the forces: the vectorised
fuzzy and PI arithmetic rounds differently from the scalar LeafSystems), so their metrics
agree within 1e-9 and their digest differs (tests/test_batched_runs.py).

The watchdog promise holds for batched runs: the batch engine has no watchdog, so every
returned log is scanned with :func:`~avic_drake.systems.watchdog.first_violation_in_log`
against the diagram logger's own :func:`~avic_drake.systems.watchdog.log_envelope` (every
signal finite, forces within max(100 max f_d, 100 N), commanded position within 10 m). A
violation gives the result ``simulate_tasks`` gives for the DivergenceError the diagram
raises at that sample: ``diverged`` set, ``stable`` False (:func:`diverged_result`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from avic_drake.batch import simulate_batch
from avic_drake.batch_inputs import BATCH_CONTROLLERS, BatchRun
from avic_drake.errors import DivergenceError
from avic_drake.metrics import segments_metrics
from avic_drake.plants.reduced import ReducedEnvironment
from avic_drake.recording import LOG_COLUMNS
from avic_drake.scenario import Scenario
from avic_drake.summary import summarize_run
from avic_drake.systems.watchdog import first_violation_in_log, log_envelope
from avic_drake.tasks import (
    RunResult,
    RunTask,
    diverged_result,
    run_digest,
    simulate_tasks,
    task_scenario,
)

if TYPE_CHECKING:
    from avic_drake.simulation import ControllerRun

__all__ = [
    "BATCH_MEMORY_BYTES",
    "batched_chunk_size",
    "controller_run",
    "is_batchable",
    "simulate_tasks_batched",
]

#: Largest log of one simulate_batch call [bytes] (8 columns x (steps + 1) x N doubles): a
#: larger group is split into sub-batches (about 260 runs of 4 s, 2000 of 0.5 s).
BATCH_MEMORY_BYTES = 64 * 2**20
#: The logged signals, in the order of the diagram's log row (recording.LOG_COLUMNS).
_SIGNALS = LOG_COLUMNS[1:]


def _whole_periods(duration: float, period: float) -> bool:
    steps = round(duration / period)
    return steps >= 1 and abs(steps * period - duration) <= 1e-9 * max(1.0, duration)


def is_batchable(scenario: Scenario) -> bool:
    """True if every controller of ``scenario`` (overrides applied) can run in the batch:
    the reduced plant, IC or AVIC only, and a duration of whole control periods."""
    environment = scenario.environment
    return (
        isinstance(environment, ReducedEnvironment)
        and bool(scenario.controllers)
        and all(isinstance(c, BATCH_CONTROLLERS) for c in scenario.controllers)
        and _whole_periods(scenario.duration, environment.control_period)
    )


def _looks_batchable(task: RunTask) -> bool:
    """The cheap guess of :func:`is_batchable` (before the overrides) for chunk planning."""
    scenario = task.scenario
    chosen = [c for c in scenario.controllers if not task.controller or c.name == task.controller]
    return isinstance(scenario.environment, ReducedEnvironment) and all(
        isinstance(c, BATCH_CONTROLLERS) for c in chosen
    )


def batched_chunk_size(tasks: Sequence[RunTask], workers: int) -> int:
    """Executor chunk size for :func:`simulate_tasks_batched`: one chunk per worker when at
    least half the tasks can be batched (a batch amortises its per-step numpy overhead over
    its runs, so fewer, larger chunks are faster); else the executor's default, about four
    chunks per worker (Drake diagram runs balance better in small chunks)."""
    n = len(tasks)
    batchable = sum(_looks_batchable(t) for t in tasks)
    if 2 * batchable >= n:
        return max(1, math.ceil(n / max(1, workers)))
    return max(1, math.ceil(n / (4 * max(1, workers))))


def _validated(scenario: Scenario) -> bool:
    """True if the batch would accept every run (otherwise the diagram reports the error)."""
    try:
        for controller in scenario.controllers:
            controller.validate()
        scenario.environment.validate("environment")
        scenario.sensor.validate("sensor")
    except ValueError:
        return False
    return True


def simulate_tasks_batched(tasks: list[RunTask]) -> list[RunResult]:
    """A run function (executor.RunFunction): batchable tasks through the batch engine, one
    ``simulate_batch`` per (duration, period) group; the others through ``simulate_tasks``.
    One result per (task, controller), in task order (module docstring)."""
    per_task: list[list[RunResult] | None] = [None] * len(tasks)
    # (duration, period) -> [(task index, controller index, scenario, BatchRun)]
    groups: dict[tuple[float, float], list[tuple[int, int, Scenario, BatchRun]]] = {}
    for index, task in enumerate(tasks):
        try:
            scenario = task_scenario(task)
        except (ValueError, KeyError):
            scenario = None  # simulate_tasks reports the configuration error
        if scenario is None or not is_batchable(scenario) or not _validated(scenario):
            per_task[index] = simulate_tasks([task])
            continue
        key = (float(scenario.duration), float(scenario.environment.control_period))
        per_task[index] = [None] * len(scenario.controllers)  # type: ignore[list-item]
        for slot, controller in enumerate(scenario.controllers):
            run = BatchRun(
                controller=controller,
                environment=scenario.environment,
                sensor=scenario.sensor,
                random_seed=scenario.random_seed,
            )
            groups.setdefault(key, []).append((index, slot, scenario, run))
    for (duration, period), members in groups.items():
        steps = round(duration / period)
        size = max(1, BATCH_MEMORY_BYTES // (8 * len(_SIGNALS) * (steps + 1)))
        for start in range(0, len(members), size):
            part = members[start : start + size]
            batch = simulate_batch([m[3] for m in part], duration=duration, period=period)
            wall = batch.wall_time / len(part)
            for i, (index, slot, scenario, _) in enumerate(part):
                columns = batch.run_columns(i)
                per_task[index][slot] = _result(tasks[index], scenario, slot, columns, wall)
            del batch
    return [result for results in per_task for result in results]


def controller_run(
    scenario: Scenario, slot: int, columns: dict[str, np.ndarray], wall: float = 0.0
) -> ControllerRun:
    """The :class:`~avic_drake.simulation.ControllerRun` of controller ``slot`` of a
    reduced-plant scenario from its batch log columns (``BatchResult.run_columns``), with
    the segments the diagram run gives it, so that :func:`~avic_drake.summary.summarize_run`
    judges a batched run as it judges a diagram run."""
    from avic_drake.simulation import ControllerRun, ElementRun

    duration = scenario.duration
    segments = segments_metrics(
        columns["time"],
        columns["measured_force"],
        columns["desired_force"],
        scenario.environment.segment_times(duration),
        duration,
    )
    return ControllerRun(
        name=scenario.controllers[slot].name,
        columns=columns,
        elements=[ElementRun("element", "", segments)],
        wall_time=wall,
        real_time_factor=duration / wall if wall > 0 else math.inf,
    )


def _result(
    task: RunTask, scenario: Scenario, slot: int, columns: dict[str, np.ndarray], wall: float
) -> RunResult:
    """The RunResult simulate_tasks gives for this run (module docstring)."""
    controller = scenario.controllers[slot]
    environment = scenario.environment
    parameters = dict(task.parameters)
    t = columns["time"]
    envelope = log_envelope(_SIGNALS, environment.force_scale())
    violation = first_violation_in_log(t, np.stack([columns[n] for n in _SIGNALS]), envelope)
    if violation is not None:
        error = DivergenceError(
            controller.name, violation.time, violation.signal, violation.value, violation.limit
        )
        return diverged_result(task, scenario, controller.name, parameters, error)
    run = controller_run(scenario, slot, columns, wall)
    return RunResult(
        label=task.label,
        controller=controller.name,
        parameters=parameters,
        seed=scenario.random_seed,
        segments=run.elements[0].segments,
        summary=summarize_run(run, force_scale=environment.force_scale()),
        wall_time=wall,
        digest=run_digest(columns),
        columns=columns if task.keep_columns else None,
    )


#: Executor.map asks a run function for its chunk size through this attribute.
simulate_tasks_batched.chunk_size = batched_chunk_size  # type: ignore[attr-defined]
