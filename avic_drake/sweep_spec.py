"""``avic-drake sweep SPEC.yaml``: grid or random variants of any scenario, as a YAML spec.

A spec names a base scenario (a built-in name or a file, relative to the spec) and the
parameters to vary, each by its ``--set`` path (``sensor.noise_std``,
``environment.stiffness``, ``controllers[*].switch.threshold`` for every controller,
``controllers[1].pi.kp``, a cell's ``environment.milling...``). Example::

    scenario: paper_6_2
    mode: grid                    # or random: `samples` draws, seeded by `seed`
    duration: 1.0                 # 0 keeps the scenario's
    set: ["sensor.delay=0.002"]   # fixed overrides of every run
    parameters:
      - path: environment.stiffness
        values: [500, 2000, 1.0e+4]
        template: "{times: [0.0], values: [{}]}"   # the value text; {} is the value
      - path: controllers[*].switch.threshold
        range: [0.25, 2.0]
        count: 4
        log: true

Grid: the Cartesian product of every parameter's values (``values``, ``choices``, or
``count`` points over ``range``). Random: ``samples`` draws, each parameter independently,
uniform over ``range`` (log-uniform with ``log``) or a uniform pick of its values, from a
``numpy`` generator seeded by ``seed``. Every variant runs ``repeats`` times with noise
seeds ``seed``, ``seed + 1``, ... (the same seeds for every variant: common random numbers).
A cell scenario's Meshcat recording is switched off (a sweep keeps no replay). Runs fan out
through :mod:`avic_drake.executor`; each (variant, repeat, controller) is one
row of ``sweep.csv``: the parameters, the sweep cost J (:mod:`avic_drake.sweep`) and the
metrics of :mod:`avic_drake.summary`.

Before anything runs, :func:`load_sweep_spec` bounds the sweep (:mod:`avic_drake.bounds`:
runs from the spec's sizes, then control steps) and builds and validates every variant's
scenario (all but the sampled-loop check, whose refusal is a run's result); a value that
does not fit is a SweepSpecError naming the variant, the path and the value. A path is
varied once, and not also fixed by ``set``; a key the mode ignores (``samples`` in grid
mode, a parameter's ``count`` in random mode) is refused; seeds ``seed`` ..
``seed + repeats - 1`` are Drake seeds (uint32). A sweep whose runs are estimated to take
longer than ``bounds.LONG_RUN_NOTE_SECONDS`` prints a one-line note on stderr
(:func:`sweep_cost_note`) when every check has passed, just before its runs start.
"""

import csv
import dataclasses
import itertools
import math
import pathlib
import re
import sys
from collections.abc import Callable, Mapping

import numpy as np

from avic_drake.bounds import (
    LONG_RUN_NOTE_SECONDS,
    SECONDS_PER_STEP,
    check_total_runs,
    check_total_steps,
    control_steps,
    duration_text,
)
from avic_drake.errors import ConfigError
from avic_drake.executor import Executor, SerialExecutor
from avic_drake.run_folder import FolderKind
from avic_drake.scenario import Scenario, ScenarioError, apply_overrides, load_scenario
from avic_drake.sweep import CostWeights, run_cost
from avic_drake.tasks import RunResult, RunTask, expand_wildcards, task_scenario
from avic_drake.validation import check_seed
from avic_drake.yaml_strict import Tagged, load_file, load_typed_file

__all__ = [
    "SweepParameter",
    "SweepSpec",
    "SweepSpecError",
    "Variant",
    "estimate_sweep_seconds",
    "format_sweep_table",
    "load_sweep_spec",
    "run_sweep_spec",
    "spec_tasks",
    "spec_variants",
    "sweep_cost_note",
    "write_sweep_csv",
]

MODES = ("grid", "random")

#: Wall time of each sweep task beyond its control steps [s]: the scenario validation of
#: the task's run (the sampled-loop check of apply_overrides, about 25 ms a task, README
#: "Sweeps and the comparison"; 18 ms measured on 500 tasks of 0.01 s). A sweep of many
#: short runs is dominated by it, not by its steps. (The load's check of every variant,
#: about 4 ms a variant, bounds.py, is done before the note: at most 1e5 x 4 ms = 400 s,
#: under LONG_RUN_NOTE_SECONDS.)
SECONDS_PER_TASK = 25e-3

