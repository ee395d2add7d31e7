"""One way to fan runs out: serial, local worker processes, or a Dask distributed cluster.

``sweep``, ``compare`` and the tuner all hand a list of :class:`RunTask` (a scenario, the
``--set`` overrides to apply to it, the controller to run and the noise seed; all
picklable) to an :class:`Executor`, which splits it into chunks and calls a *run
function* on each chunk, where the chunk lands:

- :class:`SerialExecutor`: in this process;
- :class:`ProcessExecutor`: ``concurrent.futures.ProcessPoolExecutor`` with ``forkserver``
  workers (``spawn`` where forkserver is missing), never ``fork``: a forked child of a
  process that already runs Drake's or tqdm's threads may deadlock. Drake's own
  ``MonteCarloSimulation`` runs Python systems serially, hence processes;
- :class:`DaskExecutor`: ``distributed.Client(address)`` (``--dask ADDRESS``).

A run function maps a chunk (``list[RunTask]``) to a list of :class:`RunResult`, in order.
The default is :func:`~avic_drake.batched_runs.simulate_tasks_batched`: the reduced-plant
IC/AVIC tasks of a chunk through the batch engine (:mod:`avic_drake.batch`), one
``simulate_batch`` per (duration, period), and every other task (cells, baselines) through
:func:`~avic_drake.tasks.simulate_tasks` (the Drake diagram,
:func:`~avic_drake.simulation.simulate_controller`), which
``make_executor(run_function=simulate_tasks)`` (``--engine drake``) uses for all.
Chunks keep the per-task overhead (pickling, scheduling, one round trip) small: by default
each worker gets about four chunks, or the chunk size the run function's ``chunk_size``
attribute asks for (the batched function: one chunk per worker when most tasks batch).

Tasks, results and the Drake run function are :mod:`avic_drake.tasks`.

Reproducibility: every task carries its seed (``Scenario.random_seed``, which seeds the
sensor noise through the context), and a result depends only on its task, so serial,
process and Dask runs give bit-identical results (``RunResult.digest`` hashes the logged
forces; ``tests/test_executor.py``).
"""

import concurrent.futures
import math
import multiprocessing
import os
import time
from collections.abc import Sequence

from avic_drake.errors import ConfigError
from avic_drake.tasks import RunFunction, RunResult, RunTask
from avic_drake.validation import check_int

__all__ = [
    "DaskExecutor",
    "Executor",
    "ProcessExecutor",
    "SerialExecutor",
    "check_dask_address",
    "make_executor",
    "max_workers",
]

#: How long ``--dask ADDRESS`` waits for its scheduler before the command gives up [s].
DASK_CONNECT_TIMEOUT = 10.0


def max_workers() -> int:
    """The most local worker processes ``--workers`` may ask for: 4 per CPU."""
    return 4 * (os.cpu_count() or 1)


def check_dask_address(address: str) -> str:
    """``address`` if it has the form of a Dask scheduler address (``tcp://HOST:PORT``,
    ``HOST:PORT``, another known scheme); ConfigError naming it otherwise."""
    from distributed.comm.addressing import get_address_host_port, parse_address

    try:
        if parse_address(address, strict=False)[0] != "inproc":
            get_address_host_port(address, strict=False)
    except ValueError as e:
        raise ConfigError(
            f"--dask {address!r}: not a scheduler address like tcp://HOST:PORT ({e})"
        ) from None
    return address


def _chunks(tasks: Sequence[RunTask], size: int) -> list[list[RunTask]]:
    return [list(tasks[i : i + size]) for i in range(0, len(tasks), size)]


class Executor:
    """Runs chunks of tasks through a run function; subclasses say where.

    Use as a context manager (``with make_executor(workers=2) as ex:``) so that worker
    processes are started once and reused by every ``map`` call (the tuner calls it per
    candidate grid).
    """

    #: Parallel slots (for the default chunk size).
    workers: int = 1
    #: The run function ``map`` uses unless given one: a module-level function (picklable);
    #: None = :func:`~avic_drake.batched_runs.simulate_tasks_batched`.
    run_function: RunFunction | None = None

    def map(
        self,
        tasks: Sequence[RunTask],
        run_function: RunFunction | None = None,
        *,
        chunk_size: int | None = None,
        progress: bool = False,
        description: str = "runs",
    ) -> list[RunResult]:
        """Every task's results, in task order (a task yields one result per controller).

        ``run_function`` defaults to the executor's (``simulate_tasks_batched``, or the one
        given to :func:`make_executor`), so sweep, compare and the tuner switch engines with
        it. ``chunk_size`` defaults to ``run_function.chunk_size(tasks, workers)`` if the
        function has that attribute, else to about four chunks per worker.
        """
        run_function = run_function or self.run_function
        if run_function is None:
            from avic_drake.batched_runs import simulate_tasks_batched

            run_function = simulate_tasks_batched
        tasks = list(tasks)
        if not tasks:
            return []
        if chunk_size is None:
            hint = getattr(run_function, "chunk_size", None)
            if hint is not None:
                chunk_size = int(hint(tasks, self.workers))
            else:
                chunk_size = max(1, math.ceil(len(tasks) / (4 * self.workers)))
        if chunk_size < 1:
            raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
        chunks = _chunks(tasks, chunk_size)
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=len(tasks), desc=description, unit="run")
        try:
            outputs = self._map_chunks(run_function, chunks, bar)
        finally:
            if bar is not None:
                bar.close()
        return [result for output in outputs for result in output]

    def _map_chunks(self, run_function, chunks, bar) -> list[list[RunResult]]:
        raise NotImplementedError

    def close(self) -> None:
        """Releases workers (a no-op for the serial executor)."""

    def __enter__(self) -> "Executor":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None and issubclass(exc_type, KeyboardInterrupt):
            self.abort()  # Ctrl-C, SIGTERM, SIGHUP: do not wait for the running chunks
        else:
            self.close()

    def abort(self) -> None:
        """Stops at once, dropping work in progress (after an interrupt); else as close."""
        self.close()


