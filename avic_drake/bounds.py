"""Bounds on what one run may cost: control steps, delay buffers, centroid grids, input files.

Every accepted scenario finishes in bounded time and memory. The limits, and the measured
costs behind them (this 2-core machine):

- **Control steps** per controller: ``duration / control_period <= MAX_CONTROL_STEPS``
  (2e6: 2000 s at 1 kHz). Each step logs one row of about 10 (reduced) to 40 (cell) float
  columns, so the bound keeps a run's log under 2e6 x 40 x 8 B = 640 MB in memory. The reduced
  plant costs about 33 us (IC) to 65 us (AVIC) per step with the watchdog
  (``simulate_controller`` on paper_6_1 over 10 s at load 2.9: 0.33 s and 0.65 s; the
  watchdog, checking every 10 periods, adds about 5 %), so its largest run takes about 2
  minutes per controller, 4 under load (SECONDS_PER_STEP keeps the loaded figure); the cell
  costs about 1.6 ms per step (real-time factor 0.62 at 1 kHz), about 55 minutes per
  controller.
- **Sensor delay**: ``round(delay / control_period) <= MAX_DELAY_SAMPLES`` (100 samples,
  0.1 s at 1 kHz). The delay line lives in the discrete state, and the sampled stability
  check that every load runs (``control/sampled_stability.py``) gives each delay sample a
  state of the closed-loop matrix it eigen-decomposes for every mode and k_e. Its cost grows
  with the cube of the delay: ``avic-drake check trimming_cell`` took 8.5 s at 0.1 s of
  delay, 41 s at 0.2 s, and more than a minute at 0.5 s (until this bound, a load that
  looked hung). A force loop behind 100 periods of dead time has a usable bandwidth below
  0.3 / (100 T), 3 rad/s at 1 kHz: no supporting force is held that way.
- **Centroid grid**: ``fuzzy.centroid_resolution <= MAX_CENTROID_RESOLUTION`` (10 001): the
  (7, n) membership matrix is 0.56 MB and every inference sums over it.
- **Sweeps and comparisons**, all their runs together (variants x repeats x controllers,
  or candidates x scenarios): at most ``MAX_TOTAL_RUNS`` runs (1e5: each is a task and a
  result row in memory, and its configuration is validated before anything runs, about
  4 ms a variant of IC and AVIC, 8.5 ms until the fuzzy rule file was parsed once per text)
  and ``MAX_TOTAL_STEPS`` control steps (2e8: 100 runs at the per-run bound, about 7 h on
  the reduced plant's diagram at SECONDS_PER_STEP, minutes batched). The run count is
  checked from the spec's sizes before any variant is built (``count: 1e9`` never becomes an
  array), the steps once every variant's duration and period are known.
- **Input files** (scenarios, fuzzy rule files, sweep specs, comparison matrices, --gains
  files, cell model directives and the model files they add): a regular file of at most
  ``MAX_INPUT_BYTES`` (16 MB; the largest shipped one, flexible_panel.sdf, is 21 kB),
  checked before it is opened (``yaml_strict.check_input_file``), so ``/dev/zero`` cannot
  fill memory and a named pipe cannot hang a load.
- **Times and forces** of the inputs: no run lasts longer than ``MAX_RUN_TIME`` (2e4 s:
  MAX_CONTROL_STEPS at the largest control period of either plant, 0.01 s), so a schedule's
  breakpoints and the cell's milling times are at most that; breakpoints are at least
  ``MIN_SCHEDULE_SPACING`` (1e-6 s, a thousandth of the 1 kHz period) apart, so the
  zero-order-hold trajectory Drake samples (``systems/schedule_source.py``) keeps them in
  order, and at most ``MAX_SCHEDULE_POINTS`` (1000) per schedule; every force input (f_d,
  the cell's hold force and limits, panel pushes, the sensor's noise) is at most
  ``MAX_FORCE`` (1e5 N, ten tonnes-force: no supported panel survives it) in magnitude, so
  no product of forces and velocities overflows a float mid-run.
- **Long runs** start with a note on stderr (``avic-drake: note: ...``) giving the
  estimated wall time and log size when the estimate exceeds ``LONG_RUN_NOTE_SECONDS``
  (10 minutes): the largest cell run is about 55 minutes per controller.
"""

