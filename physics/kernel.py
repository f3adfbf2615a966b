"""Numerical kernel of the plant: derivatives and the fixed-step RK4 with its hybrid events.

Compiled with numba (``cache=True``): pure functions of flat arrays. The layouts are in
``physics.layout``; the public, named API is ``physics.plant.Plant``. Equations: ERRATA §2
(Newton-Euler form of the seed's (1.7)-(1.13) and chapter 2, with the closed-form cable tension).
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

import numpy as np

from physics.geometry import inside
from physics.jit import kernel
from physics.layout import AUX, ENV, LAW, P, X

# LiPo open-circuit voltage per cell against state of charge (typical discharge curve).
_SOC = np.array([0.0, 0.05, 0.10, 0.20, 0.40, 0.60, 0.80, 0.90, 1.00])
_OCV = np.array([3.27, 3.61, 3.69, 3.73, 3.80, 3.87, 3.99, 4.07, 4.20])


@kernel
def noise_index(t, sample_time):
    """Which held angular-acceleration noise sample acts at time ``t`` (s): sample k holds over
    [k T, (k + 1) T) for the sample time T (a tolerance of 1e-9 T at the boundaries)."""
    return int(math.floor(t / sample_time + 1e-9))


@kernel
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


@kernel
def ocv(soc, cells):
    s = min(max(soc, 0.0), 1.0)
    for i in range(1, _SOC.shape[0]):
        if s <= _SOC[i]:
            f = (s - _SOC[i - 1]) / (_SOC[i] - _SOC[i - 1])
            return cells * (_OCV[i - 1] + f * (_OCV[i] - _OCV[i - 1]))
    return cells * _OCV[-1]


@kernel
def fluid_xyz(env, off, t):
    """Chapter-4 law: speed and azimuth as constants plus three sines, polar angle constant.

    theta is the polar angle from +Z (ERRATA 19), phi the azimuth from +X (East) towards +Y; the
    vector is the velocity of the fluid (blowing *to*). Zero before ``t_on``. Returns (vx, vy, vz)."""
    if t < env[off + LAW.T_ON]:
        return 0.0, 0.0, 0.0
    u = env[off + LAW.SPEED]
    for k in range(3):
        j = off + LAW.SPEED_SINES + 3 * k
        u += env[j] * math.sin(env[j + 1] * t + env[j + 2])
    az = env[off + LAW.AZ]
    for k in range(3):
        j = off + LAW.AZ_SINES + 3 * k
        az += env[j] * math.sin(env[j + 1] * t + env[j + 2])
    pol = env[off + LAW.POLAR]
    sp = math.sin(pol)
    return u * sp * math.cos(az), u * sp * math.sin(az), u * math.cos(pol)


@kernel
def fluid_velocity(env, off, t, out):
    """:func:`fluid_xyz` into ``out`` (3)."""
    out[0], out[1], out[2] = fluid_xyz(env, off, t)


@kernel
def water_at(x, y, wpoly, wstart, wsurf, wbot):
    """Index of the water body containing (x, y), or -1."""
    for b in range(wsurf.shape[0]):
        if inside(x, y, wpoly, wstart[b], wstart[b + 1]):
            return b
    return -1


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


@kernel
def derivatives(t, x, V, p, env, wpoly, wstart, wsurf, wbot, noise, dx, aux):
    """dx = f(t, x, V). ``aux`` receives tension, bus voltage, currents, ... (layout.A_*).

    Written with scalars only (no temporary arrays): this function runs four to five times per step."""
    for i in range(X.SIZE):
        dx[i] = 0.0
    g = p[P.G]
    M = p[P.M]
    Ixx, Iyy, Izz = p[P.IXX], p[P.IYY], p[P.IZZ]
    b, d, l = p[P.B], p[P.D], p[P.L_ARM]
    jtp = p[P.JTP]
    rpen = p[P.R_PEN]
    r = p[P.R_LOAD]
    rho_w = p[P.RHO_W]
    hold_quad = p[P.HOLD_QUAD] > 0.5 or x[X.LANDED] > 0.5
    hold_att = hold_quad or p[P.HOLD_ATT] > 0.5

    phi, th, psi = x[X.EUL], x[X.EUL + 1], x[X.EUL + 2]
    pr, qr, rr = x[X.OMG], x[X.OMG + 1], x[X.OMG + 2]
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
    cells = p[P.CELLS]
    soc = 1.0 - x[X.CHG] / p[P.CAP_C]
    e0 = ocv(soc, cells)
    ke, km, eta, ng, rm = p[P.KE], p[P.KM], p[P.ETA], p[P.NG], p[P.RM]
    pwr = 0.0
    for i in range(4):
        vi = min(max(V[i], 0.0), e0)
        im = (vi - ke * ng * x[X.ROT + i]) / rm
        if im > 0.0:
            pwr += vi * im
    rint = p[P.R_INT]
    disc = e0 * e0 - 4.0 * rint * pwr
    vbus = 0.5 * (e0 + math.sqrt(disc)) if disc > 0.0 else 0.5 * e0
    pwr = 0.0
    domr = 0.0
    for i in range(4):
        vi = min(max(V[i], 0.0), vbus)
        om = x[X.ROT + i]
        im = (vi - ke * ng * om) / rm
        aux[AUX.VM + i] = vi
        aux[AUX.IMOT + i] = im
        if im > 0.0:
            pwr += vi * im
        dom = (-(ke * km * eta * ng * ng / rm) * om - d * om * om + (km * eta * ng / rm) * vi) / jtp
        if om <= 0.0 and dom < 0.0:
            dom = 0.0
        dx[X.ROT + i] = dom
        sgn = 1.0 if (i % 2 == 0) else -1.0
        domr += sgn * dom
    ibat = pwr / vbus if vbus > 0.0 else 0.0
    dx[X.CHG] = ibat
    dx[X.NRG] = pwr
    aux[AUX.VBUS] = vbus
    aux[AUX.IBAT] = ibat
    om1, om2_, om3, om4 = x[X.ROT], x[X.ROT + 1], x[X.ROT + 2], x[X.ROT + 3]
    omr = om1 - om2_ + om3 - om4
    s1, s2, s3, s4 = om1 * om1, om2_ * om2_, om3 * om3, om4 * om4

    U1 = b * (s1 + s2 + s3 + s4)
    U2 = l * b * (s4 - s2)
    U3 = l * b * (s3 - s1)
    U4 = d * (-s1 + s2 - s3 + s4)
    aux[AUX.U1] = U1

    # ---- quad forces (world) and torques (body) without the cable ---------------------------
    wx, wy, wz = fluid_xyz(env, ENV.WIND, t)
    Fq0 = U1 * R02
    Fq1 = U1 * R12
    Fq2 = U1 * R22
    Fq2 -= M * g
    kair = p[P.K_AIR]
    rx, ry, rz = wx - x[X.VEL], wy - x[X.VEL + 1], wz - x[X.VEL + 2]
    rn = math.sqrt(rx * rx + ry * ry + rz * rz)
    Fq0 += kair * rn * rx
    Fq1 += kair * rn * ry
    Fq2 += kair * rn * rz
    aux[AUX.LIFT] = Fq2 + M * g  # upward force besides gravity and the ground (cable added below)

    gyro = p[P.GYRO]
    tq0 = (Iyy - Izz) * qr * rr + gyro * jtp * omr * (-qr) + U2
    tq1 = (Izz - Ixx) * pr * rr + gyro * jtp * omr * pr + U3
    tq2 = (Ixx - Iyy) * pr * qr + U4 - p[P.ROTOR_REACTION] * jtp * domr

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
    mass = p[P.M_SHELL] + rho_w * x[X.FILL]
    xp0, xp1, xp2 = x[X.LPOS], x[X.LPOS + 1], x[X.LPOS + 2]
    vp0, vp1, vp2 = x[X.LVEL], x[X.LVEL + 1], x[X.LVEL + 2]
    wb = water_at(xp0, xp1, wpoly, wstart, wsurf, wbot)
    if wb >= 0:
        zs = wsurf[wb]
        zg_load = wbot[wb]
        aux[AUX.SURF] = zs
    else:
        zs = -1e30
        zg_load = p[P.GROUND_Z]
        aux[AUX.SURF] = np.nan
    h = min(max(zs - (xp2 - r), 0.0), 2.0 * r)
    vsub = cap_volume(h, r)
    vtot = 4.0 / 3.0 * math.pi * r ** 3
    frac = vsub / vtot
    aux[AUX.SUBFRAC] = frac
    buoy = rho_w * g * vsub
    aux[AUX.BUOY] = buoy
    madd = p[P.ADDED_MASS] * 0.5 * rho_w * vsub
    meff = mass + madd
    Fp0 = 0.0
    Fp1 = 0.0
    Fp2 = buoy - mass * g
    # water drag (4.1) on the wetted part, relative to the current
    if h > 0.0:
        cx, cy, cz = fluid_xyz(env, ENV.CUR, t)
        ux, uy, uz = cx - vp0, cy - vp1, cz - vp2
        un = math.sqrt(ux * ux + uy * uy + uz * uz)
        hh = min(h, 2.0 * r)
        c = (r - hh) / r
        c = min(max(c, -1.0), 1.0)
        a_side = r * r * math.acos(c) - (r - hh) * math.sqrt(max(2.0 * r * hh - hh * hh, 0.0))
        a_top = math.pi * r * r if hh >= r else math.pi * (2.0 * r * hh - hh * hh)
        kw = 0.5 * p[P.CD_LOAD] * rho_w * un
        Fp0 += kw * a_side * ux
        Fp1 += kw * a_side * uy
        Fp2 += kw * a_top * uz
    # air drag on the dry part, relative to the wind
    ax_, ay_, az_ = wx - vp0, wy - vp1, wz - vp2
    an = math.sqrt(ax_ * ax_ + ay_ * ay_ + az_ * az_)
    ka = 0.5 * p[P.CD_LOAD_AIR] * p[P.RHO_AIR] * math.pi * r * r * (1.0 - frac) * an
    Fp0 += ka * ax_
    Fp1 += ka * ay_
    Fp2 += ka * az_
    aux[AUX.LOADFH] = math.sqrt(Fp0 * Fp0 + Fp1 * Fp1)
    # ground under the canister: stiff penalty spring-damper, Coulomb friction (viscous regularised)
    pen = zg_load - (xp2 - r)
    fn = 0.0
    if pen > 0.0:
        kg = p[P.K_GND]
        fn = kg * pen - 2.0 * math.sqrt(kg * meff) * vp2
        if fn < 0.0:
            fn = 0.0
        Fp2 += fn
        mu = p[P.MU_GND]
        vh = math.sqrt(vp0 * vp0 + vp1 * vp1)
        if vh > 1e-12:
            ff = min(mu * fn, 20.0 * mass * vh)
            Fp0 -= ff * vp0 / vh
            Fp1 -= ff * vp1 / vh
    aux[AUX.LOADGND] = fn
    ap0 = Fp0 / meff
    ap1 = Fp1 / meff
    ap2 = Fp2 / meff
    if x[X.LREST] > 0.5:  # held by static friction (step-level latch)
        ap0 = 0.0
        ap1 = 0.0

    # ---- cable: closed-form tension (ERRATA §2) ---------------------------------------------
    sB2 = -rpen  # s_B = [0, 0, -r_pen]
    att0 = x[X.POS] + R02 * sB2
    att1 = x[X.POS + 1] + R12 * sB2
    att2 = x[X.POS + 2] + R22 * sB2
    dv0 = xp0 - att0
    dv1 = xp1 - att1
    dv2 = xp2 - att2
    dist = math.sqrt(dv0 ** 2 + dv1 ** 2 + dv2 ** 2)
    # w x s_B  (body)
    wxs0 = qr * sB2
    wxs1 = -pr * sB2
    wxs2 = 0.0
    dd0 = vp0 - (x[X.VEL] + R00 * wxs0 + R01 * wxs1 + R02 * wxs2)
    dd1 = vp1 - (x[X.VEL + 1] + R10 * wxs0 + R11 * wxs1 + R12 * wxs2)
    dd2 = vp2 - (x[X.VEL + 2] + R20 * wxs0 + R21 * wxs1 + R22 * wxs2)
    T = 0.0
    if x[X.TAUT] > 0.5 and dist > 1e-9:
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
        aux[AUX.LIFT] += T * n2
    aux[AUX.TENSION] = T

    # ---- assemble ---------------------------------------------------------------------------
    if not hold_quad:
        dx[X.POS] = x[X.VEL]
        dx[X.POS + 1] = x[X.VEL + 1]
        dx[X.POS + 2] = x[X.VEL + 2]
        dx[X.VEL] = aq0
        dx[X.VEL + 1] = aq1
        dx[X.VEL + 2] = aq2
        # Euler-angle rates: Theta_dot = T_Theta w
        tt = math.tan(th)
        dx[X.EUL] = pr + sf * tt * qr + cf * tt * rr
        dx[X.EUL + 1] = cf * qr - sf * rr
        dx[X.EUL + 2] = (sf * qr + cf * rr) / ct
        dx[X.OMG] = wd0
        dx[X.OMG + 1] = wd1
        dx[X.OMG + 2] = wd2
    dx[X.LPOS] = x[X.LVEL]
    dx[X.LPOS + 1] = x[X.LVEL + 1]
    dx[X.LPOS + 2] = x[X.LVEL + 2]
    dx[X.LVEL] = ap0
    dx[X.LVEL + 1] = ap1
    dx[X.LVEL + 2] = ap2
    if x[X.LREST] > 0.5:
        dx[X.LPOS] = 0.0
        dx[X.LPOS + 1] = 0.0

    # specific force (accelerometer) in body axes: R^T (a - g)
    sf0 = aq0
    sf1 = aq1
    sf2 = aq2 + g
    if hold_quad:
        sf0 = 0.0
        sf1 = 0.0
        sf2 = g
    aux[AUX.SF] = R00 * sf0 + R10 * sf1 + R20 * sf2
    aux[AUX.SF + 1] = R01 * sf0 + R11 * sf1 + R21 * sf2
    aux[AUX.SF + 2] = R02 * sf0 + R12 * sf1 + R22 * sf2

    # ---- canister fill: orifice law through the bottom inlet ------------------------------------
    vint = p[P.V_INT]
    head_out = zs - (xp2 - r)  # depth of the inlet below the surface
    if head_out > 0.0 and x[X.FILL] < vint:
        h_in = cap_height(x[X.FILL], r)
        dh = head_out - h_in
        if dh > 0.0:
            dx[X.FILL] = p[P.CD_INLET] * p[P.A_INLET] * math.sqrt(2.0 * g * dh)
    # ground height under the quad
    wq = water_at(x[X.POS], x[X.POS + 1], wpoly, wstart, wsurf, wbot)
    aux[AUX.GROUND] = wsurf[wq] if wq >= 0 else p[P.GROUND_Z]


@kernel
def _impulse_taut(x, p, R, wpoly, wstart, wsurf):
    """Make the relative velocity along the cable zero with an impulse along it (momentum-conserving),
    after projecting the load onto |d| = L. The load's inertia includes the added mass of its wetted
    part, as in :func:`derivatives`. Returns the impulse (>= 0 pulls the pair together)."""
    rpen = p[P.R_PEN]
    L = p[P.L_CABLE]
    M = p[P.M]
    Ixx, Iyy = p[P.IXX], p[P.IYY]
    hold_quad = p[P.HOLD_QUAD] > 0.5 or x[X.LANDED] > 0.5
    hold_att = hold_quad or p[P.HOLD_ATT] > 0.5
    sB2 = -rpen
    att0 = x[X.POS] + R[0, 2] * sB2
    att1 = x[X.POS + 1] + R[1, 2] * sB2
    att2 = x[X.POS + 2] + R[2, 2] * sB2
    dv0 = x[X.LPOS] - att0
    dv1 = x[X.LPOS + 1] - att1
    dv2 = x[X.LPOS + 2] - att2
    dist = math.sqrt(dv0 ** 2 + dv1 ** 2 + dv2 ** 2)
    if dist < 1e-12:
        return 0.0
    n0 = dv0 / dist
    n1 = dv1 / dist
    n2 = dv2 / dist
    # project the load onto the sphere |d| = L
    x[X.LPOS] = att0 + L * n0
    x[X.LPOS + 1] = att1 + L * n1
    x[X.LPOS + 2] = att2 + L * n2
    pr, qr = x[X.OMG], x[X.OMG + 1]
    wxs0 = qr * sB2
    wxs1 = -pr * sB2
    vrel = 0.0
    vrel += n0 * (x[X.LVEL] - (x[X.VEL] + R[0, 0] * wxs0 + R[0, 1] * wxs1))
    vrel += n1 * (x[X.LVEL + 1] - (x[X.VEL + 1] + R[1, 0] * wxs0 + R[1, 1] * wxs1))
    vrel += n2 * (x[X.LVEL + 2] - (x[X.VEL + 2] + R[2, 0] * wxs0 + R[2, 1] * wxs1))
    mass = p[P.M_SHELL] + p[P.RHO_W] * x[X.FILL]
    wb = water_at(x[X.LPOS], x[X.LPOS + 1], wpoly, wstart, wsurf, wsurf) if wsurf.shape[0] > 0 else -1
    if wb >= 0:
        r = p[P.R_LOAD]
        h = min(max(wsurf[wb] - (x[X.LPOS + 2] - r), 0.0), 2.0 * r)
        mass += p[P.ADDED_MASS] * 0.5 * p[P.RHO_W] * cap_volume(h, r)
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
    x[X.LVEL] -= J * n0 / mass
    x[X.LVEL + 1] -= J * n1 / mass
    x[X.LVEL + 2] -= J * n2 / mass
    if not hold_quad:
        x[X.VEL] += J * n0 / M
        x[X.VEL + 1] += J * n1 / M
        x[X.VEL + 2] += J * n2 / M
        if not hold_att:
            x[X.OMG] += J * sxn0 / Ixx
            x[X.OMG + 1] += J * sxn1 / Iyy
    return J


@kernel(inline="always")
def _rk4_plain(t, x0, k1, h, V, p, env, wpoly, wstart, wsurf, wbot, noise, out, aux, buf):
    """Classical RK4 step of size h from x0 (k1 = f(t, x0) given) into ``out``; buf[0:4] scratch."""
    k2 = buf[0]
    k3 = buf[1]
    k4 = buf[2]
    xs = buf[3]
    for i in range(X.SIZE):
        xs[i] = x0[i] + 0.5 * h * k1[i]
    derivatives(t + 0.5 * h, xs, V, p, env, wpoly, wstart, wsurf, wbot, noise, k2, aux)
    for i in range(X.SIZE):
        xs[i] = x0[i] + 0.5 * h * k2[i]
    derivatives(t + 0.5 * h, xs, V, p, env, wpoly, wstart, wsurf, wbot, noise, k3, aux)
    for i in range(X.SIZE):
        xs[i] = x0[i] + h * k3[i]
    derivatives(t + h, xs, V, p, env, wpoly, wstart, wsurf, wbot, noise, k4, aux)
    for i in range(X.SIZE):
        out[i] = x0[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@kernel(inline="always")
def _clamp(x, p):
    """Rotor speeds stay >= 0, the fill at most the canister's volume."""
    for i in range(4):
        if x[X.ROT + i] < 0.0:
            x[X.ROT + i] = 0.0
    vint = p[P.V_INT]
    if x[X.FILL] > vint:
        x[X.FILL] = vint


