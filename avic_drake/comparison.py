"""``avic-drake compare``: every controller over a scenario matrix, baselines tuned fairly.

A matrix (:class:`ComparisonMatrix`, YAML; the built-in one is
``avic_drake/matrices/default.yaml``) is a base scenario, the controllers to compare and a
list of scenarios, each a list of ``--set`` assignments over the base
(``controllers[*].impedance.damping=10`` sets b_d of every controller; ``controllers[*].sigma``
sets Duan's σ and is left out of the runs of the controllers without a ``sigma``; an index
path ``controllers[1].`` is refused, as each run keeps only its own controller, and so is a
``set`` of a gain that ``tuning`` tunes or ``--gains`` gives). Scenario ``i``
runs with noise seed ``seed + i``, the same for every controller (common random numbers).

Fairness. The matrix splits its scenarios into a training half (``training: even``: the
even indices 0, 2, ...; ``odd``: the odd ones) and the test half (the rest). Each entry of
``tuning`` grids one controller's own gains (Duan's σ, Jung's η, Seraji's forgetting and
k_d); :func:`~avic_drake.sweep.sweep` runs every candidate on every TRAINING scenario only
and keeps the cheapest by the sweep cost J (summed over the training half) among the
candidates stable (:mod:`avic_drake.summary`) on all of them (``require_stable``). IC and
AVIC are not tuned (IC has no gain of its own; AVIC runs its defaults). The table reports
the TEST half with the tuned gains, which are written to ``tuned_gains.yaml`` and can be
passed back (``--gains FILE``) to skip tuning.

Metrics per (scenario, controller), from :mod:`avic_drake.summary` (true contact force):
IAE summed over segments, the worst segment's settling time (inf: not settled), the
largest overshoot and steady-state error, mode switches, and ``stable``.

Before anything runs, :func:`load_matrix` refuses a cell base (the matrix runs the reduced
plant), builds and validates every (scenario, controller) task and every tuning candidate
(all but the sampled-loop check and the diagram builder's own limits, whose refusals are a
run's result: not stable), and bounds the runs and control steps of the whole comparison
(:mod:`avic_drake.bounds`).
"""

import dataclasses
import itertools
import math
import pathlib
import sys

from avic_drake.bounds import check_total_runs, check_total_steps, control_steps
from avic_drake.control.config import (
    AdaptiveVariableImpedance,
    ConstantImpedance,
    ControllerConfig,
    DuanAdaptiveImpedance,
    JungAdaptiveReference,
    SerajiIndirectAdaptive,
)
from avic_drake.errors import ConfigError
from avic_drake.executor import Executor, SerialExecutor
from avic_drake.scenario import Scenario, ScenarioError, apply_overrides, load_scenario
from avic_drake.sweep import CostWeights, SweepResult, candidate_config, replace_path, sweep
from avic_drake.sweep_spec import SweepParameter, check_parameters
from avic_drake.tasks import RunResult, RunTask, task_scenario
from avic_drake.validation import check_seed
from avic_drake.yaml_strict import (
    check_input_file,
    check_keys,
    load_typed_file,
    parse,
    read_text,
)

__all__ = [
    "COLUMNS",
    "ComparisonMatrix",
    "ComparisonResult",
    "MatrixError",
    "MatrixScenario",
    "TuningGrid",
    "builtin_matrices",
    "load_matrix",
    "run_comparison",
    "tune_controllers",
]

MATRIX_DIR = pathlib.Path(__file__).parent / "matrices"

#: The columns of comparison.csv, in order.
COLUMNS = (
    "scenario",
    "controller",
    "iae",
    "settling_time",
    "overshoot",
    "steady_state_error",
    "mode_switches",
    "stable",
)

TRAINING_HALVES = ("even", "odd")


class MatrixError(ScenarioError):
    """A comparison matrix cannot be loaded or breaks a rule; the message names the key."""


#: A scenario ``set`` path with this prefix applies to every controller of the matrix that
#: has the field (the only way a matrix scenario sets a controller's field).
WILDCARD = "controllers[*]."


