"""Every built-in scenario (and variants) and 24 generated worlds give, bit for bit, the
trajectories, phases, ranks and events that main gave before the engine redesign
(tests/fixtures/engine_digests.json, written by tests/engine_digests.py)."""

from __future__ import annotations

import json

import pytest

import ctrsim
from engine_digests import FIXTURE, cases, digest

pytestmark = pytest.mark.slow

EXPECTED = json.loads(FIXTURE.read_text(encoding="utf-8"))
CASES = cases()


def test_every_case_has_a_recorded_digest() -> None:
    """The cases and the fixture name the same runs."""
    assert [label for label, _ in CASES] == list(EXPECTED)


@pytest.mark.parametrize(("label", "scenario"), CASES, ids=[label for label, _ in CASES])
def test_run_equals_the_recorded_one(label: str, scenario: ctrsim.Scenario) -> None:
    """Same steps, final positions (exact), ranks, events and array bytes."""
    got = digest(ctrsim.simulate(scenario))
    want = EXPECTED[label]
    assert got["steps"] == want["steps"]
    assert got["rank"] == want["rank"]
    assert got["n_events"] == want["n_events"]
    assert got["final"] == want["final"]
    assert got == want
