"""Numerical kernel of the plant: derivatives and the fixed-step RK4 with its hybrid events.

Compiled with numba (``cache=True``): pure functions of flat arrays. The layouts are in
``physics.layout``; the public, named API is ``physics.plant.Plant``. Equations: ERRATA §2
(Newton-Euler form of the seed's (1.7)-(1.13) and chapter 2, with the closed-form cable tension),
and the terms beyond the seed in ``physics.rotor`` (rotor aerodynamics), ``physics.terrain`` (shores)
and ``physics.hull`` (contact points, the frame in water), each behind a switch (docs/physics.md).

Performance note (measured, docs/physics.md "Kernel structure"): helpers inlined into ``derivatives``
take scalars (and at most the parameter vector) and return tuples; passing arrays to an inlined
helper costs ~20 % of the step (reference counting at every call), so the array-reading helpers
(terrain, contacts, frame) are ordinary calls made only when they are needed.
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

import numpy as np

from physics.hull import contact_force, frame_hydro, quad_contacts
from physics.jit import kernel
from physics.layout import AUX, ENV, LAW, WB, P, X
from physics.rotor import ground_effect, inflow_factor
from physics.terrain import BANK_MARGIN, FAR, OFF_WATER, inner_box, terrain, water_index

# the terrain under the quad's CM is resolved (banks) while the CM is less than this above the bank top, m
REACH_QUAD = 2.0
# a quad resting on its contact points latches as landed below these speeds and accelerations
REST_V, REST_W, REST_A, REST_WD = 2e-3, 2e-2, 0.05, 0.5
# a touchdown less than this after the last ground contact is a bounce of the same landing, s
BOUNCE_T = 1.0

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
        if env[j] != 0.0:       # (a zero amplitude adds exactly nothing: its sine is not evaluated)
            u += env[j] * math.sin(env[j + 1] * t + env[j + 2])
    az = env[off + LAW.AZ]
    for k in range(3):
        j = off + LAW.AZ_SINES + 3 * k
        if env[j] != 0.0:
            az += env[j] * math.sin(env[j + 1] * t + env[j + 2])
    pol = env[off + LAW.POLAR]
    sp = math.sin(pol)
    return u * sp * math.cos(az), u * sp * math.sin(az), u * math.cos(pol)


@kernel
def fluid_velocity(env, off, t, out):
    """:func:`fluid_xyz` into ``out`` (3)."""
    out[0], out[1], out[2] = fluid_xyz(env, off, t)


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
def _motor(p, om, vi):
    """Motor (1.13) with ERRATA 13-15 at rotor speed ``om`` and applied voltage ``vi``:
    (J_TP dOmega/dt without the rotor's water torque, motor current A)."""
    ke, km, eta, ng, rm = p[P.KE], p[P.KM], p[P.ETA], p[P.NG], p[P.RM]
    im = (vi - ke * ng * om) / rm
    torque = -(ke * km * eta * ng * ng / rm) * om - p[P.D] * om * om + (km * eta * ng / rm) * vi
    return torque, im


@kernel(inline="always")
def _wetted_areas(h, r):
    """Projected areas (m^2) of the wetted part of a sphere of radius r immersed to the depth h of its
    bottom: horizontally the circular segment, vertically the waterline disc (pi r^2 past the equator)."""
    hh = min(h, 2.0 * r)
    c = (r - hh) / r
    c = min(max(c, -1.0), 1.0)
    a_side = r * r * math.acos(c) - (r - hh) * math.sqrt(max(2.0 * r * hh - hh * hh, 0.0))
    a_top = math.pi * r * r if hh >= r else math.pi * (2.0 * r * hh - hh * hh)
    return a_side, a_top


@kernel(inline="always")
def gyro_term(p, jg, omr, w):
    """One component of the rotors' gyroscopic torque J Omega_r [-q, p, 0] (ERRATA §2 / 9), switchable."""
    return p[P.GYRO] * jg * omr * w


@kernel
def derivatives(t, x, V, p, env, wpoly, wstart, wsurf, wtab, noise, dx, aux):
    """dx = f(t, x, V). ``aux`` receives tension, bus voltage, currents, ... (layout.AUX; never the event
    registers). ``wtab`` is the water-body table (layout.WB rows).

    Written with scalars only (no temporary arrays): this function runs four to five times per step.
    Sections: rotation; terrain and water under the quad; frame in water; battery and motors; rotor
    forces; quad forces and torques; contact points; load; cable; assembly; fill."""
    for i in range(X.SIZE):
        dx[i] = 0.0
    g = p[P.G]
    M = p[P.M]
    Ixx, Iyy, Izz = p[P.IXX], p[P.IYY], p[P.IZZ]
    b, d, l = p[P.B], p[P.D], p[P.L_ARM]
    jtp = p[P.JTP]
    jg = p[P.JGYRO]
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
    qx0, qx1, qx2 = x[X.POS], x[X.POS + 1], x[X.POS + 2]

    # ---- terrain and water under the quad (flat ground unless within a water body's box) -----------
    ztq, zsq, clear = p[P.GROUND_Z], OFF_WATER, FAR
    for wb in range(wtab.shape[0]):
        if wtab[wb, WB.X0] <= qx0 <= wtab[wb, WB.X1] and wtab[wb, WB.Y0] <= qx1 <= wtab[wb, WB.Y1]:
            ib = inner_box(wtab, wb, qx0, qx1)
            if ib >= 0:
                # over open water (terrain.terrain's shortcut, here without the call)
                o = WB.IBOX + 4 * ib
                ztq, zsq = wtab[wb, WB.BOT], wsurf[wb]
                clear = BANK_MARGIN + min(qx0 - wtab[wb, o], wtab[wb, o + 1] - qx0,
                                          qx1 - wtab[wb, o + 2], wtab[wb, o + 3] - qx1)
            else:
                _pen, _nx, _ny, _nz, ztq, zsq, clear = terrain(qx0, qx1, qx2, 0.0, REACH_QUAD, wpoly, wstart,
                                                               wsurf, wtab, p[P.GROUND_Z])
            break
    over_water = zsq > OFF_WATER
    zsurf_q = zsq if over_water else ztq       # what is below the rotors (and a rangefinder)
    aux[AUX.GROUND] = zsurf_q
    aux[AUX.TERRAIN] = ztq
    aux[AUX.QSURF] = zsq if over_water else np.nan

    # ---- the frame in water (ditching; off while the water counts as ground) ----------------------
    fw1 = fw2 = fw3 = fw4 = 0.0
    HF0 = HF1 = HF2 = HT0 = HT1 = HT2 = 0.0
    cx = cy = cz = 0.0
    have_cur = False
    wet = 0.0
    fbuoy = 0.0
    frame = (p[P.WATER_GROUND] < 0.5 and over_water and not hold_quad
             and qx2 - l - p[P.FRAME_H] < zsq)
    if frame:
        cx, cy, cz = fluid_xyz(env, ENV.CUR, t)
        have_cur = True
        HF0, HF1, HF2, HT0, HT1, HT2, fw1, fw2, fw3, fw4, wet, fbuoy = frame_hydro(
            x, p, R00, R01, R02, R10, R11, R12, R20, R21, R22, zsq, cx, cy, cz)
    aux[AUX.FRAME_SUB] = wet
    aux[AUX.FRAME_BUOY] = fbuoy

    # ---- battery and motors (1.13) --------------------------------------------------------------
    cells = p[P.CELLS]
    soc = 1.0 - x[X.CHG] / p[P.CAP_C]
    e0 = ocv(soc, cells)
    ke, ng, rm = p[P.KE], p[P.NG], p[P.RM]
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
    tq_water = 0.0
    for i in range(4):
        vi = min(max(V[i], 0.0), vbus)
        om = x[X.ROT + i]
        torque, im = _motor(p, om, vi)
        aux[AUX.VM + i] = vi
        aux[AUX.IMOT + i] = im
        if im > 0.0:
            pwr += vi * im
        sgn = 1.0 if (i % 2 == 0) else -1.0
        if frame:   # a submerged propeller: viscous water torque (its reaction yaws the body)
            fw = fw1 if i == 0 else (fw2 if i == 1 else (fw3 if i == 2 else fw4))
            if fw > 0.0:
                tw = p[P.ROTOR_WATER] * fw * om
                torque -= tw
                tq_water -= sgn * tw
        dom = torque / jtp
        if om <= 0.0 and dom < 0.0:
            dom = 0.0
        dx[X.ROT + i] = dom
        domr += sgn * dom
    ibat = pwr / vbus if vbus > 0.0 else 0.0
    dx[X.CHG] = ibat
    dx[X.NRG] = pwr
    aux[AUX.VBUS] = vbus
    aux[AUX.IBAT] = ibat
    om1, om2_, om3, om4 = x[X.ROT], x[X.ROT + 1], x[X.ROT + 2], x[X.ROT + 3]
    omr = om1 - om2_ + om3 - om4
    s1, s2, s3, s4 = om1 * om1, om2_ * om2_, om3 * om3, om4 * om4

    # ---- rotor forces: the seed's mixer, or per-rotor thrust with ground effect, inflow, submersion --
    wx, wy, wz = fluid_xyz(env, ENV.WIND, t)
    aux[AUX.WIND], aux[AUX.WIND + 1], aux[AUX.WIND + 2] = wx, wy, wz
    ge_on = p[P.GROUND_EFFECT] > 0.5
    in_on = p[P.INFLOW] > 0.5
    if ge_on or in_on or frame:
        # air velocity relative to the body, body frame: R^T (v - w)
        ra0, ra1, ra2 = x[X.VEL] - wx, x[X.VEL + 1] - wy, x[X.VEL + 2] - wz
        vbz = R02 * ra0 + R12 * ra1 + R22 * ra2
        T1_ = b * s1
        T2_ = b * s2
        T3_ = b * s3
        T4_ = b * s4
        Rr = p[P.ROTOR_R]
        if ge_on:   # rotor k at l (c_k, s_k, 0): height above the surface under the CM
            T1_ *= ground_effect(qx2 + R20 * l - zsurf_q, Rr)
            T2_ *= ground_effect(qx2 - R21 * l - zsurf_q, Rr)
            T3_ *= ground_effect(qx2 - R20 * l - zsurf_q, Rr)
            T4_ *= ground_effect(qx2 + R21 * l - zsurf_q, Rr)
        if in_on:   # axial velocity of rotor k: v_bz + (w x r_k)_z = v_bz + p r_y - q r_x
            ik, ith, ict0 = p[P.INFLOW_K], p[P.INFLOW_TH], p[P.INFLOW_CT0]
            T1_ *= inflow_factor(vbz - qr * l, om1, Rr, ik, ith, ict0)
            T2_ *= inflow_factor(vbz - pr * l, om2_, Rr, ik, ith, ict0)
            T3_ *= inflow_factor(vbz + qr * l, om3, Rr, ik, ith, ict0)
            T4_ *= inflow_factor(vbz + pr * l, om4, Rr, ik, ith, ict0)
        if frame:
            T1_ *= 1.0 - fw1
            T2_ *= 1.0 - fw2
            T3_ *= 1.0 - fw3
            T4_ *= 1.0 - fw4
        U1 = T1_ + T2_ + T3_ + T4_
        U2 = l * (T4_ - T2_)
        U3 = l * (T3_ - T1_)
    else:
        T1_ = b * s1
        T2_ = b * s2
        T3_ = b * s3
        T4_ = b * s4
        U1 = b * (s1 + s2 + s3 + s4)
        U2 = l * b * (s4 - s2)
        U3 = l * b * (s3 - s1)
    U4 = d * (-s1 + s2 - s3 + s4)
    aux[AUX.U1] = U1
    aux[AUX.THRUST] = T1_
    aux[AUX.THRUST + 1] = T2_
    aux[AUX.THRUST + 2] = T3_
    aux[AUX.THRUST + 3] = T4_

    # ---- quad forces (world) and torques (body) without the cable and the ground -----------------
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
    krd = p[P.ROTOR_DRAG]
    if krd > 0.0:   # rotor drag / blade flapping: -k_rd sum(Omega) times the in-plane air velocity
        k_sum = krd * (om1 + om2_ + om3 + om4)
        vb0 = -(R00 * rx + R10 * ry + R20 * rz)
        vb1 = -(R01 * rx + R11 * ry + R21 * rz)
        Fq0 -= k_sum * (R00 * vb0 + R01 * vb1)
        Fq1 -= k_sum * (R10 * vb0 + R11 * vb1)
        Fq2 -= k_sum * (R20 * vb0 + R21 * vb1)
    if frame:
        Fq0 += HF0
        Fq1 += HF1
        Fq2 += HF2
    aux[AUX.LIFT] = Fq2 + M * g  # upward force besides gravity and the ground (cable added below)

    tq0 = (Iyy - Izz) * qr * rr + gyro_term(p, jg, omr, -qr) + U2
    tq1 = (Izz - Ixx) * pr * rr + gyro_term(p, jg, omr, pr) + U3
    tq2 = (Ixx - Iyy) * pr * qr + U4 - p[P.ROTOR_REACTION] * jg * domr
    if frame:
        tq0 += HT0
        tq1 += HT1
        tq2 += HT2 + tq_water

    # ---- the quad's contact points on the ground (compliant legs) ---------------------------------
    leg_load = 0.0
    n_contact = 0
    if p[P.LEGS] > 0.5 and not hold_quad:
        reach = max(math.sqrt(p[P.R_FOOT] ** 2 + p[P.H_LEG] ** 2), l, p[P.H_TOP])   # farthest contact point
        near = qx2 - reach < (ztq if clear > reach else max(ztq, p[P.GROUND_Z]))
    else:
        near = False
    if near:
        CF0, CF1, CF2, CT0, CT1, CT2, leg_load, n_contact = quad_contacts(
            x, p, R00, R01, R02, R10, R11, R12, R20, R21, R22, wpoly, wstart, wsurf, wtab)
        if n_contact > 0:
            Fq0 += CF0
            Fq1 += CF1
            Fq2 += CF2
            tq0 += CT0
            tq1 += CT1
            tq2 += CT2
    if x[X.LANDED] > 0.5:
        leg_load = max(M * g - aux[AUX.LIFT], 0.0)   # while latched: the support
    aux[AUX.LEGLOAD] = leg_load
    aux[AUX.NCONTACT] = n_contact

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

    # ---- load: buoyancy, water drag (4.1), air drag, ground ------------------------------------
    mass = p[P.M_SHELL] + rho_w * x[X.FILL]
    xp0, xp1, xp2 = x[X.LPOS], x[X.LPOS + 1], x[X.LPOS + 2]
    vp0, vp1, vp2 = x[X.LVEL], x[X.LVEL + 1], x[X.LVEL + 2]
    pen, nlx, nly, nlz, zs = p[P.GROUND_Z] - (xp2 - r), 0.0, 0.0, 1.0, OFF_WATER
    for wb in range(wtab.shape[0]):
        if wtab[wb, WB.X0] <= xp0 <= wtab[wb, WB.X1] and wtab[wb, WB.Y0] <= xp1 <= wtab[wb, WB.Y1]:
            if inner_box(wtab, wb, xp0, xp1) >= 0:
                pen, zs = wtab[wb, WB.BOT] - (xp2 - r), wsurf[wb]       # open water: the flat bottom
            else:
                pen, nlx, nly, nlz, _ztl, zs, _clear = terrain(xp0, xp1, xp2, r, 0.0, wpoly, wstart, wsurf, wtab,
                                                               p[P.GROUND_Z])
            break
    aux[AUX.SURF] = zs if zs > OFF_WATER else np.nan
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
        if not have_cur:
            cx, cy, cz = fluid_xyz(env, ENV.CUR, t)
        ux, uy, uz = cx - vp0, cy - vp1, cz - vp2
        un = math.sqrt(ux * ux + uy * uy + uz * uz)
        a_side, a_top = _wetted_areas(h, r)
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
    # the ground (a bank, a wall, the bottom): stiff penalty spring, critically damped, with Coulomb
    # friction regularised by a viscous slope c_slip: on flat ground the seed project's 20 m (creeps
    # under a side force, so the static latch takes over below 1 mm/s), on a bank the stiffest the
    # step integrates (m / dt), so gravity along the bank cannot make it creep
    fn = 0.0
    fh = math.sqrt(Fp0 * Fp0 + Fp1 * Fp1)
    vt = math.sqrt(vp0 * vp0 + vp1 * vp1)
    flat = nlz == 1.0
    if pen > 0.0:
        kg = p[P.K_GND]
        c_slip = 20.0 * mass if flat else mass / p[P.DT]
        gf0, gf1, gf2, fn = contact_force(pen, nlx, nly, nlz, vp0, vp1, vp2, kg, 2.0 * math.sqrt(kg * meff),
                                          p[P.MU_GND], c_slip)
        if fn > 0.0 and not flat:   # force and speed along the ground besides friction (static latch)
            fa0, fa1, fa2 = Fp0 + fn * nlx, Fp1 + fn * nly, Fp2 + fn * nlz
            fdn = fa0 * nlx + fa1 * nly + fa2 * nlz
            t0_, t1_, t2_ = fa0 - fdn * nlx, fa1 - fdn * nly, fa2 - fdn * nlz
            fh = math.sqrt(t0_ * t0_ + t1_ * t1_ + t2_ * t2_)
            vdn = vp0 * nlx + vp1 * nly + vp2 * nlz
            u0_, u1_, u2_ = vp0 - vdn * nlx, vp1 - vdn * nly, vp2 - vdn * nlz
            vt = math.sqrt(u0_ * u0_ + u1_ * u1_ + u2_ * u2_)
        Fp0 += gf0
        Fp1 += gf1
        Fp2 += gf2
    aux[AUX.LOADFH] = fh
    aux[AUX.LOADGND] = fn
    aux[AUX.LOADVT] = vt
    aux[AUX.LOADFLAT] = 1.0 if flat else 0.0
    ap0 = Fp0 / meff
    ap1 = Fp1 / meff
    ap2 = Fp2 / meff
    if x[X.LREST] > 0.5:  # held by static friction (step-level latch)
        ap0 = 0.0
        ap1 = 0.0

    # ---- cable: closed-form tension of the rigid rod (ERRATA §2), or the elastic cable -----------
    sB2 = -rpen  # s_B = [0, 0, -r_pen]
    att0 = qx0 + R02 * sB2
    att1 = qx1 + R12 * sB2
    att2 = qx2 + R22 * sB2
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
    elastic = p[P.CABLE_ELASTIC] > 0.5
    if (x[X.TAUT] > 0.5 or elastic) and dist > 1e-9 and p[P.LOAD_FREE] < 0.5:
        n0 = dv0 / dist
        n1 = dv1 / dist
        n2 = dv2 / dist
        # body-frame n and s_B x n_B
        nb0 = R00 * n0 + R10 * n1 + R20 * n2
        nb1 = R01 * n0 + R11 * n1 + R21 * n2
        sxn0 = -sB2 * nb1
        sxn1 = sB2 * nb0
        if elastic:   # tension-only spring-damper: EA/L stretch + damping on the stretch rate
            if dist > p[P.L_CABLE]:
                T = p[P.K_CABLE] * (dist - p[P.L_CABLE]) + p[P.C_CABLE] * (n0 * dd0 + n1 * dd1 + n2 * dd2)
                if T < 0.0:
                    T = 0.0
        else:
            # attachment acceleration with T = 0: aq + R (wd x s_B + w x (w x s_B))
            c0 = wd1 * sB2 + (qr * wxs2 - rr * wxs1)
            c1 = -wd0 * sB2 + (rr * wxs0 - pr * wxs2)
            c2 = 0.0 + (pr * wxs1 - qr * wxs0)
            nd0 = 0.0
            nd0 += n0 * (ap0 - (aq0 + R00 * c0 + R01 * c1 + R02 * c2))
            nd0 += n1 * (ap1 - (aq1 + R10 * c0 + R11 * c1 + R12 * c2))
            nd0 += n2 * (ap2 - (aq2 + R20 * c0 + R21 * c1 + R22 * c2))
            vd2 = dd0 ** 2 + dd1 ** 2 + dd2 ** 2
            denom = 1.0 / meff
            if not hold_quad:
                denom += 1.0 / M
                if not hold_att:
                    denom += sxn0 * sxn0 / Ixx + sxn1 * sxn1 / Iyy
            T = (nd0 + vd2 / dist) / denom
        if T != 0.0:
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
            Fq0 += T * n0
            Fq1 += T * n1
    aux[AUX.TENSION] = T
    aux[AUX.QFH] = math.sqrt(Fq0 * Fq0 + Fq1 * Fq1)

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


@kernel
def _impulse_taut(x, p, R, wpoly, wstart, wsurf, wtab):
    """Make the relative velocity along the cable zero with an impulse along it (momentum-conserving),
    after projecting the load onto |d| = L. The load's inertia includes the added mass of its wetted
    part, as in :func:`derivatives`. Returns (impulse N s (>= 0 pulls the pair together), 1 / reduced
    mass of the pair along the cable, 1/kg)."""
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
        return 0.0, 0.0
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
    wb = water_index(x[X.LPOS], x[X.LPOS + 1], wpoly, wstart, wtab)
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
    return J, denom


@kernel(inline="always")
def _rk4_plain(t, x0, k1, h, V, p, env, wpoly, wstart, wsurf, wtab, noise, out, aux, buf):
    """Classical RK4 step of size h from x0 (k1 = f(t, x0) given) into ``out``; buf[0:4] scratch."""
    k2 = buf[0]
    k3 = buf[1]
    k4 = buf[2]
    xs = buf[3]
    for i in range(X.SIZE):
        xs[i] = x0[i] + 0.5 * h * k1[i]
    derivatives(t + 0.5 * h, xs, V, p, env, wpoly, wstart, wsurf, wtab, noise, k2, aux)
    for i in range(X.SIZE):
        xs[i] = x0[i] + 0.5 * h * k2[i]
    derivatives(t + 0.5 * h, xs, V, p, env, wpoly, wstart, wsurf, wtab, noise, k3, aux)
    for i in range(X.SIZE):
        xs[i] = x0[i] + h * k3[i]
    derivatives(t + h, xs, V, p, env, wpoly, wstart, wsurf, wtab, noise, k4, aux)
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


@kernel(inline="always")
def _record_snatch(aux, J, denom, p):
    """Event registers of a rigid-cable snap: the impulse and its equivalent peak force, the catch of
    a cable of stiffness EA/L acting on the pair's reduced mass, J sqrt(k denom), on top of the tension
    just after the snap (``aux`` then holds the derivatives there)."""
    aux[AUX.SN_N] += 1.0
    aux[AUX.SN_J] = J
    aux[AUX.SN_F] = J * math.sqrt(p[P.K_CABLE] * denom) + max(aux[AUX.TENSION], 0.0)


@kernel(inline="always")
def _record_touchdown(aux, t, v_td, peak, p, was_landed):
    """Event registers of a ground contact at time t with vertical speed v_td (m/s, down positive) and
    ground force ``peak`` (N): a new landing after BOUNCE_T airborne, else a bounce of the last one
    (a quad that starts the step latched on the ground has not touched down)."""
    if aux[AUX.TD_ON] < 0.5 and not was_landed:
        if aux[AUX.TD_N] < 0.5 or t - aux[AUX.TD_LAST] > BOUNCE_T:
            aux[AUX.TD_N] += 1.0
            aux[AUX.TD_V] = v_td
            aux[AUX.TD_F] = peak
        else:
            aux[AUX.TD_V] = max(aux[AUX.TD_V], v_td)
    aux[AUX.TD_ON] = 1.0
    aux[AUX.TD_F] = max(aux[AUX.TD_F], peak)
    aux[AUX.TD_LAST] = t
    if aux[AUX.TD_V] > p[P.HARD_V] or aux[AUX.TD_F] > p[P.HARD_F]:
        aux[AUX.TD_HARD] = 1.0


@kernel
def _rk4_core(t, V, dt, p, env, wpoly, wstart, wsurf, wtab, noise, xout, aux, k1, have_k1, buf, R):
    """One fixed step in place on ``xout`` (the state at ``t``).

    ``k1`` holds f(t, xout) (and ``aux`` its outputs) when ``have_k1``; on return it holds
    f(t + dt, xout) for the new state, so consecutive steps evaluate the derivatives four times,
    not six. ``buf`` is (7, X.SIZE) scratch, ``R`` (3, 3) scratch. Updates the event registers."""
    x0 = buf[4]
    k10 = buf[5]
    xe = buf[6]
    M, g = p[P.M], p[P.G]
    rigid = p[P.CABLE_ELASTIC] < 0.5
    legs = p[P.LEGS] > 0.5
    free = p[P.LOAD_FREE] > 0.5          # the load detached: no cable, no cable events
    if free:
        xout[X.TAUT] = 0.0
    vz_start = xout[X.VEL + 2]
    was_landed = xout[X.LANDED] > 0.5
    # mode switches decided on the state at the start of the step
    if not have_k1:
        derivatives(t, xout, V, p, env, wpoly, wstart, wsurf, wtab, noise, k1, aux)
    if rigid and xout[X.TAUT] > 0.5 and aux[AUX.TENSION] < 0.0:
        xout[X.TAUT] = 0.0  # the cable goes slack
        derivatives(t, xout, V, p, env, wpoly, wstart, wsurf, wtab, noise, k1, aux)
    if xout[X.LANDED] > 0.5 and (aux[AUX.LIFT] > M * g or (
            legs and aux[AUX.QFH] > p[P.MU_GND] * (M * g - aux[AUX.LIFT]))):
        xout[X.LANDED] = 0.0  # take-off: thrust (and cable) lift more than the weight (or drag it)
        derivatives(t, xout, V, p, env, wpoly, wstart, wsurf, wtab, noise, k1, aux)
    if xout[X.LREST] > 0.5 and (aux[AUX.LOADGND] <= 0.0 or aux[AUX.LOADFH] > p[P.MU_GND] * aux[AUX.LOADGND]
                              or aux[AUX.TENSION] > 0.0):
        xout[X.LREST] = 0.0
        derivatives(t, xout, V, p, env, wpoly, wstart, wsurf, wtab, noise, k1, aux)
    if not rigid:
        _rk4_plain(t, xout, k1, dt, V, p, env, wpoly, wstart, wsurf, wtab, noise, xout, aux, buf)
    elif xout[X.TAUT] > 0.5:
        _rk4_plain(t, xout, k1, dt, V, p, env, wpoly, wstart, wsurf, wtab, noise, xout, aux, buf)
    else:  # keep the start of the step for locating a slack -> taut event
        for i in range(X.SIZE):
            x0[i] = xout[i]
            k10[i] = k1[i]
        _rk4_plain(t, x0, k10, dt, V, p, env, wpoly, wstart, wsurf, wtab, noise, xout, aux, buf)
    _clamp(xout, p)
    # ---- cable events -----------------------------------------------------------------------
    L = p[P.L_CABLE]
    d1 = _cable_dist(xout, p, R)
    if not rigid:
        xout[X.TAUT] = 1.0 if d1 > L and not free else 0.0   # (a flag only: the elastic force is continuous)
    elif xout[X.TAUT] > 0.5:
        _impulse_taut(xout, p, R, wpoly, wstart, wsurf, wtab)  # constraint projection (removes integration drift)
    elif d1 > L and not free:
        # slack -> taut: the cable snaps taut, an inelastic jerk conserving the pair's momentum.
        # Locate the instant |d| = L inside the step (Illinois regula falsi on RK4 sub-steps from the
        # step start), apply the jerk there and integrate the rest of the step on the taut branch.
        d0 = _cable_dist(x0, p, R)
        if d0 < L:
            lo, flo, hi, fhi = 0.0, d0 - L, dt, d1 - L
            side = 0
            fe = flo
            for _ in range(40):
                tau = lo - flo * (hi - lo) / (fhi - flo)
                _rk4_plain(t, x0, k10, tau, V, p, env, wpoly, wstart, wsurf, wtab, noise, xe, aux, buf)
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
            if fe >= 1e-13:
                # not converged (rounding far from the origin) and the last iterate is past |d| = L:
                # take the bracket's near end instead, so that the projection never moves the load far
                tau = lo
                if lo > 0.0:
                    _rk4_plain(t, x0, k10, lo, V, p, env, wpoly, wstart, wsurf, wtab, noise, xe, aux, buf)
                else:
                    for i in range(X.SIZE):
                        xe[i] = x0[i]
            _clamp(xe, p)
            rotation(xe[X.EUL], xe[X.EUL + 1], xe[X.EUL + 2], R)
            J, den = _impulse_taut(xe, p, R, wpoly, wstart, wsurf, wtab)
            if J >= 0.0:
                xe[X.TAUT] = 1.0
            derivatives(t + tau, xe, V, p, env, wpoly, wstart, wsurf, wtab, noise, k1, aux)
            if J > 0.0:
                _record_snatch(aux, J, den, p)
            if xe[X.TAUT] > 0.5 and aux[AUX.TENSION] < 0.0:
                # the pair moves apart no more but its accelerations pull it together: the cable is
                # slack again at once (rather than a rod pushing for the rest of the step)
                xe[X.TAUT] = 0.0
                derivatives(t + tau, xe, V, p, env, wpoly, wstart, wsurf, wtab, noise, k1, aux)
            _rk4_plain(t + tau, xe, k1, dt - tau, V, p, env, wpoly, wstart, wsurf, wtab, noise, xout, aux, buf)
            _clamp(xout, p)
            rotation(xout[X.EUL], xout[X.EUL + 1], xout[X.EUL + 2], R)
            if xout[X.TAUT] > 0.5:
                _impulse_taut(xout, p, R, wpoly, wstart, wsurf, wtab)
        else:
            # already at |d| >= L at the start of the step (a snap exactly on the step boundary, or a
            # state set by hand): the jerk happens at the start, the whole step is taut
            for i in range(X.SIZE):
                xe[i] = x0[i]
            rotation(xe[X.EUL], xe[X.EUL + 1], xe[X.EUL + 2], R)
            J, den = _impulse_taut(xe, p, R, wpoly, wstart, wsurf, wtab)
            if J >= 0.0:
                xe[X.TAUT] = 1.0
            derivatives(t, xe, V, p, env, wpoly, wstart, wsurf, wtab, noise, k1, aux)
            if J > 0.0:
                _record_snatch(aux, J, den, p)
            if xe[X.TAUT] > 0.5 and aux[AUX.TENSION] < 0.0:
                xe[X.TAUT] = 0.0
                derivatives(t, xe, V, p, env, wpoly, wstart, wsurf, wtab, noise, k1, aux)
            _rk4_plain(t, xe, k1, dt, V, p, env, wpoly, wstart, wsurf, wtab, noise, xout, aux, buf)
            _clamp(xout, p)
            rotation(xout[X.EUL], xout[X.EUL + 1], xout[X.EUL + 2], R)
            if xout[X.TAUT] > 0.5:
                _impulse_taut(xout, p, R, wpoly, wstart, wsurf, wtab)
    # ---- quad touchdown ---------------------------------------------------------------------
    derivatives(t + dt, xout, V, p, env, wpoly, wstart, wsurf, wtab, noise, k1, aux)
    changed = False
    hleg = p[P.H_LEG]
    touched = False
    if not legs:
        # seed contact: the legs reach the ground (or the water surface, if it counts as ground):
        # the quad is snapped level onto it and latched landed
        zg = aux[AUX.GROUND] if p[P.WATER_GROUND] > 0.5 else aux[AUX.TERRAIN]
        if xout[X.LANDED] < 0.5 and p[P.HOLD_QUAD] < 0.5 and xout[X.POS + 2] - hleg <= zg and xout[X.VEL + 2] <= 0.0:
            changed = True
            touched = True
            v_td = -xout[X.VEL + 2]   # event registers: the impact's speed, equivalent peak on the legs
            _record_touchdown(aux, t + dt, v_td, v_td * math.sqrt(4.0 * p[P.K_LEG] * M), p, False)
            if p[P.WATER_GROUND] > 0.5 and aux[AUX.QSURF] == aux[AUX.QSURF] and aux[AUX.DITCHED] < 0.5:
                aux[AUX.DITCHED] = 1.0      # "landed" on water
                aux[AUX.DITCH_T] = t + dt
            xout[X.POS + 2] = zg + hleg
            for k in range(3):
                xout[X.VEL + k] = 0.0
                xout[X.OMG + k] = 0.0
            xout[X.EUL] = 0.0
            xout[X.EUL + 1] = 0.0
            if aux[AUX.LIFT] <= M * g:
                xout[X.LANDED] = 1.0
            if xout[X.TAUT] > 0.5 and rigid:
                rotation(0.0, 0.0, xout[X.EUL + 2], R)
                _impulse_taut(xout, p, R, wpoly, wstart, wsurf, wtab)
        if xout[X.LANDED] > 0.5 or xout[X.POS + 2] - hleg - zg < 0.01:
            touched = True
            aux[AUX.TD_LAST] = t + dt
    else:
        # compliant legs: contact forces act in the derivatives; a quad that has come to rest on two
        # or more points latches as landed (held exactly, no creep) until it is lifted or dragged
        touched = xout[X.LANDED] > 0.5 or aux[AUX.LEGLOAD] > 0.0
        if touched:
            _record_touchdown(aux, t + dt, -vz_start, aux[AUX.LEGLOAD], p, was_landed or aux[AUX.EV_INIT] < 0.5)
        if (xout[X.LANDED] < 0.5 and p[P.HOLD_QUAD] < 0.5 and aux[AUX.NCONTACT] >= 2
                and aux[AUX.LIFT] <= M * g):
            vq = math.sqrt(xout[X.VEL] ** 2 + xout[X.VEL + 1] ** 2 + xout[X.VEL + 2] ** 2)
            wq = math.sqrt(xout[X.OMG] ** 2 + xout[X.OMG + 1] ** 2 + xout[X.OMG + 2] ** 2)
            aq = math.sqrt(k1[X.VEL] ** 2 + k1[X.VEL + 1] ** 2 + k1[X.VEL + 2] ** 2)
            wdq = math.sqrt(k1[X.OMG] ** 2 + k1[X.OMG + 1] ** 2 + k1[X.OMG + 2] ** 2)
            if vq < REST_V and wq < REST_W and aq < REST_A and wdq < REST_WD:
                changed = True
                xout[X.LANDED] = 1.0
                for k in range(3):
                    xout[X.VEL + k] = 0.0
                    xout[X.OMG + k] = 0.0
    if not touched:
        aux[AUX.TD_ON] = 0.0
    # canister static friction latch: inside the friction cone and slow (flat ground: below 1 mm/s; on
    # a bank: slow enough for the friction to stop it within two steps)
    if xout[X.LREST] < 0.5 and aux[AUX.LOADGND] > 0.0:
        vh = math.sqrt(xout[X.LVEL] ** 2 + xout[X.LVEL + 1] ** 2)
        if aux[AUX.LOADFLAT] > 0.5:
            slow = vh < 1e-3
        else:
            slow = (p[P.M_SHELL] + p[P.RHO_W] * xout[X.FILL]) * aux[AUX.LOADVT] <= 2.0 * p[P.MU_GND] * aux[AUX.LOADGND] * dt
        if slow and aux[AUX.LOADFH] <= p[P.MU_GND] * aux[AUX.LOADGND] and xout[X.TAUT] < 0.5:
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
        derivatives(t + dt, xout, V, p, env, wpoly, wstart, wsurf, wtab, noise, k1, aux)
    # a taut cable whose tension has turned negative goes slack now, so that every returned state
    # satisfies "taut => tension >= 0" (the next step would switch it at its start anyway: the
    # trajectory is the same)
    if rigid and xout[X.TAUT] > 0.5 and aux[AUX.TENSION] < 0.0:
        xout[X.TAUT] = 0.0
        derivatives(t + dt, xout, V, p, env, wpoly, wstart, wsurf, wtab, noise, k1, aux)
    # ---- event registers that follow the state --------------------------------------------------
    if not rigid:   # elastic cable: a snatch is a taut episode; its peak is the largest tension in it
        T = aux[AUX.TENSION]
        if T > 0.0:
            if aux[AUX.EV_INIT] < 0.5:
                aux[AUX.SN_ON] = 1.0          # taut from the start: no snatch
            elif aux[AUX.SN_ON] < 0.5:
                aux[AUX.SN_N] += 1.0
                aux[AUX.SN_F] = T
                aux[AUX.SN_J] = 0.0
                aux[AUX.SN_ON] = 1.0
            elif T > aux[AUX.SN_F]:
                aux[AUX.SN_F] = T
        else:
            aux[AUX.SN_ON] = 0.0
    else:
        aux[AUX.SN_ON] = xout[X.TAUT]
    if aux[AUX.FRAME_SUB] > 0.0 and aux[AUX.DITCHED] < 0.5:
        aux[AUX.DITCHED] = 1.0
        aux[AUX.DITCH_T] = t + dt
    aux[AUX.EV_INIT] = 1.0


@kernel
def rk4_step(t, x, V, dt, p, env, wpoly, wstart, wsurf, wtab, noise, xout, aux):
    """One fixed step: mode switches at the start, RK4, then the hybrid events at the end.
    ``xout`` receives the new state, ``aux`` the outputs at it."""
    for i in range(X.SIZE):
        xout[i] = x[i]
    k1 = np.empty(X.SIZE)
    buf = np.empty((7, X.SIZE))
    R = np.empty((3, 3))
    _rk4_core(t, V, dt, p, env, wpoly, wstart, wsurf, wtab, noise, xout, aux, k1, False, buf, R)


@kernel
def rk4_steps(t, x, V, dt, n, p, env, wpoly, wstart, wsurf, wtab, noise, xout, aux):
    """``n`` steps with constant voltages (the physics steps between two control ticks)."""
    for i in range(X.SIZE):
        xout[i] = x[i]
    k1 = np.empty(X.SIZE)
    buf = np.empty((7, X.SIZE))
    R = np.empty((3, 3))
    for j in range(n):
        _rk4_core(t, V, dt, p, env, wpoly, wstart, wsurf, wtab, noise, xout, aux, k1, j > 0, buf, R)
        t += dt
    return t


def empty_aux() -> np.ndarray:
    return np.zeros(AUX.SIZE)
