"""The ground the plant stands on: flat at ``contact.ground_z``, except at water bodies, whose banks are
planes through the waterline at the body's bank angle (a vertical wall at 90 deg) from the flat bottom up
to the ground beside them (docs/physics.md, "Shores").

Across a shore the ground is a profile h(s) of s, the signed horizontal distance to the waterline
(negative over water): the bottom for s <= s_a = -(z_s - z_b) cot(a), the bank line z_s + s tan(a) up to
s_b = (z_top - z_s) cot(a), then the ground z_top. A body is met as the closest point of that profile
(rounded corners, horizontal push from a wall), so crossing a shore never makes the penetration jump.
numba kernels on the packed water table (``physics.environment._pack_water``, rows ``layout.WB``).
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

from physics.geometry import inside, inside_closest
from physics.jit import kernel
from physics.layout import N_INNER, WB

OFF_WATER = -1e30   # "surface height" where there is no water
BANK_MARGIN = 1.0   # m beyond a bank (>= the largest canister radius) where its water body's boxes end
FAR = 1e30          # "distance to the nearest shore" far from every water body


@kernel(inline="always")
def inner_box(wtab, b, x, y):
    """The first of water body ``b``'s inner boxes (layout WB.IBOX: over the flat bottom, farther than
    the bank's reach from the waterline) that holds (x, y), or -1."""
    for j in range(N_INNER):
        o = WB.IBOX + 4 * j
        if wtab[b, o] <= x <= wtab[b, o + 1] and wtab[b, o + 2] <= y <= wtab[b, o + 3]:
            return j
    return -1


@kernel
def box_clear(x0, x1, y0, y1, margin, wpoly, s, e):
    """The box (x0, x1, y0, y1) lies inside the polygon ``wpoly[s:e]`` and at least ``margin`` (m) from
    every edge: no vertex within the box grown by ``margin``, and its outline, sampled closer than
    ``margin`` (an edge crossing it passes within half a spacing of a sample), inside and clear."""
    if x0 > x1 or y0 > y1:
        return False
    for i in range(s, e):
        x, y = wpoly[i, 0], wpoly[i, 1]
        if x0 - margin < x < x1 + margin and y0 - margin < y < y1 + margin:
            return False
    n = int(min(4000.0, max(2.0, math.ceil(2.0 * max(x1 - x0, y1 - y0) / margin))))
    for k in range(n + 1):
        f = k / n
        for side in range(4):
            if side == 0:
                x, y = x0 + f * (x1 - x0), y0
            elif side == 1:
                x, y = x0 + f * (x1 - x0), y1
            elif side == 2:
                x, y = x0, y0 + f * (y1 - y0)
            else:
                x, y = x1, y0 + f * (y1 - y0)
            ins, d, _qx, _qy = inside_closest(x, y, wpoly, s, e)
            if not ins or d < margin:
                return False
    return True


@kernel
def water_index(x, y, wpoly, wstart, wtab):
    """Index of the water body whose waterline polygon contains (x, y), or -1."""
    for b in range(wtab.shape[0]):
        if x < wtab[b, WB.X0] or x > wtab[b, WB.X1] or y < wtab[b, WB.Y0] or y > wtab[b, WB.Y1]:
            continue
        if inside(x, y, wpoly, wstart[b], wstart[b + 1]):
            return b
    return -1


