"""Obstacles given on the Earth (SPEC R23): corner_geo rectangles and GeoJSON polygon
files, rasterised conservatively to the grid when the scenario is read."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from matplotlib.path import Path as MplPath

import ctrsim
from ctrsim.cli.main import main
from ctrsim.scenario import dump_toml, with_overrides
from ctrsim.scenario.geo_obstacles import rectangles
from ctrsim.scenario.world import obstacle_grid

ORIGIN = [47.397, 8.546, 488.0]
EXAMPLE = Path(__file__).parent.parent / "docs" / "on-the-map" / "on-the-map.toml"


@given(arrays(bool, st.tuples(st.integers(1, 12), st.integers(1, 12))))
@settings(max_examples=200, deadline=None)
def test_rectangles_cover_exactly_the_cells(mask) -> None:
    """The rectangles tile the True cells: each True cell once, no False cell."""
    count = np.zeros(mask.shape, int)
    for i, j, ni, nj in rectangles(mask):
        assert ni > 0 and nj > 0
        count[i : i + ni, j : j + nj] += 1
    assert np.array_equal(count, mask.astype(int))


def test_without_the_extra_a_geographic_obstacle_says_how_to_install_it(tmp_path) -> None:
    data = _data(ORIGIN, [{"corner_geo": [47.3975, 8.547], "size": [10.0, 10.0]}])
    path = tmp_path / "s.toml"
    path.write_text(dump_toml(data))
    code = ("import sys; sys.modules['shapely'] = None\n"
            f"import ctrsim; ctrsim.load_scenario({str(path)!r})")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    hint = 'an obstacle in geographic coordinates needs the geo extra: pip install "ctrsim[geo]"'
    assert f"obstacles[0]: {hint}" in out.stderr
    assert "ScenarioError: 1 problem(s)" in out.stderr  # the loader's error, not another


pymap3d = pytest.importorskip("pymap3d", reason='the geo extra: pip install "ctrsim[geo]"')
pytest.importorskip("shapely", reason='the geo extra: pip install "ctrsim[geo]"')


def _data(origin, obstacles) -> dict:
    """paper-fig1 as TOML data, with world.geo_origin and the given obstacle tables."""
    data = ctrsim.load_scenario("paper-fig1").to_dict()
    data["world"]["geo_origin"] = origin
    data["obstacles"] = obstacles
    return data


def _latlon(x: float, y: float) -> list[float]:
    """An ENU point (m, at the origin's height) as [lat, lon], unrounded."""
    lat, lon, _ = pymap3d.enu2geodetic(x, y, 0.0, *ORIGIN)
    return [float(lat), float(lon)]


def _lonlat_ring(xy) -> list[list[float]]:
    ring = [_latlon(x, y)[::-1] for x, y in xy]
    return [*ring, ring[0]]


def _load(tmp_path: Path, obstacles, features=None) -> ctrsim.Scenario:
    if features is not None:
        (tmp_path / "zones.geojson").write_text(
            json.dumps({"type": "FeatureCollection", "features": features}))  # fmt: skip
    path = tmp_path / "s.toml"
    path.write_text(dump_toml(_data(ORIGIN, obstacles)))
    return ctrsim.load_scenario(path)


def test_corner_geo_on_the_grid_is_that_rectangle(tmp_path) -> None:
    """A corner_geo that is an ENU grid corner gives exactly the plain rectangle."""
    s = _load(
        tmp_path, [{"corner_geo": _latlon(40.0, 60.0), "size": [30.0, 20.0], "kind": "no-fly"}]
    )
    assert [(o.corner, o.size, o.kind) for o in s.obstacles] == [
        ((40.0, 60.0), (30.0, 20.0), "no-fly")
    ]


def test_corner_geo_off_the_grid_grows_to_every_cell_it_touches(tmp_path) -> None:
    """Off the grid by 0.4 m, the rectangle claims the partly covered cells too."""
    s = _load(tmp_path, [{"corner_geo": _latlon(40.4, 60.4), "size": [30.0, 20.0]}])
    assert [(o.corner, o.size) for o in s.obstacles] == [((40.0, 60.0), (31.0, 21.0))]


def _met(ring_xy: np.ndarray, cells: np.ndarray, res: float, samples: int) -> np.ndarray:
    """The oracle: for cells (k, 2) indices, whether a sample point of the cell's
    interior (samples x samples of them) lies inside the polygon."""
    u = (np.arange(samples) + 0.5) / samples
    a, b = np.meshgrid(u, u, indexing="ij")
    x = (cells[:, 0, None] + a.ravel()) * res
    y = (cells[:, 1, None] + b.ravel()) * res
    inside = MplPath(ring_xy).contains_points(np.column_stack([x.ravel(), y.ravel()]))
    return inside.reshape(len(cells), -1).any(axis=1)


def test_polygon_claims_every_cell_it_touches_and_no_other(tmp_path) -> None:
    """A skewed pentagon: every cell with part of the polygon in it is an obstacle
    cell (conservative), and every obstacle cell has part of the polygon in it."""
    ring = np.array([[50.3, 40.7], [120.2, 55.1], [131.7, 102.9], [88.4, 140.6], [47.9, 96.2]])
    feature = {"type": "Feature", "properties": {},
               "geometry": {"type": "Polygon", "coordinates": [_lonlat_ring(ring)]}}  # fmt: skip
    with pytest.warns(ctrsim.ScenarioWarning, match=r"obstacles\[\d+\], .* and \d+ more inflated"):
        s = _load(tmp_path, [{"geojson": "zones.geojson"}], [feature])  # reaches B(p_g, D)
    grid = obstacle_grid(s).astype(bool)
    cells = np.argwhere(np.ones(grid.shape, bool))
    oracle = np.zeros(grid.shape, bool)
    oracle[tuple(cells.T)] = _met(ring, cells, s.world.resolution, 8)
    assert np.all(grid[oracle]), "a touched cell was missed"
    extra = np.argwhere(grid & ~oracle)  # cells the coarse sampling missed: slivers
    assert np.all(_met(ring, extra, s.world.resolution, 400)), "a cell the polygon misses"
    assert grid.sum() > 3000


def test_holes_multipolygons_and_feature_kinds(tmp_path) -> None:
    """A hole stays free; a MultiPolygon gives each part; a feature's kind wins."""
    outer = _lonlat_ring([(20, 20), (80, 20), (80, 80), (20, 80)])
    hole = _lonlat_ring([(40, 40), (40, 60), (60, 60), (60, 40)])
    parts = [[_lonlat_ring([(100, 20), (110, 20), (110, 30), (100, 30)])],
             [_lonlat_ring([(100, 60), (110, 60), (110, 70), (100, 70)])]]  # fmt: skip
    features = [
        {"type": "Feature", "properties": {"kind": "no-fly"},
         "geometry": {"type": "Polygon", "coordinates": [outer, hole]}},
        {"type": "Feature", "properties": None,
         "geometry": {"type": "MultiPolygon", "coordinates": parts}},
    ]  # fmt: skip
    s = _load(tmp_path, [{"geojson": "zones.geojson", "kind": "obstacle"}], features)
    grid = obstacle_grid(s)
    assert grid[20:80, 20:80].sum() == 60 * 60 - 20 * 20 and grid[45, 50] == 0
    assert (
        grid[100:110, 20:30].all() and grid[100:110, 60:70].all() and grid[100:110, 35].sum() == 0
    )
    kinds = {o.kind for o in s.obstacles if o.corner[0] < 90}
    assert kinds == {"no-fly"} and {o.kind for o in s.obstacles if o.corner[0] >= 100} == {
        "obstacle"
    }


@pytest.mark.parametrize("name", ["paper-fig1", "on-the-map"])
def test_an_exported_run_reads_back_as_its_obstacles(tmp_path, name) -> None:
    """ctrsim export --geojson, then the file as a scenario's obstacles: the same grid,
    kind by kind (the target, circle and paths are left out; the 8-decimal rounding
    claims no cell). on-the-map's no-fly zone, many rectangles, is one polygon."""
    scenario = str(EXAMPLE) if name == "on-the-map" else name
    run, zones = tmp_path / "run", tmp_path / "zones.geojson"
    assert main(["run", scenario, "--out", str(run), "--set", "sim.t_max=5",
                 "--set", f"world.geo_origin={ORIGIN}"]) == 0  # fmt: skip
    assert main(["export", str(run), "--geojson", str(zones)]) == 0
    first = ctrsim.Result.load(run).scenario
    polygons = [f for f in json.loads(zones.read_text())["features"]
                if f["properties"]["kind"] in ("obstacle", "no-fly")]  # fmt: skip
    assert len(polygons) == 4  # three obstacles and one no-fly zone, each one polygon
    back = _load(tmp_path, [{"geojson": zones.name}])
    for kind in ("obstacle", "no-fly"):
        assert np.array_equal(obstacle_grid(back, (kind,)), obstacle_grid(first, (kind,)))


def test_a_run_folder_keeps_the_rectangles(tmp_path) -> None:
    """The run folder's scenario.toml holds the rasterised rectangles, so it loads
    without the GeoJSON file (or the geo extra) and gives the same obstacles."""
    features = [
        {
            "type": "Feature",
            "properties": {},
            "geometry": {
                "type": "Polygon",
                "coordinates": [_lonlat_ring([(60.5, 70.2), (90.1, 75.0), (70.3, 99.9)])],
            },
        }
    ]
    s = _load(tmp_path, [{"geojson": "zones.geojson"}], features)
    (tmp_path / "zones.geojson").unlink()
    ctrsim.simulate(with_overrides(s, {"sim.t_max": 2.0})).save(tmp_path / "run")
    saved = ctrsim.load_scenario(tmp_path / "run" / "scenario.toml")
    assert saved.obstacles == s.obstacles and len(s.obstacles) > 1


def _one(kind: str, coordinates) -> list[dict]:
    """A GeoJSON feature list of one geometry."""
    return [{"type": "Feature", "properties": {},
             "geometry": {"type": kind, "coordinates": coordinates}}]  # fmt: skip


FILE = {"geojson": "zones.geojson"}
BOWTIE = [_lonlat_ring([(10, 10), (50, 50), (50, 10), (10, 50)])]


@pytest.mark.parametrize(
    ("obstacle", "features", "message"),
    [
        ({"corner_geo": _latlon(190.0, 60.0), "size": [30.0, 20.0]}, None,
         r"obstacles\[0\]: reaches 20 m beyond the area's east edge "
         r"\(the area is \[0, 200\] x \[0, 200\]"),
        ({"corner_geo": [47.4, 8.5]}, None,
         r"obstacles\[0\]: corner_geo = \[lat, lon\] \(degrees\) needs size"),
        ({"corner_geo": [95.0, 8.5], "size": [1.0, 1.0]}, None,
         r"must be \[lat, lon\] in \[-90, 90\]"),
        ({**FILE, "size": [1.0, 1.0]}, None, "give either corner_geo"),
        ({**FILE, "kind": "wall"}, [], r"obstacles\[0\].kind = 'wall' must be one of"),
        ({"geojson": "missing.geojson"}, None,
         r"obstacles\[0\].geojson = 'missing.geojson': no such file"),
        (FILE, _one("Point", [8.5, 47.4]), r"feature 0: a Point, but obstacles must be Polygons"),
        (FILE, _one("Polygon", BOWTIE), r"feature 0 polygon 0: not a valid polygon \(Self-inter"),
        (FILE, _one("Polygon", [[[8.5, 47.4], [8.6, 47.4], [8.6, 47.5]]]),
         r"ring 0: a ring must be an array of at least 4 positions"),
        (FILE, _one("Polygon", [[[8.5, 47.4], [8.6, 47.4], [8.6, 97.5], [8.5, 47.4]]]),
         r"position 2 = \[8.6, 97.5\] is no \[lon, lat\]"),
        (FILE, _one("Polygon", [[[8.5, 47.4], [8.6, 47.4], [8.6, 47.5], [8.5, 47.5]]]),
         r"a ring must end at its first position"),
        (FILE, _one("Polygon", [[["8.5", 47.4], [8.6, 47.4], [8.6, 47.5], ["8.5", 47.4]]]),
         r"every position must be \[lon, lat\] or \[lon, lat, alt\], finite numbers"),
        ({"corner_geo": [47.4, 8.5], "size": [float("nan"), 10.0]}, None, "finite numbers"),
        ({"corner_geo": [47.4, 8.5], "size": [True, True]}, None, "finite numbers"),
    ],
)  # fmt: skip
def test_bad_geographic_obstacles_are_named(tmp_path, obstacle, features, message) -> None:
    with pytest.raises(ctrsim.ScenarioError, match=message):
        _load(tmp_path, [obstacle], features)


def test_geographic_obstacles_need_the_origin(tmp_path) -> None:
    data = _data(None, [{"corner_geo": [47.4, 8.5], "size": [1.0, 1.0]}])
    del data["world"]["geo_origin"]
    with pytest.raises(
        ctrsim.ScenarioError, match=r"obstacles\[0\]: geographic coordinates need world.geo_origin"
    ):
        ctrsim.scenario.scenario_from_dict(data)


@pytest.mark.parametrize(("key", "value"), [("resolution", 0.0), ("resolution", 1e-300),
                                            ("size", [float("inf"), 200.0])])  # fmt: skip
def test_an_unusable_world_reports_its_own_problem_only(key, value) -> None:
    """Geographic obstacles on a world that spans no grid: the world's problem is named,
    and the obstacles are left unrasterised, with no problem (or traceback) of theirs."""
    data = _data(ORIGIN, [{"corner_geo": [47.3975, 8.5465], "size": [10.0, 10.0]}])
    data["world"][key] = value
    with pytest.raises(ctrsim.ScenarioError) as err:
        ctrsim.scenario.scenario_from_dict(data)
    problems = err.value.problems
    assert any(p.startswith("world") for p in problems), problems
    assert not any("obstacles" in p for p in problems), problems


def test_a_polygon_too_thin_to_claim_a_cell_is_said(tmp_path) -> None:
    """A sliver along a grid line reaches less than GEO_SNAP into any cell: a warning."""
    sliver = _lonlat_ring([(40.0, 40.0), (60.0, 40.0), (60.0, 40.004), (40.0, 40.004)])
    with pytest.warns(
        ctrsim.ScenarioWarning, match=r"obstacles\[0\]: the geographic obstacle covers no"
    ):
        s = _load(tmp_path, [FILE], _one("Polygon", [sliver]))
    assert s.obstacles == ()


def test_deeply_nested_geojson_is_refused(tmp_path) -> None:
    (tmp_path / "deep.geojson").write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(
        ctrsim.ScenarioError, match=r"obstacles\[0\].geojson = 'deep.geojson': JSON nested too deep"
    ):
        _load(tmp_path, [{"geojson": "deep.geojson"}])


def test_the_example_on_the_map_reads_as_the_readme_says() -> None:
    """docs/on-the-map: corner_geo gives paper-fig1's rectangles exactly, the GeoJSON
    file a no-fly zone of many rectangles whose drawn outline is the union's boundary."""
    import shapely

    from ctrsim.viz.style import no_fly_outline

    s = ctrsim.load_scenario(EXAMPLE)
    fig1 = ctrsim.load_scenario("paper-fig1")
    assert s.obstacles[:2] == fig1.obstacles[:2] and s.obstacles[-1] == fig1.obstacles[-1]
    no_fly = [o for o in s.obstacles if o.kind == "no-fly"]
    assert len(no_fly) > 5 and len(s.obstacles) == 3 + len(no_fly)
    outline = no_fly_outline(s)
    drawn = float(np.sum(np.linalg.norm(outline[:, 1] - outline[:, 0], axis=1)))
    union = shapely.union_all([shapely.box(o.corner[0], o.corner[1], o.corner[0] + o.size[0],
                                           o.corner[1] + o.size[1]) for o in no_fly])  # fmt: skip
    assert drawn == pytest.approx(union.boundary.length)
    one = no_fly_outline(fig1)  # paper-fig1's no-fly zone: one 50 x 15 m rectangle
    assert float(np.sum(np.linalg.norm(one[:, 1] - one[:, 0], axis=1))) == 2 * (50 + 15)


def test_a_rasterised_zone_is_one_geofence(tmp_path) -> None:
    """ctrsim export --qgc of on-the-map: four exclusion polygons, the no-fly zone one of
    them, its vertices on the grid's corners round the zone's cells (within 1 cm)."""
    run, plans = tmp_path / "run", tmp_path / "plans"
    assert main(["run", str(EXAMPLE), "--out", str(run), "--set", "sim.t_max=5"]) == 0
    assert main(["export", str(run), "--qgc", str(plans)]) == 0
    s = ctrsim.Result.load(run).scenario
    fences = json.loads((plans / "agent-0.plan").read_text())["geoFence"]["polygons"]
    assert len(fences) == 4 and sorted(len(f["polygon"]) for f in fences)[:3] == [4, 4, 4]
    zone = max(fences, key=lambda f: len(f["polygon"]))["polygon"]
    lat, lon = np.array(zone).T
    e, n, _ = pymap3d.geodetic2enu(lat, lon, s.world.geo_origin[2], *s.world.geo_origin)
    assert np.allclose(e, np.round(e), atol=0.01) and np.allclose(n, np.round(n), atol=0.01)
    cells = [o for o in s.obstacles if o.kind == "no-fly"]
    assert min(e) == pytest.approx(min(o.corner[0] for o in cells), abs=0.01)
