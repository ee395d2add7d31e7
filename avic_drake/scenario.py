"""Scenarios: the schema of a run, loaded from YAML with ``yaml_load_typed``.

A scenario file holds one ``Scenario`` at its top level. Built-ins ship in
``avic_drake/scenarios/`` and are run by name (``avic-drake run paper_6_1``).
Everything is validated once, here, so that a bad file fails before anything
is simulated or written, with a ``ScenarioError`` that names the field.

Overrides (``avic-drake run NAME --set controllers[1].switch.threshold=0.5``, or
``--override-yaml TEXT``), in the style of Drake's hardware_sim: a second
``yaml_load_typed`` pass over the loaded scenario (:func:`apply_overrides`).
"""

import copy
import dataclasses
import functools
import pathlib
import typing
from collections.abc import Callable

import numpy as np
from pydrake.common.yaml import yaml_load_typed

from avic_drake.bounds import RunCost, check_delay_samples, check_run_cost, estimate_run_cost
from avic_drake.cell.config import TrimmingCell
from avic_drake.control.baseline_loops import (
    seraji_latency_note,
    seraji_memory_line,
    seraji_prior_note,
    seraji_prior_peak_line,
    seraji_servo_note,
)
from avic_drake.control.config import (
    AdaptiveVariableImpedance,
    ConstantImpedance,
    ControllerConfig,
)
from avic_drake.control.fuzzy import FuzzyDampingInference
from avic_drake.control.noise_gain import noise_notes
from avic_drake.control.sampled_stability import (
    SampledStabilityError,
    SettlingLine,
    StabilityMargin,
    analyze_controller,
    check_margins,
    settling_lines,
    stiffness_grid,
)
from avic_drake.control.seraji import SerajiIndirectAdaptive
from avic_drake.errors import ConfigError
from avic_drake.plants.reduced import ReducedEnvironment
from avic_drake.systems.sensor import SensorParams
from avic_drake.systems.watchdog import force_envelope
from avic_drake.validation import Rule, check_fields, check_seed
from avic_drake.yaml_strict import (
    check_input_file,
    check_schema,
    load_typed_file,
    parse,
    schema_fields,
)

BUILTIN_DIR = pathlib.Path(__file__).parent / "scenarios"


class ScenarioError(ConfigError):
    """A scenario cannot be loaded or breaks a rule; the message says which and where."""


def _quiet_arithmetic(method: Callable) -> Callable:
    """Run a check's method with numpy's overflow warnings off: its figures on absurd inputs
    (1e7 N/m, 1e300 gains) are non-finite, judged as such, never a warning on stderr
    beside the one line."""

    @functools.wraps(method)
    def quiet(*args, **kwargs):
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return method(*args, **kwargs)

    return quiet


