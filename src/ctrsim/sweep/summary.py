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
            **_spread(ok),
        })  # fmt: skip
    return out


def _quartiles(values: list[float]) -> dict[str, float | None]:
    """Median and interquartile range of values (None for none)."""
    if not values:
        return {"median": None, "iqr": None}
    q1, q2, q3 = np.percentile(values, [25, 50, 75])
    return {"median": float(q2), "iqr": float(q3 - q1)}


def _spread(ok: list[dict[str, Any]]) -> dict[str, Any]:
    """Over the completed runs: medians and IQRs of the formation times (of the runs that
    reached them), the median final side error, the least inter-agent distance, the most
    steps inside an obstacle and the mean turn saturation."""
    out: dict[str, Any] = {}
    for key in ("time_to_formation", "formation_time_1pct"):
        stats = _quartiles([r[key] for r in ok if r.get(key) is not None])
        out[f"{key}_median"], out[f"{key}_iqr"] = stats["median"], stats["iqr"]
    sides = [r["final_side_error_max"] for r in ok if r.get("final_side_error_max") is not None]
    out["final_side_error_median"] = float(np.median(sides)) if sides else None
    gaps = [r["min_interagent_distance"] for r in ok if r.get("min_interagent_distance")]
    out["min_interagent_distance_min"] = min(gaps) if gaps else None
    out["steps_inside_obstacle_max"] = max((r.get("steps_inside_obstacle") or 0 for r in ok),
                                           default=None)  # fmt: skip
    turns = [r["turn_saturation_fraction"] for r in ok
             if r.get("turn_saturation_fraction") is not None]  # fmt: skip
    out["turn_saturation_mean"] = float(np.mean(turns)) if turns else None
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