#: The output folder of ``avic-drake sweep``: only these files (run_folder.FolderKind).
SWEEP_FOLDER = FolderKind(
    "sweep", "sweep.csv", ("sweep.csv", "sweep.png"), header=("seed", "controller", "cost")
)


class SweepSpecError(ScenarioError):
    """A sweep spec cannot be loaded or breaks a rule; the message names the key."""


@dataclasses.dataclass(kw_only=True)
class SweepParameter:
    """One varied scenario field."""

    # Its `--set` path, e.g. sensor.noise_std; `controllers[*].` means every controller.
    path: str = ""
    # Candidate numbers (grid: each; random: a uniform pick).
    values: list[float] = dataclasses.field(default_factory=list)
    # Candidate values as YAML text, for what is not a number (`true`, a mapping).
    choices: list[str] = dataclasses.field(default_factory=list)
    # [low, high]: grid: `count` points; random: uniform draws (log-uniform with `log`).
    range: list[float] = dataclasses.field(default_factory=list)
    # Grid points over `range`; >= 1.
    count: int = 5
    # Spacing (grid) or draws (random) uniform in log(value); needs low > 0.
    log: bool = False
    # The text the value becomes in `path=TEXT`; `{}` is replaced by the value.
    template: str = "{}"

    def validate(self, where: str) -> None:
        if not self.path:
            raise SweepSpecError(f"{where}.path: a --set path is needed")
        given = [name for name in ("values", "choices", "range") if getattr(self, name)]
        if len(given) != 1:
            raise SweepSpecError(
                f"{where}: give exactly one of values, choices, range (got {given or 'none'})"
            )
        if self.range:
            if len(self.range) != 2 or not all(math.isfinite(v) for v in self.range):
                raise SweepSpecError(f"{where}.range: expected [low, high], got {self.range}")
            low, high = self.range
            if not low <= high:
                raise SweepSpecError(f"{where}.range: low must be <= high, got {self.range}")
            if self.log and not low > 0:
                raise SweepSpecError(f"{where}.range: log spacing needs low > 0, got {low}")
            if self.count < 1:
                raise SweepSpecError(f"{where}.count must be >= 1, got {self.count}")
        elif self.log or self.count != SweepParameter.count:
            # count and log shape a range only: with values or choices they would be ignored.
            key = "log" if self.log else "count"
            raise SweepSpecError(
                f"{where}.{key} applies to a range only, not to {given[0]} (it would be ignored)"
            )
        if "{}" not in self.template:
            raise SweepSpecError(f"{where}.template must contain {{}}, got {self.template!r}")

    def size(self) -> int:
        """The number of grid values (without building them: ``count`` may be huge)."""
        return len(self.values or self.choices) or self.count

    def grid_values(self) -> list:
        if self.values:
            return list(self.values)
        if self.choices:
            return list(self.choices)
        low, high = self.range
        if self.count == 1:
            return [low]
        space = np.geomspace if self.log else np.linspace
        return [float(v) for v in space(low, high, self.count)]

    def draw(self, rng: np.random.Generator):
        if not self.range:
            options = self.grid_values()
            return options[int(rng.integers(len(options)))]
        low, high = self.range
        if self.log:
            return float(math.exp(rng.uniform(math.log(low), math.log(high))))
        return float(rng.uniform(low, high))

    def assignment(self, value) -> str:
        text = value if isinstance(value, str) else _yaml_float(float(value))
        return f"{self.path}={self.template.replace('{}', text)}"


def _yaml_float(value: float) -> str:
    """``value`` as YAML reads it back: ``.nan``, ``.inf`` and ``-.inf`` for the non-finite,
    an integer for an integral value."""
    if math.isnan(value):
        return ".nan"
    if math.isinf(value):
        return ".inf" if value > 0 else "-.inf"
    if value == int(value) and abs(value) < 2**53:
        # An integral value as a YAML int: a float field takes it, and an integer field
        # (random_seed, switch.min_dwell) can be swept with `values` too ("1.0" was refused).
        return str(int(value))
    return repr(value)


