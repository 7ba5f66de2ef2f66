"""The MAVLink bridge (SPEC R24) and the fake vehicle, over UDP on 127.0.0.1."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import ctrsim
from ctrsim.cli.main import main
from ctrsim.scenario import with_overrides


@pytest.mark.parametrize("how", [["--fake-vehicles"], ["--vehicle", "0=udpin:127.0.0.1:1"]])
def test_without_the_extra_fly_says_how_to_install_it(tmp_path, how) -> None:
    """No pymavlink: the install hint, before any vehicle or process is started."""
    code = ("import sys; sys.modules['pymavlink'] = None\n"
            "from ctrsim.cli.main import main\n"
            f"sys.exit(main(['fly', 'paper-fig1', '--out', {str(tmp_path)!r}, *{how!r}]))"
            )  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 1 and "Traceback" not in out.stderr
    assert out.stderr.strip() == (
        'ctrsim: the MAVLink bridge needs the mavlink extra: pip install "ctrsim[mavlink]"'
    )


mavutil = pytest.importorskip("pymavlink.mavutil", reason='pip install "ctrsim[mavlink]"')
from ctrsim.bridge.fake_vehicle import FakeOptions, FakeVehicle, Fleet, free_udp_ports  # noqa: E402
from ctrsim.bridge.mavlink import FlightOptions, fly  # noqa: E402
from ctrsim.engine.warmup import ensure_compiled  # noqa: E402
from ctrsim.viz.report import map_layer  # noqa: E402

M = mavutil.mavlink


class Endpoint(threading.Thread):
    """Any MAVLink vehicle, written here with pymavlink alone: a PX4 HEARTBEAT, a
    fixed position (LOCAL_POSITION_NED or GLOBAL_POSITION_INT) at 20 Hz, an ACK for
    every command; it keeps every message the bridge sends."""

    def __init__(self, port: int, ned_position, system: int = 7, global_position=None):
        super().__init__(daemon=True)
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=system,
                                               source_component=1)  # fmt: skip
        self.ned, self.global_position = ned_position, global_position
        self.received: list = []
        self.stop = threading.Event()

    def run(self) -> None:
        beat = 0.0
        while not self.stop.is_set():
            if time.monotonic() - beat > 0.5:
                beat = time.monotonic()
                self.conn.mav.heartbeat_send(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, 0, 0,
                                             M.MAV_STATE_ACTIVE)  # fmt: skip
            if self.global_position is None:
                self.conn.mav.local_position_ned_send(0, *self.ned, 0.0, 0.0, 0.0)
            else:
                self.conn.mav.global_position_int_send(0, *self.global_position, 0, 0, 0, 0, 0)
            while (msg := self.conn.recv_match(blocking=False)) is not None:
                self.received.append(msg)
                if msg.get_type() == "COMMAND_LONG":
                    self.conn.mav.command_ack_send(msg.command, M.MAV_RESULT_ACCEPTED)
            time.sleep(0.05)
        self.conn.close()

    def of(self, kind: str) -> list:
        return [m for m in self.received if m.get_type() == kind]


def _two_agents(name: str = "paper-fig1", **extra) -> ctrsim.Scenario:
    """name with its first two agents only (the scheme needs two), flown for 2 s."""
    s = ctrsim.load_scenario(name)
    overrides = {"agents.starts": [list(p) for p in s.agents.starts[:2]], "sim.t_max": 2.0,
                 **extra}  # fmt: skip
    if s.dim == 3:
        overrides["agents.altitudes"] = list(s.agents.altitudes[:2])
    return with_overrides(s, overrides)


def _fly_against(endpoints: list[Endpoint], s, linger: float = 0.0, **options) -> ctrsim.Result:
    """fly s against the endpoints, which go on reading for linger s after it."""
    for e in endpoints:
        e.start()
    try:
        vehicles = {i: f"udpin:127.0.0.1:{e.port}" for i, e in enumerate(endpoints)}
        return fly(s, vehicles, FlightOptions(wait=10.0, **options))
    finally:
        time.sleep(linger)
        for e in endpoints:
            e.stop.set()
            e.join()


def _endpoints(s: ctrsim.Scenario, positions=None) -> list[Endpoint]:
    """An endpoint at each agent's start (systems 7, 8, ...); positions, if given, the
    GLOBAL_POSITION_INT fields (lat, lon in 1e-7 degrees, alt in mm) of each."""
    out = []
    for i, port in enumerate(free_udp_ports(s.n_agents)):
        p = np.zeros(3)
        p[: s.dim] = s.start_positions[i]
        e = Endpoint(port, (p[1], p[0], -p[2]), system=7 + i,
                     global_position=None if positions is None else positions[i])  # fmt: skip
        e.port = port  # ENU to NED written out by hand above
        out.append(e)
    return out


@pytest.mark.filterwarnings("ignore::ctrsim.ScenarioWarning")
@pytest.mark.parametrize("name", ["paper-fig1", "paper-fig3"])
def test_every_setpoint_decodes_to_the_frame_mask_and_ned_signs(name) -> None:
    """The bridge's messages, decoded by pymavlink: velocity-only setpoints in
    MAV_FRAME_LOCAL_NED to the reporting system, (v_north, v_east, -v_up) of the law's
    velocity at the reported position; no command (arming, mode) unless asked."""
    s = _two_agents(name)
    if s.dim == 3:  # inside the cylinder B(p_g, D) at once, where the altitude law acts
        s = with_overrides(s, {"agents.starts": [[40.0, 120.0], [80.0, 150.0]]})
    endpoints = _endpoints(s)
    result = _fly_against(endpoints, s)
    ignore = M.POSITION_TARGET_TYPEMASK_X_IGNORE | M.POSITION_TARGET_TYPEMASK_Y_IGNORE
    ignore |= M.POSITION_TARGET_TYPEMASK_Z_IGNORE | M.POSITION_TARGET_TYPEMASK_AX_IGNORE
    ignore |= M.POSITION_TARGET_TYPEMASK_AY_IGNORE | M.POSITION_TARGET_TYPEMASK_AZ_IGNORE
    ignore |= M.POSITION_TARGET_TYPEMASK_YAW_IGNORE | M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
    laws = ctrsim.Simulation(result.scenario).law_velocities()  # the vehicles stay put:
    for i, e in enumerate(endpoints):  # every step commands the same
        setpoints = e.of("SET_POSITION_TARGET_LOCAL_NED")
        assert len(setpoints) >= 15 and not e.of("COMMAND_LONG") and e.of("HEARTBEAT")
        law = laws[i]
        for m in setpoints:
            assert m.coordinate_frame == M.MAV_FRAME_LOCAL_NED == 1
            assert m.type_mask == ignore == 3527
            assert (m.target_system, m.target_component) == (7 + i, 1)
            assert m.vx == pytest.approx(law[1], abs=1e-5)  # north
            assert m.vy == pytest.approx(law[0], abs=1e-5)  # east
            assert m.vz == pytest.approx(-law[2] if s.dim == 3 else 0.0, abs=1e-5)  # down
        assert np.all(result.positions[:, i] == result.positions[0, i])  # as reported
    assert np.max(np.abs(laws[:, 0] - laws[:, 1])) > 0.5  # a swap of east and north shows
    if s.dim == 3:  # agent 0 starts below z_d = 50: it climbs, so vz < 0 in NED
        assert (
            s.agents.altitudes[0] < 50
            and endpoints[0].of("SET_POSITION_TARGET_LOCAL_NED")[-1].vz < 0
        )


def test_arm_and_mode_when_asked_after_a_second_of_setpoints() -> None:
    """--arm --mode OFFBOARD: DO_SET_MODE with PX4's OFFBOARD (custom main mode 6) and
    ARM once 1 s of setpoints has streamed; the vehicle's ACKs are events."""
    s = _two_agents()
    endpoints = _endpoints(s)
    result = _fly_against(endpoints, s, arm=True, mode="OFFBOARD")
    e = endpoints[0]
    commands = e.of("COMMAND_LONG")
    assert [c.command for c in commands] == [M.MAV_CMD_DO_SET_MODE, M.MAV_CMD_COMPONENT_ARM_DISARM]
    assert commands[0].param2 == 6 and commands[1].param1 == 1
    first = e.received.index(commands[0])
    assert len([m for m in e.received[:first] if m.get_type().startswith("SET_POSITION")]) >= 10
    acks = result.events_of("command_ack", agent=0)
    assert [a.detail["command"] for a in acks] == ["MAV_CMD_DO_SET_MODE",
                                                  "MAV_CMD_COMPONENT_ARM_DISARM"]  # fmt: skip
    assert {a.detail["result"] for a in acks} == {"MAV_RESULT_ACCEPTED"}


