"""Digests of whole runs, to hold the engine to the results of an earlier main bit for bit.

`python tests/engine_digests.py --write` records the digests of CASES into
tests/fixtures/engine_digests.json (done once, on the main before the engine redesign);
tests/test_engine_fixtures.py recomputes them and compares. A digest covers the exact
bytes of the positions, phases and ranks and the events as JSON.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

import ctrsim
from ctrsim.generate import random_scenario
from ctrsim.scenario import with_overrides

FIXTURE = Path(__file__).parent / "fixtures" / "engine_digests.json"

# built-in scenarios whole, and variants that take the other paths of the engine
BUILTIN_CASES: list[tuple[str, dict[str, Any]]] = [
    ("paper-fig1", {}),
    ("paper-fig2", {}),
    ("paper-fig3", {}),
    ("pocket", {}),
    ("ring-6", {}),
    ("ring-12", {}),
    ("paper-fig1", {"sim.replan": "on-conflict", "sim.deadlock": "detect"}),
    ("paper-fig2", {"sim.memory": "static", "sim.replan": "on-conflict"}),
    ("paper-fig3", {"sim.replan": "on-conflict"}),
    ("pocket", {"sim.deadlock": "resolve"}),
    ("pocket", {"sim.memory": "static", "sim.replan": "on-conflict"}),
]


def random_cases() -> list[tuple[str, ctrsim.Scenario]]:
    """Generated worlds (seeds 0..23): 2 to 6 agents, both memories and replan policies."""
    out = []
    for seed in range(24):
        rng = np.random.default_rng(seed)
        params = {
            "n_agents": 2 + seed % 5,
            "obstacle_density": (0.05, 0.1, 0.2)[seed % 3],
            "memory": ("none", "static")[seed % 2],
            "replan": ("on-change", "on-conflict")[(seed // 2) % 2],
            "t_max": 400.0,
            "deadlock": ("off", "detect", "resolve")[(seed // 4) % 3],
        }
        out.append((f"random-{seed}", random_scenario(rng, **params)))
    return out


def cases() -> list[tuple[str, ctrsim.Scenario]]:
    """Every case as (id, scenario)."""
    out = []
    for name, overrides in BUILTIN_CASES:
        label = name + "".join(f",{k}={v}" for k, v in overrides.items())
        out.append((label, with_overrides(ctrsim.load_scenario(name), overrides)))
    return out + random_cases()


def digest(result: ctrsim.Result) -> dict[str, Any]:
    """What a run must reproduce: hashes of its arrays and events, and a few plain figures
    that say where a difference lies."""

    def sha(data: bytes) -> str:
        return hashlib.sha256(data).hexdigest()

    events = json.dumps([json.loads(e.to_json()) for e in result.events]).encode()
    return {
        "steps": len(result.t) - 1,
        "positions": sha(np.ascontiguousarray(result.positions).tobytes()),
        "phase": sha(np.ascontiguousarray(result.phase).tobytes()),
        "rank": [int(r) for r in result.rank],
        "events": sha(events),
        "n_events": len(result.events),
        "final": [[float(c).hex() for c in row] for row in result.positions[-1]],
    }


def main() -> None:
    """With --write, record the digests of every case."""
    table = {}
    for label, s in cases():
        table[label] = digest(ctrsim.simulate(s))
        print(label, table[label]["n_events"], flush=True)
    if "--write" in sys.argv:
        FIXTURE.write_text(json.dumps(table, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
