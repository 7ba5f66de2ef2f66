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
from collections.abc import Callable, Iterator, Mapping
from types import ModuleType
from typing import Any

import numpy as np

from ..errors import CtrsimError
from ..extras import require
from ..geo.frames import local, ned
from ..results.formed import formed_at, held_rows
from ..results.result import Event, Result
from ..scenario import Scenario, with_overrides
from .options import POSITIONS, FlightOptions

__all__ = ["MAV_FRAME_LOCAL_NED", "VELOCITY_ONLY", "FlightOptions", "fly", "mavutil"]

MAV_FRAME_LOCAL_NED = 1  # SET_POSITION_TARGET_LOCAL_NED.coordinate_frame (SPEC R24)
# type_mask: ignore x, y, z (1, 2, 4), the accelerations (64, 128, 256), yaw (1024) and
# yaw rate (2048); use vx, vy, vz
VELOCITY_ONLY = 3527
BRIDGE_SYSTEM, BRIDGE_COMPONENT = 255, 191  # a ground station's id; MAV_COMP_ID_ONBOARD_COMPUTER
MODE_AFTER = 1.0  # s (vehicle time) of setpoints before the mode is asked: PX4 refuses
# OFFBOARD without a setpoint stream
HEARTBEAT_PERIOD = 1.0  # s (vehicle time)
MAX_OFFSET = 1e6  # m: a reported position farther than this from the origin is none
LATE_REBOOT = 60.0  # s: a report this much older than the last is a rebooted vehicle's


def mavutil() -> ModuleType:
    """pymavlink's mavutil, or the install hint."""
    return require("pymavlink.mavutil", "mavlink", "the MAVLink bridge")


def connect(address: str, system: int, component: int, option: str) -> Any:
    """A live pymavlink connection to address (its source system and component), or a
    CtrsimError naming the option (its text before the address, as "--connect "): an
    address that cannot be opened, or a path pymavlink would read as a log file (.bin,
    .log, .tlog) rather than a link."""
    mu = mavutil()
    try:
        conn = mu.mavlink_connection(address, source_system=system, source_component=component)
    except Exception as exc:  # pymavlink raises what the socket or device raised
        raise CtrsimError(f"{option}{address}: cannot open ({exc})") from None
    if not isinstance(conn, mu.mavfile) or isinstance(conn, mu.mavlogfile):
        close = getattr(conn, "close", None)
        if close is not None:
            close()
        raise CtrsimError(f"{option}{address}: not a live MAVLink link (pymavlink reads a "
                          "file path such as a .bin, .log or .tlog as a log); give udpin:, "
                          "udpout:, tcp: or a serial device")  # fmt: skip
    return conn


