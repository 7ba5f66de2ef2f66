"""Obstacles given on the Earth (SPEC R23): `[[obstacles]]` tables with `corner_geo` (a
rectangle's corner as [lat, lon], its size in m east and north) or `geojson` (a file of
Polygons and MultiPolygons in WGS84 [lon, lat]) become grid rectangles when the scenario
is read.

The rasterisation is conservative: every cell whose interior the polygon overlaps by more
than GEO_SNAP is an obstacle cell. The cells are then written as few axis-aligned
rectangles (runs along y merged across x), so every later stage sees ordinary
obstacles, and a run folder's scenario.toml holds them without needing the geo extra.
Conversions use pymap3d, the geometry shapely (both in the `geo` extra).
"""

from __future__ import annotations

import json
import math
import os
import stat
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import CtrsimError, ScenarioWarning
from ..extras import require
from ..geo.frames import local
from ..values import is_finite_number
from .model import OBSTACLE_KINDS, World
from .world import cell_index

# m: a polygon must reach this far into a cell to claim it. Coordinates at 8 decimals of
# a degree (as ctrsim export writes them) are exact to about 1.1 mm, so a rectangle on
# the grid that went out and back claims no neighbouring row.
GEO_SNAP = 0.01
GEO_KEYS = ("corner_geo", "geojson")
CHUNK_CELLS = 65_536  # cells tested against a polygon at once (one shapely box each)
SKIPPED_KINDS = ("target", "formation circle", "path")  # ctrsim export's other features
PURPOSE = "an obstacle in geographic coordinates"  # what needs the geo extra
MAX_GEOJSON_BYTES = 64 * 1024 * 1024  # the largest GeoJSON file an obstacle may name
GEOJSON_TYPES = ("Point", "MultiPoint", "LineString", "MultiLineString", "Polygon",
                 "MultiPolygon", "GeometryCollection", "Feature", "FeatureCollection")  # fmt: skip
OUTSIDE_HINT = (
    "load_scenario(..., outside_files=True) or ctrsim run / validate "
    "--outside-files"
)  # how a caller allows files outside the scenario's folder


def is_geographic(raw: Any) -> bool:
    """Whether a raw [[obstacles]] table is given in geographic coordinates."""
    return isinstance(raw, dict) and any(key in raw for key in GEO_KEYS)


