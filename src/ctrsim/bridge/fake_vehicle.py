"""A small MAVLink vehicle for tests and demos (`ctrsim fake-vehicle`, SPEC R24).

It flies one agent of a scenario from its start with the scenario's vehicle model (SPEC
section 8): the simulator's own kernel (the `move` of its module in
ctrsim.registry.VEHICLES), the setpoint as the command at agents.speed, in the
scenario's mean wind, K times faster than real time if asked. It sends HEARTBEAT (as a
PX4 vehicle), LOCAL_POSITION_NED (its NED origin at the scenario's origin) and, if asked,
GLOBAL_POSITION_INT through world.geo_origin, each physics step; it obeys
SET_POSITION_TARGET_LOCAL_NED velocity setpoints in MAV_FRAME_LOCAL_NED addressed to it,
and acknowledges MAV_CMD_DO_SET_MODE and MAV_CMD_COMPONENT_ARM_DISARM (it obeys
setpoints whether armed or not). Until its first setpoint it waits at its start, but a
forward-only vehicle (a fixed-wing), which circles counter-clockwise at its tightest
turn. A setpoint older than setpoint_timeout s is no longer obeyed: a vehicle of
constant speed (R16) flies on with its last command, a forward-only one circles at its
tightest turn, as an autopilot loiters.
"""

from __future__ import annotations

import dataclasses
import math
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ..engine.state import params_of
from ..geo.frames import geodetic, ned
from ..registry import names
from ..scenario import Scenario, dump_toml, with_overrides
from .link import MAV_FRAME_LOCAL_NED, mavutil
from .link import connect as open_link
from .options import FakeOptions

__all__ = ["FakeOptions", "FakeVehicle", "Fleet", "free_udp_ports"]

USES_VELOCITY = 0b111000  # type_mask bits that would ignore vx, vy, vz


