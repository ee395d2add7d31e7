"""Figures a reviewer reads at a glance (matplotlib, no pyplot state)."""

import numpy as np
from matplotlib.figure import Figure

from avic_drake.metrics import SETTLING_BAND
from avic_drake.simulation import ControllerRun, ScenarioRun


def plot_force(runs: list[ControllerRun], *, title: str = "") -> Figure:
    """Measured force of each controller against f_d, with the ±2 % settling band."""
    figure = Figure(figsize=(9, 4.5), layout="constrained")
    axes = figure.subplots()
    reference = runs[0].columns
    t, fd = reference["time"], reference["desired_force"]
    axes.fill_between(
        t, fd * (1 - SETTLING_BAND), fd * (1 + SETTLING_BAND), color="0.85", label="±2 % of f_d"
    )
    axes.step(t, fd, where="post", color="k", lw=1, ls="--", label="f_d")
    for run in runs:
        axes.plot(run.columns["time"], run.columns["measured_force"], lw=1.4, label=run.name)
    axes.set_xlabel("time [s]")
    axes.set_ylabel("force [N]")
    axes.set_title(title or "Force tracking")
    axes.grid(alpha=0.3)
    axes.legend(loc="lower right")
    return figure


def plot_damping(runs: list[ControllerRun], *, title: str = "") -> Figure:
    """Total damping b_d + Δb over time (the paper's Figs. 11 and 13) and the mode timeline."""
    figure = Figure(figsize=(9, 5), layout="constrained")
    damping_axes, mode_axes = figure.subplots(2, 1, sharex=True, height_ratios=[3, 1])
    for run in runs:
        t = run.columns["time"]
        damping_axes.plot(t, np.clip(run.columns["damping"], -2000, 2000), lw=1.2, label=run.name)
        mode_axes.step(t, run.columns["mode"], where="post", lw=1.2, label=run.name)
    damping_axes.set_ylabel("b_d + Δb [N s/m]")
    damping_axes.set_title(title or "Target damping (PI mode: equivalent u/ė)")
    damping_axes.grid(alpha=0.3)
    damping_axes.legend(loc="upper right")
    mode_axes.set_yticks([0, 1, 2], ["IC", "fuzzy", "PI"])
    mode_axes.set_xlabel("time [s]")
    mode_axes.grid(alpha=0.3)
    return figure


def save_run_figures(result: ScenarioRun) -> dict[str, Figure]:
    """The figures ``avic-drake run`` writes, by file name."""
    title = result.scenario.description or result.name
    return {
        "force.png": plot_force(result.runs, title=title),
        "damping.png": plot_damping(result.runs, title=f"{result.name}: damping and mode"),
    }
