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
    """A vector between the ENU frame and MAVLink's local NED frame, either way.

    ``(x_n, y_n, z_n) = (y, x, -z)`` (SPEC R23); the map is its own inverse.

    Parameters
    ----------
    v : array_like, shape (3,) or (m, 3)
        Positions (m) or velocities (m/s), one per row.

    Returns
    -------
    numpy.ndarray, shape of v

    Examples
    --------
    >>> from ctrsim.geo import ned
    >>> ned([1.0, 2.0, 3.0])  # 1 m east, 2 m north, 3 m up
    array([ 2.,  1., -3.])
    """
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


HIGHEST = 1e5  # m above or below a frame's origin that a point on the Earth may be


def check_heights(s: Scenario, up: np.ndarray | float) -> None:
    """Raise CtrsimError when a height (m) in s's frame is beyond HIGHEST or not a
    number: nothing flies there, and the conversions would write inf or NaN."""
    height = np.abs(np.asarray(up, float))
    if height.size and not height.max() <= HIGHEST:
        raise CtrsimError(f"{s.name}: a height of {float(height.max()):.4g} m above the "
                          f"frame's origin lies beyond {HIGHEST:g} m, where nothing flies: it "
                          "has no place on the Earth")  # fmt: skip


def geodetic(
    s: Scenario,
    east: np.ndarray,
    north: np.ndarray,
    up: np.ndarray | float = 0.0,
    origin: tuple[float, float, float] | None = None,
) -> tuple[np.ndarray, ...]:
    """Points of a scenario's local ENU frame on the Earth (SPEC R23, WGS84).

    Needs the ``geo`` extra (pymap3d).

    Parameters
    ----------
    s : ctrsim.Scenario
        Its ``world.geo_origin`` places the frame, unless ``origin`` is given.
    east, north : array_like
        Coordinates in the frame (m), arrays of one shape.
    up : array_like or float, optional
        Height in the frame (m).
    origin : (float, float, float), optional
        (lat, lon, alt) of the frame's origin: degrees, degrees, m above the ellipsoid.

    Returns
    -------
    lat, lon, alt : numpy.ndarray
        Degrees, degrees, m above the ellipsoid, in the shape of ``east``.

    Raises
    ------
    ctrsim.CtrsimError
        When neither ``origin`` nor ``world.geo_origin`` is given, or a height is beyond
        HIGHEST (100 km) or not a number.

    Examples
    --------
    >>> import numpy as np
    >>> import ctrsim
    >>> from ctrsim.geo import geodetic, local
    >>> from ctrsim.scenario import with_overrides
    >>> s = with_overrides(ctrsim.load_scenario("paper-fig1"),
    ...                    {"world.geo_origin": [47.397, 8.546, 488.0]})
    >>> lat, lon, alt = geodetic(s, np.array([0.0, 100.0]), np.array([0.0, 0.0]))
    >>> np.round(lon, 6)  # 100 m east
    array([8.546   , 8.547325])
    >>> east, north, up = local(lat, lon, alt, s.world.geo_origin)
    >>> np.round(east, 6)
    array([  0., 100.])
    """
    lat0, lon0, h0 = origin_of(s, origin)
    check_heights(s, up)
    lat, lon, alt = pymap3d().enu2geodetic(np.asarray(east, float), np.asarray(north, float),
                                            np.asarray(up, float), lat0, lon0, h0)  # fmt: skip
    return np.asarray(lat), np.asarray(lon), np.asarray(alt)


def local(lat: np.ndarray, lon: np.ndarray, alt: np.ndarray | float,
          origin: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Geodetic points in a local ENU frame (SPEC R23, WGS84): the inverse of geodetic.

    Needs the ``geo`` extra (pymap3d).

    Parameters
    ----------
    lat, lon : array_like
        Degrees, arrays of one shape.
    alt : array_like or float
        m above the ellipsoid.
    origin : (float, float, float)
        (lat, lon, alt) of the frame's origin.

    Returns
    -------
    east, north, up : numpy.ndarray
        m, in the shape of ``lat``.
    """
    lat = np.asarray(lat, float)
    e, n, u = pymap3d().geodetic2enu(lat, np.asarray(lon, float), np.broadcast_to(alt, lat.shape),
                                     *origin)  # fmt: skip
    return np.asarray(e), np.asarray(n), np.asarray(u)
