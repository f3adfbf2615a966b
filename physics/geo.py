"""Geodesy: the local ENU frame of the simulation and WGS-84 coordinates (through pymap3d)."""
from __future__ import annotations

from dataclasses import dataclass

import pymap3d


@dataclass(frozen=True)
class LocalFrame:
    """Local East-North-Up tangent frame with its origin at ``lat0, lon0`` (deg), ``alt0`` (m AMSL;
    the ellipsoid height is taken equal to AMSL: the geoid offset cancels for a local frame)."""

    lat0: float
    lon0: float
    alt0: float

    def to_enu(self, lat: float, lon: float, alt: float) -> tuple[float, float, float]:
        e, n, u = pymap3d.geodetic2enu(lat, lon, alt, self.lat0, self.lon0, self.alt0)
        return float(e), float(n), float(u)

    def to_geodetic(self, e: float, n: float, u: float) -> tuple[float, float, float]:
        lat, lon, alt = pymap3d.enu2geodetic(e, n, u, self.lat0, self.lon0, self.alt0)
        return float(lat), float(lon), float(alt)
