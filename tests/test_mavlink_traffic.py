"""The MAVLink bridge under bad traffic (issue 31, item 9), over UDP on 127.0.0.1: a
truncated datagram does not swallow the next reports, a late report is not taken as
current, a position beyond the globe or a float's range is none, and --on-exit asks the
vehicles to hold or land when the flight ends."""

from __future__ import annotations

import time

import numpy as np
import pytest

import ctrsim
from ctrsim.cli.main import main

mavutil = pytest.importorskip("pymavlink.mavutil", reason='pip install "ctrsim[mavlink]"')
from ctrsim.bridge.fake_vehicle import free_udp_ports  # noqa: E402
from ctrsim.bridge.mavlink import FlightOptions, Link, fly  # noqa: E402
from test_mavlink import Endpoint, _endpoints, _fly_against, _two_agents, on_the_earth  # noqa: E402

M = mavutil.mavlink


class Hostile(Endpoint):
    """A PX4 endpoint moving north at 1 m/s whose every good report (time_boot_ms counting
    up) is followed by a truncated copy of itself in its own datagram; every fifth
    also by a 3-s-old report from 3 m back, every seventh by one at 3.4e38 m."""

    def run(self) -> None:
        began, k = time.monotonic(), 0
        while not self.stop.is_set():
            age = time.monotonic() - began
            boot = 10_000 + int(age * 1000)
            north = self.ned[0] + age
            report = self.conn.mav.local_position_ned_encode(boot, north, *self.ned[1:], 1.0,
                                                             0.0, 0.0)  # fmt: skip
            self.conn.write(report.pack(self.conn.mav))
            self.conn.write(report.pack(self.conn.mav)[:12])  # truncated
            if k % 5 == 0:
                self.conn.mav.local_position_ned_send(boot - 3000, north - 3.0, *self.ned[1:],
                                                      1.0, 0.0, 0.0)  # fmt: skip
            if k % 7 == 0:
                self.conn.mav.local_position_ned_send(boot, 3.4e38, 0.0, 0.0, 0.0, 0.0, 0.0)
            if k % 25 == 0:
                self.conn.mav.heartbeat_send(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, 0, 0,
                                             M.MAV_STATE_ACTIVE)  # fmt: skip
            while (msg := self.conn.recv_match(blocking=False)) is not None:
                self.received.append(msg)
            k += 1
            time.sleep(0.02)
        self.conn.close()


def test_a_truncated_datagram_does_not_swallow_the_next_report() -> None:
    """Each good report followed by a truncated copy in a datagram of its own: the
    bridge takes every good one (pymavlink's parser alone read the next datagrams as the
    truncated packet's rest and lost most of them: 3 of 50 here)."""
    port = free_udp_ports(1)[0]
    link = Link(0, f"udpin:127.0.0.1:{port}", FlightOptions(), None)
    sender = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1)
    taken = 0
    try:
        for k in range(30):
            report = sender.mav.local_position_ned_encode(k, float(k), 0.0, 0.0, 0.0, 0.0, 0.0)
            sender.write(report.pack(sender.mav))
            sender.write(report.pack(sender.mav)[:12])
            time.sleep(0.005)
            link.poll()
            taken += link.position is not None and link.position[1] == float(k)
    finally:
        sender.close()
        link.conn.close()
    assert taken == 30


def test_bad_datagrams_late_and_impossible_reports_are_not_taken() -> None:
    """A truncated datagram after each good report made a healthy vehicle lost within
    1.4-4 s; a 3-s-old report made the track jump back; 3.4e38 m was taken."""
    s = _two_agents(**{"sim.t_max": 6.0})
    endpoints = _endpoints(s)
    endpoints[0].__class__ = Hostile
    result = _fly_against(endpoints, s)
    assert not result.events_of("lost")
    north = result.positions[:, 0, 1]
    assert np.abs(result.positions).max() < 1000.0
    assert np.all(np.diff(north) >= 0.0) and north[-1] - north[0] > 3.0