def test_a_mode_the_autopilot_lacks_is_refused_before_flying() -> None:
    s = _two_agents()
    endpoints = _endpoints(s)
    with pytest.raises(ctrsim.CtrsimError, match=r"--mode GUIDED: vehicle 0 .* is PX4"):
        _fly_against(endpoints, s, mode="GUIDED")
    for e in endpoints:
        assert not e.of("SET_POSITION_TARGET_LOCAL_NED") and not e.of("COMMAND_LONG")


def on_the_earth() -> tuple[ctrsim.Scenario, list[tuple[int, int, int]]]:
    """_two_agents with a world.geo_origin, and GLOBAL_POSITION_INT's (lat, lon in 1e-7
    degrees, alt in mm) of each start."""
    pymap3d = pytest.importorskip("pymap3d")
    origin = [47.397, 8.546, 488.0]
    s = _two_agents(**{"world.geo_origin": origin})
    fields = []
    for x, y in s.agents.starts:
        lat, lon, alt = pymap3d.enu2geodetic(x, y, 0.0, *origin)
        fields.append((round(lat * 1e7), round(lon * 1e7), round(alt * 1e3)))
    return s, fields


def test_global_position_through_geo_origin() -> None:
    """--position global: GLOBAL_POSITION_INT (1e-7 degrees, mm) placed in the ENU
    frame by world.geo_origin, within a centimetre."""
    s, fields = on_the_earth()
    result = _fly_against(_endpoints(s, fields), s, position="global")
    assert np.allclose(result.positions[0], s.agents.starts, atol=0.01)


