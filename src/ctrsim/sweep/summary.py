"""Summaries of a sweep's rows: rates per grid value, as a markdown table."""

from __future__ import annotations

import json
from typing import Any

import numpy as np


def summarise(
    grid: list[tuple[str, list[Any]]], rows: list[dict[str, Any]], by: list[str]
) -> list[dict[str, Any]]:
    """Per value combination of the keys in `by` (in grid order): runs, errors, rates.

    success_rate counts every run (a run that failed did not form); deadlock_rate and the
    mean time to formation are over the runs that completed.
    """
    order = {key: [json.dumps(v) for v in values] for key, values in grid}
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault(tuple(row.get(k) for k in by), []).append(row)

    def rank(item: tuple) -> list[int]:
        return [order[k].index(json.dumps(v)) if json.dumps(v) in order[k] else -1
                for k, v in zip(by, item[0], strict=True)]  # fmt: skip

    out = []
    for values, group in sorted(groups.items(), key=rank):
        ok = [r for r in group if r["status"] == "ok"]
        times = [r["time_to_formation"] for r in ok if r["time_to_formation"] is not None]
        out.append({
            **dict(zip(by, values, strict=True)),
            "runs": len(group),
            "errors": len(group) - len(ok),
            "success_rate": sum(bool(r["formation_reached"]) for r in ok) / len(group),
            "deadlock_rate": sum((r["deadlocks"] or 0) > 0 for r in ok) / len(ok) if ok else None,
            "time_to_formation_mean": float(np.mean(times)) if times else None,
        })  # fmt: skip
    return out


def format_table(table: list[dict[str, Any]]) -> str:
    """A markdown table of summarise() rows."""
    if not table:
        return "(no runs)\n"
    cols = list(table[0])

    def cell(v: Any) -> str:
        if v is None:
            return "-"
        return f"{v:.3g}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(cell(r[c]) for c in cols) + " |" for r in table]
    return "\n".join(lines) + "\n"
