"""Figures a reviewer reads at a glance (matplotlib ``Figure`` objects, no pyplot state).

Run figures (from :class:`~avic_drake.simulation.ControllerRun` logs):

* :func:`plot_force` -- f_e against f_d with the ±2 % settling band (Figs. 10, 12, 14, 15);
* :func:`plot_damping_increment` -- Δb(t) = (b_d + Δb) - b_d (Figs. 11 and 13);
* :func:`plot_mode_timeline` -- which law of Eq. 21 is active (IC / fuzzy / PI);
* :func:`plot_tracking_error` -- the inner position loop's error, for plants that log it;
* :func:`plot_comparison` -- settling time, overshoot, steady-state error and IAE per
  segment and controller (:mod:`avic_drake.metrics`).

Fuzzy controller figures (Sect. 4.1): :func:`plot_membership_functions` (Fig. 6),
:func:`plot_rule_table` (Table 1, Eqs. 14-15) and :func:`plot_control_surface`
(Δb(e_f, ec_f), Eqs. 13-19).

Sweep figures (rows of :func:`avic_drake.sweep.sweep`): :func:`plot_sweep` (metrics against
a swept parameter) and :func:`plot_tradeoff` (settling time against steady-state error
over ε, Sect. 6.4).

:func:`save_run_figures` picks the run figures that apply to a run; ``avic-drake run``
writes them as PNG next to the logs.
"""

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure

from avic_drake.control.config import AdaptiveVariableImpedance
from avic_drake.control.fuzzy import DOMAIN, LABELS, FuzzyDampingInference, FuzzyParams
from avic_drake.control.switching import Mode
from avic_drake.metrics import SETTLING_BAND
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
    "plot_mode_timeline",
    "plot_rule_table",
    "plot_sweep",
    "plot_tradeoff",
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


def _finish(axes, *, xlabel: str = "time [s]", ylabel: str, title: str) -> None:
    axes.set_xlabel(xlabel)
    axes.set_ylabel(ylabel)
    axes.set_title(title)
    axes.grid(alpha=0.3)


def _robust_limits(values: list[np.ndarray], *, margin: float = 0.1) -> tuple[float, float]:
    """Y limits holding the 0.5..99.5 % quantiles of ``values`` (the PI branch's
    equivalent damping u/ė spikes when ė crosses zero)."""
    data = np.concatenate([v[np.isfinite(v)] for v in values]) if values else np.zeros(1)
    if data.size == 0:
        data = np.zeros(1)
    low, high = np.quantile(data, [0.005, 0.995])
    span = max(high - low, 1e-9)
    return float(low - margin * span), float(high + margin * span)


def plot_force(runs: Sequence[ControllerRun], *, title: str = "") -> Figure:
    """Measured force of each controller against f_d, with the ±2 % settling band."""
    figure = Figure(figsize=(9, 4.5), layout="constrained")
    axes = figure.subplots()
    reference = runs[0].columns
    t, fd = reference["time"], reference["desired_force"]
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
        axes.plot(run.columns["time"], run.columns["measured_force"], lw=1.4, label=run.name)
    _finish(axes, ylabel="force [N]", title=title or "Force tracking")
    axes.legend(loc="lower right")
    return figure


def nominal_damping(result: ScenarioRun) -> dict[str, float]:
    """b_d [N s/m] of every controller of ``result``, by name (the Δb = 0 line)."""
    return {c.name: float(c.impedance.damping) for c in result.scenario.controllers}


def plot_damping_increment(
    runs: Sequence[ControllerRun],
    nominal: Mapping[str, float],
    *,
    title: str = "",
) -> Figure:
    """Damping increment Δb(t) = (b_d + Δb) - b_d of each run (the paper's Figs. 11, 13).

    ``nominal`` maps a run name to its b_d [N s/m] (see :func:`nominal_damping`). In PI
    mode the logged damping is the equivalent b_d + u/ė_x (Eq. 20), which spikes when ė_x
    crosses zero, so the y-axis holds the 0.5..99.5 % quantiles rather than the extremes.
    """
    figure = Figure(figsize=(9, 4), layout="constrained")
    axes = figure.subplots()
    increments = []
    for run in runs:
        increment = run.columns["damping"] - nominal[run.name]
        increments.append(increment)
        axes.plot(run.columns["time"], increment, lw=1.2, label=run.name)
    axes.axhline(0.0, color="k", lw=0.8)
    axes.set_ylim(*_robust_limits(increments))
    _finish(axes, ylabel="Δb [N s/m]", title=title or "Damping increment Δb (Figs. 11, 13)")
    axes.legend(loc="lower right")
    return figure


