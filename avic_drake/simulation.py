"""Runs a scenario: every controller on a fresh plant, logs and metrics."""

import dataclasses
import time

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import Simulator

from avic_drake.control.config import ControllerConfig
from avic_drake.metrics import SegmentMetrics, segments_metrics
from avic_drake.plants.cell import SimulateTrimmingCell, TrimmingCell
from avic_drake.plants.reduced import MakeReducedSimulation
from avic_drake.recording import LOG_COLUMNS
from avic_drake.scenario import Scenario

__all__ = ["LOG_COLUMNS", "ControllerRun", "ScenarioRun", "run_scenario", "simulate_controller"]


@dataclasses.dataclass
class ControllerRun:
    """One controller's run: its log columns, per-segment metrics and timing."""

    name: str
    columns: dict[str, np.ndarray]
    segments: list[SegmentMetrics]
    wall_time: float
    real_time_factor: float
    events: list[str] = dataclasses.field(default_factory=list)
    # Cell runs: per hold (robot, support point, overshoot, steady-state and RMS force error,
    # inner-loop tracking error RMS/max); empty for the reduced plant.
    holds: list[dict] = dataclasses.field(default_factory=list)
    # Cell runs: the Meshcat recording as a self-contained HTML page (replay.html).
    replay_html: str | None = None


@dataclasses.dataclass
class ScenarioRun:
    """All controllers' runs of one scenario."""

    name: str
    scenario: Scenario
    runs: list[ControllerRun]

    def run(self, controller_name: str) -> ControllerRun:
        for run in self.runs:
            if run.name == controller_name:
                return run
        raise KeyError(controller_name)


def simulate_controller(
    scenario: Scenario,
    controller: ControllerConfig,
    *,
    duration: float | None = None,
    meshcat=None,
    progress: bool = False,
) -> ControllerRun:
    """Builds the scenario's plant around ``controller``, simulates it and measures it.

    ``meshcat`` (a pydrake.geometry.Meshcat) shows a TrimmingCell run live; the reduced
    plant has nothing to show and ignores it. ``progress`` shows a bar in simulated seconds
    for cell runs (reduced runs take well under a second).
    """
    duration = scenario.duration if duration is None else duration
    if isinstance(scenario.environment, TrimmingCell):
        return _simulate_cell(scenario, controller, duration, meshcat, progress)
    simulation = MakeReducedSimulation(
        environment=scenario.environment,
        desired_force=scenario.desired_force,
        sensor=scenario.sensor,
        controller=controller,
        period=scenario.control_period,
    )
    simulator = Simulator(simulation.diagram)
    context = simulator.get_mutable_context()
    simulation.diagram.SetRandomContext(context, RandomGenerator(scenario.random_seed))
    simulation.SetInitialConditions(context, scenario.environment)
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    wall = time.perf_counter() - start
    columns = simulation.log.read(context)
    columns = {name: columns[name] for name in LOG_COLUMNS}
    starts = [t for t in scenario.segment_times if t < duration]
    segments = segments_metrics(
        columns["time"], columns["measured_force"], columns["desired_force"], starts, duration
    )
    return ControllerRun(
        name=controller.name,
        columns=columns,
        segments=segments,
        wall_time=wall,
        real_time_factor=duration / wall if wall > 0 else float("inf"),
    )


def _simulate_cell(
    scenario: Scenario, controller: ControllerConfig, duration: float, meshcat, progress: bool
) -> ControllerRun:
    """A TrimmingCell run: LOG_COLUMNS first, then the cell's columns; one segment per hold."""
    from avic_drake.metrics import SegmentMetrics

    cell_run = SimulateTrimmingCell(
        cell=scenario.environment,
        sensor=scenario.sensor,
        controller=controller,
        period=scenario.control_period,
        duration=duration,
        random_seed=scenario.random_seed,
        meshcat=meshcat,
        progress=progress,
    )
    columns = {name: cell_run.columns[name] for name in LOG_COLUMNS}
    columns.update({k: v for k, v in cell_run.columns.items() if k not in columns})
    segments = [SegmentMetrics(**hold["segment"]) for hold in cell_run.holds]
    return ControllerRun(
        name=controller.name,
        columns=columns,
        segments=segments,
        wall_time=cell_run.wall_time,
        real_time_factor=cell_run.real_time_factor,
        events=cell_run.events,
        holds=cell_run.holds,
        replay_html=cell_run.replay_html,
    )


def run_scenario(
    name: str,
    scenario: Scenario,
    *,
    duration: float | None = None,
    progress: bool = False,
    meshcat=None,
) -> ScenarioRun:
    """Runs every controller of ``scenario`` (optionally shortened to ``duration``)."""
    controllers = scenario.controllers
    if progress:
        from tqdm.auto import tqdm

        controllers = tqdm(controllers, desc=name, unit="controller")
    runs = [
        simulate_controller(scenario, c, duration=duration, meshcat=meshcat, progress=progress)
        for c in controllers
    ]
    return ScenarioRun(name=name, scenario=scenario, runs=runs)
