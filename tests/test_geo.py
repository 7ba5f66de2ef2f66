"""A run on the Earth (SPEC R23): world.geo_origin and the GeoJSON export."""

from __future__ import annotations

import dataclasses
import itertools
import json
import subprocess
import sys

import numpy as np
import pytest

import ctrsim
from ctrsim.cli.main import main
from ctrsim.scenario import with_overrides

ORIGIN = [47.397, 8.546, 488.0]


def test_geo_origin_is_checked() -> None:
    """[lat, lon, alt] with the latitude and longitude in range, each problem named."""
    base = ctrsim.load_scenario("pocket")
    assert with_overrides(base, {"world.geo_origin": ORIGIN}).world.geo_origin == tuple(ORIGIN)
    with pytest.raises(ctrsim.ScenarioError, match=r"world.geo_origin\[0\] = 91 \(the latitude\)"):
        with_overrides(base, {"world.geo_origin": [91.0, 8.0, 0.0]})
    with pytest.raises(ctrsim.ScenarioError, match=r"must be \[lat, lon, alt\]"):
        with_overrides(base, {"world.geo_origin": [47.0, 8.0]})


def test_without_the_extra_the_export_says_how_to_install_it() -> None:
    code = ("import sys; sys.modules['pymap3d'] = None\n"
            "import ctrsim; from ctrsim.geo.geojson import run_geojson\n"
            "from ctrsim.scenario import with_overrides\n"
            "s = with_overrides(ctrsim.load_scenario('pocket'), {'sim.t_max': 1.0,"
            " 'world.geo_origin': [47.0, 8.0, 0.0]})\n"
            "run_geojson(ctrsim.simulate(s))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert 'pip install "ctrsim[geo]"' in out.stderr


pymap3d = pytest.importorskip("pymap3d", reason='the geo extra: pip install "ctrsim[geo]"')


def _enu(lon: float, lat: float, alt: float = ORIGIN[2]) -> np.ndarray:
    """A GeoJSON position back in the ENU frame (2D positions: at the origin's height)."""
    return np.array(pymap3d.geodetic2enu(lat, lon, alt, *ORIGIN))


def _ccw(ring: list) -> bool:
    xy = np.asarray(ring)[:-1]
    return float(np.sum(xy[:, 0] * np.roll(xy[:, 1], -1) - np.roll(xy[:, 0], -1) * xy[:, 1])) > 0


@pytest.mark.parametrize("name", ["paper-fig1", "paper-fig3"])
def test_geojson_is_valid_and_in_lon_lat_order(tmp_path, name) -> None:
    """ctrsim export --geojson: a FeatureCollection with a polygon per obstacle (closed,
    counter-clockwise, its corners back at the obstacle's within 1 cm), the target as a
    Point, the formation circle, and a LineString per agent with a time per vertex;
    coordinates [lon, lat] (plus the altitude in 3D) convert back to ENU."""
    run = tmp_path / "run"
    assert main(["run", name, "--out", str(run), "--set", "sim.t_max=100",
                 "--set", f"world.geo_origin={ORIGIN}"]) == 0  # fmt: skip
    out = tmp_path / "run.geojson"
    assert main(["export", str(run), "--geojson", str(out)]) == 0
    data = json.loads(out.read_text())
    s = ctrsim.Result.load(run).scenario
    kinds = [f["properties"]["kind"] for f in data["features"]]
    assert data["type"] == "FeatureCollection"
    assert kinds.count("path") == s.n_agents and kinds.count("target") == 1
    assert sum(k in ("obstacle", "no-fly") for k in kinds) == len(s.obstacles)  # apart
    covered = [k for f in data["features"] for k in f["properties"].get("indices", [])]
    assert sorted(covered) == list(range(len(s.obstacles)))
    for f in data["features"]:
        g = f["geometry"]
        if g["type"] == "Polygon":
            ring = g["coordinates"][0]
            assert ring[0] == ring[-1] and len(ring) >= 4 and _ccw(ring)
        if f["properties"]["kind"] in ("obstacle", "no-fly"):
            (k,) = f["properties"]["indices"]
            o = s.obstacles[k]
            corners = {(o.corner[0] + dx, o.corner[1] + dy) for dx in (0, o.size[0])
                       for dy in (0, o.size[1])}  # fmt: skip
            back = {tuple(np.round(_enu(*v)[:2], 2)) for v in f["geometry"]["coordinates"][0]}
            assert back == {tuple(np.round(c, 2)) for c in corners}
    target = next(f for f in data["features"] if f["properties"]["kind"] == "target")
    assert np.allclose(_enu(*target["geometry"]["coordinates"])[:2], s.target.position, atol=1e-2)
    circle = next(f for f in data["features"] if f["properties"]["kind"] == "formation circle")
    radii = [
        np.hypot(*(_enu(*v)[:2] - s.target.position)) for v in circle["geometry"]["coordinates"][0]
    ]
    assert np.allclose(radii, s.formation.radius, atol=1e-2)
    result = ctrsim.Result.load(run)
    for f in (f for f in data["features"] if f["properties"]["kind"] == "path"):
        line, times = f["geometry"]["coordinates"], f["properties"]["times"]
        assert len(line) == len(times) == len(result.t) and np.all(np.diff(times) > 0)
        assert len(line[0]) == s.dim
        first = _enu(*line[0])
        assert np.allclose(first[: s.dim], result.positions[0, f["properties"]["agent"]], atol=1e-2)


def test_export_needs_an_origin(tmp_path, capsys) -> None:
    """Without world.geo_origin the export says how to give one; --origin places it; a
    malformed --origin is a usage error."""
    run = tmp_path / "run"
    assert main(["run", "pocket", "--out", str(run), "--set", "sim.t_max=5"]) == 0
    capsys.readouterr()
    assert main(["export", str(run), "--geojson", str(tmp_path / "a.geojson")]) == 1
    assert "world.geo_origin is not set" in capsys.readouterr().err
    assert main(["export", str(run), "--geojson", str(tmp_path / "a.geojson"),
                 "--origin", "47.4,8.5,400"]) == 0  # fmt: skip
    with pytest.raises(SystemExit) as info:
        main(["export", str(run), "--geojson", "x", "--origin", "47.4,8.5"])
    assert info.value.code == 2


def _distance_to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Each point's distance (m) to the polyline through line's points."""
    best = np.full(len(points), np.inf)
    for a, b in itertools.pairwise(line):
        seg = b - a
        t = np.clip((points - a) @ seg / max(seg @ seg, 1e-300), 0.0, 1.0)[:, None]
        best = np.minimum(best, np.linalg.norm(points - (a + t * seg), axis=1))
    return best


@pytest.mark.parametrize("name", ["paper-fig1", "paper-fig3"])
def test_qgc_plans_follow_the_path_and_loiter_on_the_circle(tmp_path, name) -> None:
    """ctrsim export --qgc: one .plan per agent in QGroundControl's format, home at the
    agent's start, waypoints keeping its phase-1 path within the tolerance, an unlimited
    loiter of radius -L_g (counter-clockwise) at the target, the obstacles as exclusion
    polygons."""
    run = tmp_path / "run"
    assert main(["run", name, "--out", str(run), "--set", f"world.geo_origin={ORIGIN}"]) == 0
    plans = tmp_path / "plans"
    assert main(["export", str(run), "--qgc", str(plans), "--tolerance", "0.5"]) == 0
    result = ctrsim.Result.load(run)
    s = result.scenario
    assert sorted(p.name for p in plans.iterdir()) == [f"agent-{i}.plan" for i in range(3)]
    for i in range(3):
        plan = json.loads((plans / f"agent-{i}.plan").read_text())
        assert plan["fileType"] == "Plan" and plan["version"] == 1
        mission = plan["mission"]
        home = mission["plannedHomePosition"]
        start = _enu(home[1], home[0], home[2])
        assert np.allclose(start[: s.dim], result.positions[0, i], atol=1e-2)
        items = mission["items"]
        assert all(it["type"] == "SimpleItem" and it["frame"] == 3 for it in items)
        assert [it["command"] for it in items] == [16] * (len(items) - 1) + [17]
        loiter = items[-1]["params"]
        assert loiter[2] == -s.formation.radius
        assert np.allclose(_enu(loiter[5], loiter[4])[:2], s.target.position, atol=1e-2)
        legs = [_enu(it["params"][5], it["params"][4])[:2] for it in items[:-1]]
        route = np.array([_enu(home[1], home[0])[:2], *legs])
        flown = result.positions[result.phase[:, i] == 1, i, :2]
        assert len(route) < len(flown) / 20
        assert _distance_to_polyline(flown, route).max() <= 0.5 + 1e-2
        fences = plan["geoFence"]["polygons"]
        assert len(fences) == len(s.obstacles) and not any(f["inclusion"] for f in fences)
        assert all(len(f["polygon"]) == 4 for f in fences)  # the obstacles stand apart
        assert plan["rallyPoints"]["points"] == []


def test_simplified_keeps_the_corners_only() -> None:
    """A straight run of points keeps its ends; an L keeps its corner; a tolerance <= 0
    is refused."""
    from ctrsim.geo.qgc import simplified

    line = np.column_stack([np.linspace(0, 10, 50), np.zeros(50)])
    assert simplified(line, 0.1).tolist() == [0, 49]
    ell = np.vstack([line, np.column_stack([np.full(20, 10.0), np.linspace(0.5, 10, 20)])])
    assert simplified(ell, 0.1).tolist() == [0, 49, 69]
    with pytest.raises(ValueError, match="tolerance = 0 m must be > 0"):
        simplified(line, 0.0)


def test_an_export_beyond_100_km_of_height_is_refused_and_writes_nothing(tmp_path) -> None:
    """Issue 31, item 10: an altitude of 1e300 m was exported (NaN or 1e300 in the
    files); a height beyond 100 km has no place on the Earth: a CtrsimError naming it,
    and neither file nor plan folder is left."""
    from ctrsim.geo.geojson import write_geojson
    from ctrsim.geo.qgc import write_plans

    s = with_overrides(ctrsim.load_scenario("paper-fig3"),
                       {"formation.altitude": 1e300, "sim.t_max": 2.0,
                        "world.geo_origin": [47.4, 8.5, 400.0]})  # fmt: skip
    result = ctrsim.simulate(s)
    with pytest.raises(ctrsim.CtrsimError, match=r"a height of 1e\+300 m above the frame's "
                       "origin lies beyond 100000 m"):  # fmt: skip
        write_plans(result, tmp_path / "plans")
    assert not (tmp_path / "plans").exists()
    high = dataclasses.replace(result, positions=result.positions + [0.0, 0.0, 2e5])
    with pytest.raises(ctrsim.CtrsimError, match="beyond 100000 m"):
        write_geojson(high, tmp_path / "x.geojson")
    assert not (tmp_path / "x.geojson").exists()