class _Grid:
    """The area's grid, and the ENU frame of its geo_origin."""

    def __init__(self, world: World) -> None:
        self.x0, self.y0 = world.origin
        self.res = world.resolution
        self.nx, self.ny = world.shape
        self.geo_origin = world.geo_origin

    def enu(self, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        """Geodetic points (degrees, shape (m,)) on the origin's ellipsoid height as ENU
        east, north (m, shape (m, 2))."""
        require("pymap3d", "geo", PURPOSE)
        e, n, _ = local(lat, lon, self.geo_origin[2], self.geo_origin)
        return np.column_stack([np.atleast_1d(e), np.atleast_1d(n)])

    def cells(self, shape: Any) -> np.ndarray:
        """The (nx, ny) bool mask of the cells whose interior shape overlaps (GEO_SNAP)."""
        shapely = require("shapely", "geo", PURPOSE)
        mask = np.zeros((self.nx, self.ny), bool)
        xmin, ymin, xmax, ymax = shape.bounds
        i0, j0 = (max(0, c) for c in cell_index(xmin, ymin, self.x0, self.y0, self.res))
        i1 = min(self.nx, math.ceil((xmax - self.x0) / self.res))
        j1 = min(self.ny, math.ceil((ymax - self.y0) / self.res))
        if i1 <= i0 or j1 <= j0:
            return mask
        shapely.prepare(shape)
        step = max(1, CHUNK_CELLS // (j1 - j0))
        for a in range(i0, i1, step):  # columns in chunks: one box per cell at a time
            b = min(a + step, i1)
            i, j = np.meshgrid(np.arange(a, b), np.arange(j0, j1), indexing="ij")
            x, y = self.x0 + i * self.res, self.y0 + j * self.res
            boxes = shapely.box(x + GEO_SNAP, y + GEO_SNAP, x + self.res - GEO_SNAP,
                                y + self.res - GEO_SNAP)  # fmt: skip
            mask[a:b, j0:j1] = shapely.intersects(shape, boxes)
        return mask

    def outside(self, shape: Any) -> str | None:
        """How shape (ENU, m) leaves the area by more than GEO_SNAP, or None."""
        xmin, ymin, xmax, ymax = shape.bounds
        x1, y1 = self.x0 + self.nx * self.res, self.y0 + self.ny * self.res
        over = {"west": self.x0 - xmin, "south": self.y0 - ymin, "east": xmax - x1,
                "north": ymax - y1}  # fmt: skip
        side, by = max(over.items(), key=lambda kv: kv[1])
        if by <= GEO_SNAP:
            return None
        area = f"[{self.x0:g}, {x1:g}] x [{self.y0:g}, {y1:g}]"
        return (f"reaches {by:.3g} m beyond the area's {side} edge (the area is {area} m ENU "
                "from world.geo_origin)")  # fmt: skip


def rectangles(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Axis-aligned rectangles (i0, j0, ni, nj) in cells that cover exactly the True
    cells of mask (nx, ny): each column's runs along j, merged across consecutive
    columns with the same run."""
    out = []
    open_runs: dict[tuple[int, int], int] = {}
    for i in range(mask.shape[0] + 1):
        runs = set()
        if i < mask.shape[0]:
            edges = np.flatnonzero(np.diff(np.concatenate([[0], mask[i].astype(np.int8), [0]])))
            runs = {(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)}
        for run, start in list(open_runs.items()):
            if run not in runs:
                out.append((start, run[0], i - start, run[1] - run[0]))
                del open_runs[run]
        for run in runs:
            open_runs.setdefault(run, i)
    return sorted(out)


def _positions(coords: Any, where: str) -> tuple[np.ndarray, np.ndarray]:
    """A GeoJSON ring's positions [lon, lat(, alt)] as (lat, lon) arrays, checked."""
    if not isinstance(coords, list) or len(coords) < 4:
        raise CtrsimError(f"{where}: a ring must be an array of at least 4 positions")
    if not all(isinstance(p, list) and 2 <= len(p) <= 3 and all(map(is_finite_number, p))
               for p in coords):  # fmt: skip
        raise CtrsimError(f"{where}: every position must be [lon, lat] or [lon, lat, alt], "
                          "finite numbers")  # fmt: skip
    lonlat = np.array([[p[0], p[1]] for p in coords], float)
    lon, lat = lonlat[:, 0], lonlat[:, 1]
    if np.any(np.abs(lat) > 90) or np.any(np.abs(lon) > 180):
        k = int(np.argmax((np.abs(lat) > 90) | (np.abs(lon) > 180)))
        raise CtrsimError(f"{where}: position {k} = [{lon[k]:g}, {lat[k]:g}] is no [lon, lat] "
                          "with lon in [-180, 180] and lat in [-90, 90] degrees")  # fmt: skip
    if not np.array_equal(lonlat[0], lonlat[-1]):
        raise CtrsimError(f"{where}: a ring must end at its first position (RFC 7946)")
    return lat, lon


def _polygon(grid: _Grid, rings: Any, where: str) -> Any:
    """A GeoJSON Polygon's rings as a shapely Polygon in ENU (m), checked for validity."""
    shapely = require("shapely", "geo", PURPOSE)
    if not isinstance(rings, list) or not rings:
        raise CtrsimError(f"{where}: a Polygon's coordinates must be an array of rings")
    enu = [grid.enu(*_positions(r, f"{where} ring {k}")) for k, r in enumerate(rings)]
    shape = shapely.Polygon(enu[0], enu[1:])
    if not shapely.is_valid(shape):
        raise CtrsimError(f"{where}: not a valid polygon ({shapely.is_valid_reason(shape)})")
    return shape


def _features(data: Any, where: str, kind: str) -> list[tuple[str, Any, str]]:
    """(where, geometry, kind) of each feature of a GeoJSON object that is an obstacle:
    a Feature's properties.kind, if an obstacle kind, overrides the table's kind; the
    other features ctrsim export writes (SKIPPED_KINDS) are left out."""
    if not isinstance(data, dict):
        raise CtrsimError(f"{where}: not a GeoJSON object")
    if data.get("type") == "FeatureCollection":
        items = data.get("features")
        if not isinstance(items, list):
            raise CtrsimError(f"{where}: a FeatureCollection needs an array 'features'")
        return [g for k, f in enumerate(items) for g in _features(f, f"{where} feature {k}", kind)]
    if data.get("type") == "Feature":
        props = data.get("properties") or {}
        own = props.get("kind") if isinstance(props, dict) else None
        if own in SKIPPED_KINDS:
            return []
        return _features(data.get("geometry"), where, own if own in OBSTACLE_KINDS else kind)
    if data.get("type") in ("Polygon", "MultiPolygon"):
        return [(where, data, kind)]
    kind = data.get("type")
    what = f"a {kind}" if kind in GEOJSON_TYPES else "not a GeoJSON object"  # quote no content
    raise CtrsimError(f"{where}: {what}, but obstacles must be Polygons or MultiPolygons")


def _geojson_file(name: str, base: Path, outside: bool, where: str) -> Path:
    """The regular file (resolved, links followed) of an obstacle's geojson = name, taken
    from base when relative; with outside False it must lie inside base (no absolute
    path, no way out through .. or a link). Raise CtrsimError naming the bound."""
    given = Path(name)
    try:
        real = (given if given.is_absolute() else base / given).resolve(strict=True)
        root = base.resolve()
    except (OSError, RuntimeError):
        raise CtrsimError(f"{where} = {name!r}: no such file (from {base})") from None
    if not outside and (given.is_absolute() or not real.is_relative_to(root)):
        raise CtrsimError(f"{where} = {name!r} lies outside the scenario's folder {root}: "
                          "give a relative path inside it, or allow files outside "
                          f"({OUTSIDE_HINT})")  # fmt: skip
    try:
        info = os.stat(real)
    except OSError:
        raise CtrsimError(f"{where} = {name!r}: cannot read {real}") from None
    if not stat.S_ISREG(info.st_mode):
        raise CtrsimError(f"{where} = {name!r} is not a regular file")
    if info.st_size > MAX_GEOJSON_BYTES:
        raise CtrsimError(f"{where} = {name!r} has {info.st_size} bytes, above the "
                          f"{MAX_GEOJSON_BYTES} a GeoJSON file of obstacles may have")  # fmt: skip
    return real


def _read_json(path: Path, where: str) -> Any:
    """The JSON of the regular file path, read to at most MAX_GEOJSON_BYTES; its content
    is quoted in no message."""
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_GEOJSON_BYTES + 1)
    except OSError as exc:
        raise CtrsimError(f"{where}: cannot read {path} ({exc.strerror})") from None
    if len(raw) > MAX_GEOJSON_BYTES:
        raise CtrsimError(f"{where}: the file grew above {MAX_GEOJSON_BYTES} bytes")
    try:
        return json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise CtrsimError(f"{where}: not UTF-8 text (byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise CtrsimError(f"{where}: not JSON ({exc.msg} at line {exc.lineno}, column "
                          f"{exc.colno})") from None  # fmt: skip
    except RecursionError:
        raise CtrsimError(f"{where}: JSON nested too deep") from None


def _shapes(grid: _Grid, raw: dict[str, Any], where: str, base: Path,
            outside: bool) -> list[tuple[Any, str]]:  # fmt: skip
    """The ENU shapes one geographic [[obstacles]] table gives, each with its kind (its
    file as _geojson_file allows it)."""
    kind = raw.get("kind", "obstacle")
    shapely = require("shapely", "geo", PURPOSE)
    if "corner_geo" in raw:
        corner, size = raw["corner_geo"], raw.get("size")
        ok = isinstance(corner, list) and len(corner) == 2 and isinstance(size, list)
        if not ok or len(size) != 2 or not all(is_finite_number(v) for v in corner + size):
            raise CtrsimError(f"{where}: corner_geo = [lat, lon] (degrees) needs size = "
                              "[east, north] (m), finite numbers")  # fmt: skip
        if not (-90 <= corner[0] <= 90 and -180 <= corner[1] <= 180) or min(size) <= 0:
            raise CtrsimError(f"{where}: corner_geo = {corner} must be [lat, lon] in "
                              f"[-90, 90] x [-180, 180] and size = {size} > 0")  # fmt: skip
        (x, y) = grid.enu(np.array([float(corner[0])]), np.array([float(corner[1])]))[0]
        return [(shapely.box(x, y, x + size[0], y + size[1]), kind)]
    if not isinstance(raw["geojson"], str):
        raise CtrsimError(f"{where}.geojson = {raw['geojson']!r} must be a file path")
    path = _geojson_file(raw["geojson"], base, outside, f"{where}.geojson")
    data = _read_json(path, f"{where}.geojson = {raw['geojson']!r}")
    shapes = []
    for at, geometry, own in _features(data, f"{where} ({path.name})", kind):
        polygons = (geometry.get("coordinates") if geometry["type"] == "MultiPolygon"
                    else [geometry.get("coordinates")])  # fmt: skip
        if not isinstance(polygons, list):
            raise CtrsimError(f"{at}: a MultiPolygon's coordinates must be an array")
        shapes += [(_polygon(grid, rings, f"{at} polygon {k}"), own)
                   for k, rings in enumerate(polygons)]  # fmt: skip
    return shapes


def expand(raw_obstacles: list[Any], world: World | None, base: Path, problems: list[str],
           outside: bool = False) -> list[tuple[str, Any]]:  # fmt: skip
    """(name, raw table) of every obstacle: plain tables as given, geographic ones as the
    rectangles resolve gives, in place and named obstacles[k] rectangle m. world is None
    when it is unusable (its problems are reported elsewhere): geographic tables are then
    left out. Problems of geographic tables go to problems. A GeoJSON file must lie in
    base unless outside."""
    out: list[tuple[str, Any]] = []
    for k, raw in enumerate(raw_obstacles):
        where = f"obstacles[{k}]"
        if not is_geographic(raw):
            out.append((where, raw))
        elif world is not None:
            try:
                tables = resolve(raw, world, where, base, outside)
            except CtrsimError as exc:
                said = str(exc)
                problems.append(said if said.startswith(where) else f"{where}: {said}")
                continue
            if not tables:
                warnings.warn(f"{where}: the geographic obstacle covers no grid cell (a "
                              f"polygon must reach {GEO_SNAP} m into a cell to claim it)",
                              ScenarioWarning, stacklevel=4)  # fmt: skip
            out += [(f"{where} rectangle {m}", t) for m, t in enumerate(tables)]
    return out


def resolve(raw: dict[str, Any], world: World, where: str, base: Path,
            outside: bool = False) -> list[dict[str, Any]]:  # fmt: skip
    """The plain [[obstacles]] tables (corner, size, kind; on the grid) that cover the
    geographic table raw conservatively, a GeoJSON path taken from base when relative
    (inside base unless outside); raise CtrsimError naming the problem. world must be
    valid (usable_world)."""
    extra = set(raw) - {*GEO_KEYS, "size", "kind"}
    both = ("corner_geo" in raw) == ("geojson" in raw)
    if extra or both or ("geojson" in raw and "size" in raw):
        got = ", ".join(sorted(raw))
        raise CtrsimError(f"{where}: give either corner_geo = [lat, lon] with size, or geojson "
                          f"= FILE, each with an optional kind (got {got})")  # fmt: skip
    kind = raw.get("kind", "obstacle")
    if kind not in OBSTACLE_KINDS:
        raise CtrsimError(f"{where}.kind = {kind!r} must be one of {', '.join(OBSTACLE_KINDS)}")
    if world.geo_origin is None:
        raise CtrsimError(f"{where}: geographic coordinates need world.geo_origin = "
                          "[lat, lon, alt] to place the area on the Earth")  # fmt: skip
    grid = _Grid(world)
    masks = {k: np.zeros((grid.nx, grid.ny), bool) for k in OBSTACLE_KINDS}
    for shape, own in _shapes(grid, raw, where, base, outside):
        off = grid.outside(shape)
        if off is not None:
            raise CtrsimError(f"{where}: {off}")
        masks[own] |= grid.cells(shape)
    return [{"corner": [grid.x0 + i * grid.res, grid.y0 + j * grid.res],
             "size": [ni * grid.res, nj * grid.res], "kind": own}
            for own, mask in masks.items() for i, j, ni, nj in rectangles(mask)]  # fmt: skip
