"""ctrsim sweep-report: rates against each grid dimension, as PNG plots and markdown."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from ..sweep import format_table, read_rows, summarise

RATES = (("success_rate", "formation reached"), ("deadlock_rate", "runs with a deadlock"),
         ("time_to_formation_mean", "mean time to formation [s]"))  # fmt: skip


def _value(value: object) -> object:
    """A grid value as the sweep file gave it (a table or list stored as JSON read back)."""
    if isinstance(value, str) and value[:1] in "{[":
        try:
            return json.loads(value)
        except json.JSONDecodeError:
            return value
    return value


def _label(value: object, keyed: bool = False) -> str:
    """A grid value as a tick label: a table's values joined ("fixed-wing 3"), with their
    keys when keyed ("position_noise 0.1": values alone would be ambiguous), an empty
    table as "none", anything else as it is."""
    value = _value(value)
    if isinstance(value, dict):
        if not value:
            return "none"
        shown = {k: f"{v:g}" if isinstance(v, float) else str(v) for k, v in value.items()}
        return (
            "\n".join(f"{k} {v}" for k, v in shown.items()) if keyed else " ".join(shown.values())
        )
    return str(value)


def _ticks(options: list) -> list[str]:
    """Tick labels of a key's values: short, unless two would read the same."""
    short = [_label(v) for v in options]
    return short if len(set(short)) == len(short) else [_label(v, keyed=True) for v in options]


def _place(options: list, value: object) -> int:
    """The index of a row's value among the key's values in the sweep file."""
    wanted = json.dumps(_value(value), sort_keys=True)
    return [json.dumps(v, sort_keys=True) for v in options].index(wanted)


MAX_GROUPS = 12  # bars per value of a key: combinations of the other keys drawn apart


def _group_label(row: dict, others: list[str]) -> str:
    """The combination of the other keys' values a summarise() row belongs to."""
    return ", ".join(f"{k.split('.')[-1]} {_label(row[k])}" for k in others)


def _groups(grid: list, rows: list[dict], key: str) -> tuple[list[dict], list[str], str]:
    """summarise() rows by key and by the other keys (the keys drawn apart), and a note;
    pooled over the other keys when they combine in more than MAX_GROUPS ways (the
    note says so)."""
    others = [k for k, _ in grid if k != key]
    combos = len(summarise(grid, rows, others)) if others else 1
    if not others or combos > MAX_GROUPS:
        note = f"pooled over {combos} combinations of {', '.join(others)}" if others else ""
        return summarise(grid, rows, [key]), [], note
    return summarise(grid, rows, [key, *others]), others, ""


def _bars(ax, table: list[dict], key: str, others: list[str], options: list,
          metric: str) -> float:  # fmt: skip
    """One panel: a bar per row of table at its value of key, side by side by its group
    (the other keys' values), 95 % intervals as error bars, n above the axis; returns
    the panel's top."""
    labels = list(dict.fromkeys(_group_label(r, others) for r in table))
    width = 0.8 / len(labels)
    highs = [r[f"{metric}_ci"][1] for r in table if r[f"{metric}_ci"] is not None]
    top = 1.0 if metric != "time_to_formation_mean" else 1.1 * max(
        [*highs, *(r[metric] or 0.0 for r in table), 1.0])  # fmt: skip
    for g, label in enumerate(labels):
        mine = [r for r in table if _group_label(r, others) == label]
        x = np.array([_place(options, r[key]) for r in mine], float)
        x += (g - (len(labels) - 1) / 2) * width
        y = np.array([r[metric] if r[metric] is not None else 0.0 for r in mine])
        ci = np.array([r[f"{metric}_ci"] or (v, v) for r, v in zip(mine, y, strict=True)])
        err = np.clip(np.stack([y - ci[:, 0], ci[:, 1] - y]), 0.0, None)
        ax.bar(x, y, width, yerr=err, capsize=2, label=label or None,
               error_kw={"linewidth": 0.8})  # fmt: skip
        for xi, r in zip(x, mine, strict=True):
            n = {
                "success_rate": r["runs"],
                "deadlock_rate": r["runs"] - r["errors"],
                "time_to_formation_mean": r["formed"],
            }[metric]  # the runs each figure counts
            text = "n/a" if r[metric] is None else f"n={n}"
            ax.text(xi, 0.01 * top, text, ha="center", va="bottom", fontsize=6, rotation=90)
    return top


