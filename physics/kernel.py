"""Numerical kernel of the plant: derivatives and the fixed-step RK4 with its hybrid events.

Compiled with numba (``cache=True``): pure functions of flat arrays. The layouts are in
``physics.layout``; the public, named API is ``physics.plant.Plant``. Equations: ERRATA §2
(Newton-Euler form of the seed's (1.7)-(1.13) and chapter 2, with the closed-form cable tension).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from physics.layout import (
    A_BUOY, A_GROUND, A_IBAT, A_IMOT, A_LIFT, A_LOADFH, A_LOADGND, A_SF, A_SUBFRAC, A_SURF,
    A_TENSION, A_U1, A_VBUS, A_VM, CHG, EUL, FILL, LANDED, LPOS, LREST, LVEL, NAUX, NRG,
    NX, OMG, POS, ROT, TAUT, VEL, E_CUR, E_WIND,
    P_A_INLET, P_ADDED_MASS, P_B, P_CAP_C, P_CD_INLET, P_CD_LOAD, P_CD_LOAD_AIR, P_CELLS, P_D,
    P_ETA, P_G, P_GROUND_Z, P_GYRO, P_H_LEG, P_HOLD_ATT, P_HOLD_QUAD, P_IXX, P_IYY, P_IZZ,
    P_JTP, P_K_AIR, P_K_GND, P_KE, P_KM, P_L_ARM, P_L_CABLE, P_M, P_M_SHELL, P_MU_GND, P_NG,
    P_R_INT, P_R_LOAD, P_R_PEN, P_RHO_AIR, P_RHO_W, P_RM, P_ROTOR_REACTION, P_V_INT,
)

# LiPo open-circuit voltage per cell against state of charge (typical discharge curve).
_SOC = np.array([0.0, 0.05, 0.10, 0.20, 0.40, 0.60, 0.80, 0.90, 1.00])
_OCV = np.array([3.27, 3.61, 3.69, 3.73, 3.80, 3.87, 3.99, 4.07, 4.20])


@njit(cache=True)
def rotation(phi, th, psi, R):
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(th), math.sin(th)
    cp, sp = math.cos(psi), math.sin(psi)
    R[0, 0] = cp * ct
    R[0, 1] = cp * st * sf - sp * cf
    R[0, 2] = cp * st * cf + sp * sf
    R[1, 0] = sp * ct
    R[1, 1] = sp * st * sf + cp * cf
    R[1, 2] = sp * st * cf - cp * sf
    R[2, 0] = -st
    R[2, 1] = ct * sf
    R[2, 2] = ct * cf


@njit(cache=True)
def ocv(soc, cells):
    s = min(max(soc, 0.0), 1.0)
    for i in range(1, _SOC.shape[0]):
        if s <= _SOC[i]:
            f = (s - _SOC[i - 1]) / (_SOC[i] - _SOC[i - 1])
            return cells * (_OCV[i - 1] + f * (_OCV[i] - _OCV[i - 1]))
    return cells * _OCV[-1]


@njit(cache=True)
def fluid_xyz(env, off, t):
    """Chapter-4 law: speed and azimuth as constants plus three sines, polar angle constant.

    theta is the polar angle from +Z (ERRATA 19), phi the azimuth from +X (East) towards +Y; the
    vector is the velocity of the fluid (blowing *to*). Zero before ``t_on``. Returns (vx, vy, vz)."""
    if t < env[off]:
        return 0.0, 0.0, 0.0
    u = env[off + 1]
    for k in range(3):
        j = off + 2 + 3 * k
        u += env[j] * math.sin(env[j + 1] * t + env[j + 2])
    az = env[off + 11]
    for k in range(3):
        j = off + 12 + 3 * k
        az += env[j] * math.sin(env[j + 1] * t + env[j + 2])
    pol = env[off + 21]
    sp = math.sin(pol)
    return u * sp * math.cos(az), u * sp * math.sin(az), u * math.cos(pol)


@njit(cache=True)
def fluid_velocity(env, off, t, out):
    """:func:`fluid_xyz` into ``out`` (3)."""
    out[0], out[1], out[2] = fluid_xyz(env, off, t)


@njit(cache=True)
def water_at(x, y, wpoly, wstart, wsurf, wbot):
    """Index of the water body containing (x, y), or -1 (even-odd point-in-polygon)."""
    nb = wsurf.shape[0]
    for b in range(nb):
        i0 = wstart[b]
        i1 = wstart[b + 1]
        inside = False
        j = i1 - 1
        for i in range(i0, i1):
            xi, yi = wpoly[i, 0], wpoly[i, 1]
            xj, yj = wpoly[j, 0], wpoly[j, 1]
            if (yi > y) != (yj > y):
                xc = xi + (y - yi) * (xj - xi) / (yj - yi)
                if x < xc:
                    inside = not inside
            j = i
        if inside:
            return b
    return -1


@njit(cache=True)
def cap_volume(h, r):
    """Volume of a spherical cap of height h (0..2r) of a sphere of radius r."""
    if h <= 0.0:
        return 0.0
    if h >= 2.0 * r:
        return 4.0 / 3.0 * math.pi * r ** 3
    return math.pi * h * h * (3.0 * r - h) / 3.0


@njit(cache=True)
def cap_height(v, r):
    """Inverse of :func:`cap_volume` (closed form)."""
    vs = 4.0 / 3.0 * math.pi * r ** 3
    f = min(max(v / vs, 0.0), 1.0)
    return r * (1.0 - 2.0 * math.cos((math.acos(1.0 - 2.0 * f) + math.pi) / 3.0))


@njit(cache=True)
def derivatives(t, x, V, p, env, wpoly, wstart, wsurf, wbot, noise, dx, aux):
    """dx = f(t, x, V). ``aux`` receives tension, bus voltage, currents, ... (layout.A_*).

    Written with scalars only (no temporary arrays): this function runs four to five times per step."""
    for i in range(NX):
        dx[i] = 0.0
    g = p[P_G]
    M = p[P_M]
    Ixx, Iyy, Izz = p[P_IXX], p[P_IYY], p[P_IZZ]
    b, d, l = p[P_B], p[P_D], p[P_L_ARM]
    jtp = p[P_JTP]
    rpen = p[P_R_PEN]
    r = p[P_R_LOAD]
    rho_w = p[P_RHO_W]
    hold_quad = p[P_HOLD_QUAD] > 0.5 or x[LANDED] > 0.5
    hold_att = hold_quad or p[P_HOLD_ATT] > 0.5

    phi, th, psi = x[EUL], x[EUL + 1], x[EUL + 2]
    pr, qr, rr = x[OMG], x[OMG + 1], x[OMG + 2]
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(th), math.sin(th)
    cp, sp = math.cos(psi), math.sin(psi)
    # R = Rz(psi) Ry(theta) Rx(phi), body -> world (ERRATA §2)
    R00 = cp * ct
    R01 = cp * st * sf - sp * cf
    R02 = cp * st * cf + sp * sf
    R10 = sp * ct
    R11 = sp * st * sf + cp * cf
    R12 = sp * st * cf - cp * sf
    R20 = -st
    R21 = ct * sf
    R22 = ct * cf

    # ---- battery and motors (1.13) ----------------------------------------------------------
    cells = p[P_CELLS]
    soc = 1.0 - x[CHG] / p[P_CAP_C]
    e0 = ocv(soc, cells)
    ke, km, eta, ng, rm = p[P_KE], p[P_KM], p[P_ETA], p[P_NG], p[P_RM]
    pwr = 0.0
    for i in range(4):
        vi = min(max(V[i], 0.0), e0)
        im = (vi - ke * ng * x[ROT + i]) / rm
        if im > 0.0:
            pwr += vi * im
    rint = p[P_R_INT]
    disc = e0 * e0 - 4.0 * rint * pwr
    vbus = 0.5 * (e0 + math.sqrt(disc)) if disc > 0.0 else 0.5 * e0
    pwr = 0.0
    domr = 0.0
    for i in range(4):
        vi = min(max(V[i], 0.0), vbus)
        om = x[ROT + i]
        im = (vi - ke * ng * om) / rm
        aux[A_VM + i] = vi
        aux[A_IMOT + i] = im
        if im > 0.0:
            pwr += vi * im
        dom = (-(ke * km * eta * ng * ng / rm) * om - d * om * om + (km * eta * ng / rm) * vi) / jtp
        if om <= 0.0 and dom < 0.0:
            dom = 0.0
        dx[ROT + i] = dom
        sgn = 1.0 if (i % 2 == 0) else -1.0
        domr += sgn * dom
    ibat = pwr / vbus if vbus > 0.0 else 0.0
    dx[CHG] = ibat
    dx[NRG] = pwr
    aux[A_VBUS] = vbus
    aux[A_IBAT] = ibat
    om1, om2_, om3, om4 = x[ROT], x[ROT + 1], x[ROT + 2], x[ROT + 3]
    omr = om1 - om2_ + om3 - om4
    s1, s2, s3, s4 = om1 * om1, om2_ * om2_, om3 * om3, om4 * om4

    U1 = b * (s1 + s2 + s3 + s4)
    U2 = l * b * (s4 - s2)
    U3 = l * b * (s3 - s1)
    U4 = d * (-s1 + s2 - s3 + s4)
    aux[A_U1] = U1

    # ---- quad forces (world) and torques (body) without the cable ---------------------------
    wx, wy, wz = fluid_xyz(env, E_WIND, t)
    Fq0 = U1 * R02
    Fq1 = U1 * R12
    Fq2 = U1 * R22
    Fq2 -= M * g
    kair = p[P_K_AIR]
    rx, ry, rz = wx - x[VEL], wy - x[VEL + 1], wz - x[VEL + 2]
    rn = math.sqrt(rx * rx + ry * ry + rz * rz)
    Fq0 += kair * rn * rx
    Fq1 += kair * rn * ry
    Fq2 += kair * rn * rz
    aux[A_LIFT] = Fq2 + M * g  # upward force besides gravity and the ground (cable added below)

    gyro = p[P_GYRO]
    tq0 = (Iyy - Izz) * qr * rr + gyro * jtp * omr * (-qr) + U2
    tq1 = (Izz - Ixx) * pr * rr + gyro * jtp * omr * pr + U3
    tq2 = (Ixx - Iyy) * pr * qr + U4 - p[P_ROTOR_REACTION] * jtp * domr

    # accelerations with T = 0
    if hold_quad:
        aq0 = 0.0
        aq1 = 0.0
        aq2 = 0.0
        wd0 = 0.0
        wd1 = 0.0
        wd2 = 0.0
    else:
        aq0 = Fq0 / M
        aq1 = Fq1 / M
        aq2 = Fq2 / M
        wd0 = tq0 / Ixx + noise[0]
        wd1 = tq1 / Iyy + noise[1]
        wd2 = tq2 / Izz + noise[2]
        if hold_att:
            wd0 = 0.0
            wd1 = 0.0
            wd2 = 0.0

    # ---- load -------------------------------------------------------------------------------
    mass = p[P_M_SHELL] + rho_w * x[FILL]
    xp0, xp1, xp2 = x[LPOS], x[LPOS + 1], x[LPOS + 2]
    vp0, vp1, vp2 = x[LVEL], x[LVEL + 1], x[LVEL + 2]
    wb = water_at(xp0, xp1, wpoly, wstart, wsurf, wbot)
    if wb >= 0:
        zs = wsurf[wb]
        zg_load = wbot[wb]
        aux[A_SURF] = zs
    else:
        zs = -1e30
        zg_load = p[P_GROUND_Z]
        aux[A_SURF] = np.nan
    h = min(max(zs - (xp2 - r), 0.0), 2.0 * r)
    vsub = cap_volume(h, r)
    vtot = 4.0 / 3.0 * math.pi * r ** 3
    frac = vsub / vtot
    aux[A_SUBFRAC] = frac
    buoy = rho_w * g * vsub
    aux[A_BUOY] = buoy
    madd = p[P_ADDED_MASS] * 0.5 * rho_w * vsub
    meff = mass + madd
    Fp0 = 0.0
    Fp1 = 0.0
    Fp2 = buoy - mass * g
    # water drag (4.1) on the wetted part, relative to the current
    if h > 0.0:
        cx, cy, cz = fluid_xyz(env, E_CUR, t)
        ux, uy, uz = cx - vp0, cy - vp1, cz - vp2
        un = math.sqrt(ux * ux + uy * uy + uz * uz)
        hh = min(h, 2.0 * r)
        c = (r - hh) / r
        c = min(max(c, -1.0), 1.0)
        a_side = r * r * math.acos(c) - (r - hh) * math.sqrt(max(2.0 * r * hh - hh * hh, 0.0))
        a_top = math.pi * r * r if hh >= r else math.pi * (2.0 * r * hh - hh * hh)
        kw = 0.5 * p[P_CD_LOAD] * rho_w * un
        Fp0 += kw * a_side * ux
        Fp1 += kw * a_side * uy
        Fp2 += kw * a_top * uz
    # air drag on the dry part, relative to the wind
    ax_, ay_, az_ = wx - vp0, wy - vp1, wz - vp2
    an = math.sqrt(ax_ * ax_ + ay_ * ay_ + az_ * az_)
    ka = 0.5 * p[P_CD_LOAD_AIR] * p[P_RHO_AIR] * math.pi * r * r * (1.0 - frac) * an
    Fp0 += ka * ax_
    Fp1 += ka * ay_
    Fp2 += ka * az_
    aux[A_LOADFH] = math.sqrt(Fp0 * Fp0 + Fp1 * Fp1)
    # ground under the canister: stiff penalty spring-damper, Coulomb friction (viscous regularised)
    pen = zg_load - (xp2 - r)
    fn = 0.0
    if pen > 0.0:
        kg = p[P_K_GND]
        fn = kg * pen - 2.0 * math.sqrt(kg * meff) * vp2
        if fn < 0.0:
            fn = 0.0
        Fp2 += fn
        mu = p[P_MU_GND]
        vh = math.sqrt(vp0 * vp0 + vp1 * vp1)
        if vh > 1e-12:
            ff = min(mu * fn, 20.0 * mass * vh)
            Fp0 -= ff * vp0 / vh
            Fp1 -= ff * vp1 / vh
    aux[A_LOADGND] = fn
    ap0 = Fp0 / meff
    ap1 = Fp1 / meff
    ap2 = Fp2 / meff
    if x[LREST] > 0.5:  # held by static friction (step-level latch)
        ap0 = 0.0
        ap1 = 0.0

    # ---- cable: closed-form tension (ERRATA §2) ---------------------------------------------
    sB2 = -rpen  # s_B = [0, 0, -r_pen]
    att0 = x[POS] + R02 * sB2
    att1 = x[POS + 1] + R12 * sB2
    att2 = x[POS + 2] + R22 * sB2
    dv0 = xp0 - att0
    dv1 = xp1 - att1
    dv2 = xp2 - att2
    dist = math.sqrt(dv0 ** 2 + dv1 ** 2 + dv2 ** 2)
    # w x s_B  (body)
    wxs0 = qr * sB2
    wxs1 = -pr * sB2
    wxs2 = 0.0
    dd0 = vp0 - (x[VEL] + R00 * wxs0 + R01 * wxs1 + R02 * wxs2)
    dd1 = vp1 - (x[VEL + 1] + R10 * wxs0 + R11 * wxs1 + R12 * wxs2)
    dd2 = vp2 - (x[VEL + 2] + R20 * wxs0 + R21 * wxs1 + R22 * wxs2)
    T = 0.0
    if x[TAUT] > 0.5 and dist > 1e-9:
        n0 = dv0 / dist
        n1 = dv1 / dist
        n2 = dv2 / dist
        # attachment acceleration with T = 0: aq + R (wd x s_B + w x (w x s_B))
        c0 = wd1 * sB2 + (qr * wxs2 - rr * wxs1)
        c1 = -wd0 * sB2 + (rr * wxs0 - pr * wxs2)
        c2 = 0.0 + (pr * wxs1 - qr * wxs0)
        nd0 = 0.0
        nd0 += n0 * (ap0 - (aq0 + R00 * c0 + R01 * c1 + R02 * c2))
        nd0 += n1 * (ap1 - (aq1 + R10 * c0 + R11 * c1 + R12 * c2))
        nd0 += n2 * (ap2 - (aq2 + R20 * c0 + R21 * c1 + R22 * c2))
        vd2 = dd0 ** 2 + dd1 ** 2 + dd2 ** 2
        # body-frame n and s_B x n_B
        nb0 = R00 * n0 + R10 * n1 + R20 * n2
        nb1 = R01 * n0 + R11 * n1 + R21 * n2
        sxn0 = -sB2 * nb1
        sxn1 = sB2 * nb0
        denom = 1.0 / meff
        if not hold_quad:
            denom += 1.0 / M
            if not hold_att:
                denom += sxn0 * sxn0 / Ixx + sxn1 * sxn1 / Iyy
        T = (nd0 + vd2 / dist) / denom
        ap0 -= T * n0 / meff
        ap1 -= T * n1 / meff
        ap2 -= T * n2 / meff
        if not hold_quad:
            aq0 += T * n0 / M
            aq1 += T * n1 / M
            aq2 += T * n2 / M
            if not hold_att:
                wd0 += T * sxn0 / Ixx
                wd1 += T * sxn1 / Iyy
        aux[A_LIFT] += T * n2
    aux[A_TENSION] = T

    # ---- assemble ---------------------------------------------------------------------------
    if not hold_quad:
        dx[POS] = x[VEL]
        dx[POS + 1] = x[VEL + 1]
        dx[POS + 2] = x[VEL + 2]
        dx[VEL] = aq0
        dx[VEL + 1] = aq1
        dx[VEL + 2] = aq2
        # Euler-angle rates: Theta_dot = T_Theta w
        tt = math.tan(th)
        dx[EUL] = pr + sf * tt * qr + cf * tt * rr
        dx[EUL + 1] = cf * qr - sf * rr
        dx[EUL + 2] = (sf * qr + cf * rr) / ct
        dx[OMG] = wd0
        dx[OMG + 1] = wd1
        dx[OMG + 2] = wd2
    dx[LPOS] = x[LVEL]
    dx[LPOS + 1] = x[LVEL + 1]
    dx[LPOS + 2] = x[LVEL + 2]
    dx[LVEL] = ap0
    dx[LVEL + 1] = ap1
    dx[LVEL + 2] = ap2
    if x[LREST] > 0.5:
        dx[LPOS] = 0.0
        dx[LPOS + 1] = 0.0

    # specific force (accelerometer) in body axes: R^T (a - g)
    sf0 = aq0
    sf1 = aq1
    sf2 = aq2 + g
    if hold_quad:
        sf0 = 0.0
        sf1 = 0.0
        sf2 = g
    aux[A_SF] = R00 * sf0 + R10 * sf1 + R20 * sf2
    aux[A_SF + 1] = R01 * sf0 + R11 * sf1 + R21 * sf2
    aux[A_SF + 2] = R02 * sf0 + R12 * sf1 + R22 * sf2

    # ---- canister fill: orifice law through the bottom inlet ------------------------------------
    vint = p[P_V_INT]
    head_out = zs - (xp2 - r)  # depth of the inlet below the surface
    if head_out > 0.0 and x[FILL] < vint:
        h_in = cap_height(x[FILL], r)
        dh = head_out - h_in
        if dh > 0.0:
            dx[FILL] = p[P_CD_INLET] * p[P_A_INLET] * math.sqrt(2.0 * g * dh)
    # ground height under the quad
    wq = water_at(x[POS], x[POS + 1], wpoly, wstart, wsurf, wbot)
    aux[A_GROUND] = wsurf[wq] if wq >= 0 else p[P_GROUND_Z]


@njit(cache=True)
def _impulse_taut(x, p, R, wpoly, wstart, wsurf):
    """Make the relative velocity along the cable zero with an impulse along it (momentum-conserving),
    after projecting the load onto |d| = L. The load's inertia includes the added mass of its wetted
    part, as in :func:`derivatives`. Returns the impulse (>= 0 pulls the pair together)."""
    rpen = p[P_R_PEN]
    L = p[P_L_CABLE]
    M = p[P_M]
    Ixx, Iyy = p[P_IXX], p[P_IYY]
    hold_quad = p[P_HOLD_QUAD] > 0.5 or x[LANDED] > 0.5
    hold_att = hold_quad or p[P_HOLD_ATT] > 0.5
    sB2 = -rpen
    att0 = x[POS] + R[0, 2] * sB2
    att1 = x[POS + 1] + R[1, 2] * sB2
    att2 = x[POS + 2] + R[2, 2] * sB2
    dv0 = x[LPOS] - att0
    dv1 = x[LPOS + 1] - att1
    dv2 = x[LPOS + 2] - att2
    dist = math.sqrt(dv0 ** 2 + dv1 ** 2 + dv2 ** 2)
    if dist < 1e-12:
        return 0.0
    n0 = dv0 / dist
    n1 = dv1 / dist
    n2 = dv2 / dist
    # project the load onto the sphere |d| = L
    x[LPOS] = att0 + L * n0
    x[LPOS + 1] = att1 + L * n1
    x[LPOS + 2] = att2 + L * n2
    pr, qr = x[OMG], x[OMG + 1]
    wxs0 = qr * sB2
    wxs1 = -pr * sB2
    vrel = 0.0
    vrel += n0 * (x[LVEL] - (x[VEL] + R[0, 0] * wxs0 + R[0, 1] * wxs1))
    vrel += n1 * (x[LVEL + 1] - (x[VEL + 1] + R[1, 0] * wxs0 + R[1, 1] * wxs1))
    vrel += n2 * (x[LVEL + 2] - (x[VEL + 2] + R[2, 0] * wxs0 + R[2, 1] * wxs1))
    mass = p[P_M_SHELL] + p[P_RHO_W] * x[FILL]
    wb = water_at(x[LPOS], x[LPOS + 1], wpoly, wstart, wsurf, wsurf) if wsurf.shape[0] > 0 else -1
    if wb >= 0:
        r = p[P_R_LOAD]
        h = min(max(wsurf[wb] - (x[LPOS + 2] - r), 0.0), 2.0 * r)
        mass += p[P_ADDED_MASS] * 0.5 * p[P_RHO_W] * cap_volume(h, r)
    nb0 = R[0, 0] * n0 + R[1, 0] * n1 + R[2, 0] * n2
    nb1 = R[0, 1] * n0 + R[1, 1] * n1 + R[2, 1] * n2
    sxn0 = -sB2 * nb1
    sxn1 = sB2 * nb0
    denom = 1.0 / mass
    if not hold_quad:
        denom += 1.0 / M
        if not hold_att:
            denom += sxn0 * sxn0 / Ixx + sxn1 * sxn1 / Iyy
    J = vrel / denom
    x[LVEL] -= J * n0 / mass
    x[LVEL + 1] -= J * n1 / mass
    x[LVEL + 2] -= J * n2 / mass
    if not hold_quad:
        x[VEL] += J * n0 / M
        x[VEL + 1] += J * n1 / M
        x[VEL + 2] += J * n2 / M
        if not hold_att:
            x[OMG] += J * sxn0 / Ixx
            x[OMG + 1] += J * sxn1 / Iyy
    return J


@njit(cache=True, inline='always')
def _rk4_plain(t, x0, k1, h, V, p, env, wpoly, wstart, wsurf, wbot, noise, out, aux, buf):
    """Classical RK4 step of size h from x0 (k1 = f(t, x0) given) into ``out``; buf[0:4] scratch."""
    k2 = buf[0]
    k3 = buf[1]
    k4 = buf[2]
    xs = buf[3]
    for i in range(NX):
        xs[i] = x0[i] + 0.5 * h * k1[i]
    derivatives(t + 0.5 * h, xs, V, p, env, wpoly, wstart, wsurf, wbot, noise, k2, aux)
    for i in range(NX):
        xs[i] = x0[i] + 0.5 * h * k2[i]
    derivatives(t + 0.5 * h, xs, V, p, env, wpoly, wstart, wsurf, wbot, noise, k3, aux)
    for i in range(NX):
        xs[i] = x0[i] + h * k3[i]
    derivatives(t + h, xs, V, p, env, wpoly, wstart, wsurf, wbot, noise, k4, aux)
    for i in range(NX):
        out[i] = x0[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True, inline='always')
def _clamp(x, p):
    """Rotor speeds stay >= 0, the fill at most the canister's volume."""
    for i in range(4):
        if x[ROT + i] < 0.0:
            x[ROT + i] = 0.0
    vint = p[P_V_INT]
    if x[FILL] > vint:
        x[FILL] = vint