import dataclasses
import math

from avic_drake.errors import RunCostError

#: Control steps one controller's run may take (duration / control_period).
MAX_CONTROL_STEPS = 2_000_000
#: Samples of the sensor's transport-delay line (round(delay / control_period)).
MAX_DELAY_SAMPLES = 100
#: Output-universe samples of the fuzzy centroid defuzzification.
MAX_CENTROID_RESOLUTION = 10_001
#: Runs of one sweep or comparison (every variant, repeat and controller).
MAX_TOTAL_RUNS = 100_000
#: Control steps of one sweep or comparison, all its runs together.
MAX_TOTAL_STEPS = 200_000_000
#: Bytes of one input file (scenario, rule file, sweep spec, matrix, gains, model file).
MAX_INPUT_BYTES = 16_000_000

#: Largest control period of either plant [s] (ReducedEnvironment and TrimmingCell: (0, 0.01]).
MAX_CONTROL_PERIOD = 0.01
#: Longest run of any scenario [s]: MAX_CONTROL_STEPS at MAX_CONTROL_PERIOD.
MAX_RUN_TIME = MAX_CONTROL_STEPS * MAX_CONTROL_PERIOD
#: Least spacing of two consecutive schedule breakpoints [s].
MIN_SCHEDULE_SPACING = 1e-6
#: Most breakpoints of one schedule: each is a segment of the metrics table and of the
#: plots, and each stiffness a k_e the sampled check analyses (30 000 hung a 0.05 s run's
#: load; 1000 cost about 15 s of plotting and 5 s of checking).
MAX_SCHEDULE_POINTS = 1000
#: Largest magnitude of any force input [N] (desired force, hold force, limits, pushes).
MAX_FORCE = 1e5
#: Why, in a message on MAX_FORCE.
FORCE_WHY = "the largest force input; avic_drake.bounds"
#: Largest target mass [N s²/m] and damping [N s/m] of an impedance: at b = 1e9 even
#: MAX_FORCE moves the pad 0.1 mm/s, far past any force-tracking use, while 1e20 overflowed
#: the robust schedule to a nan damping at the first step (exit 3 after ``check`` passed; a
#: fresh audit).
MAX_IMPEDANCE = 1e9
#: Why, in a message on MAX_IMPEDANCE.
IMPEDANCE_WHY = "the largest target mass or damping; avic_drake.bounds"
#: Estimated wall time above which ``avic-drake run`` notes the cost before it starts [s].
LONG_RUN_NOTE_SECONDS = 600.0

#: Measured wall time per control step [s] (see the module docstring).
SECONDS_PER_STEP = {"reduced": 1.25e-4, "cell": 1.6e-3}
#: Logged columns per step (bytes per row = 8 x columns).
LOG_COLUMNS_PER_STEP = {"reduced": 9, "cell": 40}


@dataclasses.dataclass(frozen=True)
class RunCost:
    """What a run will cost: control steps per controller, estimated wall time and log size."""

    steps: float
    controllers: int
    wall_time: float  # [s], all controllers
    log_bytes: float  # per controller, in memory

    def describe(self) -> str:
        return (
            f"{self.steps:.3g} control steps x {self.controllers} controller(s), about "
            f"{duration_text(self.wall_time)} and {_bytes_text(self.log_bytes)} of log "
            "per controller"
        )


def long_run_note(cost: RunCost) -> str | None:
    """A line on a run whose estimated wall time exceeds LONG_RUN_NOTE_SECONDS, else None."""
    if not cost.wall_time > LONG_RUN_NOTE_SECONDS:
        return None
    return (
        f"a long run: {cost.describe()} (estimated; more than "
        f"{duration_text(LONG_RUN_NOTE_SECONDS)}); Ctrl-C stops it, writing nothing"
    )


