"""Figures of the fuzzy controller (Sect. 4.1): membership functions, rule table, surface.

Matplotlib ``Figure`` objects, no pyplot state; :mod:`avic_drake.plotting` re-exports them.
:func:`finish_axes` is the axes styling every figure module shares.
"""

import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure
from matplotlib.text import Text

from avic_drake.control.fuzzy import DOMAIN, LABELS, FuzzyDampingInference, FuzzyParams


def plain_text(figure: Figure) -> Figure:
    """``figure`` with every text drawn as written, not as mathtext: titles, legends and tick
    labels carry user strings (a scenario's description and name, controller and matrix
    scenario names), and one like ``cost $x^$`` made matplotlib raise at savefig, after the
    run had simulated (a fresh audit). Call it before ``savefig``."""
    for text in figure.findobj(Text):
        text.set_parse_math(False)
    return figure


def finish_axes(axes, *, xlabel: str = "time [s]", ylabel: str, title: str) -> None:
    """Axis labels, title and a light grid."""
    axes.set_xlabel(xlabel)
    axes.set_ylabel(ylabel)
    axes.set_title(title)
    axes.grid(alpha=0.3)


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
        finish_axes(axes, xlabel=xlabel, ylabel="membership degree", title="")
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
    finish_axes(contour_axes, xlabel="e_f [N]", ylabel="ec_f [N/s]", title="Contours of Δb")
    return figure