@kernel(inline="always")
def _cable_dist(x, p, R):
    """Attachment-to-load distance |d| (R: scratch, left holding the rotation of x)."""
    rotation(x[X.EUL], x[X.EUL + 1], x[X.EUL + 2], R)
    sB2 = -p[P.R_PEN]
    dist2 = 0.0
    for k in range(3):
        dk = x[X.LPOS + k] - (x[X.POS + k] + R[k, 2] * sB2)
        dist2 += dk * dk
    return math.sqrt(dist2)


@kernel
def _rk4_core(t, V, dt, p, env, wpoly, wstart, wsurf, wbot, noise, xout, aux, k1, have_k1, buf, R):
    """One fixed step in place on ``xout`` (the state at ``t``).

    ``k1`` holds f(t, xout) (and ``aux`` its outputs) when ``have_k1``; on return it holds
    f(t + dt, xout) for the new state, so consecutive steps evaluate the derivatives four times,
    not six. ``buf`` is (7, X.SIZE) scratch, ``R`` (3, 3) scratch."""
    x0 = buf[4]
    k10 = buf[5]
    xe = buf[6]
    # mode switches decided on the state at the start of the step
    if not have_k1:
        derivatives(t, xout, V, p, env, wpoly, wstart, wsurf, wbot, noise, k1, aux)
    if xout[X.TAUT] > 0.5 and aux[AUX.TENSION] < 0.0:
        xout[X.TAUT] = 0.0  # the cable goes slack
        derivatives(t, xout, V, p, env, wpoly, wstart, wsurf, wbot, noise, k1, aux)
    if xout[X.LANDED] > 0.5 and aux[AUX.LIFT] > p[P.M] * p[P.G]:
        xout[X.LANDED] = 0.0  # take-off: thrust (and cable) lift more than the weight
        derivatives(t, xout, V, p, env, wpoly, wstart, wsurf, wbot, noise, k1, aux)
    if xout[X.LREST] > 0.5 and (aux[AUX.LOADGND] <= 0.0 or aux[AUX.LOADFH] > p[P.MU_GND] * aux[AUX.LOADGND]
                              or aux[AUX.TENSION] > 0.0):
        xout[X.LREST] = 0.0
        derivatives(t, xout, V, p, env, wpoly, wstart, wsurf, wbot, noise, k1, aux)
    if xout[X.TAUT] > 0.5:
        _rk4_plain(t, xout, k1, dt, V, p, env, wpoly, wstart, wsurf, wbot, noise, xout, aux, buf)
    else:  # keep the start of the step for locating a slack -> taut event
        for i in range(X.SIZE):
            x0[i] = xout[i]
            k10[i] = k1[i]
        _rk4_plain(t, x0, k10, dt, V, p, env, wpoly, wstart, wsurf, wbot, noise, xout, aux, buf)
    _clamp(xout, p)
    # ---- events -----------------------------------------------------------------------------
    L = p[P.L_CABLE]
    d1 = _cable_dist(xout, p, R)
    if xout[X.TAUT] > 0.5:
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
            rotation(xe[X.EUL], xe[X.EUL + 1], xe[X.EUL + 2], R)
            J = _impulse_taut(xe, p, R, wpoly, wstart, wsurf)
            if J >= 0.0:
                xe[X.TAUT] = 1.0
            derivatives(t + tau, xe, V, p, env, wpoly, wstart, wsurf, wbot, noise, k1, aux)
            _rk4_plain(t + tau, xe, k1, dt - tau, V, p, env, wpoly, wstart, wsurf, wbot, noise, xout, aux, buf)
            _clamp(xout, p)
            rotation(xout[X.EUL], xout[X.EUL + 1], xout[X.EUL + 2], R)
            if xout[X.TAUT] > 0.5:
                _impulse_taut(xout, p, R, wpoly, wstart, wsurf)
        else:  # already beyond L at the start (a state set by hand): jerk at the end of the step
            J = _impulse_taut(xout, p, R, wpoly, wstart, wsurf)
            if J >= 0.0:
                xout[X.TAUT] = 1.0
    # quad touchdown: legs reach the ground (or the water surface)
    derivatives(t + dt, xout, V, p, env, wpoly, wstart, wsurf, wbot, noise, k1, aux)
    changed = False
    zg = aux[AUX.GROUND]
    hleg = p[P.H_LEG]
    if xout[X.LANDED] < 0.5 and p[P.HOLD_QUAD] < 0.5 and xout[X.POS + 2] - hleg <= zg and xout[X.VEL + 2] <= 0.0:
        changed = True
        xout[X.POS + 2] = zg + hleg
        for k in range(3):
            xout[X.VEL + k] = 0.0
            xout[X.OMG + k] = 0.0
        xout[X.EUL] = 0.0
        xout[X.EUL + 1] = 0.0
        if aux[AUX.LIFT] <= p[P.M] * p[P.G]:
            xout[X.LANDED] = 1.0
        if xout[X.TAUT] > 0.5:
            rotation(0.0, 0.0, xout[X.EUL + 2], R)
            _impulse_taut(xout, p, R, wpoly, wstart, wsurf)
    # canister static friction latch
    if xout[X.LREST] < 0.5 and aux[AUX.LOADGND] > 0.0:
        vh = math.sqrt(xout[X.LVEL] ** 2 + xout[X.LVEL + 1] ** 2)
        if vh < 1e-3 and aux[AUX.LOADFH] <= p[P.MU_GND] * aux[AUX.LOADGND] and xout[X.TAUT] < 0.5:
            changed = True
            xout[X.LREST] = 1.0
            xout[X.LVEL] = 0.0
            xout[X.LVEL + 1] = 0.0
    # wrap yaw to (-pi, pi]
    psi = xout[X.EUL + 2]
    if psi > math.pi or psi <= -math.pi:
        changed = True
        xout[X.EUL + 2] = psi - 2.0 * math.pi * math.floor((psi + math.pi) / (2.0 * math.pi))
    if changed:  # otherwise k1/aux already describe the final state
        derivatives(t + dt, xout, V, p, env, wpoly, wstart, wsurf, wbot, noise, k1, aux)
    # a taut cable whose tension has turned negative goes slack now, so that every returned state
    # satisfies "taut => tension >= 0" (the next step would switch it at its start anyway: the
    # trajectory is the same)
    if xout[X.TAUT] > 0.5 and aux[AUX.TENSION] < 0.0:
        xout[X.TAUT] = 0.0
        derivatives(t + dt, xout, V, p, env, wpoly, wstart, wsurf, wbot, noise, k1, aux)


