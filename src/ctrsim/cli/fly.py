"""`ctrsim fly` and `ctrsim fake-vehicle`: the scheme over MAVLink (SPEC R24), and a
small MAVLink vehicle to fly it against (the mavlink extra)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..bridge.options import MODES, ON_EXIT, POSITIONS, FakeOptions, FlightOptions


def _default(options: type, name: str) -> Any:
    """The default of a field of an option dataclass: the command line's is the API's."""
    return next(f.default for f in dataclasses.fields(options) if f.name == name)


def _vehicle(text: str) -> tuple[int, str]:
    """argparse type: I=CONNECTION."""
    index, sep, address = text.partition("=")
    if not sep or not index.strip().isdigit() or not address:
        raise argparse.ArgumentTypeError(
            f"--vehicle {text!r} must be I=CONNECTION, e.g. 0=udpin:0.0.0.0:14550"
        )
    return int(index), address


def cmd_fly(args: argparse.Namespace) -> int:
    """ctrsim fly: fly a scenario with MAVLink vehicles and write the run folder."""
    from ..bridge.mavlink import mavutil
    from ..scenario import load_scenario, with_overrides
    from ..terminal import folder_name, parse_set
    from .output import EXIT_FAILED, EXIT_INTERRUPTED, writable, write_run

    mavutil()  # the install hint before anything starts
    scenario = load_scenario(args.scenario)
    if args.set:
        scenario = with_overrides(scenario, parse_set(args.set))
    vehicles: dict[int, str] = {}
    for index, address in args.vehicle:
        if index in vehicles:
            raise ValueError(f"--vehicle {index}=... is given twice")
        vehicles[index] = address
    if bool(vehicles) == args.fake_vehicles:
        raise ValueError("ctrsim fly needs --vehicle I=CONN for every agent, or --fake-vehicles")
    options = FlightOptions(rate=args.rate, timeout=args.timeout, speedup=args.speedup,
                            position=args.position, arm=args.arm, mode=args.mode,
                            wait=args.wait, until_formed=args.until_formed,
                            on_exit=args.on_exit)  # fmt: skip
    if options.problems():  # before a folder is made or a process started
        raise ValueError("; ".join(options.problems()))
    out = Path(args.out) if args.out else Path("flights") / folder_name(scenario.name)
    made = not out.exists()
    if not writable(out):
        return EXIT_FAILED
    try:
        result = _fly(scenario, vehicles, options, args.fake_vehicles)
    except BaseException as exc:
        if made and not any(out.iterdir()):  # nothing flown: no empty folder left behind
            out.rmdir()
        if isinstance(exc, KeyboardInterrupt):  # (in flight, Ctrl-C ends the flight)
            print("ctrsim fly: interrupted before the flight started", file=sys.stderr)
            return EXIT_INTERRUPTED
        raise
    code = write_run(result, out, report=args.report)
    for e in result.events_of("lost"):
        print(f"vehicle {e.agent} lost at t = {e.time:g} s ({e.detail['connection']})")
    (end,) = result.events_of("flight_end")
    print(f"flight ended      {end.detail['reason']} at t = {end.time:g} s")
    return EXIT_INTERRUPTED if end.detail["reason"] == "interrupted" else code


def _fly(scenario, vehicles: dict[int, str], options, fake_vehicles: bool):
    """fly() with the given vehicles, or with a Fleet of fake ones."""
    from ..bridge.mavlink import fly
    from ..terminal import RunProgress

    progress = RunProgress("fly ")
    try:
        if not fake_vehicles:
            return fly(scenario, vehicles, options, progress)
        from ..bridge.fake_vehicle import Fleet

        with Fleet(scenario, options.speedup,
                   global_position=options.position == "global") as fleet:  # fmt: skip
            return fly(scenario, fleet.vehicles, options, progress)
    finally:
        progress.close()


def cmd_fake_vehicle(args: argparse.Namespace) -> int:
    """ctrsim fake-vehicle: one agent of a scenario as a MAVLink vehicle."""
    from ..bridge.fake_vehicle import FakeVehicle
    from ..scenario import load_scenario

    options = FakeOptions(rate=args.rate, speedup=args.speedup, system_id=args.system_id,
                          global_position=args.global_position)  # fmt: skip
    vehicle = FakeVehicle(load_scenario(args.scenario), args.agent, args.connect, args.model,
                          options)  # fmt: skip
    vehicle.run(args.duration)
    return 0


def _add_fly(sub, command: Callable) -> None:
    fly = command(
        sub, cmd_fly,
        "fly", help="fly a scenario with MAVLink vehicles (the mavlink extra)",
        description="Fly SCENARIO with one MAVLink vehicle per agent (SPEC R24): each "
        "agent's controller, the one ctrsim run simulates, is fed by its vehicle's "
        "reported position and sends it velocity setpoints (SET_POSITION_TARGET_LOCAL_NED, "
        "MAV_FRAME_LOCAL_NED, type_mask 3527) at --rate; obstacles are sensed from the "
        "scenario's map around the reported positions. The flight starts where the "
        "vehicles are and ends at sim.t_max, when the formation has held (--until-formed), "
        "when every vehicle is lost or on Ctrl-C; it writes a run folder of the reported "
        "positions. It never arms a vehicle or changes its mode unless asked (--arm, "
        '--mode). Needs pip install "ctrsim[mavlink]".',
    )  # fmt: skip
    fly.add_argument("scenario", metavar="SCENARIO", help="built-in name or path to a .toml file")
    fly.add_argument("--fake-vehicles", action="store_true",
                     help="fly against one ctrsim fake-vehicle per agent, started on "
                     "127.0.0.1 at --speedup and ended with the flight (a demo)")  # fmt: skip
    fly.add_argument("--vehicle", metavar="I=CONN", type=_vehicle, action="append", default=[],
                     help="agent I's vehicle, a pymavlink connection string "
                     "(udpin:0.0.0.0:14550, udpout:HOST:PORT, tcp:HOST:PORT, /dev/ttyACM0); "
                     "one per agent")  # fmt: skip
    fly.add_argument("--rate", type=float, default=_default(FlightOptions, "rate"),
                     metavar="HZ", help="setpoints per second of vehicle time, the "
                     "controller's step sim.dt = 1 / HZ (default %(default)g; PX4 offboard "
                     "needs more than 2)")  # fmt: skip
    fly.add_argument("--timeout", type=float, default=_default(FlightOptions, "timeout"),
                     metavar="S", help="a vehicle silent for more than S s is lost (default "
                     "%(default)g)")  # fmt: skip
    fly.add_argument("--speedup", type=float, default=_default(FlightOptions, "speedup"),
                     metavar="K", help="the vehicles' clocks run K times faster than real "
                     "time (fake vehicles with --speedup K, a SITL's speed factor; default "
                     "%(default)g)")  # fmt: skip
    _add_autopilot_options(fly)
    fly.add_argument("--wait", type=float, default=_default(FlightOptions, "wait"),
                     metavar="S", help="wait up to S s (wall) for every vehicle's first "
                     "position (default %(default)g)")  # fmt: skip
    fly.add_argument("--until-formed", action="store_true",
                     help="end once the formation has held for sim.hold_time")  # fmt: skip
    fly.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                     help="override a scenario key (as ctrsim run --set)")  # fmt: skip
    fly.add_argument("--out", metavar="DIR", help="the run folder (default: flights/<name>)")
    fly.add_argument("--report", action="store_true", help="also write report.html into DIR")


def _add_autopilot_options(fly: argparse.ArgumentParser) -> None:
    """ctrsim fly's options on what the autopilots report and are asked to do."""
    fly.add_argument("--position", choices=tuple(POSITIONS),
                     default=_default(FlightOptions, "position"),
                     help="LOCAL_POSITION_NED, its origin at the scenario's origin (default), "
                     "or GLOBAL_POSITION_INT through world.geo_origin")  # fmt: skip
    fly.add_argument("--arm", action="store_true",
                     help="arm each vehicle once setpoints have streamed for 1 s")  # fmt: skip
    fly.add_argument("--mode", choices=MODES, default=_default(FlightOptions, "mode"),
                     help="ask each vehicle for this mode (PX4: OFFBOARD, ArduPilot: GUIDED) "
                     "once setpoints have streamed for 1 s")  # fmt: skip
    fly.add_argument("--on-exit", choices=ON_EXIT, default=_default(FlightOptions, "on_exit"),
                     help="ask a vehicle to hold (loiter) or land where it is when it is lost "
                     "and when the flight ends; none (default): the setpoints stop and its "
                     "autopilot's failsafe acts (PX4 leaves OFFBOARD after "
                     "COM_OF_LOSS_T)")  # fmt: skip