def test_bad_options_and_silent_vehicles_are_named() -> None:
    s = _two_agents()
    with pytest.raises(ctrsim.CtrsimError, match=r"--rate = 0 must be a finite number > 0"):
        fly(s, {0: "udpin:127.0.0.1:1"}, FlightOptions(rate=0))
    with pytest.raises(ctrsim.CtrsimError, match=r"--timeout = 0.05 s must be at least one "):
        fly(s, {0: "udpin:127.0.0.1:1"}, FlightOptions(timeout=0.05))
    with pytest.raises(ctrsim.CtrsimError, match=r"no vehicle for \[0\]; no agent \[3\]"):
        fly(s, {1: "udpin:127.0.0.1:1", 3: "udpin:127.0.0.1:2"})
    ports = free_udp_ports(2)
    with pytest.raises(ctrsim.CtrsimError, match=r"no LOCAL_POSITION_NED within --wait 0.3 s "
                       rf"from vehicle 0 \(udpin:127.0.0.1:{ports[0]}\), 1 "):  # fmt: skip
        fly(s, {i: f"udpin:127.0.0.1:{p}" for i, p in enumerate(ports)}, FlightOptions(wait=0.3))


def test_cli_fly_arguments_are_checked(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["fly", "paper-fig1", "--vehicle", "zero=udpin:1"])
    assert "must be I=CONNECTION" in capsys.readouterr().err


class _Quiet:
    """A fake vehicle's connection to nowhere: what it sends is dropped."""

    def __init__(self, s: ctrsim.Scenario, agent: int = 0, model=None, rate=10.0) -> None:
        port = free_udp_ports(1)[0]
        self.v = FakeVehicle(s, agent, f"udpout:127.0.0.1:{port}", model, FakeOptions(rate=rate))


