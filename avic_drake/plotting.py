"""Figures a reviewer reads at a glance (matplotlib ``Figure`` objects, no pyplot state).

Run figures (from :class:`~avic_drake.simulation.ControllerRun` logs):

* :func:`plot_force` -- f_e against f_d with the ±2 % settling band (Figs. 10, 12, 14, 15);
* :func:`plot_damping_increment` -- Δb(t) = (b_d + Δb) - b_d (Figs. 11 and 13);
* :func:`plot_mode_timeline` -- which law of Eq. 21 is active (IC / fuzzy / PI);
* :func:`plot_tracking_error` -- the inner position loop's error, for plants that log it;
* :func:`plot_comparison` -- settling time, overshoot, steady-state error and IAE per
  segment and controller (:mod:`avic_drake.metrics`).

Fuzzy controller figures (Sect. 4.1, in :mod:`avic_drake.plotting_fuzzy`, re-exported
here): :func:`plot_membership_functions` (Fig. 6), :func:`plot_rule_table` (Table 1,
Eqs. 14-15) and :func:`plot_control_surface` (Δb(e_f, ec_f), Eqs. 13-19).

Sweep and comparison figures are in :mod:`avic_drake.plotting_sweep`.

:func:`save_run_figures` picks the run figures that apply to a run; ``avic-drake run``
writes them as PNG next to the logs.
"""

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from avic_drake.control.config import AdaptiveVariableImpedance
from avic_drake.control.switching import Mode
from avic_drake.metrics import SETTLING_BAND
from avic_drake.plotting_fuzzy import (
    finish_axes,
    plain_text,
    plot_control_surface,
    plot_membership_functions,
    plot_rule_table,
)
from avic_drake.simulation import ControllerRun, ScenarioRun

__all__ = [
    "COMPARISON_METRICS",
    "MODE_COLORS",
    "TRACKING_ERROR_COLUMN",
    "nominal_damping",
    "plot_comparison",
    "plot_control_surface",
    "plot_damping",
    "plot_damping_increment",
    "plot_force",
    "plot_membership_functions",
    "mode_intervals",
    "plot_mode_timeline",
    "plot_rule_table",
    "plot_tracking_error",
    "save_run_figures",
]

#: Log column of the inner position loop's tracking error [m], written by multibody plants.
TRACKING_ERROR_COLUMN = "tracking_error"
#: Colours of the modes of Eq. 21 in the timeline (IC grey, fuzzy orange, PI blue).
MODE_COLORS: dict[Mode, str] = {Mode.CONSTANT: "0.6", Mode.FUZZY: "tab:orange", Mode.PI: "tab:blue"}
_MODE_NAMES: dict[Mode, str] = {Mode.CONSTANT: "IC (Δb = 0)", Mode.FUZZY: "fuzzy", Mode.PI: "PI"}
#: Metrics of :func:`plot_comparison`: SegmentMetrics attribute -> axis label.
COMPARISON_METRICS: dict[str, str] = {
    "settling_time": "settling time (±2 %) [s]",
    "overshoot": "overshoot [N]",
    "steady_state_error": "steady-state error [N]",
    "iae": "IAE [N s]",
}


def _robust_limits(values: list[np.ndarray], *, margin: float = 0.1) -> tuple[float, float]:
    """Y limits holding the 0.5..99.5 % quantiles of ``values`` (the PI branch's
    equivalent damping u/ė spikes when ė crosses zero)."""
    data = np.concatenate([v[np.isfinite(v)] for v in values]) if values else np.zeros(1)
    if data.size == 0:
        data = np.zeros(1)
    low, high = np.quantile(data, [0.005, 0.995])
    span = max(high - low, 1e-9)
    return float(low - margin * span), float(high + margin * span)