class Link:
    """One vehicle: its MAVLink connection, what it last reported, and whether it is
    lost. Positions are kept in the scenario's ENU frame, (3,) m."""

    def __init__(self, agent: int, address: str, options: FlightOptions,
                 origin: tuple[float, ...] | None) -> None:  # fmt: skip
        self.agent, self.address, self.options, self.origin = agent, address, options, origin
        self.conn = connect(address, BRIDGE_SYSTEM, BRIDGE_COMPONENT, f"--vehicle {agent}=")
        self.position: np.ndarray | None = None
        self.velocity = np.zeros(3)
        self.boot_ms: int | None = None  # time_boot_ms of the last position taken
        self.seen = math.nan  # time.monotonic() of the last position
        self.target = (1, 1)  # system, component: the sender of the positions
        self.heartbeat: Any = None
        self.lost = False
        self.acks: list[Any] = []

    def poll(self) -> None:
        """Read every message waiting: positions (of the chosen kind), the vehicle's
        HEARTBEAT and COMMAND_ACKs. The vehicle is the system whose position came
        first; what other systems on the connection send is ignored."""
        wanted = POSITIONS[self.options.position]
        for msg in self._messages():
            source = (msg.get_srcSystem(), msg.get_srcComponent())
            if self.position is not None and source[0] != self.target[0]:
                continue
            kind = msg.get_type()
            if kind == wanted and self._position(msg):
                self.target = source
                self.seen = time.monotonic()
            elif (
                kind == "HEARTBEAT"
                and self.position is not None
                and msg.autopilot != (mavutil().mavlink.MAV_AUTOPILOT_INVALID)
            ):  # the autopilot's, not a camera's or a companion computer's
                self.heartbeat = msg
            elif kind == "COMMAND_ACK":
                self.acks.append(msg)

    def _messages(self) -> Iterator[Any]:
        """The messages waiting. Over UDP each datagram is parsed on its own, whatever the
        one before held: pymavlink's parser keeps a truncated datagram's bytes and reads
        the next datagrams' packets as their rest, so one bad datagram after each good
        one lost every report."""
        conn, mu = self.conn, mavutil()
        if not isinstance(conn, mu.mavudp):
            while (msg := conn.recv_match(blocking=False)) is not None:
                yield msg
            return
        while data := conn.recv():
            if conn.first_byte:
                conn.auto_mavlink_version(data)
            messages = conn.mav.parse_buffer(data) or []
            conn.mav.buf, conn.mav.buf_index = bytearray(), 0  # what is left: the datagram's
            conn.mav.expected_length = mu.mavlink.HEADER_LEN_V1 + 2
            for msg in messages:
                conn.post_message(msg)
                yield msg

    def _position(self, msg: Any) -> bool:
        """Take the position and velocity of a LOCAL_POSITION_NED or GLOBAL_POSITION_INT;
        False (nothing taken) for one that is no position: not finite, lat = lon = 0
        (ArduPilot's before a GPS fix), a latitude or longitude beyond the globe's, a
        position more than MAX_OFFSET from the scenario's origin, or a report older
        (by its time_boot_ms) than the last one taken, which arrived late; a report
        LATE_REBOOT or more older is the vehicle's after a reboot."""
        boot = msg.time_boot_ms
        if self.boot_ms is not None and 0 < self.boot_ms - boot < LATE_REBOOT * 1000:
            return False
        if msg.get_type() == "LOCAL_POSITION_NED":  # NED to ENU (SPEC R23)
            p = ned(np.array([msg.x, msg.y, msg.z]))
            v = ned(np.array([msg.vx, msg.vy, msg.vz]))
        elif (msg.lat == 0 and msg.lon == 0) or abs(msg.lat) > 90e7 or abs(msg.lon) > 180e7:
            return False
        else:  # 1e-7 degrees, mm above mean sea level (see the README on the datum)
            e, n, u = local(msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3, self.origin)
            p = np.array([float(e), float(n), float(u)])
            v = ned(np.array([msg.vx, msg.vy, msg.vz]) * 0.01)  # cm/s
        if not (np.isfinite(p).all() and np.isfinite(v).all()) or np.abs(p).max() > MAX_OFFSET:
            return False
        self.position, self.velocity, self.boot_ms = p, v, boot
        return True

    def age(self, now: float) -> float:
        """Seconds (vehicle time) since the last position."""
        return (now - self.seen) * self.options.speedup

    def send_velocity(self, t: float, velocity: np.ndarray) -> None:
        """A velocity setpoint (ENU, (3,) m/s) as SET_POSITION_TARGET_LOCAL_NED."""
        vn, ve, vd = ned(velocity)
        self.conn.mav.set_position_target_local_ned_send(
            int(t * 1000) & 0xFFFFFFFF, *self.target, MAV_FRAME_LOCAL_NED, VELOCITY_ONLY,
            0.0, 0.0, 0.0, vn, ve, vd, 0.0, 0.0, 0.0, 0.0, 0.0)  # fmt: skip

    def command(self, command: int, *params: float) -> None:
        """A COMMAND_LONG to the vehicle (seven params, the rest 0)."""
        values = (list(params) + [0.0] * 7)[:7]
        self.conn.mav.command_long_send(*self.target, command, 0, *values)

    def heartbeat_out(self) -> None:
        """The bridge's own HEARTBEAT (an onboard controller, no autopilot)."""
        m = mavutil().mavlink
        self.conn.mav.heartbeat_send(m.MAV_TYPE_ONBOARD_CONTROLLER, m.MAV_AUTOPILOT_INVALID,
                                     0, 0, m.MAV_STATE_ACTIVE)  # fmt: skip


def mode_params(link: Link, mode: str) -> tuple[float, float, float]:
    """MAV_CMD_DO_SET_MODE's params 1-3 for mode on link's autopilot (from its
    HEARTBEAT); a CtrsimError when the autopilot has no such mode."""
    mu, hb = mavutil(), link.heartbeat
    px4 = hb.autopilot == mu.mavlink.MAV_AUTOPILOT_PX4
    if mode == "OFFBOARD" and px4:
        return tuple(float(v) for v in mu.px4_map["OFFBOARD"])  # type: ignore[return-value]
    if mode == "GUIDED" and not px4:
        names = mu.mode_mapping_byname(hb.type) or {}
        if "GUIDED" in names:
            return float(mu.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(names["GUIDED"]), 0.0
    raise CtrsimError(f"--mode {mode}: vehicle {link.agent} ({link.address}) is "
                      f"{'PX4' if px4 else f'autopilot {hb.autopilot}, type {hb.type}'}, which has "
                      f"no such mode ({'OFFBOARD' if px4 else 'GUIDED'} is its own)")  # fmt: skip


def exit_command(link: Link, action: str) -> tuple[int, tuple[float, ...]] | None:
    """The COMMAND_LONG (command, params) that asks link's vehicle to hold ("hold": PX4's
    AUTO.LOITER, ArduPilot's LOITER) or land ("land": PX4's AUTO.LAND, ArduPilot's
    MAV_CMD_NAV_LAND at its position) where it is; None for "none" or an autopilot whose
    HEARTBEAT has not been heard or that has no such mode."""
    mu, hb = mavutil(), link.heartbeat
    if action == "none" or hb is None:
        return None
    m = mu.mavlink
    if hb.autopilot == m.MAV_AUTOPILOT_PX4:
        return m.MAV_CMD_DO_SET_MODE, mu.px4_map["LOITER" if action == "hold" else "LAND"]
    if action == "land":
        return m.MAV_CMD_NAV_LAND, ()  # lat = lon = 0: where it is (ArduPilot)
    names = mu.mode_mapping_byname(hb.type) or {}
    if "LOITER" not in names:
        return None
    return m.MAV_CMD_DO_SET_MODE, (
        float(m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
        float(names["LOITER"]),
    )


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
