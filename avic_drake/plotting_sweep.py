"""Figures of sweeps and comparisons (matplotlib ``Figure`` objects, no pyplot state).

:func:`plot_sweep` (metrics against a swept parameter, rows of
:func:`avic_drake.sweep.sweep`), :func:`plot_tradeoff` (settling time against steady-state
error over ε, Sect. 6.4), :func:`plot_sweep_summary` (``avic-drake sweep``) and
:func:`plot_comparison_heatmap` (``avic-drake compare``).
"""

import math
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure

from avic_drake.plotting_fuzzy import finish_axes, plain_text

__all__ = ["plot_comparison_heatmap", "plot_sweep", "plot_sweep_summary", "plot_tradeoff"]


def _number(value) -> float | None:
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def plot_sweep_summary(rows: Sequence[dict], parameters: Sequence[str]) -> Figure:
    """The sweep cost J against each varied parameter, one panel per parameter, one
    colour per controller; unstable runs (summary.py) as crosses, refused ones left out.
    Non-numeric parameters are plotted by the index of their value."""
    count = max(len(parameters), 1)
    figure = Figure(figsize=(5 * min(count, 3), 3.6 * math.ceil(count / 3)), layout="constrained")
    panels = np.atleast_1d(figure.subplots(math.ceil(count / 3), min(count, 3))).ravel()
    controllers = sorted({row["controller"] for row in rows})
    colours = {name: f"C{i}" for i, name in enumerate(controllers)}
    for axes, path in zip(panels, parameters, strict=False):
        labels = sorted({str(row.get(path)) for row in rows})
        numeric = all(_number(row.get(path)) is not None for row in rows)
        for name in controllers:
            for stable, marker in ((True, "o"), (False, "x")):
                x, y = [], []
                for row in rows:
                    cost = _number(row["cost"])
                    if row["controller"] != name or bool(row["stable"]) != stable or cost is None:
                        continue
                    value = row.get(path)
                    x.append(float(value) if numeric else labels.index(str(value)))
                    y.append(cost)
                if x:
                    axes.scatter(
                        x,
                        y,
                        marker=marker,
                        color=colours[name],
                        label=f"{name}{'' if stable else ' (unstable)'}",
                        alpha=0.8,
                    )
        if not numeric:
            axes.set_xticks(range(len(labels)), labels, rotation=30, ha="right")
        else:
            values = [float(row.get(path)) for row in rows]
            if min(values) > 0 and max(values) / min(values) > 50:
                axes.set_xscale("log")
        axes.set_xlabel(path)
        axes.set_ylabel("sweep cost J [N s]")
        axes.set_yscale("log")
        axes.grid(alpha=0.3)
    for axes in panels[len(parameters) :]:
        axes.set_visible(False)
    if panels[0].get_legend_handles_labels()[0]:  # none when no run has a finite cost
        panels[0].legend(fontsize="small")
    return plain_text(figure)


def plot_comparison_heatmap(
    rows: Sequence[dict], *, metric: str = "iae", title: str = ""
) -> Figure:
    """Scenarios (rows) x controllers (columns), coloured by log10(metric / the scenario's
    best); the cell text is the metric; unstable runs are marked "unstable"."""
    scenarios = list(dict.fromkeys(row["scenario"] for row in rows))
    controllers = list(dict.fromkeys(row["controller"] for row in rows))
    value = np.full((len(scenarios), len(controllers)), np.nan)
    stable = np.zeros_like(value, dtype=bool)
    for row in rows:
        i, j = scenarios.index(row["scenario"]), controllers.index(row["controller"])
        number = _number(row[metric])
        value[i, j] = number if number is not None else np.nan
        stable[i, j] = bool(row["stable"])
    best = np.nanmin(np.where(stable & np.isfinite(value), value, np.nan), axis=1, initial=np.inf)
    best = np.where(np.isfinite(best), best, np.nanmin(value, axis=1, initial=np.inf))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.log10(np.maximum(value, 1e-12) / np.maximum(best[:, None], 1e-12))
    ratio = np.clip(np.nan_to_num(ratio, nan=2.0), 0.0, 2.0)
    figure = Figure(
        figsize=(2.0 + 1.5 * len(controllers), 1.0 + 0.38 * len(scenarios)), layout="constrained"
    )
    axes = figure.subplots()
    image = axes.imshow(
        ratio, cmap="RdYlGn_r", norm=TwoSlopeNorm(vmin=0.0, vcenter=0.3, vmax=2.0), aspect="auto"
    )
    for i in range(len(scenarios)):
        for j in range(len(controllers)):
            text = "—" if np.isnan(value[i, j]) else f"{value[i, j]:.3g}"
            if not stable[i, j]:
                text += "\nunstable"
            axes.text(j, i, text, ha="center", va="center", fontsize=7)
    axes.set_xticks(range(len(controllers)), controllers)
    axes.set_yticks(range(len(scenarios)), scenarios, fontsize=8)
    axes.set_title(title or f"{metric} (colour: log10 of the ratio to the scenario's best)")
    figure.colorbar(image, ax=axes, label=f"log10({metric} / best)")
    return plain_text(figure)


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
        finish_axes(axes, xlabel=xlabel or parameter, ylabel="", title=metric)
    if best is not None:
        panels[0].legend(fontsize="small")
    return plain_text(figure)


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
    finish_axes(axes, xlabel=xlabel, ylabel=ylabel, title=title or f"Trade-off over {parameter}")
    return plain_text(figure)
