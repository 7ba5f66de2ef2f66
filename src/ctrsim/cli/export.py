"""`ctrsim export`: a run folder for the tools outside ctrsim (SPEC R23): GeoJSON for GIS
tools, QGroundControl plans."""

from __future__ import annotations

import argparse
import inspect
from collections.abc import Callable
from pathlib import Path


def _origin(text: str) -> tuple[float, float, float]:
    """argparse type: LAT,LON,ALT (degrees, degrees, m above the ellipsoid)."""
    from ..scenario.vehicle_checks import origin_problems

    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    problems = (
        origin_problems(values, "--origin")
        if values
        else [
            f"--origin = {text!r} must be LAT,LON,ALT (degrees, degrees, m), e.g. 47.397,8.546,488"
        ]
    )
    if problems:
        raise argparse.ArgumentTypeError("; ".join(problems))
    return values[0], values[1], values[2]


def cmd_export(args: argparse.Namespace) -> int:
    """ctrsim export: write the run folder as GeoJSON and/or QGroundControl plans."""
    from ..geo.geojson import write_geojson
    from ..geo.qgc import write_plans
    from ..results.result import Result

    if args.geojson is None and args.qgc is None:
        raise ValueError("ctrsim export needs --geojson FILE or --qgc DIR (or both)")
    result = Result.load(args.run_dir)
    if args.geojson is not None:
        print(f"GeoJSON written to {write_geojson(result, Path(args.geojson), args.origin)}")
    if args.qgc is not None:
        paths = write_plans(result, args.qgc, args.tolerance, args.altitude, args.origin)
        print(f"{len(paths)} QGroundControl plans written to {args.qgc}")
    return 0


def add_export_command(sub, command: Callable, run_dir: Callable) -> None:
    """ctrsim export, added to the subcommands sub (command and run_dir: cli's helpers)."""
    exp = command(
        sub, cmd_export,
        "export", help="export a run folder for GIS tools and QGroundControl (the geo extra)",
        description="Write a run folder in WGS84 (SPEC R23): as a GeoJSON FeatureCollection "
        "(the obstacles and no-fly zones, the target, the formation circle and each "
        "agent's flown path with its times), and as one QGroundControl .plan per agent "
        "(its path as waypoints, an unlimited loiter on the formation circle, the "
        "obstacles as geofence exclusion polygons). The area is placed on the Earth by "
        'world.geo_origin or --origin. Needs pip install "ctrsim[geo]".',
    )  # fmt: skip
    run_dir(exp)
    exp.add_argument("--geojson", metavar="FILE", help="the .geojson file to write")
    exp.add_argument("--qgc", metavar="DIR", help="write DIR/agent-<i>.plan (QGroundControl)")
    from ..geo.qgc import write_plans

    plans = inspect.signature(write_plans).parameters  # the API's defaults are the CLI's
    exp.add_argument("--tolerance", type=float, default=plans["tolerance"].default,
                     metavar="M", help="--qgc: waypoints keep the path within M m (default "
                     "%(default)g)")  # fmt: skip
    exp.add_argument("--altitude", type=float, default=plans["altitude"].default,
                     metavar="M", help="--qgc: a 2D run's altitude above home (default "
                     "%(default)g m)")  # fmt: skip
    exp.add_argument("--origin", type=_origin, metavar="LAT,LON,ALT",
                     help="the ENU origin on the Earth (default: world.geo_origin)")  # fmt: skip