def _elements(runs: Sequence[ControllerRun]) -> list[tuple[str, str]]:
    """(name, column prefix) of every supporting element that held a force in any run,
    in the runs' element order; the first element if none did (one panel at least)."""
    found: dict[str, str] = {}
    for run in runs:
        for element in run.elements:
            if element.prefix not in found and element.held_force(run.columns):
                found[element.prefix] = element.name
    if not found:
        first = next((run.elements[0] for run in runs if run.elements), None)
        found = {first.prefix: first.name} if first else {"": ""}
    return [(name, prefix) for prefix, name in found.items()]


def _panels(figure: Figure, count: int, **kwargs) -> list:
    return list(figure.subplots(count, 1, sharex=True, squeeze=False, **kwargs)[:, 0])


def _panel_title(title: str, name: str, elements: list) -> str:
    return f"{title}: {name}" if len(elements) > 1 else title


def plot_force(runs: Sequence[ControllerRun], *, title: str = "") -> Figure:
    """Measured force of each controller against f_d, with the ±2 % settling band; one
    panel per supporting element that held a force."""
    elements = _elements(runs)
    figure = Figure(figsize=(9, 0.5 + 4.0 * len(elements)), layout="constrained")
    for axes, (name, prefix) in zip(_panels(figure, len(elements)), elements, strict=True):
        reference = next(r.columns for r in runs if prefix + "desired_force" in r.columns)
        t, fd = reference["time"], reference[prefix + "desired_force"]
        axes.fill_between(
            t,
            fd * (1 - SETTLING_BAND),
            fd * (1 + SETTLING_BAND),
            step="post",
            color="0.85",
            label="±2 % of f_d",
        )
        axes.step(t, fd, where="post", color="k", lw=1, ls="--", label="f_d")
        for run in runs:
            if prefix + "measured_force" in run.columns:
                axes.plot(
                    run.columns["time"],
                    run.columns[prefix + "measured_force"],
                    lw=1.4,
                    label=run.name,
                )
        finish_axes(
            axes,
            ylabel="force [N]",
            title=_panel_title(title or "Force tracking", name, elements),
        )
        axes.legend(loc="lower right")
    return plain_text(figure)


def nominal_damping(result: ScenarioRun) -> dict[str, float]:
    """b_d [N s/m] of every controller of ``result``, by name (the Δb = 0 line)."""
    return {c.name: float(c.impedance.damping) for c in result.scenario.controllers}


def plot_damping_increment(
    runs: Sequence[ControllerRun],
    nominal: Mapping[str, float],
    *,
    title: str = "",
) -> Figure:
    """Damping increment Δb(t) = (b_d + Δb) - b_d of each run (the paper's Figs. 11, 13);
    one panel per supporting element that held a force.

    ``nominal`` maps a run name to its b_d [N s/m] (see :func:`nominal_damping`). In PI
    mode the logged damping is the equivalent b_d + u/ė_x (Eq. 20), which spikes when ė_x
    crosses zero, so the y-axis holds the 0.5..99.5 % quantiles rather than the extremes.
    """
    elements = _elements(runs)
    figure = Figure(figsize=(9, 0.5 + 3.5 * len(elements)), layout="constrained")
    for axes, (name, prefix) in zip(_panels(figure, len(elements)), elements, strict=True):
        increments = []
        for run in runs:
            if prefix + "damping" not in run.columns:
                continue
            increment = run.columns[prefix + "damping"] - nominal[run.name]
            increments.append(increment)
            axes.plot(run.columns["time"], increment, lw=1.2, label=run.name)
        axes.axhline(0.0, color="k", lw=0.8)
        axes.set_ylim(*_robust_limits(increments))
        finish_axes(
            axes,
            ylabel="Δb [N s/m]",
            title=_panel_title(title or "Damping increment Δb (Figs. 11, 13)", name, elements),
        )
        axes.legend(loc="lower right")
    return plain_text(figure)


