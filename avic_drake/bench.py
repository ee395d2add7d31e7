"""``avic-drake bench``: every speed figure of issue 8, measured in one run.

Each figure is the median of its measurement's repeats (``avic_drake.benchmarking``,
``avic_drake.bench_cell``, ``avic_drake.sweep_scaling``), printed beside a description of
the machine and, with ``--json FILE``, written as one JSON document. The keys:

- ``fuzzy_us_per_call`` / ``skfuzzy_us_per_call``: one fuzzy inference (Eqs. 13-19), ours
  and scikit-fuzzy's ``ControlSystemSimulation`` (null where scikit-fuzzy is not installed);
- ``controller_step_us``: the AVIC controller diagram alone, per 1 kHz step;
- ``reduced_real_time_factor``: ``paper_6_2``, AVIC, the reduced Drake diagram;
- ``cell_real_time_factor``: ``trimming_cell``, AVIC, headless, no recording;
- ``batch_runs_per_second``: 3 s ``paper_6_1`` AVIC runs through the numpy batch engine;
- ``sweep_speedup_2_workers``: a 200-run sweep, serial wall time / 2 worker processes,
  beside ``parallel_capacity_2_workers``, the ceiling the machine allowed at that moment;
- ``peak_rss_mb``: the peak resident memory of this process and of its children.

No figure is asserted anywhere: these machines are noisy (a figure taken while other jobs
share the cores can be half of an idle machine's). ``--quick`` takes fewer repeats and
shorter workloads (a smoke run, not a measurement).

``--json FILE`` replaces only an earlier bench document (a JSON object holding
:data:`BENCH_MARKER_KEYS`), never another file, and writes it atomically (a temporary file
beside it, then ``os.replace``): an interrupted bench leaves the earlier document whole.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import resource
import sys
import tempfile
import time
from collections.abc import Callable

from avic_drake.benchmarking import machine_description
from avic_drake.errors import ConfigError, OutputFolderError
from avic_drake.run_folder import check_output_file
from avic_drake.yaml_strict import read_bytes

__all__ = ["BENCH_KEYS", "Measurement", "measurements", "run_bench"]


@dataclasses.dataclass(frozen=True)
class Measurement:
    """One figure: its key, unit, what it measures, and how (full and ``--quick``)."""

    key: str
    unit: str
    description: str
    measure: Callable[[], float | None]
    quick: Callable[[], float | None]


def measurements() -> list[Measurement]:
    """The figures, in the order they are printed (each import deferred to its call)."""
    from avic_drake import bench_cell, benchmarking, sweep_scaling

    return [
        Measurement(
            "fuzzy_us_per_call",
            "us",
            "one fuzzy inference, weighted average (Eqs. 13-19)",
            lambda: benchmarking.measure_fuzzy_us_per_call(),
            lambda: benchmarking.measure_fuzzy_us_per_call(calls=2000, repeats=3),
        ),
        Measurement(
            "skfuzzy_us_per_call",
            "us",
            "the same inference by scikit-fuzzy's ControlSystemSimulation (null if absent)",
            lambda: benchmarking.measure_skfuzzy_us_per_call(),
            lambda: benchmarking.measure_skfuzzy_us_per_call(calls=5, repeats=1),
        ),
        Measurement(
            "controller_step_us",
            "us",
            "AVIC controller diagram alone, per 1 kHz step (PI branch)",
            lambda: benchmarking.measure_controller_step_us(),
            lambda: benchmarking.measure_controller_step_us(duration=0.2, repeats=1),
        ),
        Measurement(
            "reduced_real_time_factor",
            "x",
            "paper_6_2, AVIC, reduced Drake diagram (simulated / wall time of AdvanceTo)",
            lambda: benchmarking.measure_reduced_real_time_factor(),
            lambda: benchmarking.measure_reduced_real_time_factor(repeats=1),
        ),
        Measurement(
            "cell_real_time_factor",
            "x",
            "trimming_cell, AVIC, headless, no recording (simulated / wall time of AdvanceTo)",
            lambda: bench_cell.measure_cell_real_time_factor(),
            lambda: bench_cell.measure_cell_real_time_factor(duration=0.5, repeats=1),
        ),
        Measurement(
            "batch_runs_per_second",
            "1/s",
            "3 s paper_6_1 AVIC runs through the numpy batch engine (N = 500 at once)",
            lambda: benchmarking.measure_batch_runs_per_second(),
            lambda: benchmarking.measure_batch_runs_per_second(n_runs=20, repeats=1),
        ),
        Measurement(
            "sweep_speedup_2_workers",
            "x",
            "200-run sweep: serial wall time / 2 worker processes",
            lambda: sweep_scaling.measure_sweep_speedup(workers=2, runs=200),
            lambda: sweep_scaling.measure_sweep_speedup(workers=2, runs=8),
        ),
        Measurement(
            "parallel_capacity_2_workers",
            "x",
            "the ceiling of any 2-worker speedup on this machine at that moment",
            lambda: sweep_scaling.measure_parallel_capacity(workers=2),
            lambda: sweep_scaling.measure_parallel_capacity(workers=2, loops=200_000),
        ),
    ]


#: Every key ``run_bench`` can report (``peak_rss_mb`` is always reported).
BENCH_KEYS = (
    "fuzzy_us_per_call",
    "skfuzzy_us_per_call",
    "controller_step_us",
    "reduced_real_time_factor",
    "cell_real_time_factor",
    "batch_runs_per_second",
    "sweep_speedup_2_workers",
    "parallel_capacity_2_workers",
    "peak_rss_mb",
)


#: The top-level keys that mark a JSON document as one ``run_bench`` wrote.
BENCH_MARKER_KEYS = ("machine", "quick", "figures")


def check_json_target(path: pathlib.Path, option: str = "--json") -> pathlib.Path:
    """The file a bench document for ``path`` is written to (a symbolic link's target);
    OutputFolderError, before anything is measured, unless ``path`` can be written
    (``check_output_file``) and is new or an earlier bench document."""
    check_output_file(path, option)
    target = pathlib.Path(os.path.realpath(path))
    if not os.path.lexists(target):
        return target
    try:
        document = json.loads(read_bytes(target, error=OutputFolderError, what="a JSON file"))
    except OutputFolderError as e:
        raise OutputFolderError(f"{option} {path}: {e}; bench replaces only its own") from None
    except ValueError:
        document = None
    if not (isinstance(document, dict) and all(k in document for k in BENCH_MARKER_KEYS)):
        raise OutputFolderError(
            f"{option} {path}: the file exists and is not a bench JSON (a JSON object with "
            f"{', '.join(BENCH_MARKER_KEYS)}); bench replaces only its own: choose a new file"
        )
    return target


def write_json_atomically(path: pathlib.Path, document: dict) -> None:
    """``document`` as ``path`` (indented JSON): written to a temporary file in the same
    folder, then renamed over ``path``, so ``path`` is the old file or the new, never half."""
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = path.stat().st_mode & 0o777 if path.exists() else 0o644
    fd, temp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.tmp-")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as file:
            file.write(json.dumps(document, indent=2) + "\n")
        os.chmod(temp, mode)
        os.replace(temp, path)
    except BaseException:
        pathlib.Path(temp).unlink(missing_ok=True)
        raise


def peak_rss_mb() -> float:
    """Peak resident set size of this process plus its largest child [MiB] (Linux: KiB)."""
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return (own + children) / 1024.0


def run_bench(
    *,
    only: list[str] | None = None,
    quick: bool = False,
    json_path: pathlib.Path | None = None,
    out=None,
) -> dict:
    """Measures the figures (``only`` a subset of BENCH_KEYS), prints each as it comes,
    writes ``json_path`` if given (checked first: OutputFolderError, before anything is
    measured, for a folder, a path under a file, an unwritable folder or an existing file
    that is not an earlier bench document; :func:`check_json_target`); returns the
    document ``{"machine", "figures", ...}``."""
    out = sys.stdout if out is None else out
    if json_path is not None:  # before anything is measured
        check_json_target(json_path)
    chosen = measurements()
    if only:
        unknown = sorted(set(only) - set(BENCH_KEYS))
        if unknown:
            raise ConfigError(
                f"--only: unknown key(s) {', '.join(unknown)} (known: {', '.join(BENCH_KEYS)})"
            )
        chosen = [m for m in chosen if m.key in only]
    machine = machine_description()
    print(
        f"machine: {machine['cpu']}, {machine['cores']} cores, load {machine['load_average']}",
        file=out,
    )
    figures: dict[str, float | None] = {}
    seconds: dict[str, float] = {}
    for measurement in chosen:
        start = time.perf_counter()
        value = (measurement.quick if quick else measurement.measure)()
        seconds[measurement.key] = time.perf_counter() - start
        figures[measurement.key] = None if value is None else float(value)
        shown = "n/a" if value is None else f"{value:.4g}"
        print(
            f"{measurement.key:<28} {shown:>10} {measurement.unit:<4} {measurement.description}",
            file=out,
            flush=True,
        )
    figures["peak_rss_mb"] = peak_rss_mb()
    print(
        f"{'peak_rss_mb':<28} {figures['peak_rss_mb']:>10.4g} MiB  peak resident memory", file=out
    )
    document = {
        "machine": machine | {"load_average_after": machine_description()["load_average"]},
        "quick": quick,
        "figures": figures,
        "seconds_per_measurement": seconds,
    }
    if json_path is not None:
        # Checked again: a file may have appeared there while the figures were measured.
        write_json_atomically(check_json_target(json_path), document)
        print(f"wrote {json_path}", file=out)
    return document