def _has_field(config: object, path: str) -> bool:
    """Whether dataclass ``config`` has the field at dotted ``path`` (``impedance.damping``);
    a part with an index (``output_range[0]``) needs only its field, the set checks the index."""
    node = config
    for part in path.split("."):
        name, bracket, _ = part.partition("[")
        name = name.strip()
        if not dataclasses.is_dataclass(node) or name not in {
            f.name for f in dataclasses.fields(node)
        }:
            return False
        if bracket:
            return True
        node = getattr(node, name)
    return True


def _applies(assignment: str, config: object) -> bool:
    """Whether a scenario's ``set`` assignment is applied to the runs of controller
    ``config``: a ``controllers[*].`` one only if it has the field; any other always."""
    path = assignment.partition("=")[0].strip()
    return not path.startswith(WILDCARD) or _has_field(config, path[len(WILDCARD) :])


def _overrides(path: str, value: str, gain: str) -> bool:
    """Whether setting ``path`` (into a controller's config) to the YAML ``value`` sets the
    field at ``gain``: the same path, a path under it, or a group holding it whose mapping
    names it (``impedance={stiffness: 300}`` sets ``impedance.stiffness``; a group's set
    keeps the fields it does not name)."""
    if path == gain or path.startswith((gain + ".", gain + "[")):
        return True
    if not gain.startswith(path + "."):
        return False
    try:
        node = parse(f"v: {value.strip()}\n", "set", error=MatrixError)["v"]
    except (MatrixError, TypeError, KeyError):
        return True  # not a value the set could apply: refused either way
    for key in gain[len(path) + 1 :].split("."):
        if not isinstance(node, dict):
            return True
        if key not in node:
            return False
        node = node[key]
    return True


@dataclasses.dataclass(kw_only=True)
class MatrixScenario:
    """One scenario of the matrix: the base with some fields set."""

    # Name in the table; unique.
    name: str = ""
    # `--set` assignments over the base (`controllers[*].` = every controller with the field;
    # a controller's runs get only the ones it has the field of; no `controllers[N].`).
    set: list[str] = dataclasses.field(default_factory=list)


@dataclasses.dataclass(kw_only=True)
class TuningGrid:
    """The candidates of one controller's own gains (paths into its config)."""

    # The controller's name in `controllers`.
    controller: str = ""
    # Each a field path of the config (`sigma`, `impedance.stiffness`) with `values` or a
    # `range` (+ `count`, `log`); the candidates are their Cartesian product.
    parameters: list[SweepParameter] = dataclasses.field(default_factory=list)


def _default_controllers() -> list:
    return [
        ConstantImpedance(name="IC"),
        AdaptiveVariableImpedance(name="AVIC"),
        DuanAdaptiveImpedance(name="Duan2018"),
        JungAdaptiveReference(name="Jung2004"),
        SerajiIndirectAdaptive(name="Seraji1997"),
    ]