def plot_damping(runs: Sequence[ControllerRun], *, title: str = "") -> Figure:
    """Total damping b_d + Δb over time (one panel per element that held a force) and the
    mode timeline under it."""
    elements = _elements(runs)
    figure = Figure(figsize=(9, 2 + 3 * len(elements)), layout="constrained")
    *damping_panels, mode_axes = _panels(
        figure, len(elements) + 1, height_ratios=[3] * len(elements) + [1]
    )
    for axes, (name, prefix) in zip(damping_panels, elements, strict=True):
        traces = [r for r in runs if prefix + "damping" in r.columns]
        for run in traces:
            axes.plot(run.columns["time"], run.columns[prefix + "damping"], lw=1.2, label=run.name)
        axes.set_ylim(*_robust_limits([r.columns[prefix + "damping"] for r in traces]))
        finish_axes(
            axes,
            xlabel="",
            ylabel="b_d + Δb [N s/m]",
            title=_panel_title(
                title or "Target damping (PI mode: equivalent b_d + u/ė_x)", name, elements
            ),
        )
        axes.legend(loc="lower right")
    _draw_modes(mode_axes, runs)
    return plain_text(figure)


def mode_intervals(time: np.ndarray, mode: np.ndarray) -> list[tuple[Mode, float, float]]:
    """(mode, start, end) of the runs of equal ``mode`` samples (zero-order hold): what
    :func:`plot_mode_timeline` draws."""
    mode = np.rint(mode).astype(int)
    if time.size == 0:
        return []
    starts = np.concatenate([[0], np.flatnonzero(np.diff(mode)) + 1])
    step = float(time[-1] - time[-2]) if time.size > 1 else 0.0
    bounds = [*(float(time[s]) for s in starts), float(time[-1]) + step]
    return [(Mode(int(mode[s])), bounds[k], bounds[k + 1]) for k, s in enumerate(starts)]


def _draw_modes(axes, runs: Sequence[ControllerRun]) -> None:
    """One row per run and supporting element that held a force."""
    elements = _elements(runs)
    rows = [
        (run, name, prefix)
        for run in runs
        for name, prefix in elements
        if prefix + "mode" in run.columns
    ]
    seen: set[Mode] = set()
    for row, (run, _, prefix) in enumerate(rows):
        for mode, start, end in mode_intervals(run.columns["time"], run.columns[prefix + "mode"]):
            label = _MODE_NAMES[mode] if mode not in seen else None
            seen.add(mode)
            axes.broken_barh(
                [(start, end - start)], (row - 0.4, 0.8), color=MODE_COLORS[mode], label=label
            )
    labels = [run.name if len(elements) == 1 else f"{run.name}: {name}" for run, name, _ in rows]
    axes.set_yticks(range(len(rows)), labels)
    axes.set_ylim(len(rows) - 0.5, -0.5)
    axes.set_xlabel("time [s]")
    axes.grid(alpha=0.3, axis="x")
    axes.legend(loc="upper right", ncols=3, fontsize="small")


def plot_mode_timeline(runs: Sequence[ControllerRun], *, title: str = "") -> Figure:
    """Which damping law is active (Eq. 21: fuzzy for |e_f| > ε, PI for |e_f| <= ε), per
    run and supporting element."""
    rows = len(runs) * len(_elements(runs))
    figure = Figure(figsize=(9, 0.9 + 0.5 * rows), layout="constrained")
    axes = figure.subplots()
    _draw_modes(axes, runs)
    axes.set_title(title or "Fuzzy / PI mode (Eq. 21)")
    return plain_text(figure)


