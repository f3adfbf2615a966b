"""The plant's continuous dynamics: the derivatives dx = f(t, x, V) and one classical RK4 step of them
(no events; those are ``physics.events``, the hybrid step ``physics.integrator``).

numba kernels (``physics.jit.kernel``): pure functions of flat arrays (layouts in ``physics.layout``; the
public, named API is ``physics.plant.Plant``). Equations: ERRATA §2 (Newton-Euler form of the seed's
(1.7)-(1.13) and chapter 2, with the closed-form cable tension), and the terms beyond the seed in
``physics.drive`` (battery, motors, each rotor's thrust) and ``physics.rotor`` (rotor aerodynamics),
``physics.terrain`` (shores) and ``physics.hull`` (contact points,
the frame in water), each behind a switch (docs/physics.md).

:func:`derivatives` is a recipe of named helpers, one a job. The inlined ones (``inline="always"``) that
branch take only scalars and tuples of scalars and return tuples (the branch-free ``_motor`` and
``_quad_torque`` read ``p``): numba counts references to an array passed to an
inlined helper that branches (measured: +25 % per derivative with ``p`` passed), so the parameters are
read from ``p`` here and the water-table look-ups are written here; code that reads arrays otherwise
(terrain, contact points, the frame in water) is an ordinary call made only when needed
(docs/physics.md, "Kernel structure and speed").
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

import numpy as np

from physics import canister
from physics.geometry import rotation_entries
from physics.hull import frame_hydro, quad_contacts
from physics.jit import kernel
from physics.layout import ENV, LAW, WB, P, X
from physics.layout import AUX
from physics.drive import _bus_voltage, _motor, _rotor_thrusts, ocv
from physics.terrain import BANK_MARGIN, FAR, OFF_WATER, inner_box, terrain
from physics.winch import cable_air_drag, winch_accel

# the terrain under the quad's CM is resolved (banks) while the CM is less than this above the bank top, m
REACH_QUAD = 2.0

# ---- the surroundings ---------------------------------------------------------------------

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


# ---- the quad and the cable ----------------------------------------------------------------------------

@kernel(inline="always")
def _quad_force(M, g, kair, krd, U1, R, om, air):
    """Force (world, N) on the quad (mass M) without the cable, the ground and the water: thrust U1,
    weight, air drag (kair) and rotor drag (blade flapping, krd) at the air velocity relative to the quad
    ``air`` = w - v."""
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = R
    Fq0 = U1 * R02
    Fq1 = U1 * R12
    Fq2 = U1 * R22
    Fq2 -= M * g
    rx, ry, rz = air
    rn = math.sqrt(rx * rx + ry * ry + rz * rz)
    Fq0 += kair * rn * rx
    Fq1 += kair * rn * ry
    Fq2 += kair * rn * rz
    if krd > 0.0:   # rotor drag / blade flapping: -k_rd sum(Omega) times the in-plane air velocity
        om1, om2, om3, om4 = om
        k_sum = krd * (om1 + om2 + om3 + om4)
        vb0 = -(R00 * rx + R10 * ry + R20 * rz)
        vb1 = -(R01 * rx + R11 * ry + R21 * rz)
        Fq0 -= k_sum * (R00 * vb0 + R01 * vb1)
        Fq1 -= k_sum * (R10 * vb0 + R11 * vb1)
        Fq2 -= k_sum * (R20 * vb0 + R21 * vb1)
    return Fq0, Fq1, Fq2


@kernel(inline="always")
def _quad_torque(p, U2, U3, om, w, domr):
    """Torque (body, N m) on the quad without the cable, the ground and the water: Euler's gyroscopic
    terms, the rotors' (switchable, ERRATA §2 / 9), the inputs U2, U3 and the yaw torque of the rotors'
    drag and of their acceleration (``domr``: sum of +-dOmega/dt)."""
    Ixx, Iyy, Izz = p[P.IXX], p[P.IYY], p[P.IZZ]
    d, jg = p[P.D], p[P.JGYRO]
    om1, om2, om3, om4 = om
    pr, qr, rr = w
    omr = om1 - om2 + om3 - om4
    s1, s2, s3, s4 = om1 * om1, om2 * om2, om3 * om3, om4 * om4
    U4 = d * (-s1 + s2 - s3 + s4)
    tq0 = (Iyy - Izz) * qr * rr + p[P.GYRO] * jg * omr * -qr + U2
    tq1 = (Izz - Ixx) * pr * rr + p[P.GYRO] * jg * omr * pr + U3
    tq2 = (Ixx - Iyy) * pr * qr + U4 - p[P.ROTOR_REACTION] * jg * domr
    return tq0, tq1, tq2


@kernel(inline="always")
def _cable_tension(cable, line, M, Ixx, Iyy, R, q, vq, w, xl, vl, aq, wd, al, meff, taut, hold_quad, hold_att):
    """Cable tension T (N) and its direction: the closed-form tension of the rigid rod (ERRATA §2) while
    ``taut``, or the elastic cable's tension-only spring-damper (EA/L on the stretch, damping on its
    rate). From the quad's position ``q``, velocity ``vq``, body rates ``w``, the canister's ``xl``,
    ``vl`` and the accelerations with T = 0 (quad ``aq``, its angular ``wd`` (p, q), canister ``al``).
    ``cable``: (elastic, attachment offset r_pen, length L, EA/L, damping); ``line``: (winch fitted, dL/dt,
    d2L/dt2) of the winch's length L(t) (docs/physics.md, "The winch": the rod's constraint |d| = L(t)
    adds (|d_dot|^2 - L_dot^2)/L - L_ddot, the elastic cable stretches by |d| - L at the rate n.d_dot -
    L_dot); M, Ixx, Iyy: the quad's mass and inertia. Returns (T, n (unit, attachment -> canister),
    s_B x n_B (body, x and y))."""
    elastic, rpen, L, k_cable, c_cable = cable
    winch, ldot, lddot = line
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = R
    pr, qr, rr = w
    xp0, xp1, xp2 = xl
    vp0, vp1, vp2 = vl
    sB2 = -rpen  # s_B = [0, 0, -r_pen]
    dv0 = xp0 - (q[0] + R02 * sB2)
    dv1 = xp1 - (q[1] + R12 * sB2)
    dv2 = xp2 - (q[2] + R22 * sB2)
    dist = math.sqrt(dv0 ** 2 + dv1 ** 2 + dv2 ** 2)
    if not ((taut or elastic) and dist > 1e-9):
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    # w x s_B  (body)
    wxs0 = qr * sB2
    wxs1 = -pr * sB2
    wxs2 = 0.0
    dd0 = vp0 - (vq[0] + R00 * wxs0 + R01 * wxs1 + R02 * wxs2)
    dd1 = vp1 - (vq[1] + R10 * wxs0 + R11 * wxs1 + R12 * wxs2)
    dd2 = vp2 - (vq[2] + R20 * wxs0 + R21 * wxs1 + R22 * wxs2)
    n0 = dv0 / dist
    n1 = dv1 / dist
    n2 = dv2 / dist
    # body-frame n and s_B x n_B
    nb0 = R00 * n0 + R10 * n1 + R20 * n2
    nb1 = R01 * n0 + R11 * n1 + R21 * n2
    sxn0 = -sB2 * nb1
    sxn1 = sB2 * nb0
    T = 0.0
    if elastic:
        if dist > L:
            if winch:
                T = k_cable * (dist - L) + c_cable * (n0 * dd0 + n1 * dd1 + n2 * dd2 - ldot)
            else:
                T = k_cable * (dist - L) + c_cable * (n0 * dd0 + n1 * dd1 + n2 * dd2)
            if T < 0.0:
                T = 0.0
    else:
        # attachment acceleration with T = 0: aq + R (wd x s_B + w x (w x s_B))
        aq0, aq1, aq2 = aq
        wd0, wd1 = wd
        ap0, ap1, ap2 = al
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
        if winch:
            T = (nd0 + (vd2 - ldot * ldot) / dist - lddot) / denom
        else:
            T = (nd0 + vd2 / dist) / denom
    return T, n0, n1, n2, sxn0, sxn1


@kernel(inline="always")
def _euler_rates(phi, th, w):
    """Euler-angle rates Theta_dot = T_Theta w of the body rates ``w``."""
    pr, qr, rr = w
    cf, sf = math.cos(phi), math.sin(phi)
    ct = math.cos(th)
    tt = math.tan(th)
    return pr + sf * tt * qr + cf * tt * rr, cf * qr - sf * rr, (sf * qr + cf * rr) / ct


@kernel(inline="always")
def _specific_force(R, a, g):
    """What an accelerometer reads, R^T (a - g) (body, m/s^2), at the acceleration ``a`` (world)."""
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = R
    sf0, sf1, sf2 = a[0], a[1], a[2] + g
    return (R00 * sf0 + R10 * sf1 + R20 * sf2, R01 * sf0 + R11 * sf1 + R21 * sf2,
            R02 * sf0 + R12 * sf1 + R22 * sf2)


# ---- the derivatives --------------------------------------------------------------------------------

@kernel
def derivatives(t, x, V, p, env, water, noise, dx, aux):
    """dx = f(t, x, V). ``aux`` receives tension, bus voltage, currents, ... (layout.AUX; never the event
    registers). ``wtab`` is the water-body table (layout.WB rows). Runs four to five times per step:
    scalars and tuples only (no temporary arrays)."""
    wpoly, wstart, wsurf, wtab = water
    for i in range(X.SIZE):
        dx[i] = 0.0
    g, M = p[P.G], p[P.M]
    hold_quad = p[P.HOLD_QUAD] > 0.5 or x[X.LANDED] > 0.5
    hold_att = hold_quad or p[P.HOLD_ATT] > 0.5
    phi, th = x[X.EUL], x[X.EUL + 1]
    R = rotation_entries(phi, th, x[X.EUL + 2])
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = R
    q = (x[X.POS], x[X.POS + 1], x[X.POS + 2])
    vq = (x[X.VEL], x[X.VEL + 1], x[X.VEL + 2])
    w = (x[X.OMG], x[X.OMG + 1], x[X.OMG + 2])
    om = (x[X.ROT], x[X.ROT + 1], x[X.ROT + 2], x[X.ROT + 3])
    xl = (x[X.LPOS], x[X.LPOS + 1], x[X.LPOS + 2])
    vl = (x[X.LVEL], x[X.LVEL + 1], x[X.LVEL + 2])
    wind = fluid_xyz(env, ENV.WIND, t)
    aux[AUX.WIND], aux[AUX.WIND + 1], aux[AUX.WIND + 2] = wind

    # terrain and water under the quad (flat ground unless within a water body's box; the water table
    # is read here, not in an inlined helper: numba counts references to arrays passed to one)
    ztq, zsq, clear = p[P.GROUND_Z], OFF_WATER, FAR
    for wb in range(wtab.shape[0]):
        if wtab[wb, WB.X0] <= q[0] <= wtab[wb, WB.X1] and wtab[wb, WB.Y0] <= q[1] <= wtab[wb, WB.Y1]:
            ib = inner_box(wtab, wb, q[0], q[1])
            if ib >= 0:   # over open water (terrain.terrain's shortcut, here without the call)
                o = WB.IBOX + 4 * ib
                ztq, zsq = wtab[wb, WB.BOT], wsurf[wb]
                clear = BANK_MARGIN + min(q[0] - wtab[wb, o], wtab[wb, o + 1] - q[0],
                                          q[1] - wtab[wb, o + 2], wtab[wb, o + 3] - q[1])
            else:
                _pen, _nx, _ny, _nz, ztq, zsq, clear = terrain(q[0], q[1], q[2], 0.0, REACH_QUAD, water, p[P.GROUND_Z])
            break
    over_water = zsq > OFF_WATER
    zsurf_q = zsq if over_water else ztq       # what is below the rotors (and a rangefinder)
    aux[AUX.GROUND] = zsurf_q
    aux[AUX.TERRAIN] = ztq
    aux[AUX.QSURF] = zsq if over_water else np.nan

    # the frame in water (ditching; off while the water counts as ground)
    fw1 = fw2 = fw3 = fw4 = 0.0
    HF0 = HF1 = HF2 = HT0 = HT1 = HT2 = 0.0
    cur = (0.0, 0.0, 0.0)
    have_cur = False
    wet = fbuoy = 0.0
    frame = (p[P.WATER_GROUND] < 0.5 and over_water and not hold_quad
             and q[2] - p[P.L_ARM] - p[P.FRAME_H] < zsq)
    if frame:
        cur = fluid_xyz(env, ENV.CUR, t)
        have_cur = True
        HF0, HF1, HF2, HT0, HT1, HT2, fw1, fw2, fw3, fw4, wet, fbuoy = frame_hydro(
            x, p, R00, R01, R02, R10, R11, R12, R20, R21, R22, zsq, cur[0], cur[1], cur[2])
    aux[AUX.FRAME_SUB] = wet
    aux[AUX.FRAME_BUOY] = fbuoy

    # battery and motors (1.13); a submerged propeller's viscous water torque yaws the body. Each motor
    # gets MOT_MUL of its commanded voltage (1: healthy; SIM_ENGINE_MUL on a failed one), the battery's
    # state of charge is less SOC_OFS (SIM_BATT_VOLTAGE); both exact no-ops at their defaults (x 1, - 0)
    e0 = ocv(1.0 - x[X.CHG] / p[P.CAP_C] - p[P.SOC_OFS], p[P.CELLS])
    mm = P.MOT_MUL
    Vm = (V[0] * p[mm], V[1] * p[mm + 1], V[2] * p[mm + 2], V[3] * p[mm + 3])
    vbus = _bus_voltage(e0, p[P.R_INT], p[P.KE], p[P.NG], p[P.RM], Vm, om)
    pwr = domr = tq_water = 0.0
    for i in range(4):
        vi = min(max(Vm[i], 0.0), vbus)
        torque, im = _motor(p, om[i], vi)
        aux[AUX.VM + i] = vi
        aux[AUX.IMOT + i] = im
        if im > 0.0:
            pwr += vi * im
        sgn = 1.0 if (i % 2 == 0) else -1.0
        if frame:
            fw = fw1 if i == 0 else (fw2 if i == 1 else (fw3 if i == 2 else fw4))
            if fw > 0.0:
                tw = p[P.ROTOR_WATER] * fw * om[i]
                torque -= tw
                tq_water -= sgn * tw
        dom = torque / p[P.JTP]
        if om[i] <= 0.0 and dom < 0.0:
            dom = 0.0
        dx[X.ROT + i] = dom
        domr += sgn * dom
    ibat = pwr / vbus if vbus > 0.0 else 0.0
    dx[X.CHG] = ibat
    dx[X.NRG] = pwr
    aux[AUX.VBUS] = vbus
    aux[AUX.IBAT] = ibat

    # rotors, then the quad's forces (world) and torques (body) without the cable and the ground
    rel_air = (vq[0] - wind[0], vq[1] - wind[1], vq[2] - wind[2])
    T1, T2, T3, T4, U1, U2, U3 = _rotor_thrusts(
        p[P.B], p[P.L_ARM], p[P.GROUND_EFFECT] > 0.5, p[P.INFLOW] > 0.5, p[P.ROTOR_R],
        (p[P.GE_SPACING], p[P.GE_KB]), (p[P.INFLOW_K], p[P.INFLOW_TH], p[P.INFLOW_CT0]), om, rel_air, (w[0], w[1]), R, q[2], zsurf_q, frame,
        (fw1, fw2, fw3, fw4))
    aux[AUX.U1] = U1
    aux[AUX.THRUST], aux[AUX.THRUST + 1], aux[AUX.THRUST + 2], aux[AUX.THRUST + 3] = T1, T2, T3, T4
    air = (wind[0] - vq[0], wind[1] - vq[1], wind[2] - vq[2])     # the air relative to the quad
    Fq0, Fq1, Fq2 = _quad_force(M, g, p[P.K_AIR], p[P.ROTOR_DRAG], U1, R, om, air)
    tq0, tq1, tq2 = _quad_torque(p, U2, U3, om, w, domr)
    if frame:
        Fq0 += HF0
        Fq1 += HF1
        Fq2 += HF2
        tq0 += HT0
        tq1 += HT1
        tq2 += HT2 + tq_water
    aux[AUX.LIFT] = Fq2 + M * g  # upward force besides gravity and the ground (cable added below)

    # the quad's contact points on the ground (compliant legs)
    leg_load = 0.0
    n_contact = 0
    if p[P.LEGS] > 0.5 and not hold_quad:
        reach = max(math.sqrt(p[P.R_FOOT] ** 2 + p[P.H_LEG] ** 2), p[P.L_ARM], p[P.H_TOP])   # farthest point
        if q[2] - reach < (ztq if clear > reach else max(ztq, p[P.GROUND_Z])):
            CF0, CF1, CF2, CT0, CT1, CT2, leg_load, n_contact = quad_contacts(
                x, p, R00, R01, R02, R10, R11, R12, R20, R21, R22, water)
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

    # the quad's accelerations with T = 0 (none while held; no angular ones while its attitude is)
    aq0 = aq1 = aq2 = wd0 = wd1 = wd2 = 0.0
    if not hold_quad:
        aq0, aq1, aq2 = Fq0 / M, Fq1 / M, Fq2 / M
        if not hold_att:
            wd0 = tq0 / p[P.IXX] + noise[0]
            wd1 = tq1 / p[P.IYY] + noise[1]
            wd2 = tq2 / p[P.IZZ] + noise[2]

    # the canister: water and air, then the ground
    r = p[P.R_LOAD]
    mass = p[P.M_SHELL] + p[P.RHO_W] * x[X.FILL]
    pen, nlx, nly, nlz, zs = p[P.GROUND_Z] - (xl[2] - r), 0.0, 0.0, 1.0, OFF_WATER
    for wb in range(wtab.shape[0]):
        if wtab[wb, WB.X0] <= xl[0] <= wtab[wb, WB.X1] and wtab[wb, WB.Y0] <= xl[1] <= wtab[wb, WB.Y1]:
            if inner_box(wtab, wb, xl[0], xl[1]) >= 0:   # open water: the flat bottom
                pen, zs = wtab[wb, WB.BOT] - (xl[2] - r), wsurf[wb]
            else:
                pen, nlx, nly, nlz, _ztl, zs, _clear = terrain(xl[0], xl[1], xl[2], r, 0.0, water, p[P.GROUND_Z])
            break
    aux[AUX.SURF] = zs if zs > OFF_WATER else np.nan
    h = min(max(zs - (xl[2] - r), 0.0), 2.0 * r)
    vsub = canister.cap_volume(h, r)
    frac = vsub / (4.0 / 3.0 * math.pi * r ** 3)
    aux[AUX.SUBFRAC] = frac
    buoy = p[P.RHO_W] * g * vsub
    aux[AUX.BUOY] = buoy
    meff = mass + p[P.ADDED_MASS] * 0.5 * p[P.RHO_W] * vsub
    if h > 0.0 and not have_cur:
        cur = fluid_xyz(env, ENV.CUR, t)
    Fp0, Fp1, Fp2 = canister.fluid_force(g, r, p[P.RHO_W], p[P.CD_LOAD], p[P.RHO_AIR], p[P.CD_LOAD_AIR], mass, buoy,
                                               h, frac, vl, cur, wind)
    gf0, gf1, gf2, fn, fh, vt, flat = canister.ground_force(p[P.K_GND], p[P.MU_GND], p[P.DT], pen, (nlx, nly, nlz),
                                                         vl, (Fp0, Fp1, Fp2), mass, meff)
    if pen > 0.0:
        Fp0 += gf0
        Fp1 += gf1
        Fp2 += gf2
    # a snag (SIM_SLNG_SNAG: weed, the bottom) holds the canister where it caught it: a critically damped
    # spring to that point, until the pull passes the breaking force (physics.events.snag_step)
    pull = 0.0
    if p[P.SNAG_ON] > 0.5:
        Fs0, Fs1, Fs2 = canister.snag_force(p[P.K_SNAG], meff, xl, vl,
                                            (p[P.SNAG_X], p[P.SNAG_X + 1], p[P.SNAG_X + 2]))
        Fp0 += Fs0
        Fp1 += Fs1
        Fp2 += Fs2
        pull = math.sqrt(Fs0 * Fs0 + Fs1 * Fs1 + Fs2 * Fs2)
    aux[AUX.SNAG_PULL] = pull
    aux[AUX.LOADFH] = fh
    aux[AUX.LOADGND] = fn
    aux[AUX.LOADVT] = vt
    aux[AUX.LOADFLAT] = 1.0 if flat else 0.0
    ap0, ap1, ap2 = Fp0 / meff, Fp1 / meff, Fp2 / meff
    if x[X.LREST] > 0.5:  # held by static friction (step-level latch)
        ap0 = ap1 = 0.0

    # the cable's own air drag (with the winch: a long line; docs/physics.md, "The winch"), half at each end
    winch = p[P.WINCH] > 0.5
    if winch and p[P.CABLE_CDA] > 0.0 and p[P.LOAD_FREE] < 0.5:
        cf0, cf1, cf2 = cable_air_drag(p[P.CABLE_CDA], p[P.R_PEN], R, q, vq, w, xl, vl, wind, zs)
        ap0 += cf0 / meff
        ap1 += cf1 / meff
        ap2 += cf2 / meff
        Fq0 += cf0
        Fq1 += cf1
        aux[AUX.LIFT] += cf2
        if not hold_quad:
            aq0 += cf0 / M
            aq1 += cf1 / M
            aq2 += cf2 / M
            if not hold_att:   # at the attachment s_B = (0, 0, -r_pen): s_B x R^T f = r_pen (f_b1, -f_b0, 0)
                fb0 = R00 * cf0 + R10 * cf1 + R20 * cf2
                fb1 = R01 * cf0 + R11 * cf1 + R21 * cf2
                wd0 += p[P.R_PEN] * fb1 / p[P.IXX]
                wd1 -= p[P.R_PEN] * fb0 / p[P.IYY]

    # the cable pulls the pair together (unless the load was released: Plant.release_load)
    T = n0 = n1 = n2 = sxn0 = sxn1 = 0.0
    L, k_cable, ldot, lddot = p[P.L_CABLE], p[P.K_CABLE], 0.0, 0.0
    if winch:   # the cable's length L(t) is the drum's (docs/physics.md, "The winch")
        L = x[X.LEN]
        k_cable = p[P.CABLE_EA] / L
        if x[X.WBRAKE] < 0.5:
            ldot = x[X.LDOT]
            lddot = winch_accel(x[X.WSET], L, ldot, p[P.WINCH_TAU], p[P.WINCH_LMIN], p[P.WINCH_LMAX])
    if p[P.LOAD_FREE] < 0.5:
        cable = (p[P.CABLE_ELASTIC] > 0.5, p[P.R_PEN], L, k_cable, p[P.C_CABLE])
        T, n0, n1, n2, sxn0, sxn1 = _cable_tension(cable, (winch, ldot, lddot), M, p[P.IXX], p[P.IYY], R, q, vq, w, xl, vl,
                                                   (aq0, aq1, aq2), (wd0, wd1), (ap0, ap1, ap2), meff,
                                                   x[X.TAUT] > 0.5, hold_quad, hold_att)
    if T != 0.0:
        ap0 -= T * n0 / meff
        ap1 -= T * n1 / meff
        ap2 -= T * n2 / meff
        if not hold_quad:
            aq0 += T * n0 / M
            aq1 += T * n1 / M
            aq2 += T * n2 / M
            if not hold_att:
                wd0 += T * sxn0 / p[P.IXX]
                wd1 += T * sxn1 / p[P.IYY]
        aux[AUX.LIFT] += T * n2
        Fq0 += T * n0
        Fq1 += T * n1
    aux[AUX.TENSION] = T
    aux[AUX.QFH] = math.sqrt(Fq0 * Fq0 + Fq1 * Fq1)

    # assemble
    if not hold_quad:
        dx[X.POS], dx[X.POS + 1], dx[X.POS + 2] = vq
        dx[X.VEL], dx[X.VEL + 1], dx[X.VEL + 2] = aq0, aq1, aq2
        dx[X.EUL], dx[X.EUL + 1], dx[X.EUL + 2] = _euler_rates(phi, th, w)
        dx[X.OMG], dx[X.OMG + 1], dx[X.OMG + 2] = wd0, wd1, wd2
    dx[X.LPOS], dx[X.LPOS + 1], dx[X.LPOS + 2] = vl
    dx[X.LVEL], dx[X.LVEL + 1], dx[X.LVEL + 2] = ap0, ap1, ap2
    if x[X.LREST] > 0.5:
        dx[X.LPOS] = 0.0
        dx[X.LPOS + 1] = 0.0
    aux[AUX.SF], aux[AUX.SF + 1], aux[AUX.SF + 2] = _specific_force(
        R, (0.0, 0.0, 0.0) if hold_quad else (aq0, aq1, aq2), g)
    # (a clogged inlet passes FILL_MUL of the orifice's flow: 1 - SIM_SLNG_CLOG)
    dx[X.FILL] = canister.fill_rate(g, r, p[P.V_INT], p[P.CD_INLET] * p[P.FILL_MUL], p[P.A_INLET], zs, xl[2],
                                    x[X.FILL])
    if winch:
        dx[X.LEN] = ldot
        dx[X.LDOT] = lddot
        dx[X.WWORK] = -T * ldot     # the winch's power into the quad and the canister (reeling in: > 0)


# ---- one classical RK4 step (no events) -----------------------------------------------------------

@kernel(inline="always")
def rk4_plain(t, x0, k1, h, V, p, env, water, noise, out, aux, buf):
    """Classical RK4 step of size h from x0 (k1 = f(t, x0) given) into ``out``; buf[0:4] scratch."""
    k2 = buf[0]
    k3 = buf[1]
    k4 = buf[2]
    xs = buf[3]
    for i in range(X.SIZE):
        xs[i] = x0[i] + 0.5 * h * k1[i]
    derivatives(t + 0.5 * h, xs, V, p, env, water, noise, k2, aux)
    for i in range(X.SIZE):
        xs[i] = x0[i] + 0.5 * h * k2[i]
    derivatives(t + 0.5 * h, xs, V, p, env, water, noise, k3, aux)
    for i in range(X.SIZE):
        xs[i] = x0[i] + h * k3[i]
    derivatives(t + h, xs, V, p, env, water, noise, k4, aux)
    for i in range(X.SIZE):
        out[i] = x0[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@kernel(inline="always")
def clamp(x, p):
    """Rotor speeds stay >= 0, the fill at most the canister's volume, the winch's length within its drum."""
    for i in range(4):
        if x[X.ROT + i] < 0.0:
            x[X.ROT + i] = 0.0
    vint = p[P.V_INT]
    if x[X.FILL] > vint:
        x[X.FILL] = vint
    if p[P.WINCH] > 0.5:       # the drum's ends (rounding only: winch_accel stops it before them)
        if x[X.LEN] > p[P.WINCH_LMAX]:
            x[X.LEN] = p[P.WINCH_LMAX]
            x[X.LDOT] = min(x[X.LDOT], 0.0)
        elif x[X.LEN] < p[P.WINCH_LMIN]:
            x[X.LEN] = p[P.WINCH_LMIN]
            x[X.LDOT] = max(x[X.LDOT], 0.0)