class FakeVehicle:
    """An agent of a scenario as a small MAVLink vehicle (``ctrsim fake-vehicle``).

    It starts at the agent's start and flies the scenario's vehicle model with the
    simulator's own kernels, following velocity setpoints; it sends ``HEARTBEAT`` (as a
    PX4 vehicle) and ``LOCAL_POSITION_NED``, and acknowledges mode and arming commands.

    Parameters
    ----------
    scenario : ctrsim.Scenario
    agent : int
        The agent it flies.
    connect : str
        A pymavlink connection string (``udpout:127.0.0.1:14540``, ...).
    model : {None, "point", "fixed-wing"}, optional
        Replaces ``vehicle.model``.
    options : FakeOptions, optional
    """

    def __init__(self, scenario: Scenario, agent: int, connect: str,
                 model: str | None = None, options: FakeOptions | None = None) -> None:  # fmt: skip
        s = scenario
        if model is not None and model != s.vehicle.model:
            if model not in names("vehicle"):
                known = ", ".join(map(repr, names("vehicle")))
                raise ValueError(f"--model = {model!r} must be one of {known}")
            s = with_overrides(s, {"vehicle": {"model": model}})  # the other model's keys go
        if not 0 <= agent < s.n_agents:
            raise ValueError(f"--agent = {agent}: {s.name} has agents 0 .. {s.n_agents - 1}")
        self.s, self.agent = s, agent
        self.options = o = options or FakeOptions()
        problems = o.problems()
        if problems:
            raise ValueError("; ".join(problems))
        if not 1 <= o.system_id <= 255:
            raise ValueError(f"--system-id = {o.system_id} must lie in [1, 255] (MAVLink)")
        if o.global_position and s.world.geo_origin is None:
            raise ValueError(f"--global: {s.name} has no world.geo_origin")
        self.mav = mavutil().mavlink
        self.conn = open_link(connect, o.system_id, 1, "--connect ")
        self.p = np.zeros(3)
        self.p[: s.dim] = s.start_positions[agent]
        self.v = np.zeros(3)
        given = s.initial_headings  # the vehicle's state, as the step's Craft holds it
        self.psi = np.array([given[agent] if given is not None else math.nan])
        self.omega, self.forced = np.zeros(1), np.full(1, math.nan)
        self.no_feed = np.zeros(1)  # no feed-forward turn rate (the laws' own, SPEC R25)
        self.command, self.commanded = np.zeros((1, s.dim)), False
        self.heading_row, self.turn_row = np.zeros(1), np.zeros(1)
        self.no_gusts = np.zeros((1, 2))  # no gusts: the scenario's mean wind only
        self.frame = np.array([s.wind.velocity], np.float64)  # setpoints: ground velocities
        physics = dataclasses.replace(s, sim=dataclasses.replace(s.sim, dt=1.0 / o.rate))
        self.params = params_of(physics)  # the run's scalars at the physics step
        self._load_kernel()
        self.t = 0.0  # s of vehicle time
        self.setpoint: np.ndarray | None = None
        self.setpoint_at = -math.inf
        self.armed, self.custom_mode = False, 0

    def _receive(self) -> None:
        """Setpoints and commands addressed to this vehicle."""
        m, me = self.mav, self.options.system_id
        while (msg := self.conn.recv_match(blocking=False)) is not None:
            kind = msg.get_type()
            if kind == "SET_POSITION_TARGET_LOCAL_NED" and msg.target_system in (0, me):
                if (
                    msg.coordinate_frame == MAV_FRAME_LOCAL_NED
                    and not msg.type_mask & USES_VELOCITY
                ):
                    self.setpoint = ned(np.array([msg.vx, msg.vy, msg.vz]))
                    self.setpoint_at = self.t
            elif kind == "COMMAND_LONG" and msg.target_system in (0, me):
                result = m.MAV_RESULT_ACCEPTED
                if msg.command == m.MAV_CMD_COMPONENT_ARM_DISARM:
                    self.armed = msg.param1 == 1
                elif msg.command == m.MAV_CMD_DO_SET_MODE:
                    self.custom_mode = int(msg.param2) << 16 | int(msg.param3) << 24
                else:
                    result = m.MAV_RESULT_UNSUPPORTED
                self.conn.mav.command_ack_send(msg.command, result)

    def _load_kernel(self) -> None:
        """Fly one step on copies, so that the kernel is loaded (or compiled) before the
        first report: a vehicle that goes silent for that long mid-flight is lost."""
        s = self.s
        command = np.zeros((1, s.dim))
        command[0, 0] = s.agents.speed
        s.vehicle_slot.move(self.p[None, : s.dim].copy(), command, self.params,
                            self.psi.copy(), self.omega.copy(), self.no_gusts,
                            np.empty((1, s.dim)), np.zeros(1), np.zeros(1),
                            self.forced.copy(), self.frame, self.no_feed)  # fmt: skip

    def _fly(self) -> None:
        """One physics step (1 / rate s) by the scenario's vehicle model (SPEC R16-R18, the
        simulator's kernel): the fresh setpoint, else the last one obeyed, as the
        command at agents.speed; circling at the tightest turn where a forward-only
        vehicle has none to obey; waiting at its start where another has never had one."""
        s, v, dt = self.s, self.setpoint, self.params.dt
        if v is not None and self.t - self.setpoint_at <= self.options.setpoint_timeout:
            norm = math.sqrt(sum(c * c for c in v[: s.dim]))
            if norm > 0.0:
                self.command[0] = v[: s.dim] * (s.agents.speed / norm)
                self.commanded, self.forced[0] = True, math.nan
        elif s.has("forward_only"):
            self.forced[0] = s.max_turn_rate  # loiter: the tightest counter-clockwise turn
        if not self.commanded and not s.has("forward_only"):
            self.t += dt  # no command yet: waiting where it started
            return
        if not self.commanded:  # circling from its start heading
            psi = 0.0 if self.psi[0] != self.psi[0] else float(self.psi[0])
            self.command[0, :2] = (s.agents.speed * math.cos(psi), s.agents.speed * math.sin(psi))
        here, after = self.p[None, : s.dim].copy(), np.empty((1, s.dim))
        s.vehicle_slot.move(here, self.command, self.params, self.psi, self.omega,
                            self.no_gusts, after, self.heading_row, self.turn_row,
                            self.forced, self.frame, self.no_feed)  # fmt: skip
        airspeed, psi = math.hypot(*self.command[0, :2]), float(self.psi[0])
        wx, wy = s.wind.velocity  # its velocity now (SPEC R21b), not the chord over dt
        self.v[:2] = (airspeed * math.cos(psi) + wx, airspeed * math.sin(psi) + wy)
        self.v[2] = self.command[0, 2] if s.dim == 3 else 0.0
        self.p[: s.dim] = after[0]
        self.t += dt

    def _send(self, heartbeat: bool) -> None:
        """LOCAL_POSITION_NED (and GLOBAL_POSITION_INT), and a HEARTBEAT if due."""
        m, ms = self.mav, int(self.t * 1000) & 0xFFFFFFFF
        if heartbeat:
            kind = m.MAV_TYPE_FIXED_WING if self.s.has("forward_only") else m.MAV_TYPE_QUADROTOR
            base = m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
                m.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)  # fmt: skip
            self.conn.mav.heartbeat_send(kind, m.MAV_AUTOPILOT_PX4, base, self.custom_mode,
                                         m.MAV_STATE_ACTIVE)  # fmt: skip
        pn, vn = ned(self.p), ned(self.v)
        self.conn.mav.local_position_ned_send(ms, *pn, *vn)
        if self.options.global_position:
            lat, lon, alt = geodetic(self.s, self.p[:1], self.p[1:2], self.p[2:3])
            hdg = math.degrees(math.atan2(self.v[0], self.v[1])) % 360.0
            cm = (round(c * 100) for c in vn)
            self.conn.mav.global_position_int_send(
                ms, round(lat[0] * 1e7), round(lon[0] * 1e7), round(alt[0] * 1e3),
                round(self.p[2] * 1e3), *cm, round(hdg * 100))  # fmt: skip

    def run(self, duration: float | None = None) -> None:
        """Fly for duration s of vehicle time (None: until Ctrl-C, which ends quietly),
        then close. The vehicle's clock is the wall clock times speedup, as a vehicle's
        is: behind it (a busy machine), it takes the physics steps it missed, up to one
        second's worth, before it sends its position again."""
        dt = 1.0 / self.options.rate
        most = max(1, round(self.options.rate))  # steps of catching up at a time
        began, beat = time.monotonic(), -math.inf
        try:
            while duration is None or self.t < duration - 1e-9:
                self._receive()
                now = (time.monotonic() - began) * self.options.speedup
                for _ in range(most):
                    if self.t + dt > now + 1e-9:
                        break
                    self._fly()
                else:  # more than a second behind: the clock slips, not the physics
                    began = time.monotonic() - self.t / self.options.speedup
                self._send(heartbeat=self.t - beat >= 1.0)
                if self.t - beat >= 1.0:
                    beat = self.t
                delay = began + (self.t + dt) / self.options.speedup - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
        except KeyboardInterrupt:
            pass
        finally:
            self.conn.close()


