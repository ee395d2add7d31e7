"""Parameter sweeps of the AVIC controller on the reduced plant, scored by a stated cost.

The paper picks the threshold ε of Eq. 21 "via many trials" (Sect. 4.2, 6.4: start at
2 N, lower it until the tracking is satisfactory, 0.8 N) and leaves the fuzzy scale
factors X_e, X_ec (Eq. 13) and Y_b (Eq. 18) unstated. Here each candidate is a modified
copy of an AVIC config (``dataclasses.replace`` along a dotted path such as
``"switch.threshold"``), simulated with :func:`~avic_drake.simulation.simulate_controller`
and scored by

    J = Σ_segments [ IAE + w_os · overshoot + w_ss · steady-state error
                     + w_ns · (1 if the segment never settles into ±2 % of f_d) ]

(metrics of :mod:`avic_drake.metrics` on the true contact force, see
:mod:`avic_drake.summary`; weights in :class:`CostWeights`), summed over
every scenario given (e.g. several support-point stiffnesses, as in the Sect. 7
experiment). The smallest J wins; with ``require_stable=True`` (the tuner of ``compare``),
only among candidates that are stable (:mod:`avic_drake.summary`) on every scenario.

The runs fan out through :mod:`avic_drake.executor` (serial, worker processes or Dask):
pass ``executor=``. Any controller config works as ``base`` (AVIC's ε and scale factors,
Duan's σ, Jung's η, Seraji's forgetting and k_d).
"""

import dataclasses
import itertools
import math
from collections.abc import Mapping, Sequence

from avic_drake.control.config import AdaptiveVariableImpedance, ControllerConfig
from avic_drake.errors import ConfigError
from avic_drake.executor import Executor, SerialExecutor
from avic_drake.metrics import SegmentMetrics
from avic_drake.scenario import Scenario
from avic_drake.schedule import Schedule
from avic_drake.simulation import ControllerRun
from avic_drake.tasks import RunResult, RunTask

__all__ = [
    "PARAMETERS",
    "CostWeights",
    "SweepResult",
    "candidate_config",
    "coordinate_search",
    "replace_path",
    "run_cost",
    "segment_cost",
    "segments_cost",
    "support_point_scenarios",
    "sweep",
]

#: The swept parameters, by dotted path in AdaptiveVariableImpedance, with their symbols.
PARAMETERS: dict[str, str] = {
    "switch.threshold": "ε [N] (Eq. 21)",
    "fuzzy.error_range": "X_e [N] (Eq. 13)",
    "fuzzy.rate_range": "X_ec [N/s] (Eq. 13)",
    "fuzzy.output_range": "Y_b [N s/m] (Eq. 18)",
}


@dataclasses.dataclass(kw_only=True, frozen=True)
class CostWeights:
    """Weights of the sweep cost J (module docstring); IAE enters with weight 1."""

    # w_os [s]: 1 N of overshoot costs as much as 1 N of error held for w_os seconds.
    overshoot: float = 0.2
    # w_ss [s]: 1 N of steady-state error (mean |e_f| over a segment's last 20 %).
    steady_state_error: float = 2.0
    # w_ns [N s]: penalty per segment that is not settled within ±2 % of f_d at its end.
    not_settled: float = 1.0

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"CostWeights.{field.name} must be finite and >= 0, got {value}")

    @classmethod
    def from_mapping(
        cls, weights: Mapping[str, float], *, error: type[ConfigError] = ConfigError
    ) -> "CostWeights":
        """The weights of a spec's or matrix's ``weights:`` mapping; ``error`` naming an
        unknown key or a value the rule above refuses."""
        known = {f.name for f in dataclasses.fields(cls)}
        for key in weights:
            if key not in known:
                raise error(f"weights.{key}: unknown weight (known: {sorted(known)})")
        try:
            return cls(**weights)
        except ValueError as e:
            raise error(f"weights: {e}") from None


def segment_cost(segment: SegmentMetrics, weights: CostWeights) -> float:
    """IAE + w_os overshoot + w_ss steady-state error + w_ns [not settled] of one segment;
    nan where the segment is too short to have a steady state (a 1 ms run: not measured)."""
    steady = segment.steady_state_error
    return (
        segment.iae
        + weights.overshoot * segment.overshoot
        + weights.steady_state_error * (math.nan if steady is None else steady)
        + (0.0 if segment.settled else weights.not_settled)
    )


def _cost_key(cost: float) -> float:
    """A row's cost for choosing the cheapest: a cost not measured (nan) is never best."""
    return math.inf if math.isnan(cost) else cost


def segments_cost(segments: Sequence[SegmentMetrics], weights: CostWeights | None = None) -> float:
    """The sweep cost J of one run's segments: :func:`segment_cost` summed [N s]."""
    weights = weights or CostWeights()
    return float(sum(segment_cost(s, weights) for s in segments))


