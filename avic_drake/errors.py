"""The package's exceptions and the command line's exit codes, in one small module.

As in python-control's ``exception.py``, each error refines the builtin it specialises.
Every configuration error of the package derives from :class:`ConfigError` (a
``ValueError``), so the command line catches bad input at one place and ends with
:data:`EXIT_BAD_INPUT`; the module-specific errors (``ScenarioError``,
``ControllerConfigError``, ``FuzzyConfigError``, ``ScheduleError``, ``CellConfigError``,
``ModelError``, ``MillingConfigError``) subclass it. A run that leaves its envelope raises
:class:`DivergenceError` (a ``RuntimeError``: the input was valid, the dynamics were not).
"""

import signal

#: Exit codes of ``avic-drake``: the run finished and wrote its folder.
EXIT_OK = 0
#: Bad input (scenario, rule file, option, output folder): one line on stderr, nothing run.
EXIT_BAD_INPUT = 2
#: A run diverged (the watchdog stopped it): one line on stderr, nothing written.
EXIT_DIVERGED = 3
#: Interrupted by Ctrl-C (128 + SIGINT, the shell's convention): nothing written.
EXIT_INTERRUPTED = 130


class ConfigError(ValueError):
    """A configuration value breaks a rule; the message names the field, the value and the rule."""


class OutputFolderError(ConfigError):
    """The output folder cannot take a run (a file, under a file, unwritable, not a run folder)."""


class FolderBusyError(OutputFolderError):
    """Another run holds the output folder's lock."""


class RunCostError(ConfigError):
    """A run would exceed a documented bound on its steps or memory; the message gives the cost."""


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised like Ctrl-C so that every clean-up runs (the staging folder
    is deleted, worker processes stop); the command exits with 128 + the signal's number."""

    def __init__(self, signum: int):
        self.signum = int(signum)
        self.name = signal.Signals(self.signum).name
        super().__init__(self.name)


class DivergenceError(RuntimeError):
    """A run left its envelope: a signal became non-finite or exceeded its documented bound.

    ``controller`` names the controller whose run it was, ``time`` is the simulated time of
    the check that caught it [s], ``signal`` the signal's name, ``value`` its value there
    and ``limit`` the bound it broke (``inf`` when the value was not finite).
    """

    def __init__(
        self,
        controller: str,
        time: float,
        signal: str,
        value: float = float("nan"),
        limit: float = float("inf"),
    ):
        self.controller = controller
        self.time = time
        self.signal = signal
        self.value = value
        self.limit = limit
        if value != value or abs(value) == float("inf"):
            rule = "is not finite"
        else:
            rule = f"left its envelope |{signal}| <= {limit:g}"
        super().__init__(
            f"{controller}: the run diverged at t = {time:.4f} s: {signal} = {value:g} {rule}"
        )


def exit_code(error: BaseException) -> int:
    """The exit code ``avic-drake`` ends with for ``error`` (EXIT_OK for None-like success)."""
    if isinstance(error, Terminated):
        return 128 + error.signum
    if isinstance(error, KeyboardInterrupt):
        return EXIT_INTERRUPTED
    if isinstance(error, DivergenceError):
        return EXIT_DIVERGED
    if isinstance(error, ConfigError):
        return EXIT_BAD_INPUT
    raise TypeError(f"no exit code for {type(error).__name__}: it is a bug, not an input error")
