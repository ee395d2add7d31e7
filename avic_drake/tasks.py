"""A run as a unit of work: what to run (:class:`RunTask`), what came of it
(:class:`RunResult`), and the Drake run function (:func:`simulate_tasks`).

A task is a scenario, the ``--set`` overrides to apply to it, the controller to run and
the noise seed, all picklable, so that any executor (:mod:`avic_drake.executor`) can ship
it to a worker. :func:`simulate_tasks` runs a chunk of tasks on the Drake diagram through
the one run loop, :func:`~avic_drake.simulation.simulate_controller`; the batched run
function (:mod:`avic_drake.batched_runs`) builds the same results from the batch engine.
A run that leaves the watchdog's envelope is a result, not an exception: ``diverged``
holds the DivergenceError's message and its summary says not stable
(:func:`diverged_result`). ``RunResult.digest`` hashes the logged forces, so results can
be compared bit for bit across executors.
"""

import dataclasses
import hashlib
import math
from collections.abc import Callable

import numpy as np

from avic_drake.errors import DivergenceError
from avic_drake.metrics import SegmentMetrics
from avic_drake.scenario import Scenario
from avic_drake.summary import RunSummary, summarize_run

__all__ = [
    "RunFunction",
    "RunResult",
    "RunTask",
    "diverged_result",
    "expand_wildcards",
    "run_digest",
    "simulate_tasks",
    "task_scenario",
]


@dataclasses.dataclass(frozen=True, kw_only=True)
class RunTask:
    """One run: ``scenario`` with ``overrides`` applied, its controller ``controller``."""

    # The loaded base scenario (its controllers included); sent to the worker as is.
    scenario: Scenario
    # `--set` assignments applied in the worker (`controllers[*].x` means every controller).
    overrides: tuple[str, ...] = ()
    # Name of the controller of the (overridden) scenario to run; "" = every controller.
    controller: str = ""
    # Noise seed (Scenario.random_seed); None keeps the scenario's.
    seed: int | None = None
    # Simulated time [s]; None keeps the scenario's duration.
    duration: float | None = None
    # Free label carried into the result (e.g. the matrix scenario's name).
    label: str = ""
    # Parameters carried into the result (e.g. a sweep variant's values), as (name, value).
    parameters: tuple[tuple[str, object], ...] = ()
    # Also return the logged columns (large for long runs).
    keep_columns: bool = False


@dataclasses.dataclass(kw_only=True)
class RunResult:
    """What a run function returns for one (task, controller); picklable and small."""

    label: str
    controller: str
    parameters: dict
    seed: int
    # Segments on the measured force, as simulate_controller reports them (sweep cost J).
    segments: list[SegmentMetrics]
    # The per-run metrics on the true contact force (summary.py).
    summary: RunSummary | None
    # Wall time of the simulation [s] (not part of the digest: it varies).
    wall_time: float
    # SHA-256 of the logged measured and contact force arrays (bit-identity checks).
    digest: str = ""
    # A configuration error (e.g. a gain refused at build) instead of a run; None if it ran.
    error: str | None = None
    # The run left the watchdog's envelope: the DivergenceError's message; None if it did not.
    diverged: str | None = None
    columns: dict[str, np.ndarray] | None = None


#: A run function: a chunk of tasks -> one result per (task, controller), in task order.
RunFunction = Callable[[list[RunTask]], list[RunResult]]


def expand_wildcards(assignment: str, scenario: Scenario) -> list[str]:
    """``controllers[*].switch.threshold=0.5`` -> one assignment per controller that has
    that field (``controllers[1].switch.threshold=0.5`` for AVIC, not for IC); every
    controller if none has it (so that the error names the field)."""
    prefix = "controllers[*]."
    if not assignment.startswith(prefix):
        return [assignment]
    path = assignment[len(prefix) :].partition("=")[0].strip()
    indices = [i for i, c in enumerate(scenario.controllers) if _has_path(c, path)]
    indices = indices or list(range(len(scenario.controllers)))
    return [assignment.replace("controllers[*]", f"controllers[{i}]", 1) for i in indices]


def _has_path(config: object, path: str) -> bool:
    node = config
    for key in path.split("."):
        if not dataclasses.is_dataclass(node) or key not in {
            f.name for f in dataclasses.fields(node)
        }:
            return False
        node = getattr(node, key)
    return True