def add_fly_commands(sub, command: Callable) -> None:
    """ctrsim fly and fake-vehicle, added to the subcommands sub (command: cli's helper)."""
    _add_fly(sub, command)
    fake = command(
        sub, cmd_fake_vehicle,
        "fake-vehicle", help="one agent of a scenario as a MAVLink vehicle (tests, demos)",
        description="Fly agent I of SCENARIO from its start as a MAVLink vehicle: HEARTBEAT "
        "(PX4), LOCAL_POSITION_NED (its NED origin at the scenario's origin) each step, "
        "velocity setpoints obeyed with the scenario's vehicle model (SPEC section 8, the "
        "simulator's kernel), K times faster than real time. On a stale setpoint it flies "
        "on with the last one (a fixed-wing circles at its tightest turn). Runs until "
        'Ctrl-C or --duration. Needs pip install "ctrsim[mavlink]".',
    )  # fmt: skip
    fake.add_argument("scenario", metavar="SCENARIO", help="built-in name or path to a .toml file")
    fake.add_argument("--agent", type=int, default=0, metavar="I", help="the agent (default 0)")
    fake.add_argument(
        "--connect",
        required=True,
        metavar="CONN",
        help="a pymavlink connection string, e.g. udpout:127.0.0.1:14550",
    )
    fake.add_argument("--model", metavar="MODEL", help="a vehicle model, as vehicle.model "
                      "takes it (default: the scenario's)")  # fmt: skip
    fake.add_argument("--speedup", type=float, default=_default(FakeOptions, "speedup"),
                      metavar="K", help="run K times faster than real time (default "
                      "%(default)g)")  # fmt: skip
    fake.add_argument("--rate", type=float, default=_default(FakeOptions, "rate"),
                      metavar="HZ", help="physics steps and position messages per second of "
                      "vehicle time (default %(default)g)")  # fmt: skip
    fake.add_argument("--system-id", type=int, default=_default(FakeOptions, "system_id"),
                      metavar="N", help="its MAVLink system id (default %(default)s)")  # fmt: skip
    fake.add_argument(
        "--global",
        dest="global_position",
        action="store_true",
        help="also send GLOBAL_POSITION_INT (world.geo_origin, the geo extra)",
    )
    fake.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="stop after S s of vehicle time (default: run until Ctrl-C)",
    )