def test_the_fake_point_vehicle_flies_the_setpoint_at_vbar_and_never_stops() -> None:
    """The point model of SPEC R16: the setpoint's direction at agents.speed (a 50 m/s
    setpoint too), and on a stale setpoint its last command, never a hover."""
    s = ctrsim.load_scenario("paper-fig1")
    v = _Quiet(s).v
    start = v.p.copy()
    v._fly()
    assert np.array_equal(v.p, start)  # no setpoint yet: waiting at its start
    v.setpoint, v.setpoint_at = np.array([3.0, 4.0, 0.0]) * 10, 0.0  # 50 m/s asked
    v._fly()
    assert np.allclose(v.p - start, 0.1 * s.agents.speed * np.array([0.6, 0.8, 0.0]))
    v.t = 1.0  # the setpoint is 1 s old: stale, it flies on
    before = v.p.copy()
    v._fly()
    assert np.allclose(v.p - before, 0.1 * s.agents.speed * np.array([0.6, 0.8, 0.0]))
    v.conn.close()


def test_the_fake_point_vehicle_corrects_for_the_wind_and_climbs_within_vbar() -> None:
    """In wind its ground track runs along the setpoint with an airspeed of vbar (SPEC
    R17); in 3D the climb is part of vbar, not added to it (section 5)."""
    windy = with_overrides(ctrsim.load_scenario("paper-fig1"), {"wind.velocity": [0.3, 0.1]})
    v = _Quiet(windy).v
    v.setpoint, v.setpoint_at = np.array([0.0, 1.0, 0.0]), 0.0
    start = v.p.copy()
    v._fly()
    ground = (v.p - start)[:2] / 0.1
    assert abs(ground[0]) < 1e-12 and ground[1] > 0  # along the setpoint, +y
    assert math.hypot(*(ground - (0.3, 0.1))) == pytest.approx(windy.agents.speed)
    v.conn.close()
    three = ctrsim.load_scenario("paper-fig3")
    v = _Quiet(three).v
    speed, climb = three.agents.speed, 0.5 * three.agents.climb_speed
    flat = math.sqrt(speed**2 - climb**2)
    v.setpoint, v.setpoint_at = np.array([flat, 0.0, climb]), 0.0
    start = v.p.copy()
    v._fly()
    assert np.allclose(v.p - start, 0.1 * np.array([flat, 0.0, climb]))
    assert np.linalg.norm(v.p - start) == pytest.approx(0.1 * speed)
    v.conn.close()


def test_the_fake_fixed_wing_turns_within_its_limit() -> None:
    """Told to fly the other way, it turns at no more than omega_max = vbar / R_min at
    an airspeed of vbar in the scenario's wind, and then flies the setpoint's direction."""
    s = ctrsim.load_scenario("fixed-wing-fig1")  # a wind of 0.2 m/s from the west
    v = _Quiet(s, rate=20.0).v
    v.psi[0] = 0.0
    rates = []
    for _ in range(400):
        v.setpoint, v.setpoint_at = np.array([-1.0, 0.0, 0.0]), v.t
        psi = float(v.psi[0])
        v._fly()
        rates.append(math.remainder(float(v.psi[0]) - psi, 2 * math.pi) / 0.05)
        air = v.v[:2] - np.array(s.wind.velocity)
        assert math.hypot(*air) == pytest.approx(s.agents.speed)
    assert max(abs(r) for r in rates) <= s.max_turn_rate * (1 + 1e-9)
    assert abs(math.remainder(float(v.psi[0]) - math.pi, 2 * math.pi)) < 0.01  # rad, after 20 s
    v.conn.close()


