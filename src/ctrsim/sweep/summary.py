"""Summaries of a sweep's rows: rates and means per grid value with 95 % confidence
intervals (Wilson for rates, bootstrap for means), as a markdown table."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

CONFIDENCE = 0.95
RESAMPLES = 2000  # bootstrap resamples of a mean


def wilson(successes: int, n: int) -> tuple[float, float] | None:
    """The 95 % Wilson score interval of a rate successes / n (None for n = 0)."""
    if n == 0:
        return None
    from scipy.stats import binomtest

    ci = binomtest(successes, n).proportion_ci(confidence_level=CONFIDENCE, method="wilson")
    return float(ci.low), float(ci.high)


def bootstrap_mean(values: list[float]) -> tuple[float, float] | None:
    """A 95 % percentile-bootstrap interval of the mean of values, from a fixed seed (the
    same rows give the same report); None for fewer than two values."""
    if len(values) < 2:
        return None
    if min(values) == max(values):
        return float(values[0]), float(values[0])
    from scipy.stats import bootstrap

    data = (np.asarray(values, float),)
    res = bootstrap(data, np.mean, confidence_level=CONFIDENCE, n_resamples=RESAMPLES,
                    method="percentile", rng=np.random.default_rng(0))  # fmt: skip
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def summarise(
    grid: list[tuple[str, list[Any]]], rows: list[dict[str, Any]], by: list[str]
) -> list[dict[str, Any]]:
    """Per value combination of the keys in `by` (in grid order): runs, errors, runs
    whose scenario warned, rates and means, each with its 95 % interval (`*_ci`: Wilson
    for rates, bootstrap for means).

    success_rate counts every run (a run that failed did not form); deadlock_rate is over
    the runs that completed, the mean time to formation over the `formed` ones (those
    that completed and reached a formation time).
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
        reached = sum(bool(r["formation_reached"]) for r in ok)
        stuck = sum((r["deadlocks"] or 0) > 0 for r in ok)
        out.append({
            **dict(zip(by, values, strict=True)),
            "runs": len(group),
            "errors": len(group) - len(ok),
            "warned": sum(bool(r.get("warnings")) for r in group),
            "formed": len(times),
            "success_rate": reached / len(group),
            "success_rate_ci": wilson(reached, len(group)),
            "deadlock_rate": stuck / len(ok) if ok else None,
            "deadlock_rate_ci": wilson(stuck, len(ok)),
            "time_to_formation_mean": float(np.mean(times)) if times else None,
            "time_to_formation_mean_ci": bootstrap_mean(times),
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
    reached them), the median final side, slot and radius errors, the least inter-agent
    distance, the most steps inside an obstacle and the mean turn saturation."""
    out: dict[str, Any] = {}
    for key in ("time_to_formation", "formation_time_1pct"):
        stats = _quartiles([r[key] for r in ok if r.get(key) is not None])
        out[f"{key}_median"], out[f"{key}_iqr"] = stats["median"], stats["iqr"]
    for key in ("side", "slot", "radius"):  # SPEC R28: the slot's with time spacing
        errors = [r[f"final_{key}_error_max"] for r in ok
                  if r.get(f"final_{key}_error_max") is not None]  # fmt: skip
        out[f"final_{key}_error_median"] = float(np.median(errors)) if errors else None
    gaps = [r["min_interagent_distance"] for r in ok if r.get("min_interagent_distance")]
    out["min_interagent_distance_min"] = min(gaps) if gaps else None
    out["steps_inside_obstacle_max"] = max((r.get("steps_inside_obstacle") or 0 for r in ok),
                                           default=None)  # fmt: skip
    turns = [r["turn_saturation_fraction"] for r in ok
             if r.get("turn_saturation_fraction") is not None]  # fmt: skip
    out["turn_saturation_mean"] = float(np.mean(turns)) if turns else None
    return out


def format_table(table: list[dict[str, Any]]) -> str:
    """A markdown table of summarise() rows, each interval beside its figure:
    `0.8 [0.49, 0.94]`."""
    if not table:
        return "(no runs)\n"
    cols = [c for c in table[0] if not c.endswith("_ci")]

    def cell(v: Any) -> str:
        if v is None:
            return "-"
        return f"{v:.3g}" if isinstance(v, float) else str(v)

    def shown(row: dict[str, Any], c: str) -> str:
        ci = row.get(f"{c}_ci")
        return cell(row[c]) + (f" [{ci[0]:.3g}, {ci[1]:.3g}]" if ci is not None else "")

    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(shown(r, c) for c in cols) + " |" for r in table]
    return "\n".join(lines) + "\n"