class FarLatitude(Endpoint):
    """GLOBAL_POSITION_INT at its place, and every other report at lat 2^31 - 1 (214.7
    degrees), which would put it thousands of km away."""

    def run(self) -> None:
        k = 0
        while not self.stop.is_set():
            lat, lon, alt = self.global_position
            self.conn.mav.global_position_int_send(0, 2**31 - 1 if k % 2 else lat, lon, alt,
                                                   0, 0, 0, 0, 0)  # fmt: skip
            while (msg := self.conn.recv_match(blocking=False)) is not None:
                self.received.append(msg)
            k += 1
            time.sleep(0.02)
        self.conn.close()


def test_a_latitude_beyond_the_pole_is_no_position() -> None:
    s, fields = on_the_earth()
    endpoints = _endpoints(s, fields)
    endpoints[0].__class__ = FarLatitude
    result = _fly_against(endpoints, s, position="global")
    assert np.allclose(result.positions[:, 0], s.agents.starts[0], atol=0.01)


@pytest.mark.parametrize(("on_exit", "mode"), [("hold", "LOITER"), ("land", "LAND")])
def test_on_exit_asks_each_px4_vehicle_to_hold_or_land(on_exit, mode) -> None:
    """--on-exit hold|land: at the flight's end each vehicle gets MAV_CMD_DO_SET_MODE with
    PX4's AUTO.LOITER or AUTO.LAND, and a commanded event says so; none sends nothing."""
    s = _two_agents()
    endpoints = _endpoints(s)
    result = _fly_against(endpoints, s, linger=0.5, on_exit=on_exit)
    for i, e in enumerate(endpoints):
        (command,) = e.of("COMMAND_LONG")
        assert command.command == M.MAV_CMD_DO_SET_MODE
        params = (command.param1, command.param2, command.param3)
        assert params == tuple(float(v) for v in mavutil.px4_map[mode])
        (said,) = result.events_of("commanded", agent=i)
        assert said.detail == {"on_exit": on_exit, "sent": True}
    endpoints = _endpoints(s)
    _fly_against(endpoints, s, linger=0.5)
    assert not any(e.of("COMMAND_LONG") for e in endpoints)


def test_on_exit_is_checked() -> None:
    with pytest.raises(ctrsim.CtrsimError, match=r"--on-exit = 'loiter' must be one of none, "):
        fly(_two_agents(), {0: "udpin:127.0.0.1:1"}, FlightOptions(on_exit="loiter"))


@pytest.mark.parametrize(("argv", "said"), [
    (["--rate", "1e300"], "--rate = 1e+300 Hz must lie in [0.1, 1000]"),
    (["--rate", "1e-300"], "--rate = 1e-300 Hz must lie in [0.1, 1000]"),
    (["--speedup", "1e9"], "--speedup = 1e+09 must be at most 1000"),
])  # fmt: skip
def test_a_fake_vehicles_clock_is_bounded(argv, said, capsys) -> None:
    """--rate 1e300 hung a fake vehicle (no step advanced its clock) and 1e-300 raised
    OverflowError in its sleep; both are refused naming the bound, as for ctrsim fly."""
    assert main(["fake-vehicle", "paper-fig1", "--connect", "udpout:127.0.0.1:9", *argv]) == 1
    assert said in capsys.readouterr().err
    assert main(["fly", "paper-fig1", "--fake-vehicles", *argv]) == 1
    assert said in capsys.readouterr().err


def test_a_log_file_is_not_a_link(tmp_path, capsys) -> None:
    """pymavlink opens a .bin path as a DataFlash log: the fake vehicle then failed with
    AttributeError deep inside; a path that is no live link is refused by name."""
    log = tmp_path / "x.bin"
    log.write_bytes(b"hello")
    assert main(["fake-vehicle", "paper-fig1", "--connect", str(log)]) == 1
    err = capsys.readouterr().err
    assert f"--connect {log}: not a live MAVLink link" in err and "Traceback" not in err
    with pytest.raises(ctrsim.CtrsimError, match=r"--vehicle 0=/.*x.bin: not a live MAVLink"):
        fly(_two_agents(), {0: str(log), 1: "udpin:127.0.0.1:9"}, FlightOptions(wait=0.1))