@dataclasses.dataclass(kw_only=True)
class ComparisonMatrix:
    """The schema of a comparison matrix file."""

    # One line on what the matrix covers.
    description: str = ""
    # The base scenario (a built-in name or a file, relative to the matrix); reduced plant.
    base: str = "paper_6_1"
    # Simulated time of every run [s]; 0 keeps the base's.
    duration: float = 4.0
    # Noise seed of scenario i is seed + i, the same for every controller.
    seed: int = 0
    # The controllers compared (replacing the base's); names unique.
    controllers: list[ControllerConfig] = dataclasses.field(default_factory=_default_controllers)
    # "even": scenarios 0, 2, 4, ... tune the gains and the odd ones are the test half;
    # "odd": the other way round.
    training: str = "even"
    # The gain grids of the tuned controllers.
    tuning: list[TuningGrid] = dataclasses.field(default_factory=list)
    # Weights of the tuning cost J (CostWeights fields).
    weights: dict[str, float] = dataclasses.field(default_factory=dict)
    # The scenarios, in order (the index decides the half).
    scenarios: list[MatrixScenario] = dataclasses.field(default_factory=list)

    def validate(self) -> None:
        if self.training not in TRAINING_HALVES:
            raise MatrixError(f"training must be one of {TRAINING_HALVES}, got {self.training!r}")
        if not (math.isfinite(self.duration) and self.duration >= 0):
            raise MatrixError(f"duration must be >= 0 [s], got {self.duration}")
        if len(self.scenarios) < 2:
            raise MatrixError("scenarios: at least 2 are needed (a training and a test half)")
        self.check_seeds(self.seed, "seed")
        names = [s.name for s in self.scenarios]
        for i, scenario in enumerate(self.scenarios):
            for j, assignment in enumerate(scenario.set):
                if assignment.partition("=")[0].strip() == "random_seed":
                    raise MatrixError(
                        f"scenarios[{i}].set[{j}]: random_seed is set for every run by the "
                        "matrix's seed (scenario i runs on seed + i), which would overwrite it"
                    )
        for i, name in enumerate(names):
            if not name:
                raise MatrixError(f"scenarios[{i}].name: a name is needed")
            if not name.isprintable() or "|" in name or len(name) > 100:
                raise MatrixError(
                    f"scenarios[{i}].name {name!r}: printable text of at most 100 characters "
                    "without '|' (it is a row of the CSV and the Markdown tables)"
                )
            if name in names[:i]:
                raise MatrixError(f"scenarios[{i}].name: {name!r} is used twice")
        controllers = [c.name for c in self.controllers]
        tuned: dict[str, int] = {}
        for i, grid in enumerate(self.tuning):
            if grid.controller not in controllers:
                raise MatrixError(
                    f"tuning[{i}].controller: {grid.controller!r} is not one of {controllers}"
                )
            if grid.controller in tuned:
                raise MatrixError(
                    f"tuning[{i}].controller: {grid.controller!r} is tuned by "
                    f"tuning[{tuned[grid.controller]}] already (one grid per controller: put "
                    "every parameter in one grid's parameters)"
                )
            tuned[grid.controller] = i
            if not grid.parameters:
                raise MatrixError(f"tuning[{i}].parameters: at least one is needed")
            check_parameters(grid.parameters, f"tuning[{i}].parameters", error=MatrixError)
            for j, parameter in enumerate(grid.parameters):
                check_gain_path(parameter.path, f"tuning[{i}].parameters[{j}].path")
                if parameter.choices:
                    raise MatrixError(
                        f"tuning[{i}].parameters[{j}].choices: tuned gains must be numbers"
                    )
        self.cost_weights()
        self.check_sets()

    def check_sets(self) -> None:
        """MatrixError naming the scenario and the path if a scenario's ``set`` names a
        controller by index (each task keeps only the controller it runs, so ``controllers[N]``
        means no fixed one), sets the whole list or a controller's name, sets a field no
        controller has, or sets a gain ``tuning`` tunes (every candidate would run the set
        value, and the report would name a gain never run)."""
        for i, j, path, _ in self._controller_sets():
            where = f"scenarios[{i}] ({self.scenarios[i].name}).set[{j}]: {path}"
            if not path.startswith(WILDCARD):
                if path == "controllers":
                    raise MatrixError(
                        f"{where}: sets the whole controllers list; a matrix compares its own "
                        "`controllers`: set their fields with controllers[*].FIELD=..."
                    )
                field = path.partition(".")[2] or "FIELD"
                raise MatrixError(
                    f"{where}: a matrix runs each controller on its own (its runs keep only "
                    f"that controller, so an index names no fixed one): write "
                    f"{WILDCARD}{field}, which sets every controller of the matrix that has "
                    "the field (a set cannot name one controller)"
                )
            field = path[len(WILDCARD) :]
            if field.split(".")[0].partition("[")[0] == "name":
                raise MatrixError(
                    f"{where}: a controller's name is its row in the tables, set in the "
                    "matrix's `controllers`, not per scenario"
                )
            if not any(_has_field(c, field) for c in self.controllers):
                kinds = ", ".join(f"{c.name} ({type(c).__name__})" for c in self.controllers)
                raise MatrixError(
                    f"{where}: no controller of the matrix has the field {field!r} ({kinds})"
                )
        tuned = {
            g.controller: (k, [p.path for p in g.parameters]) for k, g in enumerate(self.tuning)
        }
        for name, (k, paths) in tuned.items():
            conflict = self.set_conflict(name, paths)
            if conflict:
                where, gain = conflict
                raise MatrixError(
                    f"{where} sets {name}'s {gain}, which tuning[{k}] tunes: every candidate "
                    "would run the set value and the report would name a gain never run; drop "
                    "it from the set or from the tuning grid"
                )

    def _controller_sets(self) -> list[tuple[int, int, str, str]]:
        """(scenario index, set index, path, value) of every scenario assignment whose path
        starts at ``controllers``."""
        found = []
        for i, scenario in enumerate(self.scenarios):
            for j, assignment in enumerate(scenario.set):
                path, _, value = assignment.partition("=")
                path = path.strip()
                if path.split(".")[0].partition("[")[0].strip() == "controllers":
                    found.append((i, j, path, value))
        return found

    def set_conflict(self, controller: str, gains: list[str]) -> tuple[str, str] | None:
        """The first scenario ``set`` that overrides one of the ``gains`` (paths into the
        config) of the matrix's controller named ``controller``, as (``scenarios[i] (name).set[j]:
        PATH``, the gain's path); None if none does."""
        config = next((c for c in self.controllers if c.name == controller), None)
        if config is None:
            return None
        for i, j, path, value in self._controller_sets():
            if not path.startswith(WILDCARD) or not _has_field(config, path[len(WILDCARD) :]):
                continue
            for gain in gains:
                if _overrides(path[len(WILDCARD) :], value, gain.removeprefix(WILDCARD)):
                    return f"scenarios[{i}] ({self.scenarios[i].name}).set[{j}]: {path}", gain
        return None

    def check_seeds(self, seed: int, label: str) -> None:
        """``seed`` (named ``label``) and the last scenario's, ``seed`` + n - 1, are uint32."""
        check_seed(seed, label, error=MatrixError)
        check_seed(
            seed + len(self.scenarios) - 1,
            f"{label} + {len(self.scenarios) - 1} (the noise seed of the last scenario)",
            error=MatrixError,
        )

    def cost_weights(self) -> CostWeights:
        return CostWeights.from_mapping(self.weights, error=MatrixError)

    def is_training(self, index: int) -> bool:
        return index % 2 == (0 if self.training == "even" else 1)

    def training_indices(self) -> list[int]:
        return [i for i in range(len(self.scenarios)) if self.is_training(i)]

    def test_indices(self) -> list[int]:
        return [i for i in range(len(self.scenarios)) if not self.is_training(i)]


