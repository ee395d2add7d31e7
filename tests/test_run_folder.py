"""The output folder transaction: checked first, all or nothing, one run at a time."""

import json
import os
import pathlib
import subprocess
import sys
import textwrap

import pytest

from avic_drake.errors import ConfigError, FolderBusyError, OutputFolderError
from avic_drake.run_folder import RunFolder, check_output_folder


def _snapshot(folder: pathlib.Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _old_run(folder: pathlib.Path, files: dict[str, str], manifest: bool = True) -> dict:
    folder.mkdir(parents=True)
    for name, text in files.items():
        (folder / name).write_text(text)
    document = {"scenario": "old"}
    if manifest:
        document["manifest"] = sorted([*files, "metrics.json"])
    (folder / "metrics.json").write_text(json.dumps(document))
    return _snapshot(folder)


def test_a_run_replaces_the_folder_and_stale_files_do_not_survive(tmp_path):
    target = tmp_path / "runs" / "paper_6_4"
    _old_run(target, {"AVIC_eps0.25.csv": "old", "IC.csv": "old"})
    with RunFolder(target) as folder:
        folder.path("IC.csv").write_text("new")
        folder.path("metrics.json").write_text("{}")
        assert folder.manifest() == ["IC.csv", "metrics.json"]
        assert (target / "AVIC_eps0.25.csv").exists()  # untouched until commit
        assert folder.commit() == ["IC.csv", "metrics.json"]
    assert _snapshot(target) == {"IC.csv": b"new", "metrics.json": b"{}"}
    leftovers = sorted(p.name for p in target.parent.iterdir())
    assert leftovers == [".paper_6_4.lock", "paper_6_4"]  # no staging or old folder left


def test_a_new_folder_and_its_parents_are_made(tmp_path):
    target = tmp_path / "a" / "b" / "run"
    with RunFolder(target) as folder:
        folder.path("x.csv").write_text("1")
        folder.commit()
    assert _snapshot(target) == {"x.csv": b"1"}


@pytest.mark.parametrize("failure", [RuntimeError("write failed"), KeyboardInterrupt()])
def test_a_failure_before_commit_leaves_the_old_folder_byte_for_byte(tmp_path, failure):
    target = tmp_path / "run"
    before = _old_run(target, {"IC.csv": "old ic", "AVIC.csv": "old avic"})
    with pytest.raises(type(failure)), RunFolder(target) as folder:
        folder.path("IC.csv").write_text("new")
        raise failure
    assert _snapshot(target) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [".run.lock", "run"]


def test_a_failing_swap_puts_the_old_folder_back(tmp_path, monkeypatch):
    target = tmp_path / "run"
    before = _old_run(target, {"IC.csv": "old"})
    real_rename = os.rename
    calls = []

    def rename(src, dst):
        calls.append((src, dst))
        if len(calls) == 2:  # the staging folder moving in
            raise OSError(28, "No space left on device")
        real_rename(src, dst)

    monkeypatch.setattr(os, "rename", rename)
    with pytest.raises(OSError, match="No space"), RunFolder(target) as folder:
        folder.path("IC.csv").write_text("new")
        folder.commit()
    monkeypatch.undo()
    assert _snapshot(target) == before
    assert len(calls) == 3  # aside, in (failed), back


@pytest.mark.parametrize("name", ["", "a/b", "..", "."])
def test_output_file_names_are_plain(tmp_path, name):
    with RunFolder(tmp_path / "run") as folder, pytest.raises(OutputFolderError):
        folder.path(name)


def test_unusable_targets_are_refused_before_anything_runs(tmp_path):
    a_file = tmp_path / "file.txt"
    a_file.write_text("mine")
    cases = [
        (a_file, r"--output .*file.txt: is an existing file, not a folder"),
        (a_file / "sub", r"file.txt is a file, so no folder can be made under it"),
        (a_file / "sub" / "deeper", r"file.txt is a file"),
        (pathlib.Path("/proc/avic-drake-run"), r"cannot write in /proc"),
    ]
    for target, match in cases:
        with pytest.raises(OutputFolderError, match=match):
            check_output_folder(target)
        assert issubclass(OutputFolderError, ConfigError)
    assert a_file.read_text() == "mine"


def test_a_read_only_file_system_is_refused(tmp_path, monkeypatch):
    # root ignores permission bits, so the probe (a real mkdtemp) is what decides; here it
    # fails as on a read-only mount.
    import tempfile

    def read_only(*args, **kwargs):
        raise OSError(30, "Read-only file system")

    monkeypatch.setattr(tempfile, "mkdtemp", read_only)
    with pytest.raises(OutputFolderError, match=r"cannot write in .* \(read-only file system\)"):
        check_output_folder(tmp_path / "run")


def test_a_folder_no_run_wrote_is_never_replaced(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.tex").write_text("precious")
    with pytest.raises(OutputFolderError, match="not a run folder"):
        check_output_folder(home)
    run = tmp_path / "run"
    _old_run(run, {"IC.csv": "x"})
    (run / "notes.txt").write_text("mine")
    with pytest.raises(OutputFolderError, match=r"holds 'notes.txt', which its run did not write"):
        check_output_folder(run)
    legacy = tmp_path / "legacy"
    _old_run(legacy, {"IC.csv": "x", "AVIC_eps2.csv": "y"}, manifest=False)
    # A metrics.json without a manifest is not provably a run's (another tool's): refused.
    with pytest.raises(OutputFolderError, match="has no manifest of an avic-drake run"):
        check_output_folder(legacy)
    (run / "notes.txt").unlink()
    check_output_folder(run)  # an earlier run, its manifest covering every file: replaced
    (run / "sub").mkdir()
    with pytest.raises(OutputFolderError, match=r"holds the folder 'sub'"):
        check_output_folder(run)
    empty = tmp_path / "empty"
    empty.mkdir()
    check_output_folder(empty)
    assert (home / "thesis.tex").read_text() == "precious"


def test_a_second_run_into_the_same_folder_is_refused(tmp_path):
    target = tmp_path / "run"
    before = _old_run(target, {"IC.csv": "old"})
    # The holder runs in another process: flock locks belong to open files, so this is
    # what two `avic-drake run` commands do.
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            textwrap.dedent(f"""
            import sys
            from avic_drake.run_folder import RunFolder
            with RunFolder({str(target)!r}) as folder:
                print("locked", flush=True)
                sys.stdin.readline()
        """),
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(pathlib.Path(__file__).parents[1])},
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(FolderBusyError, match=r"another run is writing this folder"):
            RunFolder(target).__enter__()
    finally:
        holder.communicate("\n", timeout=30)
    assert _snapshot(target) == before
    with RunFolder(target) as folder:  # free again
        folder.commit()
