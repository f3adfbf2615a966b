"""The embedded default site: the Round Pond, Kensington Gardens, London (a real small lake).

The outline is an ellipse fitted to the pond (about 210 m east-west by 150 m north-south); home is on
the grass 15 m east of the east shore. Ground is flat at the home altitude; the water surface lies
0.4 m below the bank and the pond is 1.2 m deep.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from physics.geo import LocalFrame


@dataclass(frozen=True)
class WaterBodyGeo:
    name: str
    polygon_latlon: tuple[tuple[float, float], ...]  # (lat, lon) degrees, closed implicitly
    surface_alt: float  # m AMSL
    depth: float        # m below the surface


@dataclass(frozen=True)
class Site:
    name: str
    home: tuple[float, float, float, float]  # lat, lon (deg), ground alt (m AMSL), heading (deg from North)
    water: tuple[WaterBodyGeo, ...] = field(default_factory=tuple)

    @property
    def frame(self) -> LocalFrame:
        return LocalFrame(self.home[0], self.home[1], self.home[2])

    def water_enu(self) -> list[tuple[str, list[tuple[float, float]], float, float]]:
        """Water bodies in the local ENU frame: (name, [(x, y), ...], surface_z, bottom_z)."""
        f = self.frame
        out = []
        for w in self.water:
            poly = [f.to_enu(lat, lon, self.home[2])[:2] for lat, lon in w.polygon_latlon]
            surface_z = w.surface_alt - self.home[2]
            out.append((w.name, poly, surface_z, surface_z - w.depth))
        return out


def _ellipse_latlon(lat_c: float, lon_c: float, a_east: float, b_north: float, n: int = 48):
    f = LocalFrame(lat_c, lon_c, 0.0)
    pts = []
    for k in range(n):
        t = 2 * math.pi * k / n
        lat, lon, _ = f.to_geodetic(a_east * math.cos(t), b_north * math.sin(t), 0.0)
        pts.append((round(lat, 7), round(lon, 7)))
    return tuple(pts)


ROUND_POND_CENTER = (51.50555, -0.18361)
_GROUND_ALT = 25.0
_POND = WaterBodyGeo(
    name="Round Pond",
    polygon_latlon=_ellipse_latlon(*ROUND_POND_CENTER, a_east=105.0, b_north=75.0),
    surface_alt=_GROUND_ALT - 0.4,
    depth=1.2,
)
# home: 15 m east of the pond's east shore (105 m + 15 m east of its centre)
_home_lat, _home_lon, _ = LocalFrame(*ROUND_POND_CENTER, 0.0).to_geodetic(120.0, 0.0, 0.0)

DEFAULT_SITE = Site(
    name="Round Pond, Kensington Gardens, London",
    home=(round(_home_lat, 7), round(_home_lon, 7), _GROUND_ALT, 270.0),
    water=(_POND,),
)
