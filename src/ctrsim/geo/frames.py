"""Frames of a run on the Earth (SPEC R23): the scenario's local ENU frame, placed by
world.geo_origin, against WGS84 (lat, lon, alt) and MAVLink's local NED. Conversions use
pymap3d (the `geo` extra)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import CtrsimError
from ..extras import require

if TYPE_CHECKING:
    from ..scenario import Scenario

__all__ = ["geodetic", "local", "ned", "origin_of"]


def ned(v: np.ndarray) -> np.ndarray:
    """A vector between the ENU frame and MAVLink's local NED frame, either way (SPEC
    R23): (x_n, y_n, z_n) = (y, x, -z); v of shape (3,) or (m, 3), m or m/s."""
    v = np.asarray(v, dtype=np.float64)
    return np.stack([v[..., 1], v[..., 0], -v[..., 2]], axis=-1)


def pymap3d() -> Any:
    """The pymap3d module, or the install hint."""
    return require("pymap3d", "geo", "converting geographic coordinates")


def origin_of(s: Scenario, origin: tuple[float, float, float] | None = None
              ) -> tuple[float, float, float]:  # fmt: skip
    """The geodetic origin (lat, lon in degrees, alt in m) of s's ENU frame: origin, or
    world.geo_origin; a CtrsimError when neither is given."""
    given = origin if origin is not None else s.world.geo_origin
    if given is None:
        raise CtrsimError(
            f"{s.name}: world.geo_origin is not set, so the run has no place on the Earth; "
            "set it in the scenario or give --origin LAT,LON,ALT"
        )
    return float(given[0]), float(given[1]), float(given[2])


def geodetic(
    s: Scenario,
    east: np.ndarray,
    north: np.ndarray,
    up: np.ndarray | float = 0.0,
    origin: tuple[float, float, float] | None = None,
) -> tuple[np.ndarray, ...]:
    """ENU coordinates of s (m, arrays of one shape) as (lat, lon, alt): degrees,
    degrees, m above the ellipsoid (SPEC R23, WGS84)."""
    lat0, lon0, h0 = origin_of(s, origin)
    lat, lon, alt = pymap3d().enu2geodetic(np.asarray(east, float), np.asarray(north, float),
                                            np.asarray(up, float), lat0, lon0, h0)  # fmt: skip
    return np.asarray(lat), np.asarray(lon), np.asarray(alt)


def local(lat: np.ndarray, lon: np.ndarray, alt: np.ndarray | float,
          origin: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Geodetic points (degrees, degrees, m; arrays of one shape) as ENU east, north, up
    (m) about origin = (lat, lon, alt) (SPEC R23, WGS84)."""
    lat = np.asarray(lat, float)
    e, n, u = pymap3d().geodetic2enu(lat, np.asarray(lon, float), np.broadcast_to(alt, lat.shape),
                                     *origin)  # fmt: skip
    return np.asarray(e), np.asarray(n), np.asarray(u)
