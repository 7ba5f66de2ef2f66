"""A run exported as GeoJSON (RFC 7946) for any GIS tool, in WGS84 through the frames of
ctrsim.geo.frames (SPEC R23; the `geo` extra)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..extras import require
from ..results.atomic import write_text
from ..results.result import Result
from ..scenario import Scenario
from ..viz.style import MAX_PATH_POINTS, drawn_rows
from .frames import geodetic, origin_of

__all__ = [
    "CIRCLE_VERTICES",
    "Region",
    "degrees",
    "regions",
    "run_geojson",
    "write_geojson",
]

CIRCLE_VERTICES = 72  # the formation circle as a polygon of this many vertices
COORDINATE_DECIMALS = 8  # degrees: about 1 mm


def degrees(v: float) -> float:
    """A coordinate (degrees) rounded as the exported files carry it (about 1 mm)."""
    return round(float(v), COORDINATE_DECIMALS)


@dataclass(frozen=True)
class Region:
    """A connected part of the union of one kind's obstacle rectangles (m, ENU): its
    exterior ring (m, 2) counter-clockwise and its holes (k, 2) each, open (no repeated
    first vertex, no collinear vertex), and the indices of the rectangles it covers."""

    kind: str
    exterior: np.ndarray
    holes: tuple[np.ndarray, ...]
    indices: tuple[int, ...]


def regions(s: Scenario) -> list[Region]:
    """s's obstacles and no-fly zones as the exporters write them: the union of each
    kind's rectangles split into connected polygons, so a zone given as a polygon (and
    rasterised into many rectangles) is one polygon again (shapely, the geo extra)."""
    shapely = require("shapely", "geo", "exporting obstacles")
    out = []
    for kind in dict.fromkeys(o.kind for o in s.obstacles):
        mine = [(k, o) for k, o in enumerate(s.obstacles) if o.kind == kind]
        boxes = [shapely.box(o.corner[0], o.corner[1], o.corner[0] + o.size[0],
                             o.corner[1] + o.size[1]) for _, o in mine]  # fmt: skip
        union = shapely.simplify(shapely.union_all(boxes), 0.0)  # drops collinear vertices
        for part in shapely.get_parts(union):
            part = shapely.orient_polygons(part)  # exterior CCW, holes CW
            covered = tuple(k for (k, _), b in zip(mine, boxes, strict=True)
                            if shapely.contains(part, shapely.point_on_surface(b)))  # fmt: skip
            out.append(Region(kind, np.asarray(part.exterior.coords)[:-1],
                              tuple(np.asarray(r.coords)[:-1] for r in part.interiors),
                              covered))  # fmt: skip
    return sorted(out, key=lambda r: r.indices)


def _ring(s: Scenario, xy: np.ndarray, origin) -> list[list[float]]:
    """A ring of ENU points (m, shape (m, 2), open, oriented as RFC 7946 asks: regions
    and the circle are built so) as closed [lon, lat]."""
    lat, lon, _ = geodetic(s, xy[:, 0], xy[:, 1], 0.0, origin)
    ring = [[degrees(a), degrees(b)] for a, b in zip(lon, lat, strict=True)]
    return [*ring, ring[0]]


def _feature(geometry: dict[str, Any], **properties: Any) -> dict[str, Any]:
    return {"type": "Feature", "geometry": geometry, "properties": properties}


def run_geojson(result: Result, origin: tuple[float, float, float] | None = None) -> dict:
    """A run as a GeoJSON FeatureCollection (RFC 7946) in WGS84 ``[lon, lat(, alt)]``.

    Needs the ``geo`` extra (pymap3d). Coordinates carry 8 decimals (about 1 mm).

    Parameters
    ----------
    result : ctrsim.Result
    origin : (float, float, float), optional
        (lat, lon, alt) of the frame's origin; default ``world.geo_origin`` (if neither
        is given, a CtrsimError).

    Returns
    -------
    dict
        The features: obstacles and no-fly zones (Polygons, one per connected region,
        with ``kind`` and ``indices``), the target (Point), the formation circle
        ``C(p_g, L_g)`` (a Polygon of ``CIRCLE_VERTICES`` vertices), and each agent's
        flown path (a LineString of at most ``MAX_PATH_POINTS + 1`` vertices, with
        ``agent``, ``rank`` and ``times``, s per vertex).

    Examples
    --------
    >>> import ctrsim
    >>> from ctrsim.geo.geojson import run_geojson
    >>> from ctrsim.scenario import with_overrides
    >>> s = with_overrides(ctrsim.load_scenario("paper-fig1"),
    ...                    {"world.geo_origin": [47.397, 8.546, 488.0], "sim.t_max": 20.0})
    >>> collection = run_geojson(ctrsim.simulate(s))
    >>> collection["type"], sorted({f["properties"]["kind"] for f in collection["features"]})
    ('FeatureCollection', ['formation circle', 'no-fly', 'obstacle', 'path', 'target'])
    """
    s = result.scenario
    features = []
    for r in regions(s):
        rings = [_ring(s, r.exterior, origin)] + [_ring(s, h, origin) for h in r.holes]
        features.append(_feature({"type": "Polygon", "coordinates": rings}, kind=r.kind,
                                 indices=list(r.indices)))  # fmt: skip
    g = np.asarray(s.target.position, float)
    lat, lon, _ = geodetic(s, g[:1], g[1:2], 0.0, origin)
    point = [degrees(lon[0]), degrees(lat[0])]
    features.append(_feature({"type": "Point", "coordinates": point}, kind="target"))
    angles = np.linspace(0.0, 2.0 * math.pi, CIRCLE_VERTICES, endpoint=False)
    circle = g + s.formation.radius * np.column_stack([np.cos(angles), np.sin(angles)])
    features.append(_feature({"type": "Polygon", "coordinates": [_ring(s, circle, origin)]},
                             kind="formation circle", radius_m=s.formation.radius))  # fmt: skip
    take = drawn_rows(len(result.t), MAX_PATH_POINTS)
    for i in range(s.n_agents):
        p = result.positions[take, i]
        up = p[:, 2] if p.shape[1] == 3 else 0.0
        lat, lon, alt = geodetic(s, p[:, 0], p[:, 1], up, origin)
        columns = [lon, lat] + ([alt] if p.shape[1] == 3 else [])
        line = np.round(np.column_stack(columns), COORDINATE_DECIMALS).tolist()
        features.append(_feature({"type": "LineString", "coordinates": line}, kind="path",
                                 agent=i, rank=int(result.rank[i]),
                                 times=np.round(result.t[take], 6).tolist()))  # fmt: skip
    lat0, lon0, h0 = origin_of(s, origin)
    return {"type": "FeatureCollection", "name": s.name, "features": features,
            "properties": {"geo_origin": [lat0, lon0, h0], "frame": "ENU (SPEC R23)"}}  # fmt: skip


def write_geojson(result: Result, out: str | Path,
                  origin: tuple[float, float, float] | None = None) -> Path:  # fmt: skip
    """Write :func:`run_geojson` of a run to a file.

    Parameters
    ----------
    result : ctrsim.Result
    out : str or path-like
        The ``.geojson`` file to write.
    origin : (float, float, float), optional
        As for :func:`run_geojson`.

    Returns
    -------
    pathlib.Path
        ``out``.
    """
    path = Path(out)
    write_text(path, json.dumps(run_geojson(result, origin), allow_nan=False) + "\n")
    return path