def builtin_matrices() -> dict[str, pathlib.Path]:
    """Names and files of the matrices shipped with the package."""
    return {path.stem: path for path in sorted(MATRIX_DIR.glob("*.yaml"))}


def load_matrix(
    name_or_path: str | None = None,
    *,
    tune: bool = True,
    include_training: bool = False,
    seed: int | None = None,
    gains: dict[str, dict[str, float]] | None = None,
) -> tuple[ComparisonMatrix, Scenario]:
    """Loads a matrix (a built-in name, default ``default``, or a file) and its base scenario
    (with the matrix's controllers and duration); MatrixError naming the key if it does not
    fit. ``seed`` (``compare --seed``) replaces the matrix's noise seed. Every (scenario,
    controller) task, and with ``tune`` every tuning candidate, is built and validated, and
    the comparison's cost bounded (:func:`check_comparison_cost`, with ``tune`` and
    ``include_training`` as ``run_comparison`` will run it), before anything runs. With
    ``gains`` (``--gains``), a scenario ``set`` that overrides one of them is refused
    (:func:`check_gains`; ``run_comparison`` checks it too).
    """
    name_or_path = name_or_path or "default"
    builtins = builtin_matrices()
    path = pathlib.Path(name_or_path)
    if name_or_path in builtins and not path.exists():
        path = builtins[name_or_path]
    if path.exists():
        check_input_file(path, error=MatrixError, what="a matrix YAML file")
    else:
        known = ", ".join(builtins)
        raise MatrixError(f"{name_or_path}: no such matrix file or built-in ({known})")
    matrix = load_typed_file(ComparisonMatrix, path, error=MatrixError)
    if seed is not None:
        matrix.check_seeds(seed, "--seed")
        matrix = dataclasses.replace(matrix, seed=seed)
    try:
        matrix.validate()
        if gains is not None:
            check_gains(matrix, gains)
        base_name = matrix.base
        if base_name.endswith((".yaml", ".yml")) and not pathlib.Path(base_name).is_absolute():
            candidate = path.parent / base_name
            base_name = str(candidate) if candidate.exists() else base_name
        _, base = load_scenario(base_name)
        if base.environment.has_geometry:
            raise MatrixError(
                f"base: {matrix.base!r} is a trimming-cell scenario; a comparison matrix runs "
                "the reduced plant only: give a reduced-plant base (e.g. paper_6_1)"
            )
        sets = [f"duration={matrix.duration!r}"] if matrix.duration > 0 else []
        base = apply_overrides(dataclasses.replace(base, controllers=matrix.controllers), sets=sets)
        check_comparison_cost(matrix, base, tune=tune, include_training=include_training)
        if tune:
            _check_candidates(matrix, base)
    except ConfigError as e:  # the matrix's, the scenario's and the bounds' errors
        raise MatrixError(f"{path}: {e}") from None
    return matrix, base


