"""The command line's defaults and choices are the API's: ctrsim fly's are FlightOptions',
fake-vehicle's FakeOptions', export's write_plans'."""

from __future__ import annotations

import dataclasses
import inspect

from ctrsim.bridge.options import MODES, POSITIONS, FakeOptions, FlightOptions
from ctrsim.cli.main import build_parser
from ctrsim.geo.qgc import write_plans


def _actions(command: str) -> dict:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return {a.dest: a for a in sub.choices[command]._actions}


def test_fly_takes_flight_options_defaults_and_choices() -> None:
    fly = _actions("fly")
    for f in dataclasses.fields(FlightOptions):
        assert fly[f.name].default == f.default, f.name
    assert tuple(fly["position"].choices) == tuple(POSITIONS)
    assert tuple(fly["mode"].choices) == MODES


def test_fake_vehicle_takes_fake_options_defaults() -> None:
    fake = _actions("fake-vehicle")
    for name in ("rate", "speedup", "system_id", "global_position"):
        default = next(f.default for f in dataclasses.fields(FakeOptions) if f.name == name)
        assert fake[name].default == default, name


def test_export_takes_write_plans_defaults() -> None:
    export = _actions("export")
    for name in ("tolerance", "altitude"):
        assert export[name].default == inspect.signature(write_plans).parameters[name].default