@dataclasses.dataclass(kw_only=True)
class Scenario:
    """The schema of one run: a plant, a sensor and the controllers to compare."""

    # One line on what the scenario shows (paper section, claim).
    description: str = ""
    # Simulated time [s]; > 0.
    duration: float = 3.0
    # The plant the controllers act on: the reduced 1-D plant (with its f_d schedule and
    # control period), or `!TrimmingCell {...}` (f_d from its supervisor, period = time step).
    environment: ReducedEnvironment | TrimmingCell = dataclasses.field(
        default_factory=ReducedEnvironment
    )
    # Force sensor model; the default is ideal, as the paper assumes.
    sensor: SensorParams = dataclasses.field(default_factory=SensorParams)
    # The controllers to run, each on a fresh copy of the plant; names are unique.
    controllers: list[ControllerConfig] = dataclasses.field(
        default_factory=lambda: [ConstantImpedance(), AdaptiveVariableImpedance()]
    )
    # Seed of the sensor noise (and any other randomness), through the context.
    random_seed: int = 0

    def validate(self, *, check_stability: bool = True) -> None:
        """Raise ScenarioError naming the first field that breaks its rule.

        With ``check_stability`` (the default) every controller's sampled loop is then
        checked (:meth:`stability_margins`); a failure is the checker's one line.
        """
        try:
            self._validate()
            if check_stability:
                check_margins(self.stability_margins())
                for line in self.refusals():
                    raise SampledStabilityError(line)
        except ScenarioError:
            raise
        except ConfigError as e:  # every module's own error, one family
            raise ScenarioError(str(e)) from None

    def stability_margins(self) -> list[StabilityMargin]:
        """Sampled-loop margins of every controller, mode and k_e (``avic-drake check``):
        this scenario's sensor, the environment's control period and the stiffnesses it
        declares (``environment.stability_stiffnesses()``)."""
        stiffness_range, stiffnesses = self._checked_stiffnesses()
        margins = []
        for controller in self.controllers:
            try:
                # Overflow shows as non-finite matrices (refused below), not as warnings.
                with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                    margins += _controller_margins(
                        self.environment.resolve_controller(controller),
                        self.environment.control_period,
                        self.sensor,
                        stiffness_range,
                        stiffnesses,
                    )
            except ConfigError:
                raise  # the check's own refusal, or a field's
            except (ArithmeticError, ValueError, np.linalg.LinAlgError) as e:
                # The loop's matrices overflowed or lost finiteness: a parameter the field
                # rules let through (1e300, 5e-324) is far outside any physical range.
                raise SampledStabilityError(
                    f"{controller.name}: the sampled-loop check cannot evaluate this "
                    f"configuration ({type(e).__name__}: {e}); a parameter is far outside any "
                    "physical range"
                ) from None
        return margins

    @property
    def _plant_kind(self) -> str:
        return "cell" if self.environment.has_geometry else "reduced"

    def run_cost(self) -> RunCost:
        """The estimated cost of running every controller (``bounds.estimate_run_cost``)."""
        return estimate_run_cost(
            self.duration,
            self.environment.control_period,
            controllers=len(self.controllers),
            plant=self._plant_kind,
        )

    def _checked_stiffnesses(self) -> tuple[tuple[float, float] | None, tuple[float, ...]]:
        """(range or None, exact k_e values) the check covers, as hashable tuples."""
        stiffness_range, stiffnesses = self.environment.stability_stiffnesses(self.duration)
        return (None if stiffness_range is None else tuple(stiffness_range)), tuple(stiffnesses)

    def _per_seraji(self, rule: Callable) -> list:
        """``rule`` (a Seraji rule of ``control/baseline_loops.py``) for every Seraji
        controller, on the stiffest k_e checked (where its impedance is least damped and its
        servo fastest); the results that are not None."""
        stiffness = max(stiffness_grid(*self._checked_stiffnesses()))
        results = []
        for controller in self.controllers:
            if isinstance(controller, SerajiIndirectAdaptive):
                result = rule(
                    controller,
                    self.environment.control_period,
                    delay=self.sensor.delay,
                    lag_time_constant=self.sensor.lag_time_constant,
                    stiffness=stiffness,
                )
                if result is not None:
                    results.append(result)
        return results

    @_quiet_arithmetic
    def refusals(self) -> list[str]:
        """What the sampled check refuses beyond the margins, one line each: Seraji's RLS
        memory against the loop dead time on a lightly damped impedance
        (``baseline_loops.seraji_memory_line``), and a first press from its prior that
        leaves the run's force envelope before the sensor reports it
        (``baseline_loops.seraji_prior_peak_line``). ``validate`` raises the first."""
        lines = [line for refused, line in self._per_seraji(seraji_memory_line) if refused]
        lines += [line.text for line in self._settling_lines() if line.refused]
        return lines + self._seraji_prior_peak_lines()

    def _seraji_prior_peak_lines(self) -> list[str]:
        """``baseline_loops.seraji_prior_peak_line`` on the stiffest k_e checked and the
        largest f_d of the run, against the run's force envelope (reduced plant: the cell's
        supervisor approaches the panel at its own speed)."""
        if self.environment.has_geometry:
            return []
        force = max(self.environment.desired_force.values, default=0.0)
        rule = functools.partial(
            seraji_prior_peak_line,
            desired_force=force,
            envelope=force_envelope(force),
            reference_offset=self.environment.reference_offset,
        )
        return self._per_seraji(rule)

    @_quiet_arithmetic
    def notes(self) -> list[str]:
        """What loads but deserves a word, one line each; printed by ``check`` and, on
        stderr, by ``run``: a force filter window that leaves the cell's tooth-passing
        ripple in (``TrimmingCell.filter_notes``), a cell visit that starts after the run
        ends (``TrimmingCell.visit_notes``), and what the sampled check passes but
        does not cover (Seraji's first press: ``baseline_loops.seraji_servo_note``; its
        estimator memory: ``baseline_loops.seraji_memory_line``; its RLS's pairing against
        the sensor's delay: ``baseline_loops.seraji_latency_note``; the noise a fixed-gain
        loop passes to the true force: ``noise_gain.noise_notes``)."""
        notes = self.environment.filter_notes(self.controllers)
        if self.environment.has_geometry:
            notes += self.environment.visit_notes(self.duration)
        notes += self._per_seraji(seraji_servo_note)
        notes += [
            note
            for c in self.controllers
            if isinstance(c, SerajiIndirectAdaptive)
            and (
                note := seraji_latency_note(
                    c,
                    self.environment.control_period,
                    delay=self.sensor.delay,
                    lag_time_constant=self.sensor.lag_time_constant,
                )
            )
        ]
        notes += [line for refused, line in self._per_seraji(seraji_memory_line) if not refused]
        notes += self._seraji_prior_notes()
        notes += self._estimator_range_notes()
        notes += self._noise_notes()
        return notes

    def _noise_notes(self) -> list[str]:
        """``noise_gain.noise_notes`` of every controller: a fixed-gain steady loop whose
        ±3 σ of true force under the sensor's noise is wider than the ±2 % band of the
        smallest f_d (the cell: the supervisor's hold force), on the k_e checked."""
        if not self.sensor.noise_std > 0:
            return []
        if self.environment.has_geometry:
            force = float(self.environment.supervisor.hold_force)
        else:
            force = min((f for f in self.environment.desired_force.values if f > 0), default=0)
        stiffness_range, stiffnesses = self._checked_stiffnesses()
        notes = []
        for controller in self.controllers:
            notes += noise_notes(
                self.environment.resolve_controller(controller),
                period=self.environment.control_period,
                sensor=self.sensor,
                desired_force=force,
                stiffness_range=stiffness_range,
                stiffnesses=stiffnesses,
            )
        return notes

    def _estimator_range_notes(self) -> list[str]:
        """A scheduled AVIC whose estimator range does not hold every k_e the scenario runs:
        k̂_e is clipped to ``estimator.stiffness_range``, so on a stiffer surface its loop
        runs hotter than designed (an audit: a step to 1e6 N/m with the default k_max 1e5
        lost contact three times, peak 28 f_d, before it settled)."""
        _, stiffnesses = self._checked_stiffnesses()
        notes = []
        for controller in self.controllers:
            if not (isinstance(controller, AdaptiveVariableImpedance) and controller.schedule):
                continue
            low, high = (float(v) for v in controller.estimator.stiffness_range)
            outside = [k for k in stiffnesses if not low <= k <= high]
            if outside:
                notes.append(
                    f"{controller.name}: the environment runs k_e = "
                    f"{', '.join(f'{k:.4g}' for k in outside)} N/m, outside "
                    f"estimator.stiffness_range [{low:g}, {high:g}] N/m: k̂_e cannot follow "
                    "it (clipped to the range), so its damping and gains there are scheduled "
                    "on a wrong k̂_e; the check holds that loop, but a step onto such a surface "
                    "can bounce (widen the range)"
                )
        return notes

    def _seraji_prior_notes(self) -> list[str]:
        """``baseline_loops.seraji_prior_note`` on the softest k_e checked and the smallest
        f_d > 0 of the run (where the prior's force is least); reduced plant (the cell's
        supervisor presses the pad onto the panel)."""
        if self.environment.has_geometry:
            return []
        forces = [f for f in self.environment.desired_force.values if f > 0]
        if not forces:
            return []
        stiffness = min(stiffness_grid(*self._checked_stiffnesses()))
        notes = []
        for controller in self.controllers:
            if isinstance(controller, SerajiIndirectAdaptive):
                note = seraji_prior_note(
                    controller,
                    stiffness=stiffness,
                    desired_force=min(forces),
                    noise_std=self.sensor.noise_std,
                    reference_offset=self.environment.reference_offset,
                )
                if note is not None:
                    notes.append(note)
        return notes

    @_quiet_arithmetic
    def settling_notes(self) -> list[str]:
        """The lines of ``sampled_stability.settling_lines`` that load (a slow approach, a
        swing that may ring): printed by ``check`` beside the margins (a run's own table
        then says "not settled"); the ringing tails are :meth:`refusals`."""
        return [line.text for line in self._settling_lines() if not line.refused]

    @_quiet_arithmetic
    def ringing_notes(self) -> list[str]:
        """The swings of :meth:`settling_notes` ("may ring"): ``run`` prints them too, since
        its force will swing about f_d at the end of a segment."""
        return [line.text for line in self._settling_lines() if line.swings and not line.refused]

    def _settling_lines(self) -> list[SettlingLine]:
        """``sampled_stability.settling_lines`` of every controller on
        :meth:`_settling_cases` (reduced plant; the cell's holds are the supervisor's)."""
        if self.environment.has_geometry:
            return []
        cases = self._settling_cases()
        lines = []
        for controller in self.controllers:
            lines += settling_lines(
                controller,
                period=self.environment.control_period,
                sensor=self.sensor,
                cases=cases,
            )
        return lines

    def _settling_cases(self) -> list[tuple[float, float, float]]:
        """(k_e, segment [s], excitation) of each segment of constant f_d and k_e the run
        reaches: the excitation is the change of the force the segment starts with as a
        fraction of its f_d (1 for the first press; |f_2 - f_1| / f_2 at an f_d step; at a
        stiffness step the force jumps to f_1 k_2 / k_1 at once), at least 1; and the grid
        of a declared stiffness range on the shortest segment, from rest."""
        environment = self.environment
        starts = environment.segment_times(self.duration)
        ends = [*starts[1:], self.duration]
        cases = []
        settled, stiffness_before = 0.0, None
        for start, end in zip(starts, ends, strict=True):
            force = environment.desired_force.value_at(start)
            stiffness = environment.stiffness.value_at(start)
            jumped = settled if stiffness_before is None else settled * stiffness / stiffness_before
            if force > 0:
                cases.append((stiffness, end - start, max(1.0, abs(force - jumped) / force)))
            settled, stiffness_before = force, stiffness
        shortest = min(
            (end - start for start, end in zip(starts, ends, strict=True)), default=self.duration
        )
        declared, _ = self._checked_stiffnesses()
        if declared is not None:
            cases += [(k, shortest, 1.0) for k in stiffness_grid(declared, [])]
        return cases

    def _validate(self) -> None:
        if not isinstance(self.description, str):
            raise ScenarioError(f"description must be a string, got {self.description!r}")
        check_fields(
            self, "", {"duration": Rule(lo=0.0, lo_open=True, unit="s")}, error=ScenarioError
        )
        check_seed(self.random_seed, error=ScenarioError)
        self.environment.validate("environment")
        self.sensor.validate("sensor")
        if not isinstance(self.controllers, list) or not self.controllers:
            raise ScenarioError("controllers: at least one controller is needed")
        period = self.environment.control_period
        check_run_cost(
            self.duration, period, controllers=len(self.controllers), plant=self._plant_kind
        )
        check_delay_samples(self.sensor.delay, period)
        names = [c.name for c in self.controllers]
        for name in names:
            if names.count(name) > 1:
                raise ScenarioError(f"controllers: the name {name!r} is used twice")
        for controller in self.controllers:
            controller.validate()
            if isinstance(controller, AdaptiveVariableImpedance):
                FuzzyDampingInference(controller.fuzzy)  # loads and checks the rule file
                controller.check_resolved_estimator(
                    period, self.sensor.delay, self.sensor.lag_time_constant
                )
        self.environment.check_controllers(self.controllers)
        if self.environment.has_geometry:
            self.environment.check_duration(self.duration)


