"""The MAVLink bridge (SPEC R24): the scheme flown by autopilots that speak MAVLink.

Each tick (rate Hz of vehicle time) the bridge reads what every vehicle reported,
places the agents there (Simulation.place), lets each agent's own law compute its
command from its own map, plan and sensed neighbours (Simulation.law_velocities: the
controllers are the ones simulate() runs, one per vehicle, decentralized as the scheme
is), sends each vehicle its velocity as SET_POSITION_TARGET_LOCAL_NED (frame
MAV_FRAME_LOCAL_NED, type_mask VELOCITY_ONLY), and steps the run, so obstacles are
sensed from the scenario's map around the reported positions (hardware in the loop
with simulated sensing). The run it records is the reported positions, step by step.

A vehicle that has reported nothing for longer than the timeout is lost: a `lost` event,
no more setpoints to it (its autopilot's failsafe takes over, or the hold or landing
options.on_exit asks for, which every vehicle is also asked for when the flight ends),
and its agent stays where it was last seen, for the others to avoid. pymavlink is the
`mavlink` extra.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..errors import CtrsimError
from ..results.formed import formed_at, held_rows
from ..results.result import Event, Result
from ..scenario import Scenario, with_overrides
from .link import (
    HEARTBEAT_PERIOD,
    MAV_FRAME_LOCAL_NED,
    MODE_AFTER,
    VELOCITY_ONLY,
    Link,
    connect,
    exit_command,
    mavutil,
    mode_params,
)
from .options import POSITIONS, FlightOptions

__all__ = [
    "MAV_FRAME_LOCAL_NED",
    "VELOCITY_ONLY",
    "FlightOptions",
    "Link",
    "connect",
    "fly",
    "mavutil",
]


def _open(s: Scenario, vehicles: Mapping[int, str], options: FlightOptions) -> dict[int, Link]:
    """A Link to the vehicle of every agent of s (vehicles maps each agent to a
    pymavlink connection string, e.g. udpin:0.0.0.0:14550)."""
    n = s.n_agents
    unknown = sorted(set(vehicles) - set(range(n)))
    missing = [i for i in range(n) if i not in vehicles]
    if unknown or missing:
        raise CtrsimError(f"{s.name} has agents 0 .. {n - 1}, each needs its --vehicle I=CONN"
                          + (f"; no vehicle for {missing}" if missing else "")
                          + (f"; no agent {unknown}" if unknown else ""))  # fmt: skip
    shared = sorted({a for a in vehicles.values() if list(vehicles.values()).count(a) > 1})
    if shared:
        raise CtrsimError(f"--vehicle: each vehicle needs its own connection; {shared} is "
                          "given to more than one agent")  # fmt: skip
    origin = s.world.geo_origin
    if options.position == "global" and origin is None:
        raise CtrsimError(f"--position global: {s.name} has no world.geo_origin to place "
                          "GLOBAL_POSITION_INT in its frame")  # fmt: skip
    links: dict[int, Link] = {}
    try:
        for i in range(n):
            links[i] = Link(i, vehicles[i], options, origin)
    except BaseException:
        _close(links)
        raise
    return links


def _close(links: Mapping[int, Link]) -> None:
    for link in links.values():
        link.conn.close()


def _wait(links: Mapping[int, Link], options: FlightOptions) -> None:
    """Until every vehicle has reported a position (and, with a mode to ask, its
    HEARTBEAT, checked for the mode); the bridge's HEARTBEAT once a second meanwhile."""
    end, beat = time.monotonic() + options.wait, -math.inf
    while True:
        for link in links.values():
            link.poll()
        waiting = [lk for lk in links.values()
                   if lk.position is None or (options.mode and lk.heartbeat is None)]  # fmt: skip
        if not waiting:
            break
        now = time.monotonic()
        if now > end:
            what = POSITIONS[options.position] + (" and HEARTBEAT" if options.mode else "")
            silent = ", ".join(f"{lk.agent} ({lk.address})" for lk in waiting)
            raise CtrsimError(f"no {what} within --wait {options.wait:g} s from vehicle {silent}")
        if now - beat >= 1.0:  # some autopilots stream only to a ground station they hear
            beat = now
            for link in links.values():
                link.heartbeat_out()
        time.sleep(0.005)
    if options.mode:
        for link in links.values():
            mode_params(link, options.mode)