def plot_damping(runs: Sequence[ControllerRun], *, title: str = "") -> Figure:
    """Total damping b_d + Δb over time and the mode timeline under it."""
    figure = Figure(figsize=(9, 5), layout="constrained")
    damping_axes, mode_axes = figure.subplots(2, 1, sharex=True, height_ratios=[3, 1])
    for run in runs:
        damping_axes.plot(run.columns["time"], run.columns["damping"], lw=1.2, label=run.name)
    damping_axes.set_ylim(*_robust_limits([r.columns["damping"] for r in runs]))
    _finish(
        damping_axes,
        xlabel="",
        ylabel="b_d + Δb [N s/m]",
        title=title or "Target damping (PI mode: equivalent b_d + u/ė_x)",
    )
    damping_axes.legend(loc="lower right")
    _draw_modes(mode_axes, runs)
    return figure


def _mode_intervals(time: np.ndarray, mode: np.ndarray) -> list[tuple[Mode, float, float]]:
    """(mode, start, end) of the runs of equal ``mode`` samples (zero-order hold)."""
    mode = np.rint(mode).astype(int)
    if time.size == 0:
        return []
    starts = np.concatenate([[0], np.flatnonzero(np.diff(mode)) + 1])
    step = float(time[-1] - time[-2]) if time.size > 1 else 0.0
    bounds = [*(float(time[s]) for s in starts), float(time[-1]) + step]
    return [(Mode(int(mode[s])), bounds[k], bounds[k + 1]) for k, s in enumerate(starts)]


def _draw_modes(axes, runs: Sequence[ControllerRun]) -> None:
    seen: set[Mode] = set()
    for row, run in enumerate(runs):
        for mode, start, end in _mode_intervals(run.columns["time"], run.columns["mode"]):
            label = _MODE_NAMES[mode] if mode not in seen else None
            seen.add(mode)
            axes.broken_barh(
                [(start, end - start)], (row - 0.4, 0.8), color=MODE_COLORS[mode], label=label
            )
    axes.set_yticks(range(len(runs)), [run.name for run in runs])
    axes.set_ylim(len(runs) - 0.5, -0.5)
    axes.set_xlabel("time [s]")
    axes.grid(alpha=0.3, axis="x")
    axes.legend(loc="upper right", ncols=3, fontsize="small")


def plot_mode_timeline(runs: Sequence[ControllerRun], *, title: str = "") -> Figure:
    """Which damping law is active (Eq. 21: fuzzy for |e_f| > ε, PI for |e_f| <= ε)."""
    figure = Figure(figsize=(9, 0.9 + 0.5 * len(runs)), layout="constrained")
    axes = figure.subplots()
    _draw_modes(axes, runs)
    axes.set_title(title or "Fuzzy / PI mode (Eq. 21)")
    return figure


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
    _finish(axes, ylabel=f"{column} [{unit}]", title=title or "Inner-loop tracking error x_c - x")
    axes.legend(loc="upper right")
    return figure


