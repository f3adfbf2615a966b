"""The canister on the cable: its sphere's geometry (the cap below the waterline), the forces of the
water, the air and the ground on it, and its fill through the bottom inlet. numba kernels inlined into
``physics.dynamics.derivatives`` (scalars and tuples in, tuples out; docs/physics.md, "Water" and
"Kernel structure and speed")."""
# slung-sitl: kernel source
from __future__ import annotations

import math

from physics.hull import contact_force
from physics.jit import kernel


@kernel
def cap_volume(h, r):
    """Volume of a spherical cap of height h (0..2r) of a sphere of radius r."""
    if h <= 0.0:
        return 0.0
    if h >= 2.0 * r:
        return 4.0 / 3.0 * math.pi * r ** 3
    return math.pi * h * h * (3.0 * r - h) / 3.0


@kernel
def cap_height(v, r):
    """Inverse of :func:`cap_volume` (closed form)."""
    vs = 4.0 / 3.0 * math.pi * r ** 3
    f = min(max(v / vs, 0.0), 1.0)
    return r * (1.0 - 2.0 * math.cos((math.acos(1.0 - 2.0 * f) + math.pi) / 3.0))


@kernel(inline="always")
def wetted_areas(h, r):
    """Projected areas (m^2) of the wetted part of a sphere of radius r immersed to the depth h of its
    bottom: horizontally the circular segment, vertically the waterline disc (pi r^2 past the equator)."""
    hh = min(h, 2.0 * r)
    c = (r - hh) / r
    c = min(max(c, -1.0), 1.0)
    a_side = r * r * math.acos(c) - (r - hh) * math.sqrt(max(2.0 * r * hh - hh * hh, 0.0))
    a_top = math.pi * r * r if hh >= r else math.pi * (2.0 * r * hh - hh * hh)
    return a_side, a_top


@kernel(inline="always")
def fluid_force(g, r, rho_w, cd_w, rho_air, cd_air, mass, buoy, h, frac, vl, cur, wind):
    """Force (world, N) on the canister (radius r, mass ``mass``) besides the cable and the ground:
    weight, buoyancy ``buoy``, water drag (4.1, drag coefficient cd_w) on the wetted part (immersed to
    depth ``h``, fraction ``frac`` of its volume) relative to the current, air drag (cd_air) on the dry
    part relative to the wind. ``vl``: its velocity."""
    vp0, vp1, vp2 = vl
    Fp0 = 0.0
    Fp1 = 0.0
    Fp2 = buoy - mass * g
    if h > 0.0:
        cx, cy, cz = cur
        ux, uy, uz = cx - vp0, cy - vp1, cz - vp2
        un = math.sqrt(ux * ux + uy * uy + uz * uz)
        a_side, a_top = wetted_areas(h, r)
        kw = 0.5 * cd_w * rho_w * un
        Fp0 += kw * a_side * ux
        Fp1 += kw * a_side * uy
        Fp2 += kw * a_top * uz
    wx, wy, wz = wind
    ax_, ay_, az_ = wx - vp0, wy - vp1, wz - vp2
    an = math.sqrt(ax_ * ax_ + ay_ * ay_ + az_ * az_)
    ka = 0.5 * cd_air * rho_air * math.pi * r * r * (1.0 - frac) * an
    Fp0 += ka * ax_
    Fp1 += ka * ay_
    Fp2 += ka * az_
    return Fp0, Fp1, Fp2


@kernel(inline="always")
def ground_force(kg, mu, dt, pen, nl, vl, F, mass, meff):
    """The ground (a bank, a wall, the bottom) on the canister, penetration ``pen`` along the normal
    ``nl``: a stiff penalty spring, critically damped, with Coulomb friction regularised by a viscous
    slope c_slip: on flat ground the seed project's 20 m (creeps under a side force, so the static latch
    takes over below 1 mm/s), on a bank the stiffest the step integrates (m / dt), so gravity along the
    bank cannot make it creep (kg: stiffness, mu: friction coefficient, dt: the step; ``meff``: the mass
    with the added mass). ``F``: the other forces on it. Returns (force (world, N), normal force,
    the other forces and the speed along the ground (for the static latch), flat)."""
    nlx, nly, nlz = nl
    vp0, vp1, vp2 = vl
    Fp0, Fp1, Fp2 = F
    gf0 = gf1 = gf2 = 0.0
    fn = 0.0
    fh = math.sqrt(Fp0 * Fp0 + Fp1 * Fp1)
    vt = math.sqrt(vp0 * vp0 + vp1 * vp1)
    flat = nlz == 1.0
    if pen > 0.0:
        c_slip = 20.0 * mass if flat else mass / dt
        gf0, gf1, gf2, fn = contact_force(pen, nlx, nly, nlz, vp0, vp1, vp2, kg, 2.0 * math.sqrt(kg * meff),
                                          mu, c_slip)
        if fn > 0.0 and not flat:   # force and speed along the ground besides friction (static latch)
            fa0, fa1, fa2 = Fp0 + fn * nlx, Fp1 + fn * nly, Fp2 + fn * nlz
            fdn = fa0 * nlx + fa1 * nly + fa2 * nlz
            t0_, t1_, t2_ = fa0 - fdn * nlx, fa1 - fdn * nly, fa2 - fdn * nlz
            fh = math.sqrt(t0_ * t0_ + t1_ * t1_ + t2_ * t2_)
            vdn = vp0 * nlx + vp1 * nly + vp2 * nlz
            u0_, u1_, u2_ = vp0 - vdn * nlx, vp1 - vdn * nly, vp2 - vdn * nlz
            vt = math.sqrt(u0_ * u0_ + u1_ * u1_ + u2_ * u2_)
    return gf0, gf1, gf2, fn, fh, vt, flat


@kernel(inline="always")
def snag_force(k, meff, xl, vl, anchor):
    """Force (world, N) of a snag holding the canister (at ``xl``, velocity ``vl``; mass with its added
    mass ``meff``) at the point ``anchor``: a spring of stiffness ``k``, critically damped."""
    c = 2.0 * math.sqrt(k * meff)
    return (-k * (xl[0] - anchor[0]) - c * vl[0], -k * (xl[1] - anchor[1]) - c * vl[1],
            -k * (xl[2] - anchor[2]) - c * vl[2])


@kernel(inline="always")
def fill_rate(g, r, vint, cd_inlet, a_inlet, zs, zl, fill):
    """dV/dt (m^3/s) of the canister's water (radius r, volume vint): the orifice law through its bottom
    inlet (discharge coefficient cd_inlet, area a_inlet; at ``zl`` - r, below the surface ``zs``) against
    the water inside (``fill``)."""
    head_out = zs - (zl - r)  # depth of the inlet below the surface
    if head_out > 0.0 and fill < vint:
        dh = head_out - cap_height(fill, r)
        if dh > 0.0:
            return cd_inlet * a_inlet * math.sqrt(2.0 * g * dh)
    return 0.0