#: analyze_controller's margins by (controller, period, sensor, stiffnesses): a sweep
#: validates thousands of scenarios that differ only in what the check does not read.
_MARGINS_CACHE: dict[tuple, list[StabilityMargin]] = {}
_MARGINS_CACHE_SIZE = 4096


def _controller_margins(controller, period, sensor, stiffness_range, stiffnesses):
    rule_file = getattr(getattr(controller, "fuzzy", None), "rule_file", "")
    try:
        stat = pathlib.Path(rule_file).stat() if rule_file else None
        rule_key = (rule_file, stat.st_mtime_ns, stat.st_size) if stat else ""
    except OSError:
        rule_key = (rule_file, None)  # analyze_controller reports the missing file
    key = (repr(controller), rule_key, period, repr(sensor), stiffness_range, stiffnesses)
    if key not in _MARGINS_CACHE:
        margins = analyze_controller(
            controller,
            period=period,
            sensor=sensor,
            stiffness_range=stiffness_range,
            stiffnesses=stiffnesses,
        )
        if len(_MARGINS_CACHE) >= _MARGINS_CACHE_SIZE:
            _MARGINS_CACHE.clear()
        _MARGINS_CACHE[key] = margins
    return list(_MARGINS_CACHE[key])


def builtin_scenarios() -> dict[str, pathlib.Path]:
    """Names and files of the scenarios shipped with the package."""
    return {path.stem: path for path in sorted(BUILTIN_DIR.glob("*.yaml"))}


