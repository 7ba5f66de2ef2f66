"""ctrsim sweep-report: rates against each grid dimension, as PNG plots and markdown."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from ..sweep import format_table, read_rows, summarise

RATES = (("success_rate", "formation reached"), ("deadlock_rate", "runs with a deadlock"),
         ("time_to_formation_mean", "mean time to formation [s]"))  # fmt: skip


def _label(value: object) -> str:
    """A grid value as a tick label: a table's values joined ("fixed-wing 3"), a stored
    JSON table too, anything else as it is."""
    if isinstance(value, str) and value.startswith("{"):
        try:
            value = json.loads(value)
        except json.JSONDecodeError:
            return value
    if isinstance(value, dict):
        return " ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value.values())
    return str(value)


def _dimension_figure(key: str, table: list[dict]):
    """Three panels: success rate, deadlock rate and mean time to formation against key."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10.0, 3.2), dpi=100, layout="constrained")
    axes = fig.subplots(1, 3)
    labels = [_label(r[key]) for r in table]
    for ax, (metric, title) in zip(axes, RATES, strict=True):
        missing = [r[metric] is None for r in table]
        values = [0.0 if gap else r[metric] for r, gap in zip(table, missing, strict=True)]
        x = np.arange(len(table))
        ax.bar(x, values, color="tab:blue" if metric != "deadlock_rate" else "tab:red")
        ax.set_xticks(x, labels, rotation=20 if max(map(len, labels)) > 8 else 0)
        top = 1.0 if metric != "time_to_formation_mean" else max(max(values), 1.0) * 1.1
        ax.set_ylim(0.0, top)
        for k in np.flatnonzero(missing):  # nothing to show (no run formed): say so, not 0
            ax.text(k, 0.05 * top, "n/a", ha="center", fontsize=8)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(key)
    return fig


def write_sweep_report(directory: str | Path, csv_out: bool = False) -> Path:
    """Write report.md and one PNG per grid dimension into directory; optionally runs.csv."""
    folder = Path(directory)
    grid, rows = read_rows(folder)
    keys = [k for k, _ in grid]
    lines = [f"# Sweep report: {folder.name}", "",
             f"{len(rows)} runs, {sum(r['status'] != 'ok' for r in rows)} errors.", ""]  # fmt: skip
    for key in keys:
        table = summarise(grid, rows, [key])
        png = folder / f"by-{key.replace('.', '-')}.png"
        _dimension_figure(key, table).savefig(png)
        lines += [f"## Against `{key}`", "", format_table(table), f"![{key}]({png.name})", ""]
    lines += ["## Every grid point", "", format_table(summarise(grid, rows, keys))]
    report = folder / "report.md"
    report.write_text("\n".join(lines), encoding="utf-8")
    if csv_out:
        with open(folder / "runs.csv", "w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]) if rows else ["run_id"])
            writer.writeheader()
            writer.writerows(rows)
    return report