def check_parameters(
    parameters: list[SweepParameter], where: str, *, error: type[ConfigError]
) -> None:
    """Each parameter valid (:meth:`SweepParameter.validate`) and each path varied once;
    ``where`` is the list's key (``parameters``, ``tuning[0].parameters``)."""
    paths: list[str] = []
    for i, parameter in enumerate(parameters):
        try:
            parameter.validate(f"{where}[{i}]")
        except SweepSpecError as e:
            raise error(str(e)) from None
        if parameter.path in paths:
            raise error(
                f"{where}[{i}].path: {parameter.path!r} is listed twice (first as "
                f"{where}[{paths.index(parameter.path)}]); vary each path once"
            )
        for j, earlier in enumerate(paths):
            if _paths_overlap(earlier, parameter.path):
                raise error(
                    f"{where}[{i}].path: {parameter.path!r} varies what {where}[{j}] "
                    f"({earlier!r}) varies too, so one would silently win; vary it once"
                )
        paths.append(parameter.path)


_CONTROLLER_PATH = re.compile(r"^controllers\[(\*|\d+)\]\.(.+)$")


def _paths_overlap(a: str, b: str) -> bool:
    """Whether two ``--set`` paths can set the same field: the same field (or one inside
    the other) of the same controller, ``controllers[*]`` meaning every one."""
    ma, mb = _CONTROLLER_PATH.match(a), _CONTROLLER_PATH.match(b)
    if ma and mb:
        if "*" not in (ma[1], mb[1]) and ma[1] != mb[1]:
            return False
        a, b = ma[2], mb[2]
    elif ma or mb:
        return False
    return a == b or a.startswith(b + ".") or b.startswith(a + ".")


@dataclasses.dataclass(kw_only=True)
class SweepSpec:
    """The schema of a sweep spec file."""

    # One line on what the sweep shows.
    description: str = ""
    # The base scenario: a built-in name or a YAML file (relative to the spec file).
    scenario: str = ""
    # Names of the scenario's controllers to run; empty = all.
    controllers: list[str] = dataclasses.field(default_factory=list)
    # "grid" (Cartesian product) or "random" (`samples` seeded draws).
    mode: str = "grid"
    # Random draws (mode: random); >= 1.
    samples: int = 20
    # Seed of the random draws, and the first noise seed.
    seed: int = 0
    # Runs per variant, with noise seeds seed, seed + 1, ...; >= 1.
    repeats: int = 1
    # Simulated time of every run [s]; 0 keeps the scenario's.
    duration: float = 0.0
    # Fixed `--set` assignments applied to every run, before the varied ones.
    set: list[str] = dataclasses.field(default_factory=list)
    # The varied fields.
    parameters: list[SweepParameter] = dataclasses.field(default_factory=list)
    # Weights of the sweep cost J (CostWeights: overshoot, steady_state_error, not_settled).
    weights: dict[str, float] = dataclasses.field(default_factory=dict)

    def validate(self, document: Mapping | None = None) -> None:
        """Every rule of the module docstring. ``document``: the spec as parsed (a mapping),
        to tell a key written from a default (a key the mode ignores is refused even when
        written with its default value); without it, a value other than the default."""
        if not self.scenario:
            raise SweepSpecError("scenario: a built-in name or a scenario file is needed")
        if self.mode not in MODES:
            raise SweepSpecError(f"mode must be one of {MODES}, got {self.mode!r}")
        self._check_mode_keys(document)
        for name in ("samples", "repeats"):
            if getattr(self, name) < 1:
                raise SweepSpecError(f"{name} must be >= 1, got {getattr(self, name)}")
        check_seed(self.seed, "seed", error=SweepSpecError)
        check_seed(
            self.seed + self.repeats - 1,
            "seed + repeats - 1 (the noise seed of the last repeat)",
            error=SweepSpecError,
        )
        if not (math.isfinite(self.duration) and self.duration >= 0):
            raise SweepSpecError(
                f"duration must be >= 0 [s] (0 = the scenario's), got {self.duration}"
            )
        if not self.parameters:
            raise SweepSpecError("parameters: at least one varied field is needed")
        check_parameters(self.parameters, "parameters", error=SweepSpecError)
        self._check_owned_fields()
        self._check_set_and_varied()
        self.cost_weights()

    def _check_mode_keys(self, document: Mapping | None) -> None:
        """``samples`` shapes random mode only and a parameter's ``count`` grid mode only
        (random mode draws uniformly over a ``range``): either, given in the other mode,
        would be silently ignored (``samples: 50`` in grid mode ran the grid's variants)."""
        if document is None:
            given = {"samples"} if self.samples != SweepSpec.samples else set()
            counts = [p.count != SweepParameter.count for p in self.parameters]
        else:
            given = set(document)
            raw = document.get("parameters")
            raw = raw if isinstance(raw, list) else []
            items = [item.value if isinstance(item, Tagged) else item for item in raw]
            counts = [isinstance(item, Mapping) and "count" in item for item in items]
        if self.mode == "grid" and "samples" in given:
            raise SweepSpecError(
                f"samples: {self.samples} applies to mode: random only, not to mode: grid, "
                "which runs every grid point (it would be ignored; add mode: random to draw "
                "samples)"
            )
        if self.mode == "random":
            for i, written in enumerate(counts):
                if written:
                    raise SweepSpecError(
                        f"parameters[{i}].count: {self.parameters[i].count} applies to mode: "
                        "grid only, not to mode: random, which draws samples uniformly over "
                        "the range (it would be ignored; set samples instead)"
                    )

    def _check_set_and_varied(self) -> None:
        """A path fixed by ``set`` and also varied (or one inside the other, as
        check_parameters compares two varied paths): the varied assignment is applied
        after the fixed one, so the fixed value would silently never run."""
        for i, assignment in enumerate(self.set):
            fixed = assignment.partition("=")[0].strip()
            for j, parameter in enumerate(self.parameters):
                if _paths_overlap(fixed, parameter.path):
                    raise SweepSpecError(
                        f"set[{i}]: {fixed!r} is fixed by set and varied by parameters[{j}] "
                        f"({parameter.path!r}) too, so the varied value would silently win; "
                        "set it or vary it, not both"
                    )

    def _check_owned_fields(self) -> None:
        """The spec's own ``seed`` / ``repeats`` set every run's ``random_seed``, and its
        ``duration`` (when > 0) every run's ``duration``, after the assignments: a parameter
        or ``set`` entry on those paths would be overwritten, and its rows mislabelled."""
        owned = {"random_seed": "seed and repeats"}
        if self.duration > 0:
            owned["duration"] = f"duration ({self.duration:g} s)"
        entries = [(f"parameters[{i}].path", p.path) for i, p in enumerate(self.parameters)]
        entries += [(f"set[{i}]", a.partition("=")[0]) for i, a in enumerate(self.set)]
        for where, path in entries:
            field = path.strip()
            if field in owned:
                hint = " (or set duration: 0 to vary it)" if field == "duration" else ""
                raise SweepSpecError(
                    f"{where}: {field} is set for every run by the spec's own "
                    f"{owned[field]}, which would overwrite it{hint}"
                )

    def cost_weights(self) -> CostWeights:
        return CostWeights.from_mapping(self.weights, error=SweepSpecError)

    def variant_count(self) -> tuple[int, str]:
        """(the number of variants, how it comes about), from the sizes alone."""
        if self.mode == "random":
            return self.samples, f"samples = {self.samples}"
        sizes = []
        for i, p in enumerate(self.parameters):
            if p.range:
                sizes.append(f"parameters[{i}].count = {p.count}")
            else:
                sizes.append(
                    f"{p.size()} {'choices' if p.choices else 'values'} of parameters[{i}]"
                )
        return math.prod(p.size() for p in self.parameters), " x ".join(sizes)