class SerialExecutor(Executor):
    """Runs every chunk in this process, in order."""

    def _map_chunks(self, run_function, chunks, bar):
        outputs = []
        for chunk in chunks:
            outputs.append(run_function(chunk))
            if bar is not None:
                bar.update(len(chunk))
        return outputs


def _warm_up(_: int) -> int:
    """Imports the simulation stack in a worker (so the first chunk does not pay for it)."""
    import avic_drake.batched_runs  # noqa: F401
    import avic_drake.simulation  # noqa: F401

    return os.getpid()


class ProcessExecutor(Executor):
    """Local worker processes (forkserver, or spawn), started on first use and reused."""

    def __init__(self, workers: int, *, start_method: str | None = None):
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = workers
        methods = multiprocessing.get_all_start_methods()
        self.start_method = start_method or ("forkserver" if "forkserver" in methods else "spawn")
        if self.start_method == "fork":
            raise ValueError("start_method 'fork' is unsafe with Drake's threads; use forkserver")
        self._pool: concurrent.futures.ProcessPoolExecutor | None = None

    def start(self) -> "ProcessExecutor":
        """Starts the workers and imports pydrake in each (idempotent)."""
        if self._pool is None:
            context = multiprocessing.get_context(self.start_method)
            if self.start_method == "forkserver":
                # The fork server imports the stack once; each worker forks from it, warm.
                context.set_forkserver_preload(["avic_drake.simulation", "avic_drake.batched_runs"])
            self._pool = concurrent.futures.ProcessPoolExecutor(
                max_workers=self.workers, mp_context=context
            )
            list(self._pool.map(_warm_up, range(self.workers)))
        return self

    def _map_chunks(self, run_function, chunks, bar):
        pool = self.start()._pool
        futures = {pool.submit(run_function, chunk): i for i, chunk in enumerate(chunks)}
        outputs: list = [None] * len(chunks)
        for future in concurrent.futures.as_completed(futures):
            index = futures[future]
            outputs[index] = future.result()
            if bar is not None:
                bar.update(len(chunks[index]))
        return outputs

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def abort(self) -> None:
        """Terminates the workers (a SIGTERM sent to this process alone reaches none of
        them, and shutdown would wait for their chunks), then shuts the pool down."""
        if self._pool is not None:
            for process in list(getattr(self._pool, "_processes", {}).values()):
                if process.is_alive():
                    process.terminate()
        self.close()


class DaskExecutor(Executor):
    """A Dask distributed cluster: ``address`` of its scheduler, or a ``Client``.

    The workers need ``avic_drake`` importable (the same version) and its models; tasks
    carry loaded scenarios, so no scenario file has to exist on a worker.
    """

    def __init__(self, address=None, *, client=None):
        from distributed import Client

        if client is None and address is None:
            raise ValueError("DaskExecutor needs a scheduler address or a Client")
        self._own_client = client is None
        if client is None:
            try:
                client = Client(check_dask_address(address), timeout=DASK_CONNECT_TIMEOUT)
            except OSError as e:  # refused, unreachable, timed out
                detail = str(e).splitlines()[0] if str(e) else type(e).__name__
                raise ConfigError(
                    f"--dask {address}: cannot connect to the scheduler ({detail})"
                ) from None
        self._client = client
        workers = len(self._client.scheduler_info().get("workers", {}))
        self.workers = max(workers, 1)

    def _map_chunks(self, run_function, chunks, bar):
        from distributed import as_completed

        futures = [self._client.submit(run_function, chunk, pure=False) for chunk in chunks]
        index = {future.key: i for i, future in enumerate(futures)}
        outputs: list = [None] * len(chunks)
        for future in as_completed(futures):
            i = index[future.key]
            outputs[i] = future.result()
            if bar is not None:
                bar.update(len(chunks[i]))
        return outputs

    def close(self) -> None:
        if self._own_client:
            self._client.close()


def make_executor(
    *, workers: int = 1, dask: str | None = None, run_function: RunFunction | None = None
) -> Executor:
    """``--dask ADDRESS`` -> DaskExecutor; ``--workers N`` (N > 1) -> processes; else serial.

    ``run_function`` replaces the default
    :func:`~avic_drake.batched_runs.simulate_tasks_batched` for every ``map`` (e.g.
    :func:`simulate_tasks`, the Drake diagram for every task: ``--engine drake``).
    ConfigError for ``workers`` outside [1, :func:`max_workers`], a malformed Dask address
    or a scheduler that does not answer within DASK_CONNECT_TIMEOUT.
    """
    check_int(workers, "--workers", 1, max_workers(), why=f"4 per CPU, {os.cpu_count()} CPUs")
    if dask:
        executor: Executor = DaskExecutor(dask)
    else:
        executor = ProcessExecutor(workers) if workers > 1 else SerialExecutor()
    if run_function is not None:
        executor.run_function = run_function
    return executor


def timed_map(executor: Executor, tasks: Sequence[RunTask], **kwargs) -> tuple[list, float]:
    """``executor.map(tasks, **kwargs)`` and its wall time [s]."""
    start = time.perf_counter()
    results = executor.map(tasks, **kwargs)
    return results, time.perf_counter() - start
