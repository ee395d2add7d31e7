"""The comparison's report: ``comparison.csv`` (exactly :data:`~avic_drake.comparison.COLUMNS`),
``comparison.md`` (the table and every miss against issue 11's bar), ``comparison.png``
(the heat map), ``tuned_gains.yaml`` and ``tuning.csv``."""

import csv
import math
import pathlib

import yaml

from avic_drake.comparison import COLUMNS, ComparisonResult
from avic_drake.run_folder import FolderKind

__all__ = ["COMPARISON_FOLDER", "avic_losses", "format_markdown", "write_comparison"]

#: The files write_comparison writes (tuning.csv only if tuned).
FILES = ("comparison.csv", "comparison.md", "comparison.png", "tuned_gains.yaml", "tuning.csv")
#: The output folder of ``avic-drake compare``: only these files (run_folder.FolderKind).
COMPARISON_FOLDER = FolderKind("comparison", "comparison.csv", FILES, header=tuple(COLUMNS))


def _fmt(value, digits: int = 3) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if math.isnan(value):
            return "—"
        if math.isinf(value):
            return "not settled"
        return f"{value:.{digits}g}"
    return str(value)


def avic_losses(rows: list[dict], *, avic: str = "AVIC", ic: str = "IC") -> list[str]:
    """Where ``avic`` misses issue 11's bar on these rows, one line per miss: not stable,
    more than 10 mode switches, IAE more than 10 % above the best baseline's, true-force
    steady-state error more than 0.2 % of f_d above IC's."""
    by_scenario: dict[str, dict[str, dict]] = {}
    for row in rows:
        by_scenario.setdefault(row["scenario"], {})[row["controller"]] = row
    lines = []
    for scenario, runs in by_scenario.items():
        if avic not in runs:
            continue
        a = runs[avic]
        baselines = [r for name, r in runs.items() if name != avic and r["stable"]]
        if not a["stable"]:
            lines.append(f"{scenario}: {avic} not stable ({a['instability']})")
        if a["mode_switches"] > 10:
            lines.append(f"{scenario}: {avic} switches mode {a['mode_switches']} times")
        if baselines:
            best = min(baselines, key=lambda r: r["iae"])
            if a["iae"] > 1.1 * best["iae"]:
                lines.append(
                    f"{scenario}: {avic} IAE {a['iae']:.3g} N s vs {best['controller']} "
                    f"{best['iae']:.3g} ({a['iae'] / best['iae']:.2f}x)"
                )
        if ic in runs:
            allowed = runs[ic]["steady_state_error"] + 0.002 * a["desired_force"]
            if a["steady_state_error"] > allowed:
                lines.append(
                    f"{scenario}: {avic} steady-state error {a['steady_state_error']:.3g} N vs "
                    f"IC {runs[ic]['steady_state_error']:.3g} N (+0.2 % f_d allowed)"
                )
    return lines


def format_markdown(result: ComparisonResult) -> str:
    """The Markdown table(s): IAE, settling, steady-state error, switches, stability."""
    rows = result.rows
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    cell = {(r["scenario"], r["controller"]): r for r in rows}
    half = "odd" if result.matrix.training == "even" else "even"
    lines = [
        f"Test half ({half} indices) of the matrix; baselines tuned on the {result.matrix.training}"
        " half. Metrics on the true contact force; **bold**: the lowest IAE among stable runs;"
        " † not stable (summary.py).",
        "",
        "Tuned gains: "
        + (
            "; ".join(
                f"{name}: " + ", ".join(f"{k} = {v:.4g}" for k, v in values.items())
                for name, values in result.gains.items()
            )
            or "none"
        ),
        "",
    ]
    for metric, title in (
        ("iae", "IAE [N s]"),
        ("settling_time", "settling time, worst segment [s]"),
        ("steady_state_error", "steady-state error, worst segment [N]"),
        ("overshoot", "overshoot, worst segment [N]"),
        ("mode_switches", "mode switches"),
    ):
        lines += [f"**{title}**", ""]
        lines.append("| scenario | " + " | ".join(controllers) + " |")
        lines.append("| --- |" + " --- |" * len(controllers))
        for scenario in scenarios:
            stable = [
                cell[(scenario, c)]
                for c in controllers
                if (scenario, c) in cell and cell[(scenario, c)]["stable"]
            ]
            best = min((r["iae"] for r in stable), default=None)
            cells = []
            for c in controllers:
                r = cell.get((scenario, c))
                if r is None:
                    cells.append("")
                    continue
                text = _fmt(r[metric])
                if metric == "iae" and r["stable"] and r["iae"] == best:
                    text = f"**{text}**"
                if not r["stable"]:
                    text += " †"
                cells.append(text)
            lines.append(f"| {scenario} | " + " | ".join(cells) + " |")
        lines.append("")
    unstable = [r for r in rows if not r["stable"]]
    if unstable:
        lines += ["**Not stable**", ""]
        lines += [f"- {r['scenario']}, {r['controller']}: {r['instability']}" for r in unstable]
        lines.append("")
    lines += ["**Where AVIC misses issue 11's bar**", ""]
    if "AVIC" not in controllers:
        lines.append("- AVIC is not in this comparison (none of its controllers is named AVIC)")
    else:
        lines += [f"- {line}" for line in avic_losses(rows)] or ["- nowhere"]
    lines.append("")
    return "\n".join(lines)


def write_comparison(result: ComparisonResult, output: pathlib.Path) -> list[pathlib.Path]:
    """comparison.csv (COLUMNS exactly), comparison.md, comparison.png, tuned_gains.yaml and,
    if tuned, tuning.csv (every candidate's row)."""
    from avic_drake.plotting_sweep import plot_comparison_heatmap

    output.mkdir(parents=True, exist_ok=True)
    written = []
    path = output / "comparison.csv"
    with path.open("w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(COLUMNS)
        for row in result.rows:
            writer.writerow([row[c] for c in COLUMNS])
    written.append(path)
    path = output / "comparison.md"
    path.write_text(format_markdown(result))
    written.append(path)
    path = output / "comparison.png"
    plot_comparison_heatmap(result.rows).savefig(path, dpi=110)
    written.append(path)
    path = output / "tuned_gains.yaml"
    training = [result.matrix.scenarios[i].name for i in result.matrix.training_indices()]
    path.write_text(
        "# Gains tuned on the training half: "
        + ", ".join(training)
        + "\n"
        + yaml.safe_dump({"gains": result.gains}, sort_keys=False)
    )
    written.append(path)
    if result.tuning:
        path = output / "tuning.csv"
        with path.open("w", newline="") as file:
            writer = csv.writer(file)
            writer.writerow(["controller", "parameters", "cost", "stable", "unstable_scenarios"])
            for name, sweep_result in result.tuning.items():
                for row in sweep_result.rows:
                    params = "; ".join(f"{p}={row[p]:.6g}" for p in sweep_result.parameters)
                    writer.writerow(
                        [name, params, row["cost"], row["stable"], row["unstable_scenarios"]]
                    )
        written.append(path)
    return written
