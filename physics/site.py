"""The embedded default site: the Round Pond, Kensington Gardens, London (a real small lake).

The outline is an ellipse fitted to the pond (about 210 m east-west by 150 m north-south); home is on
the grass 15 m east of the east shore. Ground is flat at the home altitude; the water surface lies
0.4 m below the bank and the pond is 1.2 m deep.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from typing import Any

from physics.environment import BANK_DEG, WaterBody
from physics.geo import LocalFrame
from physics.schema import ConfigError, Field

LAT = Field("lat", "float", 0.0, -90.0, 90.0, "deg", "latitude")
LON = Field("lon", "float", 0.0, -180.0, 180.0, "deg", "longitude")
ALT = Field("alt", "float", 0.0, -500.0, 9000.0, "m", "altitude above mean sea level")
HEADING = Field("heading", "float", 0.0, -360.0, 360.0, "deg", "heading from North")
DEPTH = Field("depth", "float", 1.0, 0.01, 11000.0, "m", "depth below the surface")


@dataclass(frozen=True)
class WaterBodyGeo:
    name: str
    polygon_latlon: tuple[tuple[float, float], ...]  # (lat, lon) degrees, closed implicitly (the waterline)
    surface_alt: float  # m AMSL
    depth: float        # m below the surface
    bank_deg: float = 90.0  # bank angle from the horizontal (90: a vertical wall or kerb)


@dataclass(frozen=True)
class Site:
    name: str
    home: tuple[float, float, float, float]  # lat, lon (deg), ground alt (m AMSL), heading (deg from North)
    water: tuple[WaterBodyGeo, ...] = field(default_factory=tuple)

    @property
    def frame(self) -> LocalFrame:
        return LocalFrame(self.home[0], self.home[1], self.home[2])

    def water_bodies(self, frame: LocalFrame | None = None) -> tuple[WaterBody, ...]:
        """The water bodies in the local ENU frame ``frame`` (default: the site's, origin at home)."""
        f = frame or self.frame
        return tuple(WaterBody(w.name, tuple(f.to_enu(lat, lon, f.alt0)[:2] for lat, lon in w.polygon_latlon),
                               w.surface_alt - f.alt0, w.surface_alt - f.alt0 - w.depth, w.bank_deg)
                     for w in self.water)

    def with_home(self, home) -> "Site":
        """The same site (water in its geodetic place) with another home."""
        return Site(self.name, tuple(float(v) for v in home), self.water)

    @classmethod
    def from_dict(cls, d: Any, source: str = "<site>", key: str = "site") -> "Site":
        """``{name, home: [lat, lon, alt_m(, heading_deg)], water: [{name, polygon: [[lat, lon], ...],
        surface_alt, depth, bank_deg}]}`` (``surface_alt_m``/``depth_m`` accepted too; ``bank_deg`` 90 =
        vertical by default); every value checked."""
        where = f"{source}: {key}"
        if not isinstance(d, dict):
            raise ConfigError(f"{where} must be a mapping (name, home, water)")
        unknown = set(d) - {"name", "home", "water"}
        if unknown:
            raise ConfigError(f"{where}.{sorted(map(str, unknown))[0]}: unknown key (known: home, name, water)")
        home = d.get("home", list(DEFAULT_SITE.home))
        if not isinstance(home, (list, tuple)) or len(home) not in (3, 4):
            raise ConfigError(f"{where}.home must be [lat, lon, alt_m, heading_deg], got {home!r}")
        fields = (LAT, LON, ALT, HEADING)
        h = [f.check(v, f"{where}.home[{i}] ({f.description})") for i, (f, v) in enumerate(zip(fields, home))]
        if len(h) == 3:
            h.append(0.0)
        water = d.get("water", []) or []
        if not isinstance(water, list):
            raise ConfigError(f"{where}.water must be a list of water bodies")
        bodies = []
        for i, w in enumerate(water):
            wh = f"{where}.water[{i}]"
            if not isinstance(w, dict):
                raise ConfigError(f"{wh} must be a mapping (name, polygon, surface_alt, depth)")
            unknown = set(w) - {"name", "polygon", "surface_alt", "surface_alt_m", "depth", "depth_m", "bank_deg"}
            if unknown:
                raise ConfigError(f"{wh}.{sorted(map(str, unknown))[0]}: unknown key "
                                  f"(known: bank_deg, depth, name, polygon, surface_alt)")
            poly = w.get("polygon")
            if not isinstance(poly, list) or len(poly) < 3:
                raise ConfigError(f"{wh}.polygon needs at least 3 [lat, lon] points")
            pts = []
            for k, pt in enumerate(poly):
                if not isinstance(pt, (list, tuple)) or len(pt) != 2:
                    raise ConfigError(f"{wh}.polygon[{k}] must be [lat, lon], got {pt!r}")
                pts.append((LAT.check(pt[0], f"{wh}.polygon[{k}][0] (latitude)"),
                            LON.check(pt[1], f"{wh}.polygon[{k}][1] (longitude)")))
            surf = w.get("surface_alt", w.get("surface_alt_m", h[2]))
            depth = w.get("depth", w.get("depth_m", 1.0))
            bodies.append(WaterBodyGeo(str(w.get("name", f"water{i}")), tuple(pts),
                                       ALT.check(surf, f"{wh}.surface_alt"), DEPTH.check(depth, f"{wh}.depth"),
                                       BANK_DEG.check(w.get("bank_deg", 90.0), f"{wh}.bank_deg")))
        return cls(str(d.get("name", "custom site")), tuple(h), tuple(bodies))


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
    bank_deg=90.0,      # the pond's stone kerb: a vertical edge 0.4 m above the water
)
# home: 15 m east of the pond's east shore (105 m + 15 m east of its centre)
_home_lat, _home_lon, _ = LocalFrame(*ROUND_POND_CENTER, 0.0).to_geodetic(120.0, 0.0, 0.0)

DEFAULT_SITE = Site(
    name="Round Pond, Kensington Gardens, London",
    home=(round(_home_lat, 7), round(_home_lon, 7), _GROUND_ALT, 270.0),
    water=(_POND,),
)