def load_sweep_spec(path: str | pathlib.Path) -> tuple[SweepSpec, Scenario]:
    """Loads and checks a spec and its base scenario (with the fixed overrides applied).

    SweepSpecError naming the key on an unknown key, a wrong type or a broken rule; every
    variant's scenario is built and validated here too (:func:`check_variants`), before
    anything is simulated.
    """
    path = pathlib.Path(path)
    spec = load_typed_file(SweepSpec, path, error=SweepSpecError)
    _, document = load_file(path, error=SweepSpecError)  # which keys are written
    try:
        spec.validate(document)
        scenario_path = pathlib.Path(spec.scenario)
        if scenario_path.suffix in (".yaml", ".yml") and not scenario_path.is_absolute():
            candidate = path.parent / scenario_path
            spec.scenario = str(candidate if candidate.exists() else scenario_path)
        _, scenario = load_scenario(spec.scenario)
        names = [c.name for c in scenario.controllers]
        for name in spec.controllers:
            if name not in names:
                raise SweepSpecError(f"controllers: {name!r} is not one of the scenario's {names}")
        if spec.controllers:
            keep = [c for c in scenario.controllers if c.name in spec.controllers]
            scenario = dataclasses.replace(scenario, controllers=keep)
        fixed = list(spec.set)
        if scenario.environment.has_geometry:
            # A sweep keeps no Meshcat replay: do not record one per run (a user's `set`
            # may still turn it back on).
            fixed.insert(0, "environment.visualization.record=false")
        scenario = apply_overrides(scenario, sets=_expand(fixed, scenario))
        check_variants(spec, scenario)
    except ConfigError as e:  # the spec's, the scenario's and the bounds' errors
        raise SweepSpecError(f"{path}: {e}") from None
    return spec, scenario


