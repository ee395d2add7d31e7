"""An output folder as a transaction: either all of the new run is there, or all of the old.

``check_output_folder(target)`` runs before anything is simulated: it refuses a target that
is a file, lies under a file, cannot be written (read-only, /proc) or is a folder no run
wrote, naming the path, with an :class:`~avic_drake.errors.OutputFolderError`.

``RunFolder(target)`` then, as a context manager:

1. takes a lock: ``fcntl.flock`` (exclusive, non-blocking) on the sibling file
   ``.<name>.lock``; a second run into the same folder is refused at once with a
   :class:`~avic_drake.errors.FolderBusyError` (exit 2). The lock file stays (removing it
   would race with a run that has just opened it); it is empty.
2. gives a staging folder, the sibling ``.<name>.tmp-XXXX``; the run writes every file there
   (``folder.path("IC.csv")``).
3. ``commit()``: renames the old target aside (``.<name>.old-XXXX``), renames the staging
   folder in, then deletes the old one, with SIGINT, SIGTERM and SIGHUP held back until the
   old one is gone (:mod:`avic_drake.deferred_signals`). If the second rename fails, the
   old folder is renamed back. Files of an earlier run that this run does not write
   (``AVIC_eps0.25.csv`` after a run of another scenario) do not survive: the folder is
   replaced, not merged into. The committed folder is noted (:func:`written_folders`), so
   that an interrupt that lands after the swap (held back during it, or in the summary
   printed after it) is not reported as "nothing written".
4. on any exception before ``commit`` (KeyboardInterrupt, and SIGTERM or SIGHUP as
   :class:`~avic_drake.errors.Terminated`, included) the staging folder is deleted and the
   target is untouched, byte for byte.

Replacing a folder deletes what was in it, so only a folder that is provably an earlier
run's is replaced: one that is empty, or holds a ``metrics.json`` whose ``manifest`` (the
files its run wrote, ``metrics.json`` among them) covers every entry, and no sub-folder.
A ``metrics.json`` without a manifest (another tool's, or not JSON) does not make a run
folder: such a folder is refused, naming it. ``manifest()`` lists the files staged so far,
for metrics.json.

``sweep`` and ``compare`` write their folders the same way, each with its own
:class:`FolderKind` (``RunFolder(target, kind=...)``): a folder of that kind holds its marker
file (``sweep.csv``, ``comparison.csv``) and nothing but the files the command writes.

A target that is a symbolic link is written through: the command replaces the folder the
link points to (staged beside it, locked beside it) and the link stays as it is.
"""

import csv
import dataclasses
import errno
import fcntl
import json
import os
import pathlib
import shutil
import tempfile

from avic_drake.deferred_signals import signals_deferred
from avic_drake.errors import FolderBusyError, OutputFolderError

#: The name of the metrics file whose presence marks a run folder.
METRICS_FILE = "metrics.json"

_written: list[pathlib.Path] = []


def written_folders() -> tuple[pathlib.Path, ...]:
    """The folders committed since :func:`forget_written` (each command's start), as the
    command named them."""
    return tuple(_written)


def forget_written() -> None:
    """Start a new command's record of committed folders (run_guarded calls it)."""
    _written.clear()


@dataclasses.dataclass(frozen=True)
class FolderKind:
    """What a command's output folder holds, so that only its own earlier output is replaced.

    ``what`` names the command's output in messages ("run", "sweep"); ``marker`` is the file
    whose presence marks such a folder; ``files`` the only files it may hold (empty: those
    the marker's ``manifest`` lists, as a run's metrics.json does).
    """

    what: str
    marker: str
    files: tuple[str, ...] = ()
    # Columns the marker's CSV header must hold for the folder to count as the command's
    # (empty: no header check). A user's own ``sweep.csv`` or ``comparison.csv`` in a folder
    # was replaced on its file name alone (a fresh audit).
    header: tuple[str, ...] = ()


#: The folder of ``avic-drake run``: metrics.json and the files of its manifest.
RUN_FOLDER = FolderKind("run", METRICS_FILE)