def duration_text(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.3g} s"
    if seconds < 7200:
        return f"{seconds / 60:.3g} min"
    return f"{seconds / 3600:.3g} h"


def _bytes_text(size: float) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if size >= scale:
            return f"{size / scale:.3g} {unit}"
    return f"{size:.0f} B"


def control_steps(duration: float, period: float) -> float:
    """duration / period, as a float (inf for an infinite duration)."""
    return duration / period


def estimate_run_cost(
    duration: float, period: float, *, controllers: int = 1, plant: str = "reduced"
) -> RunCost:
    """The cost of simulating ``controllers`` controllers for ``duration`` at ``period``."""
    steps = control_steps(duration, period)
    return RunCost(
        steps=steps,
        controllers=controllers,
        wall_time=steps * controllers * SECONDS_PER_STEP[plant],
        log_bytes=steps * 8.0 * LOG_COLUMNS_PER_STEP[plant],
    )


def check_run_cost(
    duration: float,
    period: float,
    *,
    controllers: int = 1,
    plant: str = "reduced",
    field: str = "duration",
    max_steps: int = MAX_CONTROL_STEPS,
) -> RunCost:
    """The run's cost; RunCostError naming ``field`` if it exceeds ``max_steps`` per controller."""
    if not (math.isfinite(duration) and duration > 0):
        raise RunCostError(f"{field} must be finite and > 0 [s], got {duration}")
    if not (math.isfinite(period) and period > 0):
        raise RunCostError(f"control_period must be finite and > 0 [s], got {period}")
    cost = estimate_run_cost(duration, period, controllers=controllers, plant=plant)
    if cost.steps > max_steps:
        raise RunCostError(
            f"{field} = {duration:g} s at control_period = {period:g} s is "
            f"{cost.describe()}; the limit is {max_steps:.3g} steps per controller "
            f"({max_steps * period:g} s at this period): shorten {field} or lengthen "
            "control_period"
        )
    return cost


def check_total_runs(runs: int, sizes: str, *, what: str = "sweep") -> int:
    """``runs`` (described by ``sizes``, e.g. "parameters[0].count = 2000000 x 2
    controller(s)") within MAX_TOTAL_RUNS; RunCostError naming the sizes and the bound."""
    if runs > MAX_TOTAL_RUNS:
        raise RunCostError(
            f"the {what} is {sizes} = {runs:.3g} runs; the limit is {MAX_TOTAL_RUNS:.3g} runs "
            f"per {what}: shrink it or split it into several"
        )
    return runs


def check_total_steps(
    steps: float, runs: int, *, plant: str = "reduced", what: str = "sweep"
) -> float:
    """``steps`` control steps over ``runs`` runs within MAX_TOTAL_STEPS; RunCostError
    giving the total, its estimated wall time and the bound."""
    wall_time = steps * SECONDS_PER_STEP[plant]
    if not steps <= MAX_TOTAL_STEPS:
        raise RunCostError(
            f"the {what}'s {runs} runs take {steps:.3g} control steps in all, about "
            f"{duration_text(wall_time)} on one core; the limit is {MAX_TOTAL_STEPS:.3g} "
            f"steps per {what}: shorten the runs (duration), or shrink or split the {what}"
        )
    return steps


def check_delay_samples(delay: float, period: float, *, field: str = "sensor.delay") -> int:
    """round(delay / period), bounded by MAX_DELAY_SAMPLES; RunCostError naming ``field``."""
    samples = delay / period
    if not math.isfinite(samples) or samples > MAX_DELAY_SAMPLES + 0.5:
        raise RunCostError(
            f"{field} = {delay:g} s is {samples:.3g} samples at control_period = {period:g} s; "
            f"the delay line and the sampled stability check hold at most {MAX_DELAY_SAMPLES} "
            f"samples ({MAX_DELAY_SAMPLES * period:g} s)"
        )
    return int(round(samples))