@pytest.mark.slow
def test_fly_paper_fig1_against_three_fake_vehicles(tmp_path, capsys) -> None:
    """ctrsim fly paper-fig1 --fake-vehicles: three fake vehicles at 10x real time, formation
    with the ranks ctrsim run gives, no step inside an obstacle, and a run folder that
    every plot and the report read (its maps replayed from the reported positions)."""
    ensure_compiled()  # the kernels are in numba's cache before the clocks start
    out = tmp_path / "flight"
    code = main(["fly", "paper-fig1", "--fake-vehicles", "--speedup", "10", "--until-formed",
                 "--timeout", "3",  # 0.3 s of wall time: a loaded CI machine loses no one
                 "--out", str(out), "--report"])  # fmt: skip
    printed = capsys.readouterr()
    assert code == 0, printed
    assert re.search(r"time +\d+ steps, [\d.]+ s flown", printed.out), printed
    flight = ctrsim.Result.load(out)
    metrics = flight.metrics()
    simulated = ctrsim.simulate(ctrsim.load_scenario("paper-fig1"))
    said = {"metrics": metrics, "bridge": [e for e in flight.events if e.kind in (
        "lost", "error", "flight_end", "phase_switch")]}  # fmt: skip
    assert metrics["formation_reached"] and metrics["slot_order_ok"], said
    assert flight.rank.tolist() == simulated.rank.tolist(), said
    assert metrics["steps_inside_obstacle"] == 0, said
    assert not flight.events_of("lost"), said
    assert flight.events_of("flight_end")[0].detail["reason"] == "formed", said
    assert "<h1>ctrsim fly: paper-fig1</h1>" in (out / "report.html").read_text()
    assert (out / "trajectory.png").is_file()
    layer = map_layer(flight, np.arange(0, len(flight.t), 50))
    assert layer["note"] == "" and all(len(a["codes"]) > 0 for a in layer["agents"])


@pytest.mark.slow
def test_a_killed_vehicle_is_lost_and_the_others_go_on() -> None:
    """Vehicle 1 killed (SIGKILL) mid-flight: one lost event, its agent stays where it
    was last seen, the other two keep flying to t_max."""
    ensure_compiled()  # the kernels are in numba's cache before the clocks start
    s = with_overrides(ctrsim.load_scenario("paper-fig1"), {"sim.t_max": 300.0})
    with Fleet(s, speedup=20) as fleet:  # separate processes, each its own UDP port
        assert len(set(fleet.vehicles.values())) == 3
        killer = threading.Timer(7.0, fleet.processes[1].kill)  # the flight takes ~15 s
        killer.start()
        try:  # timeout 4 s: 0.2 s of wall time, so a loaded CI machine loses no other
            result = fly(s, fleet.vehicles, FlightOptions(speedup=20, wait=20, timeout=4.0))
        finally:
            killer.cancel()
    assert all(p.poll() is not None for p in fleet.processes)  # none outlives the fleet
    (lost,) = result.events_of("lost")
    k = round(lost.time / result.scenario.sim.dt)
    p = result.positions
    assert lost.agent == 1 and 0 < k < len(p) - 100
    assert np.linalg.norm(p[k, 1] - p[0, 1]) > 1.0  # it was flying when it was lost
    assert np.all(p[k:, 1] == p[k, 1])  # then frozen where it was last seen
    for i in (0, 2):  # the others go on
        assert np.linalg.norm(p[-1, i] - p[k, i]) > 20.0
    assert result.events_of("flight_end")[0].detail["reason"] == "t_max"