@kernel
def terrain(px, py, pz, rad, reach, water, ground_z):
    """The ground at (px, py) and a sphere of radius ``rad`` (m; 0 for a point) centred at (px, py, pz).

    Returns (pen, nx, ny, nz, zt, zs, clear): how deep the sphere is in the ground (m; <= 0: not
    touching), the contact normal (unit, out of the ground), the ground height below (px, py), the water
    surface there (OFF_WATER when not over water) and how far (m, horizontally) the ground stays flat
    around (px, py) (0 when not resolved). On flat ground (and on the flat bottom or top of a
    shore profile) pen = z_face - (pz - rad) and n = (0, 0, 1). The profile is resolved only when the
    sphere's bottom is less than ``reach`` above the bank's top; higher up, ``zt`` is the flat value of
    the side it is on (the pool bottom over water, the ground beside it)."""
    wpoly, wstart, wsurf, wtab = water
    body = -1
    ins = False
    resolved = False
    d = qx = qy = 0.0
    for b in range(wtab.shape[0]):
        if px < wtab[b, WB.X0] or px > wtab[b, WB.X1] or py < wtab[b, WB.Y0] or py > wtab[b, WB.Y1]:
            continue
        if inner_box(wtab, b, px, py) >= 0:
            zb = wtab[b, WB.BOT]   # over open water, far from the banks: the flat bottom
            return zb - (pz - rad), 0.0, 0.0, 1.0, zb, wsurf[b], 0.0
        if pz - rad - reach >= max(ground_z, wtab[b, WB.BOT], wsurf[b]):   # above the bank's top
            if inside(px, py, wpoly, wstart[b], wstart[b + 1]):
                body, ins, resolved = b, True, False
                break
            if body < 0:
                body = b          # near this body's shore, on land
            continue
        i_b, d_b, qx_b, qy_b = inside_closest(px, py, wpoly, wstart[b], wstart[b + 1])
        if i_b:
            body, ins, resolved, d, qx, qy = b, True, True, d_b, qx_b, qy_b
            break
        if body < 0:
            body, resolved, d, qx, qy = b, True, d_b, qx_b, qy_b
    if body < 0:
        return ground_z - (pz - rad), 0.0, 0.0, 1.0, ground_z, OFF_WATER, FAR
    zsb = wsurf[body]
    zb = wtab[body, WB.BOT]
    cot = wtab[body, WB.COT]
    ztop = max(ground_z, zb)
    zs = zsb if ins else OFF_WATER
    zflat = zb if ins else ztop
    if not resolved:
        return zflat - (pz - rad), 0.0, 0.0, 1.0, zflat, zs, 0.0
    # signed distance s to the waterline (negative inside) and its gradient (outward, horizontal)
    gx, gy = 1.0, 0.0
    if d > 1e-12:
        gx, gy = (px - qx) / d, (py - qy) / d
    if ins:
        s = -d
        gx, gy = -gx, -gy
    else:
        s = d
    sa = -(zsb - zb) * cot        # the bank meets the bottom
    sb = (ztop - zsb) * cot       # the bank meets the ground
    if s <= sa:
        zt, clear = zb, sa - s
    elif s >= sb:
        zt, clear = ztop, s - sb
    else:
        zt, clear = zsb + s / cot, 0.0
    # closest point of the profile to (s, pz): bottom ray, bank segment, top ray
    if s <= sa:
        best, qs, qz, face = (pz - zb) ** 2, s, zb, 1
    else:
        best, qs, qz, face = (s - sa) ** 2 + (pz - zb) ** 2, sa, zb, 0
    if s >= sb:
        d2 = (pz - ztop) ** 2
        if d2 < best:
            best, qs, qz, face = d2, s, ztop, 2
    else:
        d2 = (s - sb) ** 2 + (pz - ztop) ** 2
        if d2 < best:
            best, qs, qz, face = d2, sb, ztop, 0
    es, ez = sb - sa, ztop - zb
    le2 = es * es + ez * ez
    if le2 > 0.0:
        u = min(1.0, max(0.0, ((s - sa) * es + (pz - zb) * ez) / le2))
        cs, cz = sa + u * es, zb + u * ez
        d2 = (s - cs) ** 2 + (pz - cz) ** 2
        if d2 < best:
            best, qs, qz, face = d2, cs, cz, 0
    if face == 1:
        return zb - (pz - rad), 0.0, 0.0, 1.0, zt, zs, clear
    if face == 2:
        return ztop - (pz - rad), 0.0, 0.0, 1.0, zt, zs, clear
    dist = math.sqrt(best)
    below = pz < zt
    if dist > 1e-12:
        ns, nz = (s - qs) / dist, (pz - qz) / dist
        if below:
            ns, nz = -ns, -nz
    else:                       # on the profile: the bank's own normal
        le = math.sqrt(le2)
        ns, nz = -ez / le, es / le
    sd = -dist if below else dist
    return rad - sd, ns * gx, ns * gy, nz, zt, zs, clear