def _deepest_existing(
    path: pathlib.Path, shown: pathlib.Path, option: str = "--output"
) -> pathlib.Path:
    """The longest existing prefix of ``path`` (raises OutputFolderError under a file)."""
    probe = path
    while not probe.exists() and not probe.is_symlink():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe != path and not probe.is_dir():
        raise OutputFolderError(
            f"{option} {shown}: {probe} is a file, so no folder can be made under it"
        )
    return probe


def _probe_writable(folder: pathlib.Path, target: pathlib.Path, option: str = "--output") -> None:
    """Make and remove a temporary folder in ``folder``: the truest test (root ignores modes)."""
    try:
        probe = tempfile.mkdtemp(dir=folder, prefix=".avic-drake-probe-")
        os.rmdir(probe)
    except OSError as e:
        reason = e.strerror or str(e)
        if e.errno in (errno.EROFS,):
            reason = "read-only file system"
        raise OutputFolderError(f"{option} {target}: cannot write in {folder} ({reason})") from None


def _listed_manifest(metrics: pathlib.Path) -> list[str] | None:
    try:
        document = json.loads(metrics.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    manifest = document.get("manifest") if isinstance(document, dict) else None
    if isinstance(manifest, list) and all(isinstance(n, str) for n in manifest):
        return manifest
    return None


def _missing_columns(marker: pathlib.Path, header: tuple[str, ...]) -> str | None:
    """The first of ``header``'s columns the CSV ``marker``'s first line lacks, else None."""
    if not header:
        return None
    try:
        with marker.open(encoding="utf-8", newline="") as file:
            first = next(csv.reader(file), [])
    except (OSError, UnicodeDecodeError, csv.Error):
        first = []
    return next((column for column in header if column not in first), None)


def resolved_target(target: pathlib.Path) -> pathlib.Path:
    """The absolute folder a run into ``target`` writes: a symbolic link's target (so the
    folder swap replaces the folder, not the link), else ``target`` itself."""
    absolute = pathlib.Path(os.path.abspath(target))
    if not absolute.is_symlink():
        return absolute
    real = pathlib.Path(os.path.realpath(absolute))
    if real.is_symlink():
        raise OutputFolderError(f"--output {target}: is a symbolic link that never ends (a loop)")
    return real


def check_output_folder(target: pathlib.Path, kind: FolderKind = RUN_FOLDER) -> None:
    """Refuse, before anything runs, a target a run cannot write or must not replace
    (``kind``: whose output the folder may hold, see :class:`FolderKind`)."""
    shown = pathlib.Path(target)
    target = resolved_target(shown)
    if target.exists() and not target.is_dir():
        raise OutputFolderError(f"--output {shown}: is an existing file, not a folder")
    existing = _deepest_existing(target, shown)
    if existing == target:
        entries = sorted(p.name for p in target.iterdir())
        if entries:
            what = kind.what
            marker = target / kind.marker
            if kind.marker not in entries:
                raise OutputFolderError(
                    f"--output {shown}: the folder is not empty and holds no {kind.marker}, "
                    f"so it is not a {what} folder; a {what} replaces its folder: choose a new "
                    "or empty one"
                )
            folders = [n for n in entries if (target / n).is_dir()]
            if folders:
                raise OutputFolderError(
                    f"--output {shown}: holds the folder {folders[0]!r}, which no {what} wrote; "
                    f"a {what} replaces its folder: move it or choose another"
                )
            manifest = list(kind.files) or _listed_manifest(marker)
            if manifest is None or (not kind.files and kind.marker not in manifest):
                raise OutputFolderError(
                    f"--output {shown}: the folder is not empty and its {kind.marker} has no "
                    f"manifest of an avic-drake {what}, so it is not a {what} folder; a {what} "
                    "replaces its folder: choose a new or empty one"
                )
            extra = [n for n in entries if n not in manifest and n != kind.marker]
            if extra:
                raise OutputFolderError(
                    f"--output {shown}: holds {extra[0]!r}, which its {what} did not "
                    f"write; a {what} replaces its folder: move it or choose another"
                )
            missing = _missing_columns(marker, kind.header)
            if missing:
                raise OutputFolderError(
                    f"--output {shown}: its {kind.marker} is not one an avic-drake {what} "
                    f"wrote (its header has no {missing!r} column), so it is not a {what} "
                    f"folder; a {what} replaces its folder: choose a new or empty one"
                )
        _probe_writable(target.parent, shown)
        _probe_writable(target, shown)  # the old folder's files must be deletable
    else:
        _probe_writable(existing, shown)


def check_output_file(path: pathlib.Path, option: str) -> None:
    """Refuse, before anything runs, a file path (``option``'s value) that cannot be written:
    a folder, under a file, or in a folder that cannot be written (OutputFolderError)."""
    shown = pathlib.Path(path)
    target = pathlib.Path(os.path.abspath(shown))
    if target.is_dir():
        raise OutputFolderError(f"{option} {shown}: is a folder; give a file name in it")
    existing = _deepest_existing(target, shown, option)
    folder = target.parent if existing == target else existing
    _probe_writable(folder, shown, option)
    if existing == target and not os.access(target, os.W_OK):
        raise OutputFolderError(f"{option} {shown}: the existing file cannot be written")


class RunFolder:
    """The transaction around one run's output folder; see the module docstring."""

    def __init__(self, target: pathlib.Path, *, kind: FolderKind = RUN_FOLDER):
        self.kind = kind
        self.shown = pathlib.Path(target)
        self.target = resolved_target(self.shown)
        self._lock_fd: int | None = None
        self._staging: pathlib.Path | None = None
        self.committed = False

    @property
    def lock_path(self) -> pathlib.Path:
        return self.target.parent / f".{self.target.name}.lock"

    @property
    def staging(self) -> pathlib.Path:
        if self._staging is None:
            raise RuntimeError("RunFolder: not entered (use it as a context manager)")
        return self._staging

    def path(self, name: str) -> pathlib.Path:
        """Where the run writes the file ``name`` (inside the staging folder)."""
        if not name or "/" in name or name in (".", ".."):
            raise OutputFolderError(f"output file name {name!r} is not a plain file name")
        return self.staging / name

    def manifest(self) -> list[str]:
        """The files staged so far, sorted."""
        return sorted(p.name for p in self.staging.iterdir())

    def __enter__(self) -> "RunFolder":
        check_output_folder(self.shown, self.kind)
        self.target.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise FolderBusyError(
                f"--output {self.shown}: another run is writing this folder (it holds "
                f"{self.lock_path}); wait for it to finish or choose another folder"
            ) from None
        self._lock_fd = fd
        try:
            self._staging = pathlib.Path(
                tempfile.mkdtemp(dir=self.target.parent, prefix=f".{self.target.name}.tmp-")
            )
            os.chmod(self._staging, 0o777 & ~_umask())
        except BaseException:
            self._release()
            raise
        return self

    def commit(self) -> list[str]:
        """Replace the target by the staged folder in one step; returns the manifest."""
        manifest = self.manifest()
        old = None
        with signals_deferred():
            if self.target.exists():
                old = pathlib.Path(
                    tempfile.mkdtemp(dir=self.target.parent, prefix=f".{self.target.name}.old-")
                )
                os.rmdir(old)
                os.rename(self.target, old)
            try:
                os.rename(self.staging, self.target)
            except BaseException:
                if old is not None:
                    os.rename(old, self.target)
                raise
            self.committed = True
            _written.append(self.shown)
            if old is not None:  # held too: an interrupt here would leave .<name>.old-XXXX
                shutil.rmtree(old, ignore_errors=True)
        return manifest

    def _release(self) -> None:
        if self._lock_fd is not None:
            fcntl.flock(self._lock_fd, fcntl.LOCK_UN)
            os.close(self._lock_fd)
            self._lock_fd = None

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if not self.committed and self._staging is not None:
                shutil.rmtree(self._staging, ignore_errors=True)
        finally:
            self._release()


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
