"""The local frame's ENU -> geodetic conversion (hand-written for speed) agrees with pymap3d's."""
from __future__ import annotations

import math
import random

import pymap3d

from physics.geo import LocalFrame


def test_enu_to_geodetic_matches_pymap3d_and_inverts_to_enu():
    rng = random.Random(5)
    worst = [0.0, 0.0, 0.0]
    for _ in range(400):
        f = LocalFrame(rng.uniform(-89.0, 89.0), rng.uniform(-180.0, 180.0), rng.uniform(-400.0, 5000.0))
        e, n, u = rng.uniform(-20e3, 20e3), rng.uniform(-20e3, 20e3), rng.uniform(-500.0, 3000.0)
        lat, lon, alt = f.to_geodetic(e, n, u)
        rlat, rlon, ralt = pymap3d.enu2geodetic(e, n, u, f.lat0, f.lon0, f.alt0)
        dlon = (lon - float(rlon) + 180.0) % 360.0 - 180.0
        worst = [max(worst[0], abs(lat - float(rlat))), max(worst[1], abs(dlon) * math.cos(math.radians(lat))),
                 max(worst[2], abs(alt - float(ralt)))]
        back = f.to_enu(lat, lon, alt)
        assert math.dist(back, (e, n, u)) < 1e-6, (back, (e, n, u))
    assert worst[0] < 1e-10 and worst[1] < 1e-10 and worst[2] < 1e-6, worst


def test_the_origin_maps_to_itself():
    f = LocalFrame(51.5073, -0.1657, 30.0)
    lat, lon, alt = f.to_geodetic(0.0, 0.0, 0.0)
    assert abs(lat - 51.5073) < 1e-12 and abs(lon + 0.1657) < 1e-12 and abs(alt - 30.0) < 1e-8