def resolve_scenario(name_or_path: str) -> pathlib.Path:
    """A scenario file from a path or a built-in name; ScenarioError if neither."""
    path = pathlib.Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.exists():
        if not path.exists():
            raise ScenarioError(f"scenario file not found: {name_or_path}")
        # A folder, a device (/dev/zero), a named pipe or an oversized file, by name.
        check_input_file(path, error=ScenarioError, what="a scenario YAML file")
        return path
    builtins = builtin_scenarios()
    if name_or_path in builtins:
        return builtins[name_or_path]
    raise ScenarioError(
        f"unknown scenario {name_or_path!r}: not a file and not a built-in ({', '.join(builtins)})"
    )


def load_scenario(
    name_or_path: str,
    *,
    check_stability: bool = True,
    sets: typing.Sequence[str] = (),
    yaml_texts: typing.Sequence[str] = (),
) -> tuple[str, Scenario]:
    """Loads, type-checks and validates a scenario; returns (name, scenario).

    ``check_stability=False`` skips only the sampled-loop check (``avic-drake check`` runs
    it itself, to print the table of a failing scenario too). ``sets`` and ``yaml_texts``
    (see :func:`apply_overrides`) apply before the scenario is validated, so what is checked
    (its cost, e.g. a file's long duration shortened by ``--duration``) is what runs.
    """
    path = resolve_scenario(name_or_path)
    # Strict (yaml_strict): UTF-8, no duplicate keys, every value of its field's YAML type,
    # no unknown keys; then Drake's typed load.
    scenario = load_typed_file(Scenario, path, error=ScenarioError)
    for controller in scenario.controllers:
        fuzzy = getattr(controller, "fuzzy", None)
        if (
            fuzzy is not None
            and fuzzy.rule_file
            and not pathlib.Path(fuzzy.rule_file).is_absolute()
        ):
            # A rule file is named relative to the scenario file that uses it.
            fuzzy.rule_file = str(path.parent / fuzzy.rule_file)
    loaded = scenario
    if sets or yaml_texts:
        scenario = apply_overrides(scenario, sets=sets, yaml_texts=yaml_texts, validate=False)
    try:
        scenario.validate(check_stability=check_stability)
    except ScenarioError as e:
        if scenario is not loaded and not _refuses(loaded, str(e), check_stability):
            raise  # an override's value: the message names the field, not the file
        raise ScenarioError(f"{path}: {e}") from None
    return path.stem, scenario