def _scenario_steps(matrix: ComparisonMatrix, base: Scenario) -> list[float]:
    """Control steps of one run of each scenario; every (scenario, controller) task is
    built as a worker builds it (``task_scenario``) without the sampled-loop check, whose
    refusal is the run's result (not stable): a path or value that does not fit is an error
    naming the scenario and the controller."""
    steps = []
    for i, item in enumerate(matrix.scenarios):
        for task in _tasks(matrix, base, [i]):
            try:
                built = task_scenario(task, check_stability=False)
            except ScenarioError as e:
                raise MatrixError(f"scenarios[{i}] ({item.name}), {task.controller}: {e}") from None
        steps.append(control_steps(built.duration, built.environment.control_period))
    return steps


def _candidates(grid: TuningGrid) -> list[tuple[float, ...]]:
    return list(itertools.product(*(p.grid_values() for p in grid.parameters)))


def _check_candidates(matrix: ComparisonMatrix, base: Scenario) -> None:
    """Every tuning candidate's config, built and validated as ``sweep`` builds it."""
    for i, grid in enumerate(matrix.tuning):
        config = next(c for c in base.controllers if c.name == grid.controller)
        paths = [p.path for p in grid.parameters]
        for values in _candidates(grid):
            try:
                candidate_config(config, paths, values)
            except ValueError as e:  # replace_path's, and the config's ControllerConfigError
                shown = ", ".join(f"{p}={v!r}" for p, v in zip(paths, values, strict=True))
                raise MatrixError(f"tuning[{i}] ({grid.controller}: {shown}): {e}") from None


def check_comparison_cost(
    matrix: ComparisonMatrix, base: Scenario, *, tune: bool = True, include_training: bool = False
) -> float:
    """Bounds the comparison (bounds.check_total_runs, then check_total_steps): with
    ``tune`` every tuning candidate on every training scenario, then every controller on the
    test half (every scenario with ``include_training``). Returns the control steps in all."""
    train = matrix.training_indices()
    reported = list(range(len(matrix.scenarios))) if include_training else matrix.test_indices()
    controllers = len(base.controllers)
    runs = controllers * len(reported)
    sizes = [f"{controllers} controller(s) x {len(reported)} scenario(s)"]
    candidates = []
    for i, grid in enumerate(matrix.tuning if tune else []):
        candidates.append(math.prod(p.size() for p in grid.parameters))
        runs += candidates[-1] * len(train)
        sizes.append(f"tuning[{i}]: {candidates[-1]} candidate(s) x {len(train)} scenario(s)")
    check_total_runs(runs, " + ".join(sizes), what="comparison")
    per_run = _scenario_steps(matrix, base)
    steps = controllers * sum(per_run[i] for i in reported)
    steps += sum(candidates) * sum(per_run[i] for i in train)
    return check_total_steps(steps, runs, what="comparison")


