"""SIGTERM and SIGHUP end a command as Ctrl-C does: its clean-up runs, one line, 128 + signal.

Python's default for SIGTERM and SIGHUP ends the process at once, which left the hidden
staging folder (``.o.tmp-XXXX``) beside the target and, for ``compare --workers N``, kept the
worker processes running their chunks. An interrupt after the folder was committed says so.
"""

import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

from avic_drake import cli
from avic_drake.errors import Terminated, exit_code
from avic_drake.run_folder import RunFolder
from avic_drake.run_guard import interrupted_message, run_guarded

ENV = os.environ | {"PYTHONPATH": str(pathlib.Path(cli.__file__).parent.parent)}


def _start(tmp_path: pathlib.Path, *argv: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "avic_drake.cli", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
        cwd=tmp_path,
    )


def _wait_for(condition, what: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def _descendants(pid: int) -> set[int]:
    """Every live process below ``pid`` (from /proc's parent links)."""
    parents: dict[int, int] = {}
    for stat in pathlib.Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if fields[0] != "Z":
            parents[int(stat.parent.name)] = int(fields[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {child for child, parent in parents.items() if parent in frontier}
        found |= frontier
    return found


class _Lines:
    """A stream run_guarded prints into: each write appended to ``lines``."""

    def __init__(self, lines: list[str]):
        self.lines = lines

    def write(self, text: str) -> None:
        self.lines.append(text)

    def flush(self) -> None:
        pass


def _staging(tmp_path: pathlib.Path) -> list[pathlib.Path]:
    return sorted(tmp_path.glob(".o.*-*"))


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_a_signal_mid_run_deletes_the_staging_folder_and_says_so(tmp_path, signum) -> None:
    process = _start(tmp_path, "run", "paper_6_1", "--duration", "60", "--output", "o")
    _wait_for(lambda: _staging(tmp_path), "the staging folder")
    time.sleep(0.5)  # into the simulation
    process.send_signal(signum)
    out, err = process.communicate(timeout=60)
    name = signal.Signals(signum).name
    assert process.returncode == 128 + signum, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"avic-drake: terminated by {name} at t = ")
    assert lines[0].endswith("nothing written"), lines
    assert _staging(tmp_path) == [] and not (tmp_path / "o").exists()


def test_sigterm_stops_the_workers_instead_of_waiting_for_their_runs(tmp_path) -> None:
    # Two runs of 600 simulated seconds on the Drake diagram, one per worker: minutes each.
    (tmp_path / "long.yaml").write_text(
        "scenario: paper_6_1\nmode: grid\nduration: 600.0\nparameters:\n"
        "  - {path: environment.control_period, values: [0.001, 0.002]}\n"
    )
    process = _start(
        tmp_path, "sweep", "long.yaml", "--workers", "2", "--engine", "drake", "--output", "o"
    )
    _wait_for(lambda: _staging(tmp_path), "the staging folder", 120.0)
    _wait_for(lambda: len(_descendants(process.pid)) >= 3, "the worker processes", 120.0)
    time.sleep(3.0)  # both workers busy with their run
    workers = _descendants(process.pid)
    sent = time.monotonic()
    process.send_signal(signal.SIGTERM)
    out, err = process.communicate(timeout=300)
    assert process.returncode == 143, err
    assert time.monotonic() - sent < 20.0  # not the rest of the runs
    assert err.strip().splitlines()[-1].startswith("avic-drake: terminated by SIGTERM"), err
    _wait_for(lambda: not (workers & _descendants(1)), "the workers to exit", 30.0)
    assert _staging(tmp_path) == [] and not (tmp_path / "o").exists()


def test_terminated_exits_with_128_plus_the_signal() -> None:
    assert exit_code(Terminated(signal.SIGTERM)) == 143
    assert exit_code(Terminated(signal.SIGHUP)) == 129
    assert isinstance(Terminated(signal.SIGTERM), KeyboardInterrupt)  # every clean-up runs


def test_an_interrupt_after_the_commit_does_not_say_nothing_written(tmp_path) -> None:
    lines: list[str] = []
    stream = _Lines(lines)

    def body() -> None:
        with RunFolder(tmp_path / "o") as folder:
            folder.path("metrics.json").write_text('{"manifest": ["metrics.json"]}')
            folder.commit()
        raise KeyboardInterrupt  # e.g. during the summary printed after the swap

    assert run_guarded(body, stream=stream) == 130
    message = "".join(lines).strip()
    assert message.endswith(f"after {tmp_path / 'o'} was written whole"), message
    assert (tmp_path / "o" / "metrics.json").exists()
    # The record is per command: the next one starts with nothing written.
    assert run_guarded(lambda: (_ for _ in ()).throw(KeyboardInterrupt), stream=stream) == 130
    assert "".join(lines).strip().endswith("nothing written")
    assert interrupted_message(None) == "interrupted at t = 0.000 s, nothing written"


def test_a_signal_held_back_during_the_swap_lands_after_it(tmp_path) -> None:
    """SIGTERM sent while the folder is being swapped waits for the swap and the old
    folder's deletion, so no half-swapped target or .o.old-XXXX is left."""
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "metrics.json").write_text('{"manifest": ["metrics.json", "a.csv"]}')
    (tmp_path / "o" / "a.csv").write_text("old")
    lines: list[str] = []
    stream = _Lines(lines)

    real_rename = os.rename

    def rename_then_signal(src, dst):
        real_rename(src, dst)
        os.kill(os.getpid(), signal.SIGTERM)  # pending until the swap is done

    def body() -> None:
        with RunFolder(tmp_path / "o") as folder:
            folder.path("metrics.json").write_text('{"manifest": ["metrics.json"]}')
            os.rename = rename_then_signal
            try:
                folder.commit()
            finally:
                os.rename = real_rename

    assert run_guarded(body, stream=stream) == 143
    assert "".join(lines).strip().endswith("was written whole")
    assert sorted(p.name for p in tmp_path.iterdir()) == [".o.lock", "o"]
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["metrics.json"]
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
