"""`ctrsim export`: a run folder for the tools outside ctrsim (SPEC R23): GeoJSON."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path


def _origin(text: str) -> tuple[float, float, float]:
    """argparse type: LAT,LON,ALT (degrees, degrees, m above the ellipsoid)."""
    try:
        lat, lon, alt = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} must be LAT,LON,ALT (degrees, degrees, m), e.g. 47.397,8.546,488"
        ) from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise argparse.ArgumentTypeError(f"{text!r}: lat must lie in [-90, 90], lon in [-180, 180]")
    return lat, lon, alt


def cmd_export(args: argparse.Namespace) -> int:
    """ctrsim export: write the run folder as GeoJSON."""
    from .geo import write_geojson
    from .result import Result

    result = Result.load(args.run_dir)
    if args.geojson is None:
        raise ValueError("ctrsim export needs --geojson FILE")
    print(f"GeoJSON written to {write_geojson(result, Path(args.geojson), args.origin)}")
    return 0


def add_export_command(sub, command: Callable, run_dir: Callable) -> None:
    """ctrsim export, added to the subcommands sub (command and run_dir: cli's helpers)."""
    exp = command(
        sub, cmd_export,
        "export", help="export a run folder for GIS tools (GeoJSON, the geo extra)",
        description="Write a run folder in WGS84 longitude and latitude (SPEC R23) as a GeoJSON "
        "FeatureCollection: the obstacles and no-fly zones, the target, the formation "
        "circle and each agent's flown path with its times. The area is placed on the "
        'Earth by world.geo_origin or --origin. Needs pip install "ctrsim[geo]".',
    )  # fmt: skip
    run_dir(exp)
    exp.add_argument("--geojson", metavar="FILE", help="the .geojson file to write")
    exp.add_argument("--origin", type=_origin, metavar="LAT,LON,ALT",
                     help="the ENU origin on the Earth (default: world.geo_origin)")  # fmt: skip