def run_cost(run: ControllerRun | RunResult, weights: CostWeights | None = None) -> float:
    """The sweep cost J of one run [N s]. A ControllerRun: on its segments (the measured
    force). An executor's RunResult: on the TRUE contact force (its summary's segments; the
    same numbers with an ideal sensor, and sensor noise is not scored as error); ``inf``
    for a result whose configuration was refused or whose run diverged."""
    if isinstance(run, RunResult):
        if run.error or run.diverged or run.summary is None:
            return math.inf
        return segments_cost(run.summary.segments, weights)
    return segments_cost(run.segments, weights)


def replace_path(config: object, path: str, value: object) -> object:
    """A copy of dataclass ``config`` with the field at dotted ``path`` set to ``value``.

    ``replace_path(avic, "switch.threshold", 2.0)`` copies ``avic`` and ``avic.switch``
    (``dataclasses.replace``); ``config`` itself is not modified. ValueError for a path
    that names no field, or a group of fields (``impedance``) rather than one of them.
    """
    head, _, rest = path.partition(".")
    if not dataclasses.is_dataclass(config) or head not in {
        f.name for f in dataclasses.fields(config)
    }:
        raise ValueError(f"{type(config).__name__} has no field {head!r} (path {path!r})")
    current = getattr(config, head)
    if rest:
        value = replace_path(current, rest, value)
    elif dataclasses.is_dataclass(current) and not dataclasses.is_dataclass(value):
        fields = ", ".join(f.name for f in dataclasses.fields(current))
        raise ValueError(
            f"{type(config).__name__}.{head} is a {type(current).__name__}, not a number: give "
            f"the path of one of its fields ({head}.{{{fields}}}) (path {path!r})"
        )
    return dataclasses.replace(config, **{head: value})


@dataclasses.dataclass
class SweepResult:
    """The table of a sweep (one dict per candidate) and its argmin."""

    # One row per candidate: the parameter values, "cost" and summary metrics.
    rows: list[dict]
    # The row with the smallest cost.
    best: dict
    # The base config with the best row's parameters applied.
    best_config: ControllerConfig
    # The swept parameter paths, in order.
    parameters: tuple[str, ...]

    def column(self, name: str) -> list:
        """The values of column ``name`` over all rows, in order."""
        return [row[name] for row in self.rows]


def _summary(runs: Sequence[RunResult], weights: CostWeights) -> dict:
    unstable = [
        run.label for run in runs if run.error or run.summary is None or not run.summary.stable
    ]
    errors = sorted({run.error or run.diverged for run in runs if run.error or run.diverged})
    stability = {"stable": not unstable, "unstable_scenarios": len(unstable)}
    if errors:
        return {"cost": math.inf, **stability, "error": errors[0]}
    segments = [s for run in runs for s in run.summary.segments]
    settling = [s.settling_time for s in segments]
    return {
        "cost": float(sum(run_cost(run, weights) for run in runs)),
        **stability,
        "iae": float(sum(s.iae for s in segments)),
        "max_overshoot": float(max(s.overshoot for s in segments)),
        "max_steady_state_error": float(max(s.steady_state_error for s in segments)),
        "all_settled": all(s.settled for s in segments),
        "max_settling_time": None if None in settling else float(max(settling)),
        "first_settling_time": settling[0],
        "first_segment_overshoot": float(segments[0].overshoot),
        "first_segment_steady_state_error": float(segments[0].steady_state_error),
    }