def _refuses(scenario: Scenario, message: str, check_stability: bool) -> bool:
    """Whether ``scenario`` alone (the file, before its overrides) fails with ``message``."""
    try:
        scenario.validate(check_stability=check_stability)
    except ScenarioError as e:
        return str(e) == message
    return False


def _parse_path(path: str) -> list[str | int]:
    """``controllers[1].switch.threshold`` -> ["controllers", 1, "switch", "threshold"]."""
    keys: list[str | int] = []
    for part in path.split("."):
        name, _, rest = part.partition("[")
        if not name.isidentifier():
            raise ValueError(part)
        keys.append(name)
        while rest:
            index, _, rest = rest.partition("]")
            if not index.isdigit() or (rest and not rest.startswith("[")):
                raise ValueError(part)
            keys.append(int(index))
            rest = rest[1:]
    return keys


def _set_one(scenario: Scenario, assignment: str) -> Scenario:
    """Applies one ``path=value`` (value in YAML) to ``scenario`` via yaml_load_typed."""
    path, sep, value = assignment.partition("=")
    path = path.strip()
    if not sep or not path:
        raise ScenarioError(f"--set {assignment!r}: expected KEY=VALUE")
    try:
        keys = _parse_path(path)
    except ValueError:
        raise ScenarioError(f"--set {path}: not a key path like controllers[1].name") from None
    # Walk to the dataclass holding the last key; remember how to put copies back.
    chain: list[tuple[object, str | int]] = []
    node: object = scenario
    for key in keys[:-1]:
        chain.append((node, key))
        node = _child(node, key, path)
    last = keys[-1]
    if isinstance(last, int):
        # A list item as a whole (`controllers[0]=...`, `stiffness.values[0]=...`): the
        # assignment sets a field, so the list is set whole.
        owner = path[: path.rindex("[")]
        raise ScenarioError(
            f"--set {path}: a list item cannot be set on its own; set the whole list "
            f"({owner}=[...]) or a field of an item ({owner}[{last}].FIELD=...)"
        )
    if schema_fields(type(node)) is None:
        raise ScenarioError(f"--set {path}: {path.rsplit('.', 1)[0]} is not a mapping of fields")
    if last not in schema_fields(type(node)):
        raise ScenarioError(f"--set {path}: unknown field {last!r} of {type(node).__name__}")
    text = f"{last}: {value.strip()}\n"
    try:
        raw = parse(text, f"--set {path}", error=ScenarioError)
        extra = [key for key in raw if key != last] if isinstance(raw, dict) else []
        if not isinstance(raw, dict) or extra:
            # A newline in the value ('0.2\nrandom_seed: 5') would set a second field that
            # nothing type-checks.
            also = f", but it also sets {extra[0]!r}" if extra else ""
            raise ScenarioError(
                f"--set {path}: the value must be one YAML value for {last}{also} "
                f"(a newline in the value?), got {value!r}"
            )
        try:
            check_schema(schema_fields(type(node))[last], raw[last], path, error=ScenarioError)
        except ScenarioError as e:
            raise ScenarioError(f"--set {e}") from None
        node = yaml_load_typed(schema=type(node), data=text, defaults=node)
    except ScenarioError:
        raise
    except Exception as e:  # yaml_load_typed raises RuntimeError/ValueError/AssertionError
        detail = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ScenarioError(f"--set {path}: {detail}") from None
    for parent, key in reversed(chain):
        parent = copy.copy(parent)
        if isinstance(key, int):
            parent[key] = node
        else:
            setattr(parent, key, node)
        node = parent
    return node