def _expand(assignments, scenario: Scenario) -> list[str]:
    return [s for a in assignments for s in expand_wildcards(a, scenario)]


@dataclasses.dataclass(frozen=True)
class Variant:
    """One point of the sweep: the values of the varied parameters, by path."""

    index: int
    values: tuple[tuple[str, object], ...]


def spec_variants(spec: SweepSpec) -> list[Variant]:
    """Grid: the Cartesian product; random: `samples` seeded draws (module docstring)."""
    paths = [p.path for p in spec.parameters]
    if spec.mode == "grid":
        points = itertools.product(*(p.grid_values() for p in spec.parameters))
    else:
        rng = np.random.default_rng(spec.seed)
        points = [[p.draw(rng) for p in spec.parameters] for _ in range(spec.samples)]
    return [Variant(i, tuple(zip(paths, point, strict=True))) for i, point in enumerate(points)]


def _variant_task(spec: SweepSpec, scenario: Scenario, variant: Variant, repeat: int) -> RunTask:
    by_path = {p.path: p for p in spec.parameters}
    return RunTask(
        scenario=scenario,
        overrides=tuple(by_path[path].assignment(value) for path, value in variant.values),
        seed=spec.seed + repeat,
        duration=spec.duration or None,
        label=f"variant {variant.index}",
        parameters=(("variant", variant.index), *variant.values),
    )


def spec_tasks(spec: SweepSpec, scenario: Scenario) -> list[RunTask]:
    """One task per (variant, repeat); each runs every controller of ``scenario``."""
    return [
        _variant_task(spec, scenario, variant, repeat)
        for variant in spec_variants(spec)
        for repeat in range(spec.repeats)
    ]


def _plant(scenario: Scenario) -> str:
    return "cell" if scenario.environment.has_geometry else "reduced"


def estimate_sweep_seconds(spec: SweepSpec, scenario: Scenario) -> float:
    """The estimated wall time of the sweep's runs on one core [s], from its sizes and the
    base scenario: tasks (variants x repeats) x SECONDS_PER_TASK + runs (tasks x
    controllers) x control steps per run (the spec's duration, else the scenario's, at its
    control period) x bounds.SECONDS_PER_STEP. A parameter that varies the duration or the
    period is not looked at: it is an estimate, to warn before a long sweep starts."""
    variants, _ = spec.variant_count()
    tasks = variants * spec.repeats
    duration = spec.duration or scenario.duration
    steps = control_steps(duration, scenario.environment.control_period)
    runs = tasks * len(scenario.controllers)
    return tasks * SECONDS_PER_TASK + runs * steps * SECONDS_PER_STEP[_plant(scenario)]


def sweep_cost_note(spec: SweepSpec, scenario: Scenario) -> str | None:
    """A line on a sweep whose estimated wall time (:func:`estimate_sweep_seconds`) exceeds
    bounds.LONG_RUN_NOTE_SECONDS, else None (``bounds.long_run_note`` for a sweep)."""
    seconds = estimate_sweep_seconds(spec, scenario)
    if not seconds > LONG_RUN_NOTE_SECONDS:
        return None
    variants, _ = spec.variant_count()
    controllers = len(scenario.controllers)
    runs = variants * spec.repeats * controllers
    duration = spec.duration or scenario.duration
    return (
        f"a long sweep: {variants} variant(s) x {spec.repeats} repeat(s) x {controllers} "
        f"controller(s) = {runs} runs of {duration:g} s, about {duration_text(seconds)} on "
        f"one core (estimated; more than {duration_text(LONG_RUN_NOTE_SECONDS)}); Ctrl-C "
        "stops it, writing nothing"
    )


