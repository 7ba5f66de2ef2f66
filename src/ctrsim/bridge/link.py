"""One vehicle's MAVLink link (SPEC R24): opening it, reading what the vehicle reports,
and the commands and setpoints sent to it. pymavlink is the `mavlink` extra."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from types import ModuleType
from typing import Any

import numpy as np

from ..errors import CtrsimError
from ..extras import require
from ..geo.frames import local, ned
from .options import POSITIONS, FlightOptions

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