class Odd(Endpoint):
    """An endpoint that also sends what a real link carries now and then: a NaN
    position, an ACK of an unknown command, a camera's HEARTBEAT, and once the bridge
    has its position, the position of another system; and that moves north at 1 m/s."""

    def run(self) -> None:
        other = mavutil.mavlink_connection(f"udpout:127.0.0.1:{self.port}", source_system=99)
        began = time.monotonic()
        while not self.stop.is_set():
            north = self.ned[0] + (time.monotonic() - began)
            self.conn.mav.local_position_ned_send(0, north, *self.ned[1:], 1.0, 0.0, 0.0)
            self.conn.mav.local_position_ned_send(0, math.nan, 0.0, 0.0, 0.0, 0.0, 0.0)
            self.conn.mav.heartbeat_send(M.MAV_TYPE_CAMERA, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            self.conn.mav.command_ack_send(60000, 250)
            if self.received:  # once the bridge flies (its first position is this one's)
                other.mav.local_position_ned_send(0, 500.0, 500.0, 0.0, 0.0, 0.0, 0.0)
            while (msg := self.conn.recv_match(blocking=False)) is not None:
                self.received.append(msg)
            time.sleep(0.02)
        other.close()
        self.conn.close()


def test_odd_messages_are_ignored_or_recorded_and_the_last_row_is_fresh() -> None:
    s = _two_agents()
    endpoints = _endpoints(s)
    endpoints[0].__class__ = Odd
    result = _fly_against(endpoints, s)
    p = result.positions[:, 0]
    assert np.isfinite(p).all() and np.all(p[:, 1] < 100)  # no NaN, not system 99's
    assert p[-1, 1] > p[-2, 1] > p[0, 1]  # it moves north, up to the last row
    acks = result.events_of("command_ack", agent=0)
    assert acks and acks[0].detail == {"command": 60000, "result": 250}
    assert result.events_of("flight_end")[0].detail["reason"] == "t_max"


def test_an_error_mid_flight_keeps_the_flight(monkeypatch) -> None:
    """A failure in the loop ends the flight with an error event; the rows flown stay."""
    from ctrsim.bridge import mavlink

    sent = []

    def fail_later(self, t, v):
        sent.append(t)
        if len(sent) > 20:
            raise OSError("the link went away")

    monkeypatch.setattr(mavlink.Link, "send_velocity", fail_later)
    s = _two_agents()
    result = _fly_against(_endpoints(s), s)
    (error,) = result.events_of("error")
    assert "the link went away" in error.detail["message"] and not result.completed
    assert result.events_of("flight_end")[0].detail["reason"] == "error"
    assert len(result.t) == 11  # steps 0 .. 10 (two vehicles: 21 sends)


def test_one_connection_per_vehicle() -> None:
    with pytest.raises(ctrsim.CtrsimError, match=r"\['udpin:127.0.0.1:5'\] is given to more"):
        fly(_two_agents(), {0: "udpin:127.0.0.1:5", 1: "udpin:127.0.0.1:5"})


def test_bad_fly_options_leave_no_folder(tmp_path, capsys) -> None:
    out = tmp_path / "flight"
    assert main(["fly", "paper-fig1", "--fake-vehicles", "--rate", "0", "--out", str(out)]) == 1
    assert "--rate = 0.0 must be a finite number > 0" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(("argv", "message"), [
    (["--rate", "inf"], r"--rate = inf must be a finite number > 0"),
    (["--system-id", "300"], r"--system-id = 300 must lie in \[1, 255\]"),
    (["--connect", "udpout:nohost.invalid:x"], r"--connect udpout:nohost.invalid:x: cannot open"),
])  # fmt: skip
def test_fake_vehicle_arguments_are_checked(argv, message, capsys) -> None:
    args = ["fake-vehicle", "paper-fig1", "--connect", "udpout:127.0.0.1:9", *argv]
    if argv[0] == "--connect":
        args = ["fake-vehicle", "paper-fig1", *argv]
    assert main(args) == 1
    assert re.search(message, capsys.readouterr().err)


def test_fake_vehicles_report_global_positions(tmp_path) -> None:
    """--fake-vehicles --position global: the fleet sends GLOBAL_POSITION_INT, and the
    flight starts at the agents' starts (within the 1e-7 degree resolution)."""
    pytest.importorskip("pymap3d")
    out = tmp_path / "flight"
    assert main(["fly", "paper-fig1", "--fake-vehicles", "--position", "global", "--speedup",
                 "10", "--set", "world.geo_origin=[47.397, 8.546, 488.0]", "--set",
                 "sim.t_max=5", "--out", str(out)]) == 0  # fmt: skip
    flight = ctrsim.Result.load(out)
    assert np.allclose(flight.positions[0], ctrsim.load_scenario("paper-fig1").agents.starts,
                       atol=0.02)  # fmt: skip


def test_a_flight_hears_through_the_radio() -> None:
    """With a [comms] table (SPEC R29) the bridge's agents know each other by the same
    link model, from the vehicles' reported positions: the flight records the link's
    figures and the agents' beliefs; agents out of range hear nothing."""
    s = _two_agents(**{"comms.loss": 0.5, "comms.latency": 0.3})
    result = _fly_against(_endpoints(s), s)
    assert result.link is not None and result.belief is not None
    assert 0.2 < result.metrics()["delivery_ratio"] < 0.8  # about 20 messages each way
    apart = float(np.linalg.norm(np.subtract(*s.agents.starts[:2])))
    far = _two_agents(**{"comms.range": apart / 2})
    assert _fly_against(_endpoints(far), far).heard.sum() == 0
