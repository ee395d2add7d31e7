"""A batch's configurations and their inputs: :class:`BatchRun` (one reduced-plant run),
:class:`BatchResult` (the logs of N runs, with per-run columns and metrics),
:func:`runs_from_scenario`, and the schedules, surfaces and noise keys of N runs as arrays,
which the batch engine (:mod:`avic_drake.batch`) steps through.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence

import numpy as np

from avic_drake.control.config import AdaptiveVariableImpedance, ConstantImpedance, ControllerConfig
from avic_drake.errors import ConfigError
from avic_drake.metrics import SegmentMetrics, segments_metrics
from avic_drake.plants.reduced import ReducedEnvironment
from avic_drake.recording import LOG_COLUMNS
from avic_drake.schedule import TIME_TOLERANCE, Schedule
from avic_drake.sensing import context_noise_key
from avic_drake.systems.sensor import SensorParams

__all__ = [
    "BATCH_CONTROLLERS",
    "BatchError",
    "BatchResult",
    "BatchRun",
    "check_batch_controller",
    "noise_key",
    "runs_from_scenario",
    "schedule_table",
    "stack_values",
    "surface_table",
]


class BatchError(ConfigError):
    """A batch cannot be run; the message names the run and field."""


#: The controllers the batch engine runs; the literature baselines (Duan, Jung, Seraji) run
#: on the Drake diagram only.
BATCH_CONTROLLERS = (ConstantImpedance, AdaptiveVariableImpedance)


@dataclasses.dataclass(kw_only=True)
class BatchRun:
    """One configuration of the reduced plant (the fields of a reduced Scenario, one controller)."""

    # The controller: IC (Eq. 9) or AVIC (Eqs. 12-21).
    controller: ControllerConfig
    # Desired force f_d(t), spring environment, surface motion, reference offset, period.
    environment: ReducedEnvironment = dataclasses.field(default_factory=ReducedEnvironment)
    # Force sensor model.
    sensor: SensorParams = dataclasses.field(default_factory=SensorParams)
    # Random seed, as Scenario.random_seed (the diagram's SetRandomContext seed).
    random_seed: int = 0


@dataclasses.dataclass
class BatchResult:
    """Logs of N runs: ``columns[name]`` has shape (N, n + 1), ``columns['time']`` (n + 1,)."""

    runs: list[BatchRun]
    columns: dict[str, np.ndarray]
    duration: float
    wall_time: float

    def run_columns(self, index: int) -> dict[str, np.ndarray]:
        """Run ``index``'s log as 1-D columns, in LOG_COLUMNS order (as ControllerRun.columns)."""
        out = {"time": self.columns["time"].copy()}
        for name in LOG_COLUMNS[1:]:
            if name in self.columns:
                out[name] = np.ascontiguousarray(self.columns[name][index])
        return out

    def segments(self, index: int, segment_times: Sequence[float]) -> list[SegmentMetrics]:
        """Run ``index``'s per-segment metrics, computed as ``simulate_controller`` does."""
        starts = [t for t in segment_times if t < self.duration]
        return segments_metrics(
            self.columns["time"],
            self.columns["measured_force"][index],
            self.columns["desired_force"][index],
            starts,
            self.duration,
        )


def runs_from_scenario(scenario, controllers: Sequence[ControllerConfig] | None = None):
    """One BatchRun per controller of a reduced ``scenario`` (or of ``controllers``).

    BatchError if the environment is not the reduced plant or a controller is a baseline.
    """
    if not isinstance(scenario.environment, ReducedEnvironment):
        raise BatchError("the batch engine runs the reduced plant only (environment is a cell)")
    chosen = scenario.controllers if controllers is None else controllers
    for i, c in enumerate(chosen):
        check_batch_controller(c, f"controllers[{i}]")
    return [
        BatchRun(
            controller=c,
            environment=scenario.environment,
            sensor=scenario.sensor,
            random_seed=scenario.random_seed,
        )
        for c in chosen
    ]


def check_batch_controller(controller, where: str) -> None:
    if getattr(controller, "force_filter_window", 1) != 1:
        raise BatchError(
            f"{where}.force_filter_window ({controller.name!r}): the batch engine has no "
            "force filter; simulate it with simulate_controller (the Drake diagram)"
        )
    if getattr(controller, "damp_reference_velocity", False):
        raise BatchError(
            f"{where}.damp_reference_velocity ({controller.name!r}): the batch engine has "
            "no reference-velocity damping; simulate it with simulate_controller (the Drake "
            "diagram)"
        )
    if not isinstance(controller, BATCH_CONTROLLERS):
        name = getattr(controller, "name", "?")
        raise BatchError(
            f"{where} ({name!r}): the batch engine runs ConstantImpedance and "
            f"AdaptiveVariableImpedance only, not {type(controller).__name__}; "
            "simulate it with simulate_controller (the Drake diagram)"
        )


def schedule_table(schedules: Sequence[Schedule], times: np.ndarray) -> np.ndarray:
    """(n + 1, N) values of each schedule at ``times`` (as Schedule.value_at)."""
    probe = times + TIME_TOLERANCE
    columns: dict[tuple, int] = {}  # equal schedules are looked up once
    unique: list[np.ndarray] = []
    which = np.empty(len(schedules), dtype=np.intp)
    for i, schedule in enumerate(schedules):
        key = (tuple(schedule.times), tuple(schedule.values))
        if key not in columns:
            index = np.searchsorted(np.asarray(schedule.times, dtype=float), probe, side="right")
            unique.append(np.asarray(schedule.values, dtype=float)[np.maximum(index - 1, 0)])
            columns[key] = len(unique) - 1
        which[i] = columns[key]
    return np.stack(unique, axis=1)[:, which]


def surface_table(environments: Sequence[ReducedEnvironment], times: np.ndarray):
    """(n + 1, N) surface x_e(t) and reference x̂_e(t) (as SurfaceMotion.position)."""
    columns: dict[tuple, int] = {}  # equal surfaces are computed once
    surfaces: list[np.ndarray] = []
    references: list[np.ndarray] = []
    which = np.empty(len(environments), dtype=np.intp)
    for i, env in enumerate(environments):
        motion = env.surface
        key = (motion.amplitude, motion.frequency, motion.velocity)
        key += (env.reference_follows_surface, env.reference_offset)
        if key not in columns:
            surface = (
                motion.amplitude * np.sin(2.0 * np.pi * motion.frequency * times)
                + motion.velocity * times
            )
            follows = surface if env.reference_follows_surface else np.zeros_like(times)
            surfaces.append(surface)
            references.append(follows + env.reference_offset)
            columns[key] = len(surfaces) - 1
        which[i] = columns[key]
    return np.stack(surfaces, axis=1)[:, which], np.stack(references, axis=1)[:, which]


@functools.lru_cache(maxsize=4096)
def noise_key(seed: int) -> int:
    return context_noise_key(seed)


def stack_values(values: list, dtype=float) -> np.ndarray:
    return np.asarray(values, dtype=dtype)
