"""Geometry of the local ENU frame: the one point-in-polygon test (water bodies, fences, plans), the
distance to a polygon's edge, the geofence's zones test (:func:`zones_check`), the one angle wrap and
the one body -> world rotation matrix. numba kernels, callable from Python too (polygons as (n, 2)
float arrays, closed implicitly)."""
# slung-sitl: kernel source
from __future__ import annotations

import math

import numpy as np

from physics.jit import kernel


@kernel
def wrap_pi(a):
    """Angle (rad) wrapped into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@kernel(inline="always")
def rotation_entries(phi, th, psi):
    """R = Rz(psi) Ry(theta) Rx(phi), body FLU -> world ENU (ERRATA §2), from the Euler angles (rad),
    as the tuple (R00, R01, R02, R10, R11, R12, R20, R21, R22) (row by row; column k is R e_k)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(th), math.sin(th)
    cp, sp = math.cos(psi), math.sin(psi)
    return (cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf,
            sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf,
            -st, ct * sf, ct * cf)


@kernel
def rotation(phi, th, psi, R):
    """:func:`rotation_entries` into the (3, 3) array ``R``."""
    (R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2],
     R[2, 0], R[2, 1], R[2, 2]) = rotation_entries(phi, th, psi)


@kernel
def inside(x, y, poly, i0, i1):
    """Even-odd rule for the point (x, y) and the polygon ``poly[i0:i1]`` (rows x, y). A point exactly on
    an edge may go either way."""
    result = False
    j = i1 - 1
    for i in range(i0, i1):
        xi, yi = poly[i, 0], poly[i, 1]
        xj, yj = poly[j, 0], poly[j, 1]
        if (yi > y) != (yj > y):
            xc = xi + (y - yi) * (xj - xi) / (yj - yi)
            if x < xc:
                result = not result
        j = i
    return result


@kernel
def edge_distance(x, y, poly, i0, i1):
    """Shortest distance (m) from (x, y) to the boundary of ``poly[i0:i1]``."""
    best = math.inf
    j = i1 - 1
    for i in range(i0, i1):
        ax, ay = poly[j, 0], poly[j, 1]
        bx, by = poly[i, 0], poly[i, 1]
        dx, dy = bx - ax, by - ay
        L2 = dx * dx + dy * dy
        t = 0.0
        if L2 > 0.0:
            t = min(1.0, max(0.0, ((x - ax) * dx + (y - ay) * dy) / L2))
        d = math.hypot(x - (ax + t * dx), y - (ay + t * dy))
        if d < best:
            best = d
        j = i
    return best


@kernel
def closest_on_edge(x, y, poly, i0, i1):
    """The point of the boundary of ``poly[i0:i1]`` closest to (x, y): (distance m, qx, qy)."""
    best = math.inf
    bx_, by_ = x, y
    j = i1 - 1
    for i in range(i0, i1):
        ax, ay = poly[j, 0], poly[j, 1]
        ex, ey = poly[i, 0] - ax, poly[i, 1] - ay
        L2 = ex * ex + ey * ey
        t = 0.0
        if L2 > 0.0:
            t = min(1.0, max(0.0, ((x - ax) * ex + (y - ay) * ey) / L2))
        qx, qy = ax + t * ex, ay + t * ey
        d2 = (x - qx) * (x - qx) + (y - qy) * (y - qy)
        if d2 < best:
            best = d2
            bx_, by_ = qx, qy
        j = i
    return math.sqrt(best), bx_, by_


@kernel
def inside_closest(x, y, poly, i0, i1):
    """:func:`inside` and :func:`closest_on_edge` in one pass: (inside, distance m, qx, qy)."""
    result = False
    best = math.inf
    bx_, by_ = x, y
    j = i1 - 1
    for i in range(i0, i1):
        xi, yi = poly[i, 0], poly[i, 1]
        xj, yj = poly[j, 0], poly[j, 1]
        if (yi > y) != (yj > y):
            xc = xi + (y - yi) * (xj - xi) / (yj - yi)
            if x < xc:
                result = not result
        ex, ey = xi - xj, yi - yj
        L2 = ex * ex + ey * ey
        t = 0.0
        if L2 > 0.0:
            t = min(1.0, max(0.0, ((x - xj) * ex + (y - yj) * ey) / L2))
        qx, qy = xj + t * ex, yj + t * ey
        d2 = (x - qx) * (x - qx) + (y - qy) * (y - qy)
        if d2 < best:
            best = d2
            bx_, by_ = qx, qy
        j = i
    return result, math.sqrt(best), bx_, by_


ZONE_EXCLUSION, ZONE_INCLUSION, ZONE_HOME_INCLUSION = 0.0, 1.0, 2.0   # the kinds of a zones row (circles)


@kernel(inline="always")
def _zone_verdict(good, d, reach):
    """(breached, clearance) of a zone whose boundary is ``d`` m away, on its good side or not."""
    if good:
        return d < reach, abs(d - reach)
    return True, d + reach


@kernel
def zones_check(x, y, reach, verts, starts, incl, circ, hx, hy):
    """The geofence's zones at (x, y) (m) for a body reaching ``reach`` (m) around that point: polygons
    ``verts[starts[p]:starts[p + 1]]`` (inclusion where ``incl[p] != 0``, else exclusion) and circles,
    rows of ``circ`` (cx, cy, radius, kind: :data:`ZONE_EXCLUSION`, :data:`ZONE_INCLUSION`, or
    :data:`ZONE_HOME_INCLUSION`: centred on (hx, hy)). A zone is breached when a point within ``reach``
    lies outside an inclusion zone or inside an exclusion zone.

    Returns (the first zone breached: its index, the polygons first then the circles, -1 for none;
    the clearance: how far (m) the point may move before any zone's verdict can change, inf without
    zones). On a zone's good side at ``d`` m from its boundary that is ``|d - reach|``, on its bad
    side ``d + reach`` (it must cross the boundary and then get ``reach`` away)."""
    first = -1
    clear = math.inf
    for p in range(incl.shape[0]):
        ins, d, _qx, _qy = inside_closest(x, y, verts, starts[p], starts[p + 1])
        bad, c = _zone_verdict(ins if incl[p] != 0.0 else not ins, d, reach)
        if bad and first < 0:
            first = p
        if c < clear:
            clear = c
    n = incl.shape[0]
    for k in range(circ.shape[0]):
        kind = circ[k, 3]
        cx, cy = (hx, hy) if kind == ZONE_HOME_INCLUSION else (circ[k, 0], circ[k, 1])
        dist = math.hypot(x - cx, y - cy)
        r = circ[k, 2]
        bad, c = _zone_verdict(dist <= r if kind != ZONE_EXCLUSION else dist >= r, abs(dist - r), reach)
        if bad and first < 0:
            first = n + k
        if c < clear:
            clear = c
    return first, clear


def as_polygon(points) -> np.ndarray:
    """A polygon given as (x, y) pairs -> the (n, 2) float array the kernels take."""
    return np.asarray(points, dtype=np.float64).reshape(-1, 2)


def point_in_polygon(x: float, y: float, points) -> bool:
    poly = as_polygon(points)
    return bool(inside(float(x), float(y), poly, 0, poly.shape[0]))


def distance_to_polygon_edge(x: float, y: float, points) -> float:
    poly = as_polygon(points)
    return float(edge_distance(float(x), float(y), poly, 0, poly.shape[0]))