def _started(s: Scenario, links: Mapping[int, Link], options: FlightOptions) -> Scenario:
    """s starting where the vehicles are, one step per setpoint (sim.dt = 1 / rate),
    every step recorded."""
    p = np.array([links[i].position for i in range(s.n_agents)])
    overrides: dict[str, Any] = {"sim.dt": 1.0 / options.rate, "sim.record_every": 1,
                                 "agents.starts": p[:, :2].tolist()}  # fmt: skip
    if s.dim == 3:
        overrides["agents.altitudes"] = p[:, 2].tolist()
    return with_overrides(s, overrides)


class _Flight:
    """The flight in progress: the Simulation the reports drive and the bridge's events."""

    def __init__(self, s: Scenario, links: Mapping[int, Link], options: FlightOptions) -> None:
        from ..engine.simulation import Simulation

        self.s, self.links, self.options = s, links, options
        self.sim = Simulation(s)
        self.events = [Event(0.0, -1, "flight", {
            "vehicles": {str(i): lk.address for i, lk in links.items()},
            "rate": options.rate, "timeout": options.timeout, "speedup": options.speedup,
            "position": POSITIONS[options.position], "arm": options.arm,
            "mode": options.mode})]  # fmt: skip
        self.asked = False
        self.held = 0
        self.beat = -math.inf

    def _active(self) -> list[Link]:
        return [link for link in self.links.values() if not link.lost]

    def _poll(self) -> None:
        """Read the vehicles; a vehicle silent beyond the timeout is lost."""
        now, t = time.monotonic(), self.sim.t
        names = mavutil().mavlink.enums
        for link in self._active():
            link.poll()
            for ack in link.acks:
                command, result = (
                    names["MAV_CMD"].get(ack.command),
                    names["MAV_RESULT"].get(ack.result),
                )
                self.events.append(Event(t, link.agent, "command_ack", {
                    "command": command.name if command else ack.command,
                    "result": result.name if result else ack.result}))  # fmt: skip
            link.acks.clear()
            if link.age(now) > self.options.timeout:
                link.lost = True
                self.events.append(Event(t, link.agent, "lost", {
                    "connection": link.address, "silent_for": round(link.age(now), 3),
                    "last_position": link.position[: self.s.dim].tolist()}))  # fmt: skip
                self._exit(link, t)

    def _exit(self, link: Link, t: float) -> None:
        """Ask link's vehicle for options.on_exit (hold or land), if any; say so."""
        action = self.options.on_exit
        if action == "none":
            return
        command = exit_command(link, action)
        detail: dict[str, Any] = {"on_exit": action, "sent": command is not None}
        if command is not None:
            try:
                link.command(command[0], *command[1])
            except Exception as exc:  # a broken link: the flight's result is kept
                detail |= {"sent": False, "error": repr(exc)}
        self.events.append(Event(t, link.agent, "commanded", detail))

    def _place(self) -> np.ndarray:
        """Place every agent at its vehicle's last report; return the positions."""
        p = np.array([self.links[i].position[: self.s.dim] for i in range(self.s.n_agents)])
        v = np.array([self.links[i].velocity for i in range(self.s.n_agents)])
        moving = np.hypot(v[:, 0], v[:, 1]) > 0.1 * self.s.agents.speed
        self.sim.place(p, np.where(moving, np.arctan2(v[:, 1], v[:, 0]), np.nan))
        return p

    def _ask(self, t: float) -> None:
        """The mode and arming, once MODE_AFTER s of setpoints have streamed (PX4)."""
        m = mavutil().mavlink
        self.asked = True
        for link in self._active():
            if self.options.mode:
                link.command(m.MAV_CMD_DO_SET_MODE, *mode_params(link, self.options.mode))
            if self.options.arm:
                link.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
            self.events.append(Event(t, link.agent, "commanded", {
                "mode": self.options.mode, "arm": self.options.arm}))  # fmt: skip

    def tick(self) -> str | None:
        """One setpoint period: read, place, command, step; the reason to end, or None."""
        self._poll()
        active = self._active()
        if not active:
            return "every vehicle lost"
        p, t = self._place(), self.sim.t
        if self.options.until_formed:
            now = self.sim.state
            every = len(active) == len(self.links)  # a lost vehicle's agent is frozen
            formed = every and formed_at(self.s, p, now.phases, now.ranks, now.step)
            self.held = self.held + 1 if formed else 0
            if self.held >= held_rows(self.s):  # as the metrics count it
                return "formed"
        velocities = self.sim.law_velocities()
        for link in active:
            v = np.zeros(3)
            v[: self.s.dim] = velocities[link.agent]
            link.send_velocity(t, v)
        if not self.asked and (self.options.mode or self.options.arm) and t >= MODE_AFTER:
            self._ask(t)
        if t - self.beat >= HEARTBEAT_PERIOD:
            self.beat = t
            for link in active:
                link.heartbeat_out()
        self.sim.step()
        return None

    def run(self, progress: Callable[[int, int], None] | None = None) -> Result:
        """Tick at rate until t_max, the formation held (until_formed), every vehicle
        lost or Ctrl-C, calling progress(step, steps) after each tick; the Result of the
        reported positions, with the bridge's events."""
        period = 1.0 / (self.options.rate * self.options.speedup)
        reason, due = "t_max", time.monotonic()
        try:
            while self.sim.steps_done < self.s.steps - 1:
                stop = self.tick()
                if progress is not None:
                    progress(self.sim.steps_done, self.s.steps)
                if stop is not None:
                    reason = stop
                    break
                due += period
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                else:  # behind: the next tick now, no burst to catch up
                    due = time.monotonic()
        except KeyboardInterrupt:
            reason = "interrupted"
        except Exception as exc:  # the flight so far is kept, the error recorded
            reason = "error"
            if not self.sim.done:  # (an error inside a step is recorded by the run)
                self.events.append(Event(self.sim.t, -1, "error", {"message": repr(exc)}))
        if not (self.sim.done or self.sim.paused or reason in ("formed", "error")):
            for link in self._active():  # the last row: the last reports
                link.poll()
            self._place()
        for link in self._active():  # the lost ones were asked when they were lost
            self._exit(link, self.sim.t)
        self.events.append(Event(self.sim.t, -1, "flight_end", {"reason": reason}))
        result = self.sim.result()
        result.events = sorted(result.events + self.events, key=lambda e: e.time)
        return result


def fly(scenario: Scenario, vehicles: Mapping[int, str], options: FlightOptions | None = None,
        progress: Callable[[int, int], None] | None = None) -> Result:  # fmt: skip
    """Fly scenario with MAVLink vehicles (SPEC R24): vehicles maps every agent index to
    a pymavlink connection string (udpin:HOST:PORT, udpout:..., tcp:..., a serial
    device). Starts where the vehicles are once each has reported, and returns the run
    of their reported positions (t (T,), positions (T, n, dim), m), its events with the
    bridge's: flight, lost, commanded, command_ack, flight_end. progress(step, steps),
    when given, is called after each tick (ctrsim fly's bar). Raises CtrsimError for
    bad options or a vehicle that never reports."""
    mavutil()  # the install hint first
    options = options or FlightOptions()
    problems = options.problems()
    if problems:
        raise CtrsimError("; ".join(problems))
    links = _open(scenario, vehicles, options)
    try:
        _wait(links, options)
        return _Flight(_started(scenario, links, options), links, options).run(progress)
    finally:
        _close(links)
