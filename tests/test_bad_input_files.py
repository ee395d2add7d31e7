"""Bad input files: a device, a named pipe or an oversized file where a YAML file goes, a
--json that is another tool's file, a probe force too small to deflect the panel, and a
Ctrl-C while the command line imports. Each ends with exit 2 (130 for Ctrl-C) and one line,
never a traceback, a hang or a file lost."""

import contextlib
import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import threading
import time

import pytest
from cli_helpers import refused as _refused

from avic_drake import cli
from avic_drake.bounds import MAX_INPUT_BYTES
from avic_drake.errors import ConfigError
from avic_drake.yaml_strict import check_input_file, read_text

SCENARIOS = pathlib.Path(cli.__file__).parent / "scenarios"
MODELS = pathlib.Path(cli.__file__).parent / "models"
# The checkout (not the installed package: CI installs it non-editable).
REPO = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture
def fifo(tmp_path):
    """A named pipe; should anything open it for reading, a writer opens and closes it after
    3 s (an EOF), so a test that would hang fails instead."""
    path = tmp_path / "pipe.yaml"
    os.mkfifo(path)
    done = threading.Event()

    def release() -> None:
        while not done.wait(3.0):
            with contextlib.suppress(OSError):  # ENXIO: no reader, nothing blocked
                os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))

    thread = threading.Thread(target=release, daemon=True)
    thread.start()
    yield path
    done.set()
    thread.join()


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "paper_6_1", "--set", "controllers[1].fuzzy.rule_file=/dev/zero"],
        ["sweep", "/dev/zero", "--workers", "1"],
        ["compare", "--gains", "/dev/zero", "--workers", "1"],
        ["compare", "/dev/zero", "--workers", "1"],
        ["run", "/dev/zero"],
        ["check", "trimming_cell", "--set", "environment.directives=/dev/zero"],
    ],
)
def test_a_device_is_refused_before_it_is_read(capsys, tmp_path, argv) -> None:
    output = [] if argv[0] == "check" else ["--output", tmp_path / "out"]
    _refused(capsys, [*argv, *output], "/dev/zero: is not a regular file (a character device)")
    assert not (tmp_path / "out").exists()


def test_a_named_pipe_is_refused_without_opening_it(capsys, tmp_path, fifo) -> None:
    scenario = (SCENARIOS / "paper_6_1.yaml").read_text()
    scenario = scenario.replace("fuzzy: {", f"fuzzy: {{rule_file: {fifo.name}, ", 1)
    assert "rule_file" in scenario
    (tmp_path / "s.yaml").write_text(scenario)
    out = tmp_path / "out"
    needle = f"{fifo}: is not a regular file (a named pipe)"
    _refused(capsys, ["run", tmp_path / "s.yaml", "--output", out], needle)
    _refused(capsys, ["run", fifo, "--output", out], needle)
    _refused(capsys, ["sweep", fifo, "--workers", "1", "--output", out], needle)
    _refused(capsys, ["compare", "--gains", fifo, "--workers", "1", "--output", out], needle)
    assert not out.exists()


def test_a_named_pipe_added_as_a_model_file_is_refused(capsys, tmp_path, fifo) -> None:
    directives = (MODELS / "cell.dmd.yaml").read_text()
    directives = directives.replace("package://avic_drake_models/workpiece.sdf", str(fifo))
    (tmp_path / "cell.dmd.yaml").write_text(directives)
    _refused(
        capsys,
        ["check", "trimming_cell", "--set", f"environment.directives={tmp_path / 'cell.dmd.yaml'}"],
        f"{fifo}: is not a regular file (a named pipe); give a model file",
    )


def test_an_oversized_input_file_is_refused_naming_its_size_and_the_limit(capsys, tmp_path) -> None:
    big = tmp_path / "big.yaml"
    with big.open("wb") as file:
        file.truncate(MAX_INPUT_BYTES + 1)  # sparse: no 16 MB written
    line = _refused(capsys, ["run", big, "--output", tmp_path / "out"], str(big))
    assert f"is {MAX_INPUT_BYTES + 1} bytes" in line and f"limit of {MAX_INPUT_BYTES}" in line
    _refused(capsys, ["compare", "--gains", big, "--workers", "1"], "16 MB")
    exact = tmp_path / "exact.yaml"
    exact.write_bytes(b"a: 1\n" + b"#" * (MAX_INPUT_BYTES - 6) + b"\n")
    assert check_input_file(exact).st_size == MAX_INPUT_BYTES
    assert read_text(exact).startswith("a: 1\n")


