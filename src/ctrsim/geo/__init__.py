"""A run on the Earth (SPEC R23): frames (ENU, NED, WGS84) in ctrsim.geo.frames, apart
from the exports for tools outside ctrsim: GeoJSON (ctrsim.geo.geojson) and
QGroundControl plans (ctrsim.geo.qgc)."""