def plot_tracking_error(
    runs: Sequence[ControllerRun],
    *,
    column: str = TRACKING_ERROR_COLUMN,
    scale: float = 1e3,
    unit: str = "mm",
    title: str = "",
) -> Figure:
    """Inner position loop's tracking error x_c - x of the runs that log ``column`` (times
    ``scale``, in ``unit``); also ``<robot>.<column>`` of further supporting elements.

    The paper assumes a perfect inner loop (x = x_c, Sect. 3.2); a multibody plant logs
    how far its robot lags behind x_c. Raises ValueError if no run has the column.
    """
    traces = [
        (run, name)
        for run in runs
        for name in run.columns
        if name == column or name.endswith("." + column)
    ]
    if not traces:
        raise ValueError(f"no run logs the column {column!r}")
    figure = Figure(figsize=(9, 3.5), layout="constrained")
    axes = figure.subplots()
    for run, name in traces:
        label = run.name if name == column else f"{run.name}: {name[: -len(column) - 1]}"
        axes.plot(run.columns["time"], scale * run.columns[name], lw=1.0, label=label)
    axes.axhline(0.0, color="k", lw=0.8)
    finish_axes(
        axes, ylabel=f"{column} [{unit}]", title=title or "Inner-loop tracking error x_c - x"
    )
    axes.legend(loc="upper right")
    return plain_text(figure)


#: Above this many segments the comparison chart labels every n-th segment only and leaves
#: the "not settled" marks out (a 500-step schedule drew 12 500 texts, 25 s).
LABELLED_SEGMENTS = 24


def plot_comparison(
    runs: Sequence[ControllerRun],
    *,
    metrics: Sequence[str] = tuple(COMPARISON_METRICS),
    title: str = "",
) -> Figure:
    """Bar charts of per-segment metrics (one panel per metric, one bar per controller).

    A segment that never settles into the ±2 % band has no settling time; its bar is
    left out and marked "not settled" (unmarked above LABELLED_SEGMENTS segments). Runs
    may have different numbers of segments (a cell run that lost contact, hit the safety
    limit or was cut short has more or fewer holds); the i-th segments stand side by side,
    labelled from the run with the most.
    """
    unknown = [m for m in metrics if m not in COMPARISON_METRICS]
    if unknown:
        raise ValueError(f"unknown metrics {unknown}; choose from {list(COMPARISON_METRICS)}")
    figure = Figure(figsize=(3.2 * len(metrics) + 1, 3.6), layout="constrained")
    panels = np.atleast_1d(figure.subplots(1, len(metrics)))
    longest = max(runs, key=lambda run: len(run.segments))
    x = np.arange(len(longest.segments))
    width = 0.8 / max(len(runs), 1)
    for axes, metric in zip(panels, metrics, strict=True):
        for k, run in enumerate(runs):
            values = [getattr(s, metric) for s in run.segments]
            heights = [np.nan if v is None else v for v in values]
            offset = (k - (len(runs) - 1) / 2) * width
            axes.bar(x[: len(values)] + offset, heights, width, label=run.name)
            for i, v in enumerate(values):
                if v is None and len(x) <= LABELLED_SEGMENTS:
                    axes.text(
                        x[i] + offset,
                        0.02,
                        "not\nsettled",
                        transform=axes.get_xaxis_transform(),
                        ha="center",
                        va="bottom",
                        fontsize=7,
                        color="tab:red",
                    )
        labels = _segment_labels(longest)
        if len(x) > LABELLED_SEGMENTS:  # a label per segment would be unreadable (and slow)
            step = int(np.ceil(len(x) / LABELLED_SEGMENTS))
            axes.set_xticks(x[::step], labels[::step], fontsize=6, rotation=90)
        else:
            axes.set_xticks(x, labels)
        axes.set_title(COMPARISON_METRICS[metric], fontsize="medium")
        axes.grid(alpha=0.3, axis="y")
    panels[0].legend(fontsize="small")
    figure.suptitle(title or "Per-segment metrics")
    return plain_text(figure)


def _segment_labels(run: ControllerRun) -> list[str]:
    """Support point names for a cell run's holds, time spans for a reduced run's segments."""
    if len(run.holds) == len(run.segments) and run.holds:
        robots = {hold.robot for hold in run.holds}
        return [
            hold.support_point.replace("_", " ")
            if len(robots) == 1
            else f"{hold.robot.replace('_', ' ')}:\n{hold.support_point.replace('_', ' ')}"
            for hold in run.holds
        ]
    return [f"{s.start:g}-{s.end:g} s" for s in run.segments]