def sweep(
    scenarios: Scenario | Sequence[Scenario],
    base: ControllerConfig,
    grid: Mapping[str, Sequence[float]],
    *,
    weights: CostWeights | None = None,
    duration: float | None = None,
    progress: bool = True,
    description: str = "sweep",
    executor: Executor | None = None,
    labels: Sequence[str] | None = None,
    overrides: Sequence[Sequence[str]] | None = None,
    seeds: Sequence[int | None] | None = None,
    require_stable: bool = False,
) -> SweepResult:
    """Simulates ``base`` with every combination of ``grid`` on every scenario; scores by J.

    ``grid`` maps dotted parameter paths (see :data:`PARAMETERS`; any field of ``base``
    works) to candidate values; the candidates are their Cartesian product. ``duration``
    shortens every run (smoke tests). A candidate the config rejects (e.g. a PI gain
    breaking Eq. 32) raises its ``ControllerConfigError``; one only its diagram builder
    refuses (e.g. Duan's σ above b_d λ / m_d) scores J = inf and counts as unstable.
    ``executor`` fans the runs out (default: serial, in this process); ``labels`` name the
    scenarios in the results (default "0", "1", ...); ``overrides`` (``--set`` assignments,
    ``controllers[*].`` for the candidate) and ``seeds`` (noise seeds), one per scenario, are
    applied in the worker after the candidate replaces the scenario's controllers.
    ``require_stable``: the best row is the cheapest among those stable on every scenario;
    if none is, the one unstable on the fewest scenarios, then the cheapest (its row says
    ``stable: False``).
    """
    if isinstance(scenarios, Scenario):
        scenarios = [scenarios]
    if not scenarios:
        raise ValueError("sweep: at least one scenario is needed")
    if not grid or any(len(values) == 0 for values in grid.values()):
        raise ValueError(f"sweep: every parameter needs at least one value, got {dict(grid)}")
    weights = weights or CostWeights()
    paths = tuple(grid)
    candidates = list(itertools.product(*(grid[p] for p in paths)))
    labels = [str(i) for i in range(len(scenarios))] if labels is None else list(labels)
    overrides = [()] * len(scenarios) if overrides is None else [tuple(o) for o in overrides]
    seeds = [None] * len(scenarios) if seeds is None else list(seeds)
    for name, given in (("labels", labels), ("overrides", overrides), ("seeds", seeds)):
        if len(given) != len(scenarios):
            raise ValueError(f"sweep: {len(given)} {name} for {len(scenarios)} scenarios")
    tasks = []
    for index, values in enumerate(candidates):
        config = candidate_config(base, paths, values)
        for label, scenario, sets, seed in zip(labels, scenarios, overrides, seeds, strict=True):
            tasks.append(
                RunTask(
                    scenario=dataclasses.replace(scenario, controllers=[config]),
                    overrides=sets,
                    seed=seed,
                    duration=duration,
                    label=label,
                    parameters=(("candidate", index),),
                )
            )
    executor = executor or SerialExecutor()
    results = executor.map(tasks, progress=progress, description=description)
    by_candidate: list[list[RunResult]] = [[] for _ in candidates]
    for result in results:
        by_candidate[result.parameters["candidate"]].append(result)
    rows = [
        {**dict(zip(paths, values, strict=True)), **_summary(runs, weights)}
        for values, runs in zip(candidates, by_candidate, strict=True)
    ]
    if require_stable:
        best = min(rows, key=lambda row: (row["unstable_scenarios"], _cost_key(row["cost"])))
    else:
        best = min(rows, key=lambda row: _cost_key(row["cost"]))
    best_config = base
    for path in paths:
        best_config = replace_path(best_config, path, best[path])
    return SweepResult(rows=rows, best=best, best_config=best_config, parameters=paths)


def candidate_config(base: object, paths: Sequence[str], values: Sequence) -> object:
    """``base`` with each of ``paths`` set to its value in ``values`` (:func:`replace_path`),
    validated: replace_path's ValueError or the config's ControllerConfigError names what
    does not fit (one sweep candidate; ``comparison`` checks its tuning grids with it)."""
    config = base
    for path, value in zip(paths, values, strict=True):
        config = replace_path(config, path, value)
    config.validate()
    return config


def coordinate_search(
    scenarios: Scenario | Sequence[Scenario],
    base: AdaptiveVariableImpedance,
    grids: Sequence[Mapping[str, Sequence[float]]],
    *,
    rounds: int = 1,
    weights: CostWeights | None = None,
    duration: float | None = None,
    progress: bool = True,
    executor: Executor | None = None,
) -> tuple[AdaptiveVariableImpedance, list[SweepResult]]:
    """Sweeps each grid in turn, starting from the previous sweep's best config.

    E.g. ``[{"switch.threshold": ...}, {"fuzzy.error_range": ..., "fuzzy.rate_range": ...},
    {"fuzzy.output_range": ...}]``, repeated ``rounds`` times. Returns the final config
    and every sweep's result, in order.
    """
    if rounds < 1:
        raise ValueError(f"rounds must be >= 1, got {rounds}")
    config = base
    results = []
    for round_index in range(rounds):
        for grid in grids:
            result = sweep(
                scenarios,
                config,
                grid,
                weights=weights,
                duration=duration,
                progress=progress,
                description=f"round {round_index + 1}: {', '.join(grid)}",
                executor=executor,
            )
            config = result.best_config
            results.append(result)
    return config, results


def support_point_scenarios(
    base: Scenario,
    stiffnesses: Sequence[float],
    *,
    desired_force: float = 15.0,
    duration: float = 5.0,
) -> list[Scenario]:
    """One reduced scenario per support point, as in the Sect. 7 experiment.

    The experiment presses each of two support points of unknown stiffness for 5 s at
    f_d = 15 N; here each point is a copy of ``base`` with a constant k_e [N/m], the
    constant ``desired_force`` [N] and ``duration`` [s]. Extending the list of
    stiffnesses tests a choice of ε over a wider range of unknown environments.
    """
    scenarios = []
    for stiffness in stiffnesses:
        environment = dataclasses.replace(
            base.environment,
            stiffness=Schedule.constant(stiffness),
            desired_force=Schedule.constant(desired_force),
        )
        scenario = dataclasses.replace(
            base,
            description=f"support point k_e = {stiffness:g} N/m, f_d = {desired_force:g} N",
            duration=duration,
            environment=environment,
        )
        scenario.validate()
        scenarios.append(scenario)
    return scenarios