@njit(cache=True, inline='always')
def _cable_dist(x, p, R):
    """Attachment-to-load distance |d| (R: scratch, left holding the rotation of x)."""
    rotation(x[EUL], x[EUL + 1], x[EUL + 2], R)
    sB2 = -p[P_R_PEN]
    dist2 = 0.0
    for k in range(3):
        dk = x[LPOS + k] - (x[POS + k] + R[k, 2] * sB2)
        dist2 += dk * dk
    return math.sqrt(dist2)


@njit(cache=True)
def _rk4_core(t, V, dt, p, env, wpoly, wstart, wsurf, wbot, noise, xout, aux, k1, have_k1, buf, R):
    """One fixed step in place on ``xout`` (the state at ``t``).

    ``k1`` holds f(t, xout) (and ``aux`` its outputs) when ``have_k1``; on return it holds
    f(t + dt, xout) for the new state, so consecutive steps evaluate the derivatives four times,
    not six. ``buf`` is (7, NX) scratch, ``R`` (3, 3) scratch."""
    x0 = buf[4]
    k10 = buf[5]
    xe = buf[6]
    # mode switches decided on the state at the start of the step
    if not have_k1:
        derivatives(t, xout, V, p, env, wpoly, wstart, wsurf, wbot, noise, k1, aux)
    if xout[TAUT] > 0.5 and aux[A_TENSION] < 0.0:
        xout[TAUT] = 0.0  # the cable goes slack
        derivatives(t, xout, V, p, env, wpoly, wstart, wsurf, wbot, noise, k1, aux)
    if xout[LANDED] > 0.5 and aux[A_LIFT] > p[P_M] * p[P_G]:
        xout[LANDED] = 0.0  # take-off: thrust (and cable) lift more than the weight
        derivatives(t, xout, V, p, env, wpoly, wstart, wsurf, wbot, noise, k1, aux)
    if xout[LREST] > 0.5 and (aux[A_LOADGND] <= 0.0 or aux[A_LOADFH] > p[P_MU_GND] * aux[A_LOADGND]
                              or aux[A_TENSION] > 0.0):
        xout[LREST] = 0.0
        derivatives(t, xout, V, p, env, wpoly, wstart, wsurf, wbot, noise, k1, aux)
    if xout[TAUT] > 0.5:
        _rk4_plain(t, xout, k1, dt, V, p, env, wpoly, wstart, wsurf, wbot, noise, xout, aux, buf)
    else:  # keep the start of the step for locating a slack -> taut event
        for i in range(NX):
            x0[i] = xout[i]
            k10[i] = k1[i]
        _rk4_plain(t, x0, k10, dt, V, p, env, wpoly, wstart, wsurf, wbot, noise, xout, aux, buf)
    _clamp(xout, p)
    # ---- events -----------------------------------------------------------------------------
    L = p[P_L_CABLE]
    d1 = _cable_dist(xout, p, R)
    if xout[TAUT] > 0.5:
        _impulse_taut(xout, p, R, wpoly, wstart, wsurf)  # constraint projection (removes integration drift)
    elif d1 > L:
        # slack -> taut: the cable snaps taut, an inelastic jerk conserving the pair's momentum.
        # Locate the instant |d| = L inside the step (Illinois regula falsi on RK4 sub-steps from the
        # step start), apply the jerk there and integrate the rest of the step on the taut branch.
        d0 = _cable_dist(x0, p, R)
        if d0 < L:
            lo, flo, hi, fhi = 0.0, d0 - L, dt, d1 - L
            side = 0
            for _ in range(40):
                tau = lo - flo * (hi - lo) / (fhi - flo)
                _rk4_plain(t, x0, k10, tau, V, p, env, wpoly, wstart, wsurf, wbot, noise, xe, aux, buf)
                fe = _cable_dist(xe, p, R) - L
                if abs(fe) < 1e-13 or hi - lo < 1e-15:
                    break
                if fe > 0.0:
                    hi, fhi = tau, fe
                    if side == 1:
                        flo *= 0.5
                    side = 1
                else:
                    lo, flo = tau, fe
                    if side == -1:
                        fhi *= 0.5
                    side = -1
            _clamp(xe, p)
            rotation(xe[EUL], xe[EUL + 1], xe[EUL + 2], R)
            J = _impulse_taut(xe, p, R, wpoly, wstart, wsurf)
            if J >= 0.0:
                xe[TAUT] = 1.0
            derivatives(t + tau, xe, V, p, env, wpoly, wstart, wsurf, wbot, noise, k1, aux)
            _rk4_plain(t + tau, xe, k1, dt - tau, V, p, env, wpoly, wstart, wsurf, wbot, noise, xout, aux, buf)
            _clamp(xout, p)
            rotation(xout[EUL], xout[EUL + 1], xout[EUL + 2], R)
            if xout[TAUT] > 0.5:
                _impulse_taut(xout, p, R, wpoly, wstart, wsurf)
        else:  # already beyond L at the start (a state set by hand): jerk at the end of the step
            J = _impulse_taut(xout, p, R, wpoly, wstart, wsurf)
            if J >= 0.0:
                xout[TAUT] = 1.0
    # quad touchdown: legs reach the ground (or the water surface)
    derivatives(t + dt, xout, V, p, env, wpoly, wstart, wsurf, wbot, noise, k1, aux)
    changed = False
    zg = aux[A_GROUND]
    hleg = p[P_H_LEG]
    if xout[LANDED] < 0.5 and p[P_HOLD_QUAD] < 0.5 and xout[POS + 2] - hleg <= zg and xout[VEL + 2] <= 0.0:
        changed = True
        xout[POS + 2] = zg + hleg
        for k in range(3):
            xout[VEL + k] = 0.0
            xout[OMG + k] = 0.0
        xout[EUL] = 0.0
        xout[EUL + 1] = 0.0
        if aux[A_LIFT] <= p[P_M] * p[P_G]:
            xout[LANDED] = 1.0
        if xout[TAUT] > 0.5:
            rotation(0.0, 0.0, xout[EUL + 2], R)
            _impulse_taut(xout, p, R, wpoly, wstart, wsurf)
    # canister static friction latch
    if xout[LREST] < 0.5 and aux[A_LOADGND] > 0.0:
        vh = math.sqrt(xout[LVEL] ** 2 + xout[LVEL + 1] ** 2)
        if vh < 1e-3 and aux[A_LOADFH] <= p[P_MU_GND] * aux[A_LOADGND] and xout[TAUT] < 0.5:
            changed = True
            xout[LREST] = 1.0
            xout[LVEL] = 0.0
            xout[LVEL + 1] = 0.0
    # wrap yaw to (-pi, pi]
    psi = xout[EUL + 2]
    if psi > math.pi or psi <= -math.pi:
        changed = True
        xout[EUL + 2] = psi - 2.0 * math.pi * math.floor((psi + math.pi) / (2.0 * math.pi))
    if changed:  # otherwise k1/aux already describe the final state
        derivatives(t + dt, xout, V, p, env, wpoly, wstart, wsurf, wbot, noise, k1, aux)
    # a taut cable whose tension has turned negative goes slack now, so that every returned state
    # satisfies "taut => tension >= 0" (the next step would switch it at its start anyway: the
    # trajectory is the same)
    if xout[TAUT] > 0.5 and aux[A_TENSION] < 0.0:
        xout[TAUT] = 0.0
        derivatives(t + dt, xout, V, p, env, wpoly, wstart, wsurf, wbot, noise, k1, aux)


@njit(cache=True)
def rk4_step(t, x, V, dt, p, env, wpoly, wstart, wsurf, wbot, noise, xout, aux):
    """One fixed step: mode switches at the start, RK4, then the hybrid events at the end.
    ``xout`` receives the new state, ``aux`` the outputs at it."""
    for i in range(NX):
        xout[i] = x[i]
    k1 = np.empty(NX)
    buf = np.empty((7, NX))
    R = np.empty((3, 3))
    _rk4_core(t, V, dt, p, env, wpoly, wstart, wsurf, wbot, noise, xout, aux, k1, False, buf, R)


@njit(cache=True)
def rk4_steps(t, x, V, dt, n, p, env, wpoly, wstart, wsurf, wbot, noise, xout, aux):
    """``n`` steps with constant voltages (the physics steps between two control ticks)."""
    for i in range(NX):
        xout[i] = x[i]
    k1 = np.empty(NX)
    buf = np.empty((7, NX))
    R = np.empty((3, 3))
    for j in range(n):
        _rk4_core(t, V, dt, p, env, wpoly, wstart, wsurf, wbot, noise, xout, aux, k1, j > 0, buf, R)
        t += dt
    return t


def empty_aux() -> np.ndarray:
    return np.zeros(NAUX)
