"""
An export to GeoJSON
====================

``world.geo_origin = [lat, lon, alt]`` places the scenario's local ENU frame on the
Earth (SPEC R23), and :func:`ctrsim.geo.geojson.run_geojson` turns a run into a GeoJSON
FeatureCollection in WGS84 ``[lon, lat]`` order: the obstacles and no-fly zones as
polygons, the target, the formation circle and each agent's flown path (the ``geo``
extra). This draws the exported features as a GIS tool would, in longitude and
latitude. The run is shortened to 400 s (``sim.t_max``).
"""

import json
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

import ctrsim
from ctrsim.geo.geojson import write_geojson
from ctrsim.scenario import with_overrides

scenario = with_overrides(
    ctrsim.load_scenario("paper-fig1"),
    {"world.geo_origin": [47.397, 8.546, 488.0], "sim.t_max": 400.0},
)
result = ctrsim.simulate(scenario)
with tempfile.TemporaryDirectory() as tmp:
    path = write_geojson(result, Path(tmp) / "run.geojson")
    collection = json.loads(Path(path).read_text())
print(collection["type"], len(collection["features"]), "features")

fig, ax = plt.subplots(figsize=(7, 7))
for feature in collection["features"]:
    geometry, props = feature["geometry"], feature["properties"]
    if geometry["type"] == "Polygon":
        lon, lat = zip(*[c[:2] for c in geometry["coordinates"][0]], strict=True)
        if props.get("kind") == "formation circle":
            ax.plot(lon, lat, "k--", lw=1)
        else:
            red = props.get("kind") == "no-fly"
            ax.fill(lon, lat, color="red" if red else "black", alpha=0.5)
    elif geometry["type"] == "LineString":
        lon, lat = zip(*[c[:2] for c in geometry["coordinates"]], strict=True)
        ax.plot(lon, lat, lw=1, label=f"agent {props.get('agent')}")
    elif geometry["type"] == "Point":
        ax.plot(*geometry["coordinates"][:2], "k*", ms=12)
ax.set_xlabel("longitude [deg]")
ax.set_ylabel("latitude [deg]")
ax.set_aspect(1 / 0.676)  # a degree of longitude is cos(47.4 deg) of a degree of latitude
ax.legend(fontsize=8)
