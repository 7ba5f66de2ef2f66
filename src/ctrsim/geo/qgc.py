"""A run as QGroundControl plans (SPEC R23): one .plan file per agent, its flown path as
waypoints, an unlimited loiter on the formation circle, and the obstacles and no-fly
zones as geofence exclusion polygons (QGroundControl's JSON plan format, version 1).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ..results.atomic import write_text
from ..results.result import Result
from .frames import check_heights, geodetic
from .geojson import degrees, regions

__all__ = ["agent_plan", "fences", "simplified", "write_plans"]

NAV_WAYPOINT, NAV_LOITER_UNLIM = 16, 17  # MAV_CMD
FRAME_GLOBAL_RELATIVE_ALT = 3  # MAV_FRAME: altitudes relative to the home position
FIRMWARE_PX4, VEHICLE_FIXED_WING, VEHICLE_QUADROTOR = 12, 1, 2  # MAV_AUTOPILOT, MAV_TYPE


def simplified(path: np.ndarray, tolerance: float) -> np.ndarray:
    """The indices of the points of path (m, 2 or 3; m) that Ramer-Douglas-Peucker keeps:
    every point of path lies within tolerance (m) of the polyline through them; the
    first and the last are always kept."""
    if tolerance <= 0:
        raise ValueError(f"tolerance = {tolerance:g} m must be > 0")
    keep = np.zeros(len(path), bool)
    keep[[0, -1]] = True
    stack = [(0, len(path) - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        seg, pts = path[b] - path[a], path[a + 1 : b] - path[a]
        length = np.linalg.norm(seg)
        if length > 0:
            along = np.clip(pts @ seg / length**2, 0.0, 1.0)[:, None]
            d = np.linalg.norm(pts - along * seg, axis=1)
        else:
            d = np.linalg.norm(pts, axis=1)
        k = int(np.argmax(d))
        if d[k] > tolerance:
            keep[a + 1 + k] = True
            stack += [(a, a + 1 + k), (a + 1 + k, b)]
    return np.flatnonzero(keep)


def _item(n: int, command: int, params: list[Any]) -> dict[str, Any]:
    return {"type": "SimpleItem", "autoContinue": True, "command": command, "doJumpId": n,
            "frame": FRAME_GLOBAL_RELATIVE_ALT, "params": params}  # fmt: skip


def fences(result: Result, origin: tuple[float, float, float] | None = None) -> list[dict]:
    """The obstacles and no-fly zones as QGroundControl geofence polygons, inclusion
    false, one per region (geo.regions); a fence has no holes: an exterior excludes what
    it rings."""
    s, out = result.scenario, []
    for region in regions(s):
        c = region.exterior
        clat, clon, _ = geodetic(s, c[:, 0], c[:, 1], 0.0, origin)
        polygon = [[degrees(a), degrees(b)] for a, b in zip(clat, clon, strict=True)]
        out.append({"inclusion": False, "version": 1, "polygon": polygon})
    return out


def agent_plan(result: Result, agent: int, tolerance: float = 0.5, altitude: float = 30.0,
               origin: tuple[float, float, float] | None = None,
               fence: list[dict] | None = None) -> dict[str, Any]:  # fmt: skip
    """Agent's QGroundControl plan: plannedHomePosition at its start, its path in phase 1
    as MAV_CMD_NAV_WAYPOINT items (simplified within tolerance, m), then
    MAV_CMD_NAV_LOITER_UNLIM at the target with radius -L_g (negative: counter-clockwise,
    as the scheme circles); altitudes (m above home) are the run's z in 3D, else
    altitude; the obstacles and no-fly zones are geofence polygons with inclusion false
    (fence: fences(result, origin), computed when not given)."""
    s = result.scenario
    n = s.n_agents
    if not 0 <= agent < n:
        raise ValueError(f"agent = {agent} must be an agent of the run: 0 .. {n - 1}")
    phase1 = np.flatnonzero(result.phase[:, agent] == 1)
    rows = phase1 if len(phase1) else np.array([0])
    path = result.positions[rows, agent]
    kept = rows[simplified(path, tolerance)]
    p = result.positions[kept, agent]
    up = p[:, 2] if s.dim == 3 else np.zeros(len(p))
    lat, lon, alt = geodetic(s, p[:, 0], p[:, 1], up, origin)
    home_up = float(up[0])
    heights = up - home_up if s.dim == 3 else np.full(len(p), altitude)
    r = degrees
    legs = zip(lat[1:], lon[1:], heights[1:], strict=True)
    items = [_item(k + 1, NAV_WAYPOINT, [0, 0, 0, None, r(a), r(b), round(float(h), 3)])
             for k, (a, b, h) in enumerate(legs)]  # fmt: skip
    g = s.target.position
    glat, glon, _ = geodetic(s, np.array([g[0]]), np.array([g[1]]), 0.0, origin)
    loiter_h = (s.formation.altitude - home_up) if s.dim == 3 else altitude
    check_heights(s, loiter_h)
    items.append(_item(len(items) + 1, NAV_LOITER_UNLIM,
                       [0, 0, -s.formation.radius, None, r(glat[0]), r(glon[0]),
                        round(float(loiter_h), 3)]))  # fmt: skip
    fence = fences(result, origin) if fence is None else fence
    return {
        "fileType": "Plan", "version": 1, "groundStation": "ctrsim",
        "mission": {"version": 2, "firmwareType": FIRMWARE_PX4,
                    "vehicleType": (VEHICLE_FIXED_WING if s.has("forward_only")
                                    else VEHICLE_QUADROTOR),
                    "cruiseSpeed": s.agents.speed, "hoverSpeed": s.agents.speed,
                    "globalPlanAltitudeMode": 1,
                    "plannedHomePosition": [r(lat[0]), r(lon[0]), round(float(alt[0]), 3)],
                    "items": items},
        "geoFence": {"version": 2, "circles": [], "polygons": fence},
        "rallyPoints": {"version": 2, "points": []},
    }  # fmt: skip


def write_plans(result: Result, directory: str | Path, tolerance: float = 0.5,
                altitude: float = 30.0,
                origin: tuple[float, float, float] | None = None) -> list[Path]:  # fmt: skip
    """Write agent_plan for every agent as directory/agent-<i>.plan, each file whole
    (results.atomic), once every plan is made (a run no plan can be made of writes
    nothing); return the paths."""
    out = Path(directory)
    fence = fences(result, origin)  # the same for every agent
    plans = [agent_plan(result, i, tolerance, altitude, origin, fence)
             for i in range(result.scenario.n_agents)]  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"agent-{i}.plan" for i in range(len(plans))]
    for path, plan in zip(paths, plans, strict=True):
        write_text(path, json.dumps(plan, indent=2, allow_nan=False) + "\n")
    return paths
