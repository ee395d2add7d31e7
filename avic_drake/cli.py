"""Command line: ``avic-drake run NAME_OR_PATH [--output DIR] [--set KEY=VALUE ...]``,
``avic-drake check NAME_OR_PATH [--set KEY=VALUE ...]``, ``avic-drake probe [NAME]``,
``avic-drake list``, ``avic-drake sweep SPEC.yaml`` and ``avic-drake compare [MATRIX]``.

This module imports little at its top (errors, run_guard: about 12 ms); argparse, pydrake,
numpy and the scenario code (about 0.8 s) are imported under ``run_guarded``, the heavy ones
with Ctrl-C held back until they are done (:data:`COMMAND_MODULES`,
``deferred_signals.signals_deferred``), so a Ctrl-C after the interpreter has started ends
with exit 130 and one line, not a traceback of the imports.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import pathlib
import sys
from collections.abc import Iterator
from typing import TYPE_CHECKING

from avic_drake.bounds import long_run_note
from avic_drake.deferred_signals import signals_deferred
from avic_drake.errors import ConfigError
from avic_drake.run_guard import SimulationClock, run_guarded

# One BLAS thread per process, set before numpy is first imported (a user's own setting
# wins). The package's linear algebra is small (the sampled check's loops have at most a
# few hundred states), and OpenBLAS's threads spin against each other, against the
# --workers processes (which inherit it) and against anything else on a loaded machine:
# `check trimming_cell --set sensor.delay=0.1` took 146 s beside two busy cores, 16 s with
# one thread (12.7 s on an idle machine either way).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

if TYPE_CHECKING:
    import argparse

    from avic_drake.executor import Executor
    from avic_drake.run_folder import FolderKind, RunFolder

#: The heavy modules each command imports (pydrake, numpy, matplotlib behind them), imported
#: first with Ctrl-C held back.
COMMAND_MODULES = {
    "run": ("avic_drake.scenario", "avic_drake.simulation", "avic_drake.outputs"),
    "check": ("avic_drake.scenario", "avic_drake.control.sampled_stability"),
    "probe": ("avic_drake.scenario", "avic_drake.cell.probe"),
    "list": ("avic_drake.scenario",),
    "sweep": ("avic_drake.executor", "avic_drake.sweep_spec", "avic_drake.plotting_sweep"),
    "compare": ("avic_drake.executor", "avic_drake.comparison", "avic_drake.comparison_report"),
    "bench": ("avic_drake.bench",),
}

#: Errors that are the user's input, reported in one line with exit code 2: every
#: configuration error of the package derives from ConfigError.
USER_ERRORS = (ConfigError,)


def _parser() -> argparse.ArgumentParser:
    import argparse

    class OneLineParser(argparse.ArgumentParser):
        """A usage error is a ConfigError: one ``avic-drake: error:`` line and exit 2, as
        for any other bad input (argparse prints its usage block and a line of its own)."""

        def error(self, message: str):
            command = self.prog.split(" ", 1)[1] if " " in self.prog else ""
            where = f"{command}: " if command else ""
            raise ConfigError(f"{where}{message} (see {self.prog} --help)")

    parser = OneLineParser(
        prog="avic-drake",
        description="Adaptive variable impedance control (Fuzzy-PI) for a trimming cell.",
    )
    commands = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    run = commands.add_parser("run", help="run every controller of a scenario")
    run.add_argument("scenario", help="a built-in name (see `avic-drake list`) or a YAML file")
    run.add_argument(
        "--output", type=pathlib.Path, default=None, help="output folder (default: runs/NAME)"
    )
    run.add_argument(
        "--duration",
        type=float,
        default=None,
        help="simulate only this long [s] (smoke runs); the same as --set duration=X",
    )
    _add_override_arguments(run)
    run.add_argument(
        "--meshcat",
        action="store_true",
        help="serve a live Meshcat view of a trimming-cell run and print its URL",
    )
    commands.add_parser("list", help="list the built-in scenarios")
    probe = commands.add_parser(
        "probe", help="a cell scenario's panel: stiffness at each support point, first modes"
    )
    probe.add_argument(
        "scenario",
        nargs="?",
        default="trimming_cell_flexible",
        help="a built-in name or a YAML file with a TrimmingCell (default: %(default)s)",
    )
    probe.add_argument(
        "--force",
        type=float,
        default=None,
        help=(
            "push force at each support point [N] (default: the supervisor's hold force); "
            "at least 1e-6 N and at most what keeps every panel joint within its limits "
            "(trimming_cell: 90 N at support_point_1, 30 N at support_point_2), else exit 2"
        ),
    )
    check = commands.add_parser(
        "check", help="print the sampled-loop stability margins of every controller"
    )
    check.add_argument("scenario", help="a built-in name (see `avic-drake list`) or a YAML file")
    _add_override_arguments(check)
    _add_sweep_parsers(commands)
    bench = commands.add_parser(
        "bench", help="measure every speed figure (medians of repeats) and describe the machine"
    )
    bench.add_argument("--json", type=pathlib.Path, default=None, help="also write them here")
    bench.add_argument(
        "--only", default=None, metavar="KEY,KEY", help="only these figures (comma-separated)"
    )
    bench.add_argument(
        "--quick", action="store_true", help="few repeats, short workloads (a smoke run)"
    )
    return parser


def check(
    scenario: str, *, sets: list[str] | None = None, override_yaml: list[str] | None = None
) -> None:
    """Prints the margins table of every controller, mode and k_e, and a summary line.

    The scenario is loaded (and overridden) without the sampled-loop check, so the table is
    printed for a failing one too; then the check runs and raises the same one-line
    ScenarioError as ``run`` would at load.
    """
    from avic_drake.control.sampled_stability import (
        MIN_DECAY_RATE,
        format_margins,
        hidden_pole_notes,
    )
    from avic_drake.scenario import load_scenario

    name, loaded = load_scenario(
        scenario, check_stability=False, sets=sets or [], yaml_texts=override_yaml or []
    )
    margins = loaded.stability_margins()
    print(f"{name}: {loaded.description}")
    print(format_margins(margins))
    failing = [m for m in margins if not m.passes(MIN_DECAY_RATE)]
    refused = failing or loaded.refusals()
    loops = len({(m.controller, m.mode) for m in margins})
    for note in hidden_pole_notes(margins) + loaded.notes() + loaded.settling_notes():
        print(f"note: {note}")
    # The verdict is the last line.
    print(
        f"{name}: {len(margins) - len(failing)}/{len(margins)} margins pass "
        f"({loops} controller modes, {len({m.stiffness for m in margins})} stiffnesses); "
        + ("stable" if not refused else "REFUSED")
    )
    loaded.validate()


#: --engine choices: the executor's run function.
ENGINES = ("batch", "drake")


def _run_function(engine: str):
    """The executor run function of ``--engine`` (None: the default, batched)."""
    if engine not in ENGINES:
        raise ValueError(f"--engine must be one of {ENGINES}, got {engine!r}")
    if engine == "drake":
        from avic_drake.tasks import simulate_tasks

        return simulate_tasks
    return None


def _add_override_arguments(parser: argparse.ArgumentParser) -> None:
    """``--set KEY=VALUE`` and ``--override-yaml TEXT``, the same for every scenario command."""
    parser.add_argument(
        "--set",
        dest="sets",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one scenario field, e.g. controllers[1].switch.threshold=0.5 (YAML "
        "value; repeatable; applied after --override-yaml)",
    )
    parser.add_argument(
        "--override-yaml",
        dest="override_yaml",
        action="append",
        default=[],
        metavar="TEXT",
        help="YAML text merged over the scenario, e.g. '{duration: 0.5}' (repeatable)",
    )


def _add_fan_out(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="local worker processes (default: the CPU count; 1 = in this process)",
    )
    parser.add_argument(
        "--dask", default=None, metavar="ADDRESS", help="run on this Dask scheduler instead"
    )
    parser.add_argument(
        "--engine",
        choices=ENGINES,
        default="batch",
        help="batch (default): reduced-plant IC/AVIC runs through the numpy batch engine, "
        "the rest on the Drake diagram; drake: every run on the Drake diagram",
    )


def _add_sweep_parsers(commands) -> None:
    sweep = commands.add_parser("sweep", help="run grid or random variants of a scenario")
    sweep.add_argument("spec", type=pathlib.Path, help="a sweep spec (YAML, see sweep_spec.py)")
    sweep.add_argument(
        "--output", type=pathlib.Path, default=None, help="output folder (default: runs/sweep_SPEC)"
    )
    _add_fan_out(sweep)
    compare = commands.add_parser(
        "compare", help="every controller over a scenario matrix, baselines tuned on half of it"
    )
    compare.add_argument(
        "matrix", nargs="?", default="default", help="a built-in matrix name or a YAML file"
    )
    compare.add_argument(
        "--output", type=pathlib.Path, default=None, help="output folder (default: runs/compare)"
    )
    compare.add_argument(
        "--gains",
        type=pathlib.Path,
        default=None,
        help="tuned_gains.yaml of an earlier compare: skip tuning and use these gains",
    )
    compare.add_argument(
        "--seed",
        type=int,
        default=None,
        help="noise seed of the first scenario, in place of the matrix's `seed` (scenario i "
        "gets SEED + i): the same comparison on other noise draws",
    )
    compare.add_argument(
        "--include-training",
        action="store_true",
        help="also run (and report) the training half",
    )
    _add_fan_out(compare)


@contextlib.contextmanager
def _fan_out_into(
    output: pathlib.Path, kind: FolderKind, *, workers: int, dask: str | None, engine: str
) -> Iterator[tuple[Executor, RunFolder]]:
    """The executor and the output folder of ``sweep`` and ``compare``: the folder checked
    (``kind``'s rules, as ``run`` checks its own) before the options and any Dask scheduler,
    both before anything runs; the caller commits the folder when every file is written."""
    from avic_drake.executor import make_executor
    from avic_drake.run_folder import RunFolder, check_output_folder

    check_output_folder(output, kind)
    with (
        make_executor(workers=workers, dask=dask, run_function=_run_function(engine)) as executor,
        RunFolder(output, kind=kind) as folder,
    ):
        yield executor, folder


def sweep_command(
    spec: pathlib.Path,
    *,
    output: pathlib.Path | None = None,
    workers: int = 1,
    dask: str | None = None,
    engine: str = "batch",
) -> pathlib.Path:
    """Runs a sweep spec; writes DIR/sweep.csv and DIR/sweep.png, prints the table.

    The spec (every variant), the output folder (``run``'s rules: a sweep replaces only its
    own folder, sweep_spec.SWEEP_FOLDER) and the fan-out options are checked before anything
    runs; the folder's files appear only when all are written (run_folder.RunFolder).
    """
    from avic_drake.plotting_sweep import plot_sweep_summary
    from avic_drake.sweep_spec import (
        SWEEP_FOLDER,
        format_sweep_table,
        load_sweep_spec,
        run_sweep_spec,
        write_sweep_csv,
    )

    loaded, scenario = load_sweep_spec(spec)
    output = output or pathlib.Path("runs") / f"sweep_{spec.stem}"
    with _fan_out_into(output, SWEEP_FOLDER, workers=workers, dask=dask, engine=engine) as (
        executor,
        folder,
    ):
        rows = run_sweep_spec(loaded, scenario, executor=executor, progress=sys.stderr.isatty())
        parameters = [p.path for p in loaded.parameters]
        print(format_sweep_table(rows, parameters))
        write_sweep_csv(rows, folder.path("sweep.csv"))
        figure = plot_sweep_summary(rows, parameters)
        figure.savefig(folder.path("sweep.png"), dpi=110)
        for name in folder.commit():
            print(f"wrote {output / name}")
    return output


def compare_command(
    matrix: str = "default",
    *,
    output: pathlib.Path | None = None,
    workers: int = 1,
    dask: str | None = None,
    gains: pathlib.Path | None = None,
    include_training: bool = False,
    engine: str = "batch",
    seed: int | None = None,
) -> pathlib.Path:
    """Tunes the baselines on the training half, runs the test half, writes DIR/comparison.*

    The matrix, the gains, the run count, the output folder (a comparison replaces only its
    own folder, comparison_report.COMPARISON_FOLDER) and the fan-out options are checked
    before anything runs; the folder's files appear only when all are written.
    """
    from avic_drake.comparison import (
        apply_gains,
        load_gains,
        load_matrix,
        run_comparison,
        tuning_notes,
    )
    from avic_drake.comparison_report import COMPARISON_FOLDER, format_markdown, write_comparison

    given = load_gains(gains) if gains is not None else None
    # With the gains: a scenario `set` that overrides one is refused here, before the output
    # folder and the workers are set up (run_comparison checks it too).
    loaded, base = load_matrix(
        matrix, tune=given is None, include_training=include_training, seed=seed, gains=given
    )
    if given is not None:
        # A name or path that does not fit, before anything runs.
        apply_gains(base, given, where=f"--gains {gains}")
    output = output or pathlib.Path("runs") / "compare"
    with _fan_out_into(output, COMPARISON_FOLDER, workers=workers, dask=dask, engine=engine) as (
        executor,
        folder,
    ):
        result = run_comparison(
            loaded,
            base,
            executor=executor,
            gains=given,
            progress=sys.stderr.isatty(),
            include_training=include_training,
        )
        for note in tuning_notes(result):
            print(f"avic-drake: note: {note}", file=sys.stderr)
        print(format_markdown(result))
        write_comparison(result, folder.staging)
        for name in folder.commit():
            print(f"wrote {output / name}")
    return output


def run(
    scenario: str,
    *,
    output: pathlib.Path | None = None,
    duration: float | None = None,
    meshcat: bool = False,
    sets: list[str] | None = None,
    override_yaml: list[str] | None = None,
    clock: SimulationClock | None = None,
) -> pathlib.Path:
    """Loads and runs ``scenario``, writes its outputs, prints its table; returns the folder.

    ``meshcat``: start a live Meshcat server (printing its URL) for trimming-cell runs;
    without it a cell run is headless and still writes replay_<controller>.html. ``sets``
    and ``override_yaml`` override scenario fields (see ``apply_overrides``); ``duration``
    is ``--set duration=X``.
    """
    from avic_drake.outputs import format_metrics_table, write_outputs
    from avic_drake.run_folder import RunFolder
    from avic_drake.scenario import ScenarioError, load_scenario
    from avic_drake.simulation import run_scenario
    from avic_drake.validation import check_range

    sets = list(sets or [])
    if duration is not None:
        check_range(duration, "--duration", 0.0, lo_open=True, unit="s", error=ScenarioError)
        sets.insert(0, f"duration={duration!r}")
    # The overrides apply before the scenario is validated: the cost checked is the run's.
    name, loaded = load_scenario(scenario, sets=sets, yaml_texts=override_yaml or [])
    notes = loaded.notes() + loaded.ringing_notes()
    long_run = long_run_note(loaded.run_cost())
    for note in [*notes, long_run] if long_run else notes:
        print(f"avic-drake: note: {note}", file=sys.stderr)
    output = output or pathlib.Path("runs") / name
    # The folder is checked and locked before anything is simulated; its files appear
    # only when the whole run is written (avic_drake.run_folder).
    with RunFolder(output) as folder:
        live = None
        if meshcat and not loaded.environment.has_geometry:
            print(
                f"avic-drake: --meshcat: {name} runs the reduced 1-D plant, which has no "
                "geometry to show; running headless",
                file=sys.stderr,
            )
        elif meshcat:
            from avic_drake.visualization import StartLiveMeshcat

            live = StartLiveMeshcat()
        result = run_scenario(name, loaded, progress=sys.stderr.isatty(), meshcat=live, clock=clock)
        print(f"{name}: {loaded.description}")
        print(format_metrics_table(result))
        for path in write_outputs(result, output, folder=folder):
            print(f"wrote {path}")
    return output


def probe(scenario: str, *, force: float | None = None) -> None:
    """Prints the panel's support stiffness and first modal frequencies (avic_drake.cell.probe)."""
    from avic_drake.cell.config import TrimmingCell
    from avic_drake.cell.probe import ProbePanel
    from avic_drake.scenario import ScenarioError, load_scenario
    from avic_drake.validation import check_positive

    name, loaded = load_scenario(scenario)
    if not isinstance(loaded.environment, TrimmingCell):
        raise ScenarioError(f"probe: {name} has no TrimmingCell environment (no panel to probe)")
    if force is not None:
        check_positive(force, "--force", unit="N", error=ScenarioError)
    probed = ProbePanel(loaded.environment, force=force)  # a refused force prints nothing
    print(f"{name}: {loaded.description}")
    print(probed.format())


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``avic-drake`` console script."""
    clock = SimulationClock()

    def body() -> None:
        # Parsed inside run_guarded too: a Ctrl-C anywhere is one line and exit 130, and a
        # usage error one line and exit 2 (OneLineParser).
        args = _parser().parse_args(argv)
        with signals_deferred():
            for module in COMMAND_MODULES.get(args.command, ()):
                importlib.import_module(module)
        if args.command == "probe":
            probe(args.scenario, force=args.force)
        elif args.command == "sweep":
            sweep_command(
                args.spec,
                output=args.output,
                workers=args.workers,
                dask=args.dask,
                engine=args.engine,
            )
        elif args.command == "bench":
            from avic_drake.bench import run_bench

            only = [key.strip() for key in args.only.split(",")] if args.only else None
            run_bench(only=only, quick=args.quick, json_path=args.json)
        elif args.command == "compare":
            compare_command(
                args.matrix,
                output=args.output,
                workers=args.workers,
                dask=args.dask,
                gains=args.gains,
                include_training=args.include_training,
                engine=args.engine,
                seed=args.seed,
            )
        elif args.command == "list":
            from avic_drake.scenario import builtin_scenarios, load_scenario

            scenarios = builtin_scenarios()
            width = max(map(len, scenarios))
            for name, path in scenarios.items():
                _, scenario = load_scenario(str(path))
                print(f"{name:<{width}}  {scenario.description}")
        elif args.command == "check":
            check(args.scenario, sets=args.sets, override_yaml=args.override_yaml)
        else:
            run(
                args.scenario,
                output=args.output,
                duration=args.duration,
                meshcat=args.meshcat,
                sets=args.sets,
                override_yaml=args.override_yaml,
                clock=clock,
            )

    # Exit codes (avic_drake.errors): 0 ok, 2 bad input, 3 diverged, 130 interrupted.
    return run_guarded(body, clock=clock)


if __name__ == "__main__":
    sys.exit(main())
