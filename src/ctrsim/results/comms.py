"""The link's figures of a run (SPEC R29): what the radio delivered and how old the
beliefs the laws used were, and the rank conflicts met."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .result import Result

LINK_FIGURES = ("delivery_ratio", "message_age_mean", "message_age_max")


def link_figures(counts: np.ndarray) -> dict[str, float | None]:
    """delivery_ratio, message_age_mean (s) and message_age_max (s) from the link's
    counters (5,: copies sent to agents in range, arrived by the end, the sum of the ages
    of the leader beliefs used, s, their number, the largest, s; state.Link.counts);
    None where nothing was sent or no belief used."""
    sent, delivered, total, used, most = (float(c) for c in counts)
    return {"delivery_ratio": delivered / sent if sent > 0 else None,
            "message_age_mean": total / used if used > 0 else None,
            "message_age_max": most if used > 0 else None}  # fmt: skip


def comms_figures(result: Result) -> dict[str, Any]:
    """The metrics of the link (ctrsim.results.metric_table): null with the paper's
    perfect link (no [comms] table), rank_conflicts counted from the events."""
    figures = result.link or dict.fromkeys(LINK_FIGURES)
    conflicts = sum(e.kind == "rank_conflict" for e in result.events)
    return {**figures, "rank_conflicts": conflicts if result.link is not None else None}
