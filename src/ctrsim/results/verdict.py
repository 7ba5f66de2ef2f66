"""What a run's figures mean: a verdict on each question a user asks of it, with units.

The run summary of `ctrsim run` and the report's header print these lines. Each answers
one question (did the team form the polygon, was it safe, which agents never got to
B(p_g, D) and why, as far as the events tell) against the bound it is judged by.
"""

from __future__ import annotations

from typing import Any

from .result import Result

__all__ = ["verdicts"]


def _formation(result: Result, m: dict[str, Any]) -> str:
    """Formation reached (when), and the final errors against their tolerances (SPEC R15;
    in 3D the altitude error too; with time spacing the slot error in place of the
    side's, R28); when it was not reached, why, as far as these tell."""
    s = result.scenario
    tol = s.sim.formation_tol
    tol_r, tol_l = tol * s.formation.radius, tol * s.side
    checks = [("radius", m["final_radius_error_max"], tol_r, "m")]
    if s.spacing == "time":
        slot = m["final_slot_error_max"]
        checks.append(("slot", float("inf") if slot is None else slot, tol, "slots"))
    else:
        checks.append(("side", m["final_side_error_max"], tol_l, "m"))
    if s.dim == 3:
        checks.append(("altitude", m["final_altitude_error_max"], tol_r, "m"))
    errors = ", ".join(f"{name} error {v:.3g} {unit} {'<=' if v <= bound else '>'} {bound:.3g} "
                       f"{unit}" for name, v, bound, unit in checks)  # fmt: skip
    errors = "final " + errors
    frame = _frame(s)
    if m["formation_reached"]:
        return f"reached at t = {m['time_to_formation']:.1f} s{frame}; {errors}"
    arrived = all(int(r) > 0 for r in result.rank)
    lost = result.events_of("lost")
    if lost and m["time_to_formation"] is not None:
        why = (f"; vehicle {lost[0].agent} was lost at t = {lost[0].time:.1f} s, before the "
               "hold ended: its agent stands where it was last seen")  # fmt: skip
    elif arrived and not m["slot_order_ok"]:
        why = "; the agents end out of their rank order"
    elif arrived and all(v <= bound for _, v, bound, _ in checks):
        why = (f"; the errors are within tolerance at the end, but the formation has not "
               f"held for T_hold = {s.hold_time:.3g} s by t_max")  # fmt: skip
    else:
        why = ""
    return f"NOT reached{frame}; {errors}{why}"


def _frame(s: Any) -> str:
    """What the formation was held in, when it is not the paper's still air about a still
    target: the slots' spacing (SPEC R28), a moving target (R26), the airspeed band (R27)."""
    parts = []
    if s.spacing == "time":
        parts.append("slots spaced in time")
    if s.moving_target:
        parts.append("about the moving target")
    if s.vehicle.airspeed_range is not None:
        lo, hi = s.vehicle.airspeed_range
        parts.append(f"airspeed in [{lo:g}, {hi:g}] m/s")
    return f" ({', '.join(parts)})" if parts else ""


def _safety(result: Result, m: dict[str, Any]) -> str:
    """The least inter-agent distance against l_a - eps_a (Lemma 2), steps in obstacles."""
    s = result.scenario
    bound = s.safe_distance
    d, inside = m["min_interagent_distance"], m["steps_inside_obstacle"]
    ok = d >= bound and inside == 0
    return (f"{'ok' if ok else 'VIOLATED'}: least inter-agent distance {d:.3g} m "
            f"{'>=' if d >= bound else '<'} l_a - eps_a = {bound:.3g} m; {inside} "
            "steps with an agent inside an obstacle")  # fmt: skip


def _stragglers(result: Result) -> list[str]:
    """One line per agent that never entered B(p_g, D): what the events say, and a hint."""
    s = result.scenario
    lines = []
    for i in range(s.n_agents):
        if int(result.rank[i]) != 0:
            continue
        deadlocks = len(result.events_of("deadlock", i))
        no_path = len(result.events_of("no_path", i))
        loiters = len(result.events_of("loiter", i))
        causes = [f"{deadlocks} deadlock events"] if deadlocks else []
        causes += [f"{no_path} no-path events"] if no_path else []
        causes += [f"{loiters} loiters (no plan it could commit to)"] if loiters else []
        hints = []
        if deadlocks and s.sim.memory == "none":
            hints.append("--set sim.memory=static (remember the walls it has seen)")
        if deadlocks and s.sim.deadlock != "resolve":
            hints.append("--set sim.deadlock=resolve")
        if not result.completed:
            causes.append("the run stopped early")
        why = "; ".join(causes) or "still on its way at t_max (no deadlock or no-path event)"
        hint = f"; try {' or '.join(hints)}" if hints else ""
        lines.append(f"agent {i} never entered B(p_g, D = {s.switch_radius:.3g} m): {why}{hint}")
    return lines


def _link(m: dict[str, Any]) -> str:
    """What the radio delivered, how old the leader beliefs used were, the conflicts."""
    ratio, mean, most = m["delivery_ratio"], m["message_age_mean"], m["message_age_max"]
    sent = "nothing sent" if ratio is None else f"{100 * ratio:.1f} % of messages delivered"
    ages = ("no leader belief used beyond r_d" if mean is None
            else f"leader beliefs {mean:.3g} s old on average, {most:.3g} s at most")  # fmt: skip
    return f"{sent}; {ages}; {m['rank_conflicts']} rank conflicts"


def verdicts(result: Result, metrics: dict[str, Any] | None = None) -> list[tuple[str, str]]:
    """(question, answer) lines on result: formation, safety, agents that never got to
    B(p_g, D), planning, ranks, the link (with a [comms] table) and time; metrics are
    result.metrics() unless given."""
    m = result.metrics() if metrics is None else metrics
    lines = [("formation", _formation(result, m)), ("safety", _safety(result, m))]
    lines += [("not arrived", text) for text in _stragglers(result)]
    lines += [
        ("planning", f"{m['replans']} replans, {m['no_path_events']} no-path events, "
                     f"{m['deadlocks']} deadlocks"),
        ("ranks", ", ".join(f"agent {i}: {r or 'never entered'}"
                            for i, r in enumerate(m["ranks"]))),
        *([("link", _link(m))] if result.link is not None else []),
        ("time", f"{m['steps']} steps, {m['sim_time']:g} s "
                 f"{'flown' if result.events_of('flight') else 'simulated'}, "
                 f"{m['wall_time']:.2f} s wall"),
    ]  # fmt: skip
    return lines