def task_scenario(task: RunTask, *, check_stability: bool = True) -> Scenario:
    """The task's scenario with its overrides, seed and duration applied (validated; with
    ``check_stability=False`` without the sampled-loop check, as sweep and compare check
    every task before anything runs: a failing stability check is a run's result)."""
    from avic_drake.scenario import apply_overrides

    scenario = task.scenario
    if task.controller:
        names = [c.name for c in scenario.controllers]
        if task.controller not in names:
            raise KeyError(f"controller {task.controller!r} is not one of {names}")
        keep = [c for c in scenario.controllers if c.name == task.controller]
        scenario = dataclasses.replace(scenario, controllers=keep)
    sets = [s for a in task.overrides for s in expand_wildcards(a, scenario)]
    if task.seed is not None:
        sets.append(f"random_seed={int(task.seed)}")
    if task.duration is not None:
        sets.append(f"duration={float(task.duration)!r}")
    return apply_overrides(scenario, sets=sets, check_stability=check_stability)


def run_digest(columns: dict[str, np.ndarray]) -> str:
    """SHA-256 of a log's time, measured and contact force and mode columns (RunResult.digest)."""
    hasher = hashlib.sha256()
    for name in ("time", "measured_force", "contact_force", "mode"):
        if name in columns:
            hasher.update(np.ascontiguousarray(columns[name], dtype=float).tobytes())
    return hasher.hexdigest()


def simulate_tasks(tasks: list[RunTask]) -> list[RunResult]:
    """The default run function: each task's controllers as Drake diagrams, one by one.

    A configuration error of a task (an override that does not fit, a gain its controller's
    builder refuses) becomes a result with ``error`` set, and a run the watchdog stops one
    with ``diverged`` set (:func:`diverged_result`), so one bad variant does not end a sweep.
    """
    from avic_drake.simulation import simulate_controller

    results = []
    for task in tasks:
        parameters = dict(task.parameters)
        try:
            scenario = task_scenario(task)
        except (ValueError, KeyError) as e:  # every configuration error is a ValueError
            name = task.controller or "*"
            seed = task.seed if task.seed is not None else task.scenario.random_seed
            results.append(_failed(task, name, parameters, seed, e))
            continue
        for controller in scenario.controllers:
            try:
                run = simulate_controller(scenario, controller)
            except ValueError as e:  # e.g. a gain the controller's builder refuses
                results.append(_failed(task, controller.name, parameters, scenario.random_seed, e))
                continue
            except DivergenceError as e:
                results.append(diverged_result(task, scenario, controller.name, parameters, e))
                continue
            summary = summarize_run(run, force_scale=scenario.environment.force_scale())
            results.append(
                RunResult(
                    label=task.label,
                    controller=controller.name,
                    parameters=parameters,
                    seed=scenario.random_seed,
                    segments=run.segments,
                    summary=summary,
                    wall_time=run.wall_time,
                    digest=run_digest(run.columns),
                    columns=run.columns if task.keep_columns else None,
                )
            )
    return results


def _failed(task: RunTask, name: str, parameters: dict, seed: int, error: Exception) -> RunResult:
    return RunResult(
        label=task.label,
        controller=name,
        parameters=parameters,
        seed=int(seed),
        segments=[],
        summary=None,
        wall_time=0.0,
        # str(KeyError("x")) is "'x'": the message is its argument (other messages whole).
        error=str(error.args[0]) if isinstance(error, KeyError) and error.args else str(error),
    )


def diverged_result(
    task: RunTask, scenario: Scenario, name: str, parameters: dict, error: DivergenceError
) -> RunResult:
    """The result of a run the watchdog stopped (or whose log left the envelope): no log,
    ``diverged`` = the error's message, a summary with every metric ``inf`` and
    ``stable`` False (``instability`` = "diverged: ..."). The Drake diagram and the batch
    engine both report a divergence through this, from the first violating sample."""
    desired = getattr(scenario.environment, "desired_force", None)
    message = str(error)
    summary = RunSummary(
        iae=math.inf,
        settling_time=math.inf,
        overshoot=math.inf,
        steady_state_error=math.inf,
        mode_switches=0,
        stable=False,
        instability=f"diverged: {message}",
        peak_force=math.inf,
        desired_force=float(max(desired.values)) if desired is not None else math.nan,
    )
    return RunResult(
        label=task.label,
        controller=name,
        parameters=parameters,
        seed=int(scenario.random_seed),
        segments=[],
        summary=summary,
        wall_time=0.0,
        diverged=message,
    )
