"""Independent MAVLink software against ctrsim's exports (issue 30): QGroundControl plans
from `ctrsim export --qgc` read back by MAVSDK's mission_raw.import_qgroundcontrol_mission
(the `interop` extra), in 2D and 3D, every mission item as written."""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Iterator

import pytest

import ctrsim
from ctrsim.scenario import with_overrides

mavsdk = pytest.importorskip("mavsdk", reason='pip install "ctrsim[interop]"')
mavutil = pytest.importorskip("pymavlink.mavutil", reason='pip install "ctrsim[mavlink]"')
pytest.importorskip("pymap3d", reason='pip install "ctrsim[geo]"')
from ctrsim.bridge.fake_vehicle import free_udp_ports  # noqa: E402
from ctrsim.geo.qgc import write_plans  # noqa: E402

ORIGIN = [47.397, 8.546, 488.0]
FENCE_VERTEX = 5002  # MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION


@pytest.fixture(scope="module")
def mission_raw() -> Iterator[object]:
    """MAVSDK's MissionRaw plugin of a system it discovered: a PX4 HEARTBEAT sent here
    with pymavlink (the plan import needs a system, not a flight)."""
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw.mission_raw import MissionRaw

    port = free_udp_ports(1)[0]
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
    stop = threading.Event()

    def beat() -> None:
        conn = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{port}", source_system=1, source_component=1
        )  # an autopilot's id
        m = mavutil.mavlink
        while not stop.is_set():
            conn.mav.heartbeat_send(m.MAV_TYPE_QUADROTOR, m.MAV_AUTOPILOT_PX4, 0, 0,
                                    m.MAV_STATE_ACTIVE)  # fmt: skip
            time.sleep(0.1)
        conn.close()

    thread = threading.Thread(target=beat, daemon=True)
    thread.start()
    try:
        system = sdk.first_autopilot(10.0)
        assert system is not None, "MAVSDK discovered no autopilot"
        yield MissionRaw(system)
    finally:
        stop.set()
        thread.join()
        sdk.destroy()


def _same(a: float | None, b: float) -> bool:
    """A plan's param (None: QGC's NaN) against MAVSDK's float."""
    return math.isnan(b) if a is None else math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-4)


def _nearest(integer: int, degrees: float) -> bool:
    """MAVLink's 1e-7 degree integer is the nearest to the plan's degrees (8 decimals; a
    half unit either way, as the float product rounds)."""
    return abs(integer - degrees * 1e7) <= 0.5 + 1e-6


@pytest.mark.parametrize("name", ["paper-fig1", "paper-fig3"])
def test_mavsdk_reads_every_item_of_an_exported_plan_as_written(mission_raw, name,
                                                                tmp_path) -> None:  # fmt: skip
    s = with_overrides(ctrsim.load_scenario(name), {"sim.t_max": 60.0,
                                                   "world.geo_origin": ORIGIN})  # fmt: skip
    paths = write_plans(ctrsim.simulate(s), tmp_path / "plans")
    for path in paths:
        plan = json.loads(path.read_text())
        data = mission_raw.import_qgroundcontrol_mission(str(path))
        written = plan["mission"]["items"]
        assert len(data.mission_items) == len(written) > 1
        for k, (ours, back) in enumerate(zip(written, data.mission_items, strict=True)):
            assert (back.seq, back.command, back.frame) == (k, ours["command"], ours["frame"])
            assert back.autocontinue == int(ours["autoContinue"])
            p = ours["params"]
            assert all(_same(p[j], getattr(back, f"param{j + 1}")) for j in range(4)), (k, p)
            assert _nearest(back.x, p[4]) and _nearest(back.y, p[5])
            assert math.isclose(back.z, p[6], abs_tol=1e-3)
        fences = plan["geoFence"]["polygons"]
        vertices = [v for f in fences for v in f["polygon"]]
        assert len(data.geofence_items) == len(vertices) > 0
        for back, (lat, lon) in zip(data.geofence_items, vertices, strict=True):
            assert back.command == FENCE_VERTEX
            assert _nearest(back.x, lat) and _nearest(back.y, lon)


def test_mavsdk_as_a_ground_station_reads_a_fake_vehicle_and_arms_it(tmp_path) -> None:
    """MAVSDK as a ground station: a fake vehicle's position (GLOBAL_POSITION_INT), its
    heading and, once MAVSDK's Action plugin has armed it (COMMAND_LONG, acknowledged),
    its armed state (HEARTBEAT) read as a real ground station reads them."""
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.action.action import Action
    from mavsdk.plugins.telemetry.telemetry import Telemetry

    from ctrsim.bridge.fake_vehicle import FakeVehicle
    from ctrsim.bridge.options import FakeOptions
    from ctrsim.geo.frames import local

    s = with_overrides(ctrsim.load_scenario("paper-fig1"), {"world.geo_origin": ORIGIN})
    port = free_udp_ports(1)[0]
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
    vehicle = FakeVehicle(s, 0, f"udpout:127.0.0.1:{port}", None,
                          FakeOptions(global_position=True))  # fmt: skip
    flying = threading.Thread(target=vehicle.run, args=(8.0,), daemon=True)
    flying.start()
    try:
        system = sdk.first_autopilot(10.0)
        assert system is not None
        telemetry = Telemetry(system)
        assert not telemetry.armed()
        Action(system).arm()
        time.sleep(1.5)  # a HEARTBEAT or two
        assert telemetry.armed() and vehicle.armed
        position, heading = telemetry.position(), telemetry.heading().heading_deg
        p, v = vehicle.p.copy(), vehicle.v.copy()
    finally:
        flying.join()
        sdk.destroy()
    east, north, _ = local(position.latitude_deg, position.longitude_deg,
                          position.absolute_altitude_m, ORIGIN)  # fmt: skip
    assert math.hypot(east - p[0], north - p[1]) < 3.0  # within a second's flight at vbar
    course = math.degrees(math.atan2(v[0], v[1])) % 360.0
    assert abs((heading - course + 180.0) % 360.0 - 180.0) < 5.0
