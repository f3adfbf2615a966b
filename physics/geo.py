"""Geodesy: the local ENU frame of the simulation and WGS-84 coordinates.

Geodetic -> ENU goes through pymap3d (``geodetic2enu``). ENU -> geodetic, which every telemetry
snapshot needs (the vehicle's and the canister's positions), is computed here: the ENU offset
rotated into ECEF and Heikkinen's closed-form ECEF -> geodetic solution (Zhu 1993), ~3 us a call
against pymap3d's iterative ``enu2geodetic`` at ~160 us (docs/architecture.md, "Libraries and why");
``tests/physics/test_geo.py`` holds it to pymap3d's results within 1e-10 deg and 1e-6 m.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import pymap3d

from physics.geometry import wrap_pi

# WGS-84
_A = 6378137.0
_F = 1.0 / 298.257223563
_B = _A * (1.0 - _F)
_E2 = _F * (2.0 - _F)                  # first eccentricity squared
_EP2 = (_A * _A - _B * _B) / (_B * _B)  # second eccentricity squared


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

    @cached_property
    def _ecef_basis(self) -> tuple[float, ...]:
        """The origin in ECEF (m) and the sines and cosines of its latitude and longitude."""
        lat, lon = math.radians(self.lat0), math.radians(self.lon0)
        sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
        n = _A / math.sqrt(1.0 - _E2 * sl * sl)
        h = float(self.alt0)
        return ((n + h) * cl * co, (n + h) * cl * so, (n * (1.0 - _E2) + h) * sl, sl, cl, so, co)

    def to_geodetic(self, e: float, n: float, u: float) -> tuple[float, float, float]:
        """(lat deg, lon deg, alt m) of the ENU point (e, n, u) m."""
        x0, y0, z0, sl, cl, so, co = self._ecef_basis
        e, n, u = float(e), float(n), float(u)
        t = cl * u - sl * n
        x = x0 + co * t - so * e
        y = y0 + so * t + co * e
        z = z0 + cl * n + sl * u
        return ecef_to_geodetic(x, y, z)


def ecef_to_geodetic(x: float, y: float, z: float) -> tuple[float, float, float]:
    """WGS-84 (lat deg, lon deg, ellipsoid height m) of an ECEF point (m): Heikkinen's closed form."""
    a2, b2 = _A * _A, _B * _B
    p2 = x * x + y * y
    p = math.sqrt(p2)
    z2 = z * z
    f = 54.0 * b2 * z2
    g = p2 + (1.0 - _E2) * z2 - _E2 * (a2 - b2)
    c = _E2 * _E2 * f * p2 / (g * g * g)
    s = math.cbrt(1.0 + c + math.sqrt(c * c + 2.0 * c))
    k = s + 1.0 + 1.0 / s
    pp = f / (3.0 * k * k * g * g)
    q = math.sqrt(1.0 + 2.0 * _E2 * _E2 * pp)
    r0 = (-(pp * _E2 * p) / (1.0 + q)
          + math.sqrt(max(0.0, 0.5 * a2 * (1.0 + 1.0 / q) - pp * (1.0 - _E2) * z2 / (q * (1.0 + q)) - 0.5 * pp * p2)))
    dp = p - _E2 * r0
    uu = math.sqrt(dp * dp + z2)
    vv = math.sqrt(dp * dp + (1.0 - _E2) * z2)
    z0 = b2 * z / (_A * vv)
    h = uu * (1.0 - b2 / (_A * vv))
    lat = math.atan2(z + _EP2 * z0, p)
    lon = math.atan2(y, x)
    return math.degrees(lat), math.degrees(lon), h


def heading_to_yaw(heading: float) -> float:
    """A heading (rad, clockwise from North: a compass heading, MAVLink's yaw) -> the local frame's yaw
    psi (rad, anticlockwise from East), in [-pi, pi); the same formula maps back."""
    return wrap_pi(math.pi / 2.0 - heading)