def plot_comparison(
    runs: Sequence[ControllerRun],
    *,
    metrics: Sequence[str] = tuple(COMPARISON_METRICS),
    title: str = "",
) -> Figure:
    """Bar charts of per-segment metrics (one panel per metric, one bar per controller).

    A segment that never settles into the ±2 % band has no settling time; its bar is
    left out and marked "not settled". Runs may have different numbers of segments (a cell
    run that lost contact, hit the safety limit or was cut short has more or fewer holds);
    the i-th segments stand side by side, labelled from the run with the most.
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
                if v is None:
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
        axes.set_xticks(x, _segment_labels(longest))
        axes.set_title(COMPARISON_METRICS[metric], fontsize="medium")
        axes.grid(alpha=0.3, axis="y")
    panels[0].legend(fontsize="small")
    figure.suptitle(title or "Per-segment metrics")
    return figure


def _segment_labels(run: ControllerRun) -> list[str]:
    """Support point names for a cell run's holds, time spans for a reduced run's segments."""
    if len(run.holds) == len(run.segments) and run.holds:
        return [hold["support_point"].replace("_", " ") for hold in run.holds]
    return [f"{s.start:g}-{s.end:g} s" for s in run.segments]


def plot_membership_functions(params: FuzzyParams | None = None) -> Figure:
    """The seven triangular membership functions (Fig. 6) on the fuzzy domain [-3, 3]
    and, through Eqs. 13 and 18, on the basic domains of e_f, ec_f and Δb."""
    params = params or FuzzyParams()
    inference = FuzzyDampingInference(params)
    figure = Figure(figsize=(10, 6), layout="constrained")
    panels = figure.subplots(2, 2).ravel()
    z = np.linspace(-DOMAIN, DOMAIN, 601)
    peaks = np.arange(-DOMAIN, DOMAIN + 1)
    domains = (
        ("fuzzy domain X / Y (Fig. 6)", 1.0),
        (f"e_f [N]   (X_e = {params.error_range:g}, K_e = {inference.K_e:.3g})", 1 / inference.K_e),
        (
            f"ec_f [N/s]   (X_ec = {params.rate_range:g}, K_ec = {inference.K_ec:.3g})",
            1 / inference.K_ec,
        ),
        (f"Δb [N s/m]   (Y_b = {params.output_range:g}, K_b = {inference.K_b:.3g})", inference.K_b),
    )
    for axes, (xlabel, scale) in zip(panels, domains, strict=True):
        for j, label in enumerate(LABELS):
            degree = np.maximum(0.0, 1.0 - np.abs(z - peaks[j]))
            axes.plot(scale * z, degree, lw=1.5, label=label)
            axes.text(scale * peaks[j], 1.03, label, ha="center", va="bottom", fontsize=8)
        axes.set_ylim(0, 1.15)
        _finish(axes, xlabel=xlabel, ylabel="membership degree", title="")
    panels[0].set_title("Triangular membership functions (Fig. 6)")
    panels[1].set_title("Inputs saturate at the ends: NB, PB act as shoulders", fontsize="small")
    return figure


def plot_rule_table(rules: np.ndarray) -> Figure:
    """The 49-rule table (Eqs. 14-15) as a heat map labelled with each consequent.

    ``rules`` is a (7, 7) array of consequent indices -3..3 (rows e_f NB..PB, columns
    ec_f NB..PB), e.g. ``FuzzyDampingInference(params).rules``.
    """
    rules = np.asarray(rules)
    if rules.shape != (len(LABELS), len(LABELS)):
        raise ValueError(f"rules must have shape (7, 7), got {rules.shape}")
    figure = Figure(figsize=(6.4, 5.4), layout="constrained")
    axes = figure.subplots()
    cmap = ListedColormap([_rule_color(k) for k in range(-3, 4)])
    norm = BoundaryNorm(np.arange(-3.5, 4.5), cmap.N)
    image = axes.imshow(rules, cmap=cmap, norm=norm)
    for r in range(rules.shape[0]):
        for c in range(rules.shape[1]):
            value = int(rules[r, c])
            axes.text(
                c,
                r,
                LABELS[value + 3],
                ha="center",
                va="center",
                fontsize=9,
                color="white" if abs(value) >= 2 else "black",
            )
    axes.set_xticks(range(len(LABELS)), LABELS)
    axes.set_yticks(range(len(LABELS)), LABELS)
    axes.set_xlabel("ec_f (force error rate)")
    axes.set_ylabel("e_f (force error)")
    axes.set_title("Fuzzy rules: Δb consequent (Table 1)")
    colorbar = figure.colorbar(image, ax=axes, ticks=range(-3, 4))
    colorbar.ax.set_yticklabels(LABELS)
    colorbar.set_label("Δb label")
    return figure


def _rule_color(index: int) -> tuple[float, float, float, float]:
    from matplotlib import colormaps

    return colormaps["RdBu_r"]((index + 3) / 6)


def plot_control_surface(
    inference: FuzzyDampingInference,
    *,
    resolution: int = 81,
    span: float = 1.0,
) -> Figure:
    """Control surface Δb(e_f, ec_f) [N s/m] (Eqs. 13-19): a 3-D surface and a contour map.

    The grid covers ``span`` times the basic domains [-X_e, X_e] x [-X_ec, X_ec].
    """
    if resolution < 2:
        raise ValueError(f"resolution must be >= 2, got {resolution}")
    params = inference.params
    e_f = np.linspace(-span * params.error_range, span * params.error_range, resolution)
    ec_f = np.linspace(-span * params.rate_range, span * params.rate_range, resolution)
    E, C = np.meshgrid(e_f, ec_f, indexing="ij")
    B = inference.surface(E, C)
    figure = Figure(figsize=(12, 5), layout="constrained")
    surface_axes = figure.add_subplot(1, 2, 1, projection="3d")
    surface_axes.plot_surface(E, C, B, cmap="RdBu_r", linewidth=0, antialiased=True)
    surface_axes.set_xlabel("e_f [N]")
    surface_axes.set_ylabel("ec_f [N/s]")
    surface_axes.set_zlabel("Δb [N s/m]")
    surface_axes.set_title("Control surface Δb(e_f, ec_f)")
    contour_axes = figure.add_subplot(1, 2, 2)
    levels = np.linspace(-params.output_range, params.output_range, 15)
    filled = contour_axes.contourf(E, C, B, levels=levels, cmap="RdBu_r", extend="both")
    contour_axes.contour(E, C, B, levels=levels, colors="k", linewidths=0.3)
    colorbar = figure.colorbar(filled, ax=contour_axes, format="%.0f")
    colorbar.set_label("Δb [N s/m]")
    _finish(contour_axes, xlabel="e_f [N]", ylabel="ec_f [N/s]", title="Contours of Δb")
    return figure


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
    return figures


def plot_sweep(
    rows: Sequence[Mapping],
    parameter: str,
    *,
    metrics: Sequence[str] = ("cost", "iae", "max_overshoot", "max_steady_state_error"),
    best: Mapping | None = None,
    xlabel: str = "",
    log_x: bool = False,
) -> Figure:
    """Sweep metrics against one swept ``parameter`` (rows of :func:`avic_drake.sweep.sweep`).

    One panel per metric; ``best`` (the argmin row) is marked in every panel.
    """
    ordered = sorted(rows, key=lambda row: row[parameter])
    x = np.array([row[parameter] for row in ordered], dtype=float)
    figure = Figure(figsize=(3.2 * len(metrics) + 1, 3.4), layout="constrained")
    panels = np.atleast_1d(figure.subplots(1, len(metrics), sharex=True))
    for axes, metric in zip(panels, metrics, strict=True):
        y = np.array([np.nan if row[metric] is None else row[metric] for row in ordered], float)
        axes.plot(x, y, "o-", lw=1.2, ms=4)
        if best is not None and best.get(metric) is not None:
            axes.plot([best[parameter]], [best[metric]], "r*", ms=12, label="argmin J")
        if log_x:
            axes.set_xscale("log")
        _finish(axes, xlabel=xlabel or parameter, ylabel="", title=metric)
    if best is not None:
        panels[0].legend(fontsize="small")
    return figure


def plot_tradeoff(
    rows: Sequence[Mapping],
    parameter: str,
    *,
    x: str = "first_settling_time",
    y: str = "first_segment_steady_state_error",
    best: Mapping | None = None,
    xlabel: str = "settling time (±2 %) [s]",
    ylabel: str = "steady-state error [N]",
    title: str = "",
) -> Figure:
    """The trade-off curve of a sweep: metric ``y`` against metric ``x``, one point per
    value of ``parameter`` (annotated), e.g. response speed against steady-state
    accuracy over ε (Sect. 6.4). Rows where either metric is None are left out."""
    kept = sorted(
        (row for row in rows if row[x] is not None and row[y] is not None),
        key=lambda row: row[parameter],
    )
    figure = Figure(figsize=(6, 4.5), layout="constrained")
    axes = figure.subplots()
    xs = [row[x] for row in kept]
    ys = [row[y] for row in kept]
    axes.plot(xs, ys, "o-", lw=1.0, ms=5)
    for row in kept:
        axes.annotate(
            f"{row[parameter]:g}",
            (row[x], row[y]),
            textcoords="offset points",
            xytext=(4, 4),
            fontsize=8,
        )
    if best is not None and best[x] is not None and best[y] is not None:
        axes.plot([best[x]], [best[y]], "r*", ms=14, label=f"argmin J: {best[parameter]:g}")
        axes.legend()
    _finish(axes, xlabel=xlabel, ylabel=ylabel, title=title or f"Trade-off over {parameter}")
    return figure
