"""The verdicts of a run (ctrsim.results.verdict): what the summary and the report say of it."""

from __future__ import annotations

import dataclasses

import pytest

import ctrsim
from ctrsim.results.result import Event
from ctrsim.results.verdict import verdicts
from ctrsim.scenario import with_overrides


@pytest.fixture(scope="module")
def fig1_result() -> ctrsim.Result:
    return ctrsim.simulate(ctrsim.load_scenario("paper-fig1"))


def _lines(name: str, overrides: dict, metrics: dict | None = None) -> dict[str, list[str]]:
    result = ctrsim.simulate(with_overrides(ctrsim.load_scenario(name), overrides))
    out: dict[str, list[str]] = {}
    for label, text in verdicts(result, metrics):
        out.setdefault(label, []).append(text)
    return out


def test_a_formed_run_says_when_and_against_what() -> None:
    """paper-fig1 forms: the time and both errors against their tolerances, in metres."""
    lines = _lines("paper-fig1", {})
    formation = lines["formation"][0]
    assert formation.startswith("reached at t = 320.7 s")
    assert "<= 0.5 m" in formation and "<= 0.866 m" in formation
    assert lines["safety"][0].startswith("ok: least inter-agent distance 7.85 m >= ")
    assert "l_a - eps_a = 4.66 m; 0 steps with an agent inside an obstacle" in lines["safety"][0]
    assert "not arrived" not in lines
    assert lines["ranks"] == ["agent 0: 3, agent 1: 1, agent 2: 2"]


def test_a_trapped_agent_is_named_with_its_deadlocks_and_a_hint() -> None:
    """pocket (memory none): agent 0 never enters B(p_g, D); the summary counts its
    deadlock events and suggests memory static and deadlock resolve; the formation is
    'NOT reached' without blaming the slot order on the agents that are there."""
    lines = _lines("pocket", {})
    assert lines["formation"][0].startswith("NOT reached; final radius error")
    assert "rank order" not in lines["formation"][0]
    (trapped,) = lines["not arrived"]
    assert trapped.startswith("agent 0 never entered B(p_g, D = 44.6 m): 7 deadlock events")
    assert "--set sim.memory=static" in trapped and "--set sim.deadlock=resolve" in trapped
    static = _lines("pocket", {"sim.memory": "static"})
    assert "not arrived" not in static and static["formation"][0].startswith("reached")


def test_a_run_cut_short_and_a_breach_are_said() -> None:
    """Agents still on their way at t_max are named as such; a least distance below the
    bound (given here through the metrics) is VIOLATED with '<'."""
    lines = _lines("pocket", {"sim.t_max": 20.0})
    assert len(lines["not arrived"]) == 3
    assert all("still on its way at t_max" in t for t in lines["not arrived"])
    result = ctrsim.simulate(ctrsim.load_scenario("paper-fig1"))
    metrics = {**result.metrics(), "min_interagent_distance": 1.0, "steps_inside_obstacle": 2}
    safety = dict(verdicts(result, metrics))["safety"]
    assert safety.startswith("VIOLATED: least inter-agent distance 1 m < l_a - eps_a")
    assert safety.endswith("2 steps with an agent inside an obstacle")


def test_3d_names_the_altitude_error_and_a_formation_that_did_not_hold() -> None:
    """In 3D the altitude error is judged too; a run whose errors end within tolerance but
    that did not hold the formation long enough says so."""
    formation = dict(verdicts(ctrsim.simulate(ctrsim.load_scenario("paper-fig3"))))["formation"]
    assert "altitude error" in formation and formation.startswith("reached")
    result = ctrsim.simulate(ctrsim.load_scenario("paper-fig1"))
    metrics = {**result.metrics(), "formation_reached": False}
    text = dict(verdicts(result, metrics))["formation"]
    assert text.startswith("NOT reached") and "has not held for T_hold = 62.8 s" in text


def test_the_report_header_counts_every_step(tmp_path) -> None:
    """With record_every = 7 the header gives the run's steps, not the recorded rows."""
    from ctrsim.viz.report import write_report

    s = with_overrides(ctrsim.load_scenario("pocket"), {"sim.record_every": 7, "sim.t_max": 50.0})
    page = write_report(ctrsim.simulate(s).save(tmp_path / "r")).read_text()
    assert "3 agents, 500 steps of 0.1 s (every 7th recorded), 2D" in page


def test_a_flight_that_lost_a_vehicle_before_the_hold_ended_did_not_form(fig1_result) -> None:
    """Issue 31, item 7: a flight that lost its leader reported "formation reached" (the
    followers parked beside its frozen agent); a vehicle lost before the hold ended
    means the formation was not reached, and the verdict says which and when."""
    m = fig1_result.metrics()
    assert m["formation_reached"]
    t = m["time_to_formation"] + 1.0
    flight = dataclasses.replace(fig1_result, events=[
        *fig1_result.events, Event(t, 0, "lost", {"connection": "udpin:127.0.0.1:1"})])  # fmt: skip
    lost = flight.metrics()
    assert not lost["formation_reached"]
    said = dict(verdicts(flight, lost))["formation"]
    assert f"vehicle 0 was lost at t = {t:.1f} s, before the hold ended" in said
    late = dataclasses.replace(fig1_result, events=[
        *fig1_result.events, Event(fig1_result.t[-1], 0, "lost", {})])  # fmt: skip
    assert late.metrics()["formation_reached"]  # lost after the hold: it had formed