def free_udp_ports(k: int) -> list[int]:
    """k distinct UDP ports free on 127.0.0.1 now (the system's choice; another process
    may take one before it is bound again)."""
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(k)]
    try:
        for sock in socks:
            sock.bind(("127.0.0.1", 0))
        return [sock.getsockname()[1] for sock in socks]
    finally:
        for sock in socks:
            sock.close()


class Fleet:
    """One ``ctrsim fake-vehicle`` process per agent of a scenario, on 127.0.0.1.

    A context manager: the processes start on entering and end on leaving (SIGTERM,
    then SIGKILL after ``END_WAIT`` s), and with this process even if it is killed.

    Parameters
    ----------
    scenario : ctrsim.Scenario
    speedup : float, optional
        The vehicles' clocks run this many times faster than the wall clock.
    model : {None, "point", "fixed-wing"}, optional
        Replaces ``vehicle.model``.
    global_position : bool, optional
        The vehicles send ``GLOBAL_POSITION_INT`` as well.

    Attributes
    ----------
    vehicles : dict of int to str
        Agent -> the connection string the bridge listens on, for
        :func:`ctrsim.bridge.mavlink.fly`.
    processes : list of subprocess.Popen

    Examples
    --------
    See :func:`ctrsim.bridge.mavlink.fly`.
    """

    END_WAIT = 5.0

    def __init__(self, scenario: Scenario, speedup: float = 1.0, model: str | None = None,
                 global_position: bool = False) -> None:  # fmt: skip
        self.s, self.speedup, self.model = scenario, speedup, model
        self.global_position = global_position  # GLOBAL_POSITION_INT as well
        self.vehicles: dict[int, str] = {}
        self.processes: list[subprocess.Popen] = []

    def __enter__(self) -> Fleet:
        self._dir = tempfile.TemporaryDirectory(prefix="ctrsim-fleet-")
        path = Path(self._dir.name) / "scenario.toml"
        path.write_text(dump_toml(self.s.to_dict()), encoding="utf-8")
        ports = free_udp_ports(self.s.n_agents)  # for the bridge to listen on
        try:
            for i, port in enumerate(ports):
                self.processes.append(self._start(path, i, port))
                self.vehicles[i] = f"udpin:127.0.0.1:{port}"
        except BaseException:
            self.__exit__()
            raise
        return self

    def _start(self, path: Path, agent: int, port: int) -> subprocess.Popen:
        """The fake vehicle of agent, sending to port on 127.0.0.1."""
        argv = ["fake-vehicle", str(path), "--agent", str(agent), "--connect",
                f"udpout:127.0.0.1:{port}", "--speedup", repr(self.speedup),
                "--system-id", str(agent + 1)]  # fmt: skip
        if self.model is not None:
            argv += ["--model", self.model]
        if self.global_position:
            argv.append("--global")
        code = (f"from ctrsim.engine.processes import end_with_parent\n"
                f"end_with_parent({os.getpid()})\n"
                f"from ctrsim.cli.main import main; raise SystemExit(main({argv!r}))")  # fmt: skip
        return subprocess.Popen([sys.executable, "-c", code])

    def __exit__(self, *exc: object) -> None:
        for p in self.processes:
            if p.poll() is None:
                p.terminate()
        for p in self.processes:
            try:
                p.wait(timeout=self.END_WAIT)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        self._dir.cleanup()