@kernel
def rk4_step(t, x, V, dt, p, env, wpoly, wstart, wsurf, wbot, noise, xout, aux):
    """One fixed step: mode switches at the start, RK4, then the hybrid events at the end.
    ``xout`` receives the new state, ``aux`` the outputs at it."""
    for i in range(X.SIZE):
        xout[i] = x[i]
    k1 = np.empty(X.SIZE)
    buf = np.empty((7, X.SIZE))
    R = np.empty((3, 3))
    _rk4_core(t, V, dt, p, env, wpoly, wstart, wsurf, wbot, noise, xout, aux, k1, False, buf, R)


@kernel
def rk4_steps(t, x, V, dt, n, p, env, wpoly, wstart, wsurf, wbot, noise, xout, aux):
    """``n`` steps with constant voltages (the physics steps between two control ticks)."""
    for i in range(X.SIZE):
        xout[i] = x[i]
    k1 = np.empty(X.SIZE)
    buf = np.empty((7, X.SIZE))
    R = np.empty((3, 3))
    for j in range(n):
        _rk4_core(t, V, dt, p, env, wpoly, wstart, wsurf, wbot, noise, xout, aux, k1, j > 0, buf, R)
        t += dt
    return t


def empty_aux() -> np.ndarray:
    return np.zeros(AUX.SIZE)