def check_variants(spec: SweepSpec, scenario: Scenario) -> float:
    """Bounds the sweep and validates every variant before anything runs; returns its
    control steps in all. The run count (variants x repeats x controllers) is checked from
    the sizes first (bounds.check_total_runs); then each variant's first task is built as a
    worker builds it (``task_scenario``, without the sampled-loop check: its refusal is the
    run's result), which refuses a value that does not fit, naming the variant, path and
    value; then the steps of every run together (bounds.check_total_steps)."""
    variants, sizes = spec.variant_count()
    controllers = len(scenario.controllers)
    runs = variants * spec.repeats * controllers
    check_total_runs(
        runs, f"{sizes} x repeats = {spec.repeats} x {controllers} controller(s)", what="sweep"
    )
    steps = 0.0
    for variant in spec_variants(spec):
        task = _variant_task(spec, scenario, variant, 0)
        try:
            built = task_scenario(task, check_stability=False)
        except ScenarioError as e:
            values = ", ".join(task.overrides)
            raise SweepSpecError(f"variant {variant.index} ({values}): {e}") from None
        per_run = control_steps(built.duration, built.environment.control_period)
        steps += per_run * spec.repeats * len(built.controllers)
    return check_total_steps(steps, runs, plant=_plant(scenario), what="sweep")


#: Metric columns of sweep.csv after the parameters and the controller.
METRIC_COLUMNS = (
    "cost",
    "iae",
    "settling_time",
    "overshoot",
    "steady_state_error",
    "mode_switches",
    "stable",
    "peak_force",
    "wall_time",
    "error",
)


def result_row(result: RunResult, weights: CostWeights) -> dict:
    """A sweep.csv row: variant, seed, parameters, controller, cost and the metrics."""
    row = {**result.parameters, "seed": result.seed, "controller": result.controller}
    row["cost"] = run_cost(result, weights)
    summary = result.summary.as_dict() if result.summary is not None else {}
    for name in METRIC_COLUMNS[1:-2]:
        row[name] = summary.get(name, math.nan if name != "stable" else False)
    row["wall_time"] = result.wall_time
    row["error"] = result.error or summary.get("instability", "")
    return row


def _print_note(text: str) -> None:
    print(f"avic-drake: note: {text}", file=sys.stderr, flush=True)


def run_sweep_spec(
    spec: SweepSpec,
    scenario: Scenario,
    *,
    executor: Executor | None = None,
    progress: bool = False,
    note: Callable[[str], None] | None = _print_note,
) -> list[dict]:
    """Every task of the spec through ``executor`` (default serial); one row per result.

    ``note`` gets :func:`sweep_cost_note` of a long sweep before the first run (default: an
    ``avic-drake: note:`` line on stderr, as ``run`` notes a long run; None: no note). It
    comes here, after the load's checks and the CLI's output-folder and fan-out checks, so
    that a refused sweep is still one error line."""
    long_sweep = sweep_cost_note(spec, scenario) if note is not None else None
    if long_sweep:
        note(long_sweep)
    executor = executor or SerialExecutor()
    results = executor.map(spec_tasks(spec, scenario), progress=progress, description="sweep")
    weights = spec.cost_weights()
    return [result_row(r, weights) for r in results]


def write_sweep_csv(rows: list[dict], path: pathlib.Path) -> pathlib.Path:
    """Writes the rows (union of their keys, first-seen order) as CSV."""
    path.parent.mkdir(parents=True, exist_ok=True)
    columns: list[str] = []
    for row in rows:
        columns += [key for key in row if key not in columns]
    with path.open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)
    return path


def format_sweep_table(rows: list[dict], parameters: list[str], *, limit: int = 20) -> str:
    """A plain-text table of the rows, the cheapest first (at most ``limit`` rows)."""
    ordered = sorted(rows, key=lambda r: (r["cost"], r["controller"]))[:limit]
    header = ["variant", *parameters, "seed", "controller", "cost", "iae", "settling", "stable"]
    lines = [header]
    for row in ordered:
        lines.append(
            [
                str(row["variant"]),
                *(_fmt(row.get(p)) for p in parameters),
                str(row["seed"]),
                row["controller"],
                _fmt(row["cost"]),
                _fmt(row["iae"]),
                _fmt(row["settling_time"]),
                "yes" if row["stable"] else "NO",
            ]
        )
    widths = [max(len(line[i]) for line in lines) for i in range(len(header))]
    text = [
        "  ".join(cell.ljust(w) for cell, w in zip(line, widths, strict=True)) for line in lines
    ]
    more = len(rows) - len(ordered)
    if more > 0:
        text.append(f"... {more} more rows in sweep.csv")
    return "\n".join(text)


def _fmt(value) -> str:
    if isinstance(value, float):
        return "inf" if math.isinf(value) else f"{value:.4g}"
    return str(value)