def _child(node: object, key: str | int, path: str) -> object:
    if isinstance(key, int):
        if not isinstance(node, list):
            raise ScenarioError(f"--set {path}: [{key}] indexes {type(node).__name__}, not a list")
        if not 0 <= key < len(node):
            raise ScenarioError(f"--set {path}: index [{key}] is out of range ({len(node)} items)")
        return node[key]
    fields = schema_fields(type(node))
    if fields is None or key not in fields:
        raise ScenarioError(f"--set {path}: unknown field {key!r} of {type(node).__name__}")
    return getattr(node, key)


def apply_overrides(
    scenario: Scenario,
    *,
    sets: typing.Sequence[str] = (),
    yaml_texts: typing.Sequence[str] = (),
    check_stability: bool = True,
    validate: bool = True,
) -> Scenario:
    """``scenario`` with each YAML text merged over it (``yaml_load_typed`` with the loaded
    scenario as defaults; lists are replaced whole), then each ``path=value`` assignment
    (``controllers[1].switch.threshold=0.5``), revalidated (``check_stability`` as in
    :func:`load_scenario`; not at all without ``validate``, for a caller that validates).
    ScenarioError naming the key if a path or value does not fit."""
    for text in yaml_texts:
        raw = parse(text, "--override-yaml", error=ScenarioError)
        if not isinstance(raw, dict):
            raise ScenarioError("--override-yaml: the text must be a mapping of Scenario fields")
        try:
            check_schema(Scenario, raw, error=ScenarioError)
        except ScenarioError as e:
            raise ScenarioError(f"--override-yaml: {e}") from None
        try:
            scenario = yaml_load_typed(schema=Scenario, data=text, defaults=scenario)
        except Exception as e:
            detail = str(e).splitlines()[0] if str(e) else type(e).__name__
            raise ScenarioError(f"--override-yaml: {detail}") from None
    for assignment in sets:
        scenario = _set_one(scenario, assignment)
    if validate:
        scenario.validate(check_stability=check_stability)
    return scenario