def test_check_input_file_names_what_it_is(tmp_path) -> None:
    with pytest.raises(ConfigError, match=r"nope.yaml: file not found"):
        check_input_file(tmp_path / "nope.yaml")
    with pytest.raises(ConfigError, match=r"file not found"):
        check_input_file(tmp_path / "a" / "b.yaml")
    with pytest.raises(ConfigError, match=r"is a folder, not a YAML file"):
        check_input_file(tmp_path)
    with pytest.raises(ConfigError, match=r"^/dev/null: is not a regular file"):
        read_text("/dev/null")


BENCH = ["bench", "--quick", "--only", "fuzzy_us_per_call"]


def test_bench_refuses_to_overwrite_a_file_it_did_not_write(capsys, tmp_path) -> None:
    foreign = tmp_path / "scenario.yaml"
    shutil.copy(SCENARIOS / "paper_6_1.yaml", foreign)
    before = foreign.read_bytes()
    _refused(capsys, [*BENCH, "--json", foreign], f"--json {foreign}", "not a bench JSON")
    other = tmp_path / "other.json"
    other.write_text('{"figures": {"x": 1}}\n')
    _refused(capsys, [*BENCH, "--json", other], "not a bench JSON")
    _refused(capsys, [*BENCH, "--json", "/dev/null"], "is not a regular file")
    assert foreign.read_bytes() == before and other.read_text() == '{"figures": {"x": 1}}\n'


def test_bench_replaces_its_own_earlier_json_atomically(capsys, tmp_path) -> None:
    path = tmp_path / "bench.json"
    shutil.copy(REPO / "benchmarks" / "bench.json", path)
    assert cli.main([*BENCH, "--json", str(path)]) == 0
    document = json.loads(path.read_text())
    assert document["quick"] is True and set(document["figures"]) == {
        "fuzzy_us_per_call",
        "peak_rss_mb",
    }
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bench.json"]  # no temp file left
    assert cli.main([*BENCH, "--json", str(path)]) == 0  # and its own output again


@pytest.mark.parametrize("force", ["1e-20", "1e-100", "1e-300", "5e-7"])
def test_a_probe_force_too_small_to_deflect_the_panel_is_refused(capsys, force) -> None:
    capsys.readouterr()
    assert cli.main(["probe", "trimming_cell", "--force", force]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1, err  # one line, no half-printed table
    assert err.startswith(f"avic-drake: error: --force {float(force):g} N is below the ")
    assert "smallest probe force, 1e-06 N" in err


def test_the_smallest_probe_force_still_measures_the_stiffness() -> None:
    from avic_drake.cell.probe import MIN_PROBE_FORCE, ProbePanel
    from avic_drake.scenario import load_scenario

    _, scenario = load_scenario("trimming_cell")
    for support in ProbePanel(scenario.environment, force=MIN_PROBE_FORCE).supports:
        assert support.stiffness == pytest.approx(support.linear_stiffness, rel=1e-6)


def test_the_command_line_module_imports_no_drake() -> None:
    code = "import sys, avic_drake.cli; print(sorted({'pydrake', 'numpy'} & set(sys.modules)))"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    ).stdout
    assert out.strip() == "[]"


def test_ctrl_c_while_drake_is_imported_is_one_line_and_exit_130(tmp_path) -> None:
    process = subprocess.Popen(
        [sys.executable, "-m", "avic_drake.cli", "run", "paper_6_1", "--output", tmp_path / "o"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # The avic_drake this test imported (the checkout, or CI's installed package).
        env=os.environ | {"PYTHONPATH": str(pathlib.Path(cli.__file__).parent.parent)},
        # A SIGINT ignored by the parent (SIG_IGN is inherited across exec) stays ignored in
        # the child by design (nohup; deferred_signals): once in a full suite the child ran
        # to exit 0 with an empty stderr. Start it with the default disposition.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    maps = pathlib.Path(f"/proc/{process.pid}/maps")
    deadline = time.monotonic() + 30.0
    while "pydrake" not in maps.read_text() and time.monotonic() < deadline:
        time.sleep(0.005)  # until the first pydrake library is loaded: mid-import
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=60)
    assert process.returncode == 130, (err, out[-300:])
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("avic-drake: interrupted at t = "), lines
    assert lines[0].endswith("nothing written")
    assert not (tmp_path / "o").exists()