def save_run_figures(result: ScenarioRun) -> dict[str, Figure]:
    """The figures ``avic-drake run`` writes, by file name.

    Always ``force.png``, ``damping.png`` (total damping and modes) and ``comparison.png``;
    ``damping_increment.png`` and ``mode.png`` when an AVIC controller ran; and
    ``tracking_error.png`` when a run logs :data:`TRACKING_ERROR_COLUMN`.
    """
    title = result.scenario.description or result.name
    runs = result.runs
    figures = {
        "force.png": plot_force(runs, title=title),
        "damping.png": plot_damping(runs, title=f"{result.name}: damping and mode"),
    }
    adaptive = {
        c.name for c in result.scenario.controllers if isinstance(c, AdaptiveVariableImpedance)
    }
    adaptive_runs = [run for run in runs if run.name in adaptive]
    if adaptive_runs:
        figures["damping_increment.png"] = plot_damping_increment(
            adaptive_runs,
            nominal_damping(result),
            title=f"{result.name}: damping increment Δb (Figs. 11, 13)",
        )
        figures["mode.png"] = plot_mode_timeline(runs, title=f"{result.name}: mode (Eq. 21)")
    if any(name.endswith(TRACKING_ERROR_COLUMN) for run in runs for name in run.columns):
        figures["tracking_error.png"] = plot_tracking_error(
            runs, title=f"{result.name}: inner-loop tracking error"
        )
    figures["comparison.png"] = plot_comparison(runs, title=f"{result.name}: per-segment metrics")
    if any(run.quality is not None for run in runs):
        figures["vibration.png"] = plot_vibration(
            [run for run in runs if run.quality is not None],
            title=f"{result.name}: panel vibration at the cut point, deflection at the supports",
        )
    return figures


def plot_vibration(runs: Sequence[ControllerRun], *, title: str = "") -> Figure:
    """Top: the cut point's vibration w - w̄ (moving mean, avic_drake.metrics) [µm] over the
    trim; middle: its total displacement w [mm]; bottom: each support point's displacement
    [mm]. Displacements are along the support normal (the pad's push direction)."""
    from avic_drake.metrics import (
        CUT_POINT_COLUMN,
        SUPPORT_DEFLECTION_COLUMNS,
        VIBRATION_MEAN_WINDOW,
        moving_mean,
    )

    figure = Figure(figsize=(10, 8.5), layout="constrained")
    top, middle, bottom = figure.subplots(3, 1, sharex=True)
    for run in runs:
        t, w = run.columns["time"], run.columns[CUT_POINT_COLUMN]
        start, end = run.trim_window
        inside = (t >= start) & (t < end)
        dynamic = w - moving_mean(w, int(round(VIBRATION_MEAN_WINDOW / (t[1] - t[0]))))
        label = f"{run.name} (RMS {run.quality.trim.rms_um:.0f} µm)"
        top.plot(t[inside], 1e6 * dynamic[inside], lw=0.6, label=label)
        middle.plot(t[inside], 1e3 * w[inside], lw=0.9, label=run.name)
        for index, column in enumerate(SUPPORT_DEFLECTION_COLUMNS):
            bottom.plot(
                t,
                1e3 * run.columns[column],
                lw=0.9,
                ls="-" if index == 0 else "--",
                label=f"{run.name}, support point {index + 1}",
            )
    finish_axes(top, xlabel="", ylabel="cut point w - w̄ [µm]", title=title)
    finish_axes(middle, xlabel="", ylabel="cut point w [mm]", title="")
    finish_axes(bottom, ylabel="support point [mm]", title="")
    for axes in (top, middle, bottom):
        axes.legend(fontsize=7, loc="upper left")
    return plain_text(figure)