@dataclasses.dataclass
class ComparisonResult:
    """Rows of the test half (COLUMNS plus ``instability``), the tuned gains and tuning."""

    rows: list[dict]
    # {controller: {parameter path: value}}.
    gains: dict[str, dict[str, float]]
    # The tuning sweeps, by controller (empty if the gains were given).
    tuning: dict[str, SweepResult]
    matrix: ComparisonMatrix


def _tasks(matrix: ComparisonMatrix, base: Scenario, indices: list[int]) -> list[RunTask]:
    return [
        RunTask(
            scenario=base,
            overrides=tuple(a for a in matrix.scenarios[i].set if _applies(a, controller)),
            controller=controller.name,
            seed=matrix.seed + i,
            label=matrix.scenarios[i].name,
        )
        for i in indices
        for controller in base.controllers
    ]


def tune_controllers(
    matrix: ComparisonMatrix,
    base: Scenario,
    *,
    executor: Executor | None = None,
    progress: bool = False,
) -> tuple[dict[str, dict[str, float]], dict[str, SweepResult]]:
    """Each ``tuning`` grid swept over the TRAINING half only (module docstring)."""
    executor = executor or SerialExecutor()
    train = matrix.training_indices()
    gains: dict[str, dict[str, float]] = {}
    results: dict[str, SweepResult] = {}
    for grid in matrix.tuning:
        config = next(c for c in base.controllers if c.name == grid.controller)
        result = sweep(
            [base] * len(train),
            config,
            {p.path: p.grid_values() for p in grid.parameters},
            weights=matrix.cost_weights(),
            executor=executor,
            labels=[matrix.scenarios[i].name for i in train],
            overrides=[[a for a in matrix.scenarios[i].set if _applies(a, config)] for i in train],
            seeds=[matrix.seed + i for i in train],
            require_stable=True,
            progress=progress,
            description=f"tuning {grid.controller}",
        )
        gains[grid.controller] = {p.path: float(result.best[p.path]) for p in grid.parameters}
        results[grid.controller] = result
    return gains, results


def tuning_notes(comparison: "ComparisonResult") -> list[str]:
    """One line per tuned controller whose chosen gains are not stable on every training
    scenario: no candidate of its grid was, so the least unstable one is used."""
    notes = []
    training = len(comparison.matrix.training_indices())
    for controller, result in comparison.tuning.items():
        unstable = int(result.best.get("unstable_scenarios", 0) or 0)
        if unstable:
            shown = ", ".join(f"{p}={result.best[p]:g}" for p in result.parameters)
            notes.append(
                f"{controller}: no candidate of its tuning grid is stable on every training "
                f"scenario; the least unstable one ({shown}, unstable on {unstable} of "
                f"{training}) is used: widen the grid"
            )
    return notes


#: The target impedance every controller of a comparison shares (m_d, b_d): a scenario's
#: ``set`` varies it (bd_10_plane_steps), a tuned gain may not (it would compare one
#: controller on another impedance). Seraji's own target stiffness k_d is a gain.
TARGET_IMPEDANCE_PATHS = ("impedance.mass", "impedance.damping")


def check_gain_path(path: str, where: str) -> None:
    """MatrixError if ``path`` (a gain or tuning-grid path) sets the shared target
    impedance (TARGET_IMPEDANCE_PATHS)."""
    bare = path.removeprefix("controllers[*].")
    if bare in TARGET_IMPEDANCE_PATHS:
        raise MatrixError(
            f"{where}: {bare} is the target impedance every controller shares, not a "
            "controller's gain; vary it in a scenario's `set` (as bd_10_plane_steps does)"
        )


def apply_gains(
    base: Scenario, gains: dict[str, dict[str, float]], where: str = "gains"
) -> Scenario:
    """``base`` with each controller's gains set (``{name: {path: value}}``); errors name
    ``where`` (``--gains FILE`` for a file the user gave)."""
    names = [c.name for c in base.controllers]
    for name in gains:
        if name not in names:
            raise MatrixError(f"{where}: {name!r} is not one of the matrix's controllers {names}")
    controllers = []
    for controller in base.controllers:
        for path, value in gains.get(controller.name, {}).items():
            check_gain_path(path, f"{where}: {controller.name}.{path}")
            try:
                controller = replace_path(controller, path, value)
            except ValueError as e:
                raise MatrixError(f"{where}: {controller.name}.{path}: {e}") from None
        controller.validate()
        controllers.append(controller)
    return dataclasses.replace(base, controllers=controllers)