def _dimension_figure(grid: list, rows: list[dict], key: str):
    """Three panels against key: success rate, deadlock rate and mean time to formation,
    one bar per value of key and combination of the other keys, with 95 % intervals as
    error bars (Wilson, bootstrap) and the number of runs of each bar."""
    from matplotlib.figure import Figure

    table, others, note = _groups(grid, rows, key)
    options = list(dict(grid)[key])
    values = _ticks(options)
    fig = Figure(figsize=(11.0, 3.6), dpi=100, layout="constrained")
    axes = fig.subplots(1, 3)
    for ax, (metric, title) in zip(axes, RATES, strict=True):
        top = _bars(ax, table, key, others, options, metric)
        tall = any("\n" in v for v in values)  # keyed tables: one line per key
        ax.set_xticks(range(len(values)), values, fontsize=5 if tall else None,
                      rotation=90 if tall else 20 if max(map(len, values)) > 8 else 0)  # fmt: skip
        ax.set_ylim(0.0, top)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(key)
    if others:
        axes[-1].legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.suptitle(f"against {key}: 95 % intervals (Wilson for rates, bootstrap for means)"
                 + (f"; {note}" if note else ""), fontsize=9)  # fmt: skip
    return fig


def _csv(path: Path, table: list[dict]) -> None:
    """table (dicts with the same keys) as CSV; intervals as two columns, _lo and _hi."""
    flat = []
    for r in table:
        row = {}
        for k, v in r.items():
            if k.endswith("_ci"):
                row[f"{k[:-3]}_lo"], row[f"{k[:-3]}_hi"] = v if v is not None else (None, None)
            else:
                row[k] = v
        flat.append(row)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(flat[0]) if flat else ["run_id"])
        writer.writeheader()
        writer.writerows(flat)


def write_sweep_report(directory: str | Path, csv_out: bool = False) -> Path:
    """Write the report of a sweep folder, as ``ctrsim sweep-report`` does.

    ``report.md`` (a table per grid key and one of every grid point, rates with their
    95 % Wilson intervals and means with bootstrap intervals) and one PNG per grid key.

    Parameters
    ----------
    directory : str or path-like
        A sweep folder (:func:`ctrsim.sweep.run_sweep`).
    csv_out : bool, optional
        Also write ``runs.csv`` (a row per run) and ``points.csv`` (a row per grid
        point, with the intervals).

    Returns
    -------
    pathlib.Path
        ``report.md``.
    """
    folder = Path(directory)
    grid, rows = read_rows(folder)
    keys = [k for k, _ in grid]
    lines = [f"# Sweep report: {folder.name}", "",
             f"{len(rows)} runs, {sum(r['status'] != 'ok' for r in rows)} errors. Rates and "
             "means carry their 95 % intervals in brackets (Wilson for rates, bootstrap for "
             "means).", ""]  # fmt: skip
    for key in keys if rows else ():  # no runs stored yet: the tables say so, no figures
        png = folder / f"by-{key.replace('.', '-')}.png"
        _dimension_figure(grid, rows, key).savefig(png)
        lines += [f"## Against `{key}`", "", format_table(summarise(grid, rows, [key])),
                  f"![{key}]({png.name})", ""]  # fmt: skip
    points = summarise(grid, rows, keys)
    lines += ["## Every grid point", "", format_table(points)]
    report = folder / "report.md"
    report.write_text("\n".join(lines), encoding="utf-8")
    if csv_out:
        _csv(folder / "runs.csv", rows)
        _csv(folder / "points.csv", points)
    return report
