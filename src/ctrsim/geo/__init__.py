"""A run on the Earth (SPEC R23): the frames (ENU, NED, WGS84) of ctrsim.geo.frames, which
this package re-exports, apart from the exports for tools outside ctrsim: GeoJSON
(ctrsim.geo.geojson) and QGroundControl plans (ctrsim.geo.qgc)."""

from .frames import geodetic, local, ned, origin_of

__all__ = ["geodetic", "local", "ned", "origin_of"]