def check_gains(
    matrix: ComparisonMatrix, gains: dict[str, dict[str, float]], where: str = "--gains"
) -> None:
    """MatrixError naming the scenario, the path and the gain if a scenario's ``set``
    overrides one of the given ``gains`` (the runs would use the set value, not the gain)."""
    for name, values in gains.items():
        conflict = matrix.set_conflict(name, list(values))
        if conflict:
            at, gain = conflict
            raise MatrixError(
                f"{at} sets {name}'s {gain}, which {where} gives: the runs would use the set "
                "value, not the given gain; drop it from the set or from the gains"
            )


def load_gains(path: str | pathlib.Path) -> dict[str, dict[str, float]]:
    """Reads a tuned_gains.yaml (``gains: {controller: {path: value}}``, or the bare
    ``{controller: {path: value}}``) strictly, as scenarios are read (yaml_strict: UTF-8, no
    key twice, YAML 1.2 floats such as ``1e-3``, no unknown top-level key); MatrixError
    naming the file and the key if malformed."""
    where = f"--gains {path}"
    try:
        text = read_text(path, error=MatrixError)
    except MatrixError as e:
        raise MatrixError(f"--gains {e}") from None
    raw = parse(text, where, error=MatrixError)
    if isinstance(raw, dict) and "gains" in raw:
        check_keys(raw, ("gains",), where, error=MatrixError)
        raw = raw["gains"]
    if not isinstance(raw, dict) or not all(isinstance(v, dict) for v in raw.values()):
        raise MatrixError(f"{where}: expected gains: {{controller: {{path: value}}}}")
    for name, values in raw.items():
        if not isinstance(name, str):
            raise MatrixError(f"{where}: controller names are strings, got {name!r}")
        for key, value in values.items():
            if not isinstance(key, str):
                raise MatrixError(f"{where}: {name}: gain paths are strings, got {key!r}")
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise MatrixError(f"{where}: {name}.{key} must be a number, got {value!r}")
            if isinstance(value, int) and abs(value) > sys.float_info.max:
                digits = math.floor(math.log10(abs(value))) + 1
                raise MatrixError(
                    f"{where}: {name}.{key} must be a finite number, got an integer of "
                    f"about {digits} digits, too large for a float (at most 1.8e308)"
                )
    return {name: {k: float(v) for k, v in values.items()} for name, values in raw.items()}


def result_rows(results: list[RunResult]) -> list[dict]:
    """comparison.csv rows (COLUMNS, plus ``instability`` for the Markdown notes)."""
    rows = []
    for result in results:
        row = {"scenario": result.label, "controller": result.controller}
        summary = result.summary
        for name in COLUMNS[2:]:
            row[name] = (
                getattr(summary, name)
                if summary is not None
                else (False if name == "stable" else math.nan)
            )
        row["desired_force"] = summary.desired_force if summary is not None else math.nan
        row["instability"] = (
            f"refused: {result.error}" if result.error else (summary.instability if summary else "")
        )
        rows.append(row)
    return rows


def run_comparison(
    matrix: ComparisonMatrix,
    base: Scenario,
    *,
    executor: Executor | None = None,
    gains: dict[str, dict[str, float]] | None = None,
    progress: bool = False,
    include_training: bool = False,
) -> ComparisonResult:
    """Tunes (unless ``gains`` is given), then runs every controller on the test half (and
    the training half with ``include_training``) through ``executor``."""
    executor = executor or SerialExecutor()
    tuning: dict[str, SweepResult] = {}
    if gains is not None:
        check_gains(matrix, gains)  # before anything runs
    if gains is None:
        gains, tuning = tune_controllers(matrix, base, executor=executor, progress=progress)
    tuned = apply_gains(base, gains)
    indices = list(range(len(matrix.scenarios))) if include_training else matrix.test_indices()
    results = executor.map(_tasks(matrix, tuned, indices), progress=progress, description="compare")
    return ComparisonResult(rows=result_rows(results), gains=gains, tuning=tuning, matrix=matrix)
