"""The numerical core of both controllers (cascade PID and PD-ADRC) as one numba kernel.

:class:`autopilot.control.cascade.CascadeBase` keeps its state in a flat float64 vector ``S`` and its
gains and frame constants in ``G`` (layouts below); ``update(kind, S, G, E, SP, flags, dt, out)`` is one
control step: the exact arithmetic of the former pure-Python ``CascadeBase.update`` and the PID /
PD-ADRC hooks (same operations in the same order, Python's ``min``/``max`` semantics), so that the
results are bit-for-bit those of the scalar Python code. ``E`` is the packed estimate (``E_*``),
``SP`` the packed set-point values (``SP_*``) and ``flags`` the fields given (``F_*``), ``out`` receives the
voltages (4), U1..U4 and (phi_d, theta_d, psi_d).

Compiled once and cached (``cache=True``); a few small helpers, all called from ``update``.
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

from numba import njit

# ---- gains / constants G ----------------------------------------------------------------------
G_MASS, G_G, G_ARM, G_B, G_D, G_KE, G_KM, G_ETA, G_GEAR, G_RES, G_JTP, G_KV, G_KW = range(13)
G_MOT_FF = 13
G_MAX_TILT = 14
G_LOAD_MASS = 15
G_LEASH = 16
G_LX = 17            # position loop x: kp, ki, kd, imax, umax, leash
G_LY = 23
G_LZ = 29            # PID altitude loop
G_KP = 35            # PID attitude kp (3), ki (3), kd (3), imax (3)
G_KI = 38
G_KD = 41
G_IMAX = 44
G_K1 = 47            # ADRC k1 (4), k2 (4), td (4), rate_max (4)
G_K2 = 51
G_TD = 55
G_RMAX = 59
G_ESO_IN = 63
G_B0Z = 64           # ADRC_B0_Z parameter (0: 1/M_tot)
NG = 65
L_KP, L_KI, L_KD, L_IMAX, L_UMAX, L_LEASH = range(6)

# ---- state S ----------------------------------------------------------------------------------
S_LX = 0             # position loop x: i, tgt, has_tgt
S_LY = 3
S_LZ = 6
L_I, L_TGT, L_HAS = 0, 1, 2
S_OM = 9             # motor model rotor speeds (4)
S_OMP = 13           # previous commanded speeds (4)
S_YAWT, S_HAS_YAWT = 17, 18
S_LU = 19            # last_U (4)
S_LUA = 23           # last_Ua (4)
S_LV = 27            # last_volts (4)
S_PEND, S_HAS_PEND = 31, 35
S_SATX, S_SATY = 36, 37
S_ZTGT, S_HAS_ZTGT = 38, 39
S_IATT = 40          # PID attitude integrators (3)
S_SATATT = 43        # PID attitude saturation signs (3)
S_SATZ = 46
S_MTOT = 47
S_ESO = 48           # ADRC: 4 channels x ESO_LEN
ESO_LEN = 16
O_X2, O_X3, O_YP, O_HAS_YP, O_B0, O_METHOD = range(6)
O_P11, O_P12, O_P21, O_P22, O_G11, O_G12, O_G21, O_G22 = range(6, 14)
O_B0REF = 14         # b0 the u column (G11, G21) was computed with; O_G11 / O_G21 at O_B0REF: REF below
S_ESO_REF = S_ESO + 4 * ESO_LEN   # per channel: g11_ref, g21_ref (2 x 4)
S_X2D = S_ESO_REF + 8             # (4)
S_CC = S_X2D + 4
S_BZ = S_CC + 1
S_UPREV = S_BZ + 1   # (3)
S_UZP = S_UPREV + 3
S_TS = S_UZP + 1     # sample time the ESO matrices are for
NS = S_TS + 1

# ---- estimate E, set-point SP -----------------------------------------------------------------
E_T, E_POS, E_VEL, E_EUL, E_OMG, E_VBUS, E_MASS, E_HAS_MASS = 0, 1, 4, 7, 10, 13, 14, 15
NE = 16
SP_POS, SP_VEL, SP_ACC, SP_YAW, SP_YR, SP_ATT, SP_TILT = 0, 3, 6, 9, 10, 11, 13
NSP = 14
# which optional set-point fields are given (``flags`` bit mask)
F_POS, F_VEL, F_ACC, F_YAW, F_YR, F_ATT, F_TILT = 1, 2, 4, 8, 16, 32, 64
NOUT = 11


@njit(cache=True)
def _loop(S, G, s, g, x, v, has_xd, xd, has_vd, vd, ad, dt, saturated):
    """PositionLoop.update (common.py)."""
    if not has_xd:
        if not has_vd:
            vd = 0.0
        if S[s + L_HAS] == 0.0:
            S[s + L_TGT] = x
            S[s + L_HAS] = 1.0
        tgt = S[s + L_TGT] + vd * dt
        lo, hi = x - G[g + L_LEASH], x + G[g + L_LEASH]
        tgt = lo if tgt < lo else (hi if tgt > hi else tgt)
        S[s + L_TGT] = tgt
        xd = tgt
    else:
        S[s + L_HAS] = 0.0
        if not has_vd:
            vd = 0.0
    if ad == 0.0:     # (ad or 0.0)
        ad = 0.0
    e = xd - x
    m = G[g + L_UMAX]
    kp, ki, kd, imax = G[g + L_KP], G[g + L_KI], G[g + L_KD], G[g + L_IMAX]
    u = kp * e + S[s + L_I] + kd * (vd - v) + ad
    clipped = (u > m and e > 0.0) or (u < -m and e < 0.0)
    if not clipped and not (saturated != 0.0 and (e > 0.0) == (saturated > 0.0)):
        i = S[s + L_I] + ki * e * dt
        i = -imax if i < -imax else (imax if i > imax else i)
        S[s + L_I] = i
        u = kp * e + i + kd * (vd - v) + ad
    return -m if u < -m else (m if u > m else u)


@njit(cache=True)
def _z_target(S, z, has_zd, zd, has_vzd, vzd, dt, leash):
    """cascade.z_target with the target in S[S_ZTGT]."""
    if has_zd:
        S[S_HAS_ZTGT] = 0.0
        return zd, (vzd if has_vzd else 0.0)
    if not has_vzd:
        vzd = 0.0
    t = S[S_ZTGT] if S[S_HAS_ZTGT] != 0.0 else z
    t += vzd * dt
    lo = z - leash
    t = lo if lo > t else t              # max(t, z - leash)
    hi = z + leash
    t = hi if hi < t else t              # min(., z + leash)
    S[S_ZTGT] = t
    S[S_HAS_ZTGT] = 1.0
    return t, vzd


@njit(cache=True)
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def _eso_step(S, k, y, u):
    """LESO.step (eso.py) for channel k."""
    o = S_ESO + k * ESO_LEN
    x2, x3 = S[o + O_X2], S[o + O_X3]
    if S[o + O_HAS_YP] != 0.0:
        yp = S[o + O_YP]
        S[o + O_YP] = y
        y = 0.5 * (y + yp)
    else:
        S[o + O_YP] = y
        S[o + O_HAS_YP] = 1.0
    S[o + O_X2] = S[o + O_P11] * x2 + S[o + O_P12] * x3 + S[o + O_G11] * u + S[o + O_G12] * y
    S[o + O_X3] = S[o + O_P21] * x2 + S[o + O_P22] * x3 + S[o + O_G21] * u + S[o + O_G22] * y


@njit(cache=True)
def _x2d(S, G, k, e, de):
    x2d = G[G_K2 + k] * (e + G[G_TD + k] * de)
    m = G[G_RMAX + k]
    x2d = -m if x2d < -m else (m if x2d > m else x2d)
    S[S_X2D + k] = x2d
    return x2d


@njit(cache=True)
def _mixer_saturating(G, U1, U2, U3, U4, w2max, w2):
    """common.mixer_saturating into w2 (4)."""
    b, arm, d = G[G_B], G[G_ARM], G[G_D]
    c = U1 / (4.0 * b)
    r = U2 / (2.0 * b * arm)
    p = U3 / (2.0 * b * arm)
    y = U4 / (4.0 * d)
    ap, ar = abs(p), abs(r)
    hi = ar if ar > ap else ap
    lo = -hi
    mx, mn = p, p
    for v in (-p, r, -r):
        if v > mx:
            mx = v
        if v < mn:
            mn = v
    span = mx - mn
    if span > w2max:
        s = w2max / span
        p *= s
        r *= s
        ap, ar = abs(p), abs(r)
        hi = ar if ar > ap else ap
        lo = -hi
        y = 0.0
    c = -lo if -lo > c else c
    c = (w2max - hi) if (w2max - hi) < c else c
    a1, a2, a3, a4 = c - p, c - r, c + p, c + r
    if y != 0.0:
        s = 1.0
        for j in range(4):
            a = a1 if j == 0 else (a2 if j == 1 else (a3 if j == 2 else a4))
            sy = -y if (j == 0 or j == 2) else y
            if sy > 0.0:
                room = w2max - a
                if sy > room:
                    q = (0.0 if 0.0 > room else room) / sy
                    s = q if q < s else s
            elif sy < 0.0:
                if -sy > a:
                    q = (0.0 if 0.0 > a else a) / -sy
                    s = q if q < s else s
        y *= s
    for j in range(4):
        a = a1 if j == 0 else (a2 if j == 1 else (a3 if j == 2 else a4))
        w = a - y if (j == 0 or j == 2) else a + y
        w = 0.0 if 0.0 > w else w          # max(., 0.0)
        w2[j] = w2max if w2max < w else w  # min(., w2max)


@njit(cache=True)
def _mixer_forward(G, w1, w2, w3, w4):
    b, d = G[G_B], G[G_D]
    lb = G[G_ARM] * b
    return b * (w1 + w2 + w3 + w4), lb * (w4 - w2), lb * (w3 - w1), d * (-w1 + w2 - w3 + w4)


@njit(cache=True)
def sense_noisy(kin, bias, scale, n, E):
    """The sensors step's noise (sensors.py): E[1:13] = (pos, vel, euler, omega + bias) + scale n,
    the yaw wrapped to [-pi, pi)."""
    for i in range(12):
        x = kin[i]
        if i >= 9:
            x = x + bias[i - 9]
        E[1 + i] = x + scale[i] * n[i]
    E[9] = (E[9] + math.pi) % (2 * math.pi) - math.pi


@njit(cache=True)
def attitude_from_force(fx, fy, fz, psi, max_tilt):
    """ERRATA §2: U1 = |f|, phi_d = asin((fx s_psi - fy c_psi)/|f|), theta_d = atan2(fx c_psi +
    fy s_psi, fz), after limiting the tilt of f to ``max_tilt`` (horizontal part scaled; fz >= 0).
    Returns (U1, phi_d, theta_d)."""
    if fz < 0.0:
        fz = 0.0
    h = math.sqrt(fx * fx + fy * fy)
    hmax = fz * math.tan(max_tilt)
    if h > hmax:
        s = hmax / h if h > 0.0 else 0.0
        fx *= s
        fy *= s
    n = math.sqrt(fx * fx + fy * fy + fz * fz)
    if n < 1e-9:
        return 0.0, 0.0, 0.0
    cp, sp = math.cos(psi), math.sin(psi)
    arg = (fx * sp - fy * cp) / n
    phi = math.asin(-1.0 if arg < -1.0 else (1.0 if arg > 1.0 else arg))
    theta = math.atan2(fx * cp + fy * sp, fz)
    return n, phi, theta


@njit(cache=True)
def update(kind, S, G, E, SP, flags, dt, out):
    """One control step (kind 0 cascade PID, 1 PD-ADRC). See the module doc."""
    x, y, z = E[E_POS], E[E_POS + 1], E[E_POS + 2]
    vx, vy, vz = E[E_VEL], E[E_VEL + 1], E[E_VEL + 2]
    phi, th, psi = E[E_EUL], E[E_EUL + 1], E[E_EUL + 2]
    p, q, r = E[E_OMG], E[E_OMG + 1], E[E_OMG + 2]
    m_tot = G[G_MASS] + (E[E_MASS] if E[E_HAS_MASS] != 0.0 else G[G_LOAD_MASS])
    vbus = E[E_VBUS]
    # euler_rates
    sf, cf = math.sin(phi), math.cos(phi)
    ct = math.cos(th)
    if abs(ct) < 1e-6:
        ct = 1e-6 if ct >= 0.0 else -1e-6
    tt = math.sin(th) / ct
    dphi, dth, dpsi = p + sf * tt * q + cf * tt * r, cf * q - sf * r, (sf * q + cf * r) / ct
    max_tilt = SP[SP_TILT] if flags & F_TILT else G[G_MAX_TILT]

    # yaw target
    if S[S_HAS_YAWT] == 0.0:
        S[S_YAWT] = psi
        S[S_HAS_YAWT] = 1.0
    yaw_rate = SP[SP_YR] if flags & F_YR else 0.0
    if yaw_rate == 0.0:
        yaw_rate = 0.0
    if flags & F_YAW:
        S[S_YAWT] = SP[SP_YAW]
    elif flags & F_YR:
        S[S_YAWT] = _wrap(S[S_YAWT] + yaw_rate * dt)
    psi_d = S[S_YAWT]

    has_pos, has_vel, has_acc = (flags & F_POS) != 0, (flags & F_VEL) != 0, (flags & F_ACC) != 0
    zd = SP[SP_POS + 2]
    vzd = SP[SP_VEL + 2]
    azd = SP[SP_ACC + 2] if has_acc else 0.0

    # ---- vertical channel
    leash = G[G_LEASH]
    cc = S[S_CC]
    if kind == 0:
        zt, vt = _z_target(S, z, has_pos, zd, has_vel, vzd, dt, leash)
        uz = _loop(S, G, S_LZ, G_LZ, z, vz, True, zt, True, vt, azd, dt, S[S_SATZ])
        g = G[G_G]
        lim = -0.8 * g
        uz = lim if lim > uz else uz
        S[S_MTOT] = m_tot
        fz = m_tot * (g + uz)
    else:
        o = S_ESO + 3 * ESO_LEN
        b0 = G[G_B0Z]
        if not (b0 > 0.0):
            b0 = 1.0 / m_tot
        if b0 != S[o + O_B0]:
            S[o + O_B0] = b0
            if S[o + O_METHOD] == 0.0:       # Euler: Gamma u column = (b0 Ts, 0)
                S[o + O_G11] = b0 * S[S_TS]
                S[o + O_G21] = 0.0
            elif b0 == S[o + O_B0REF]:
                S[o + O_G11] = S[S_ESO_REF + 6]
                S[o + O_G21] = S[S_ESO_REF + 7]
            else:                            # ZOH: the u column is linear in b0
                f = b0 / S[o + O_B0REF]
                S[o + O_G11] = S[S_ESO_REF + 6] * f
                S[o + O_G21] = S[S_ESO_REF + 7] * f
        S[S_BZ] = b0
        cc = math.cos(phi) * math.cos(th)
        cc = 0.5 if 0.5 > cc else cc
        S[S_CC] = cc
        _eso_step(S, 3, vz, S[S_UZP])
        zt, vt = _z_target(S, z, has_pos, zd, has_vel, vzd, dt, leash)
        x2d = _x2d(S, G, 3, zt - z, vt - vz)
        u0 = G[G_K1 + 3] * (x2d - S[o + O_X2]) + azd
        fz = (u0 - S[o + O_X3]) / b0
        fz = 0.0 if 0.0 > fz else fz    # max(fz, 0.0)

    # ---- horizontal / attitude set-point
    if flags & F_ATT:
        phi_d, th_d = SP[SP_ATT], SP[SP_ATT + 1]
        c = math.cos(phi_d) * math.cos(th_d)
        cmin = math.cos(max_tilt)
        if not (c >= cmin):
            lo, hi = 0.0, 1.0
            for _ in range(30):
                mm = 0.5 * (lo + hi)
                if math.cos(phi_d * mm) * math.cos(th_d * mm) >= cmin:
                    lo = mm
                else:
                    hi = mm
            phi_d, th_d = phi_d * lo, th_d * lo
        if kind == 0:
            c = math.cos(phi) * math.cos(th)
            U1 = fz / (0.5 if 0.5 > c else c)
        else:
            U1 = fz / cc
    else:
        ux = _loop(S, G, S_LX, G_LX, x, vx, has_pos, SP[SP_POS], has_vel, SP[SP_VEL],
                   SP[SP_ACC] if has_acc else 0.0, dt, S[S_SATX])
        uy = _loop(S, G, S_LY, G_LY, y, vy, has_pos, SP[SP_POS + 1], has_vel, SP[SP_VEL + 1],
                   SP[SP_ACC + 1] if has_acc else 0.0, dt, S[S_SATY])
        fx, fy = m_tot * ux, m_tot * uy
        U1f, phi_d, th_d = attitude_from_force(fx, fy, fz, psi_d, max_tilt)
        h2 = fx * fx + fy * fy
        tilt_sat = h2 > 0.0 and h2 > (fz * math.tan(max_tilt)) ** 2 * (1 + 1e-9)
        S[S_SATX] = ((1.0 if ux > 0 else -1.0) if tilt_sat else 0.0)
        S[S_SATY] = ((1.0 if uy > 0 else -1.0) if tilt_sat else 0.0)
        U1 = U1f if kind == 0 else fz / cc

    # ---- attitude channels
    U2 = U3 = U4 = 0.0
    e0, e1, e2 = phi_d - phi, th_d - th, _wrap(psi_d - psi)
    if kind == 0:
        for k in range(3):
            ek = e0 if k == 0 else (e1 if k == 1 else e2)
            rk = -dphi if k == 0 else (-dth if k == 1 else yaw_rate - dpsi)
            s = S[S_SATATT + k]
            if not (s != 0.0 and (ek > 0.0) == (s > 0.0)):
                ik = S[S_IATT + k] + G[G_KI + k] * ek * dt
                m = G[G_IMAX + k]
                S[S_IATT + k] = -m if ik < -m else (m if ik > m else ik)
            uk = G[G_KP + k] * ek + S[S_IATT + k] + G[G_KD + k] * rk
            if k == 0:
                U2 = uk
            elif k == 1:
                U3 = uk
            else:
                U4 = uk
    else:
        for k in range(3):
            o = S_ESO + k * ESO_LEN
            x2k = dphi if k == 0 else (dth if k == 1 else dpsi)
            ek = e0 if k == 0 else (e1 if k == 1 else e2)
            dek = -dphi if k == 0 else (-dth if k == 1 else yaw_rate - dpsi)
            _eso_step(S, k, x2k, S[S_UPREV + k])
            x2d = _x2d(S, G, k, ek, dek)
            uk = (G[G_K1 + k] * (x2d - S[o + O_X2]) - S[o + O_X3]) / S[o + O_B0]
            if k == 0:
                U2 = uk
            elif k == 1:
                U3 = uk
            else:
                U4 = uk

    # ---- bumpless start: match the pending command exactly
    if S[S_HAS_PEND] != 0.0:
        t0, t1, t2, t3 = S[S_PEND], S[S_PEND + 1], S[S_PEND + 2], S[S_PEND + 3]
        if kind == 0:
            for k in range(3):
                m = G[G_IMAX + k]
                tk = t1 if k == 0 else (t2 if k == 1 else t3)
                rk = U2 if k == 0 else (U3 if k == 1 else U4)
                ik = S[S_IATT + k] + tk - rk
                S[S_IATT + k] = -m if ik < -m else (m if ik > m else ik)
            c = math.cos(phi) * math.cos(th)
            c = 0.5 if 0.5 > c else c
            imz = G[G_LZ + L_IMAX]
            iz = S[S_LZ + L_I] + (t0 - U1) * c / S[S_MTOT]
            S[S_LZ + L_I] = -imz if iz < -imz else (imz if iz > imz else iz)
        else:
            for k in range(3):
                o = S_ESO + k * ESO_LEN
                tk = t1 if k == 0 else (t2 if k == 1 else t3)
                S[o + O_X3] = G[G_K1 + k] * (S[S_X2D + k] - S[o + O_X2]) - S[o + O_B0] * tk
            o = S_ESO + 3 * ESO_LEN
            S[o + O_X3] = G[G_K1 + 3] * (S[S_X2D + 3] - S[o + O_X2]) - S[o + O_B0] * t0 * cc
            S[S_UPREV], S[S_UPREV + 1], S[S_UPREV + 2] = t1, t2, t3
            S[S_UZP] = t0 * cc
        U1, U2, U3, U4 = t0, t1, t2, t3
        S[S_HAS_PEND] = 0.0

    # ---- mixer inside what the battery allows, motor inverse, motor model
    res, d, km, eta, gear, ke, jtp = G[G_RES], G[G_D], G[G_KM], G[G_ETA], G[G_GEAR], G[G_KE], G[G_JTP]
    a = res * d / (km * eta * gear)
    bb = ke * gear
    vpos = 0.0 if 0.0 > vbus else vbus
    wmax = (-bb + math.sqrt(bb * bb + 4.0 * a * vpos)) / (2.0 * a)
    _mixer_saturating(G, U1, U2, U3, U4, wmax * wmax, out)      # out[0:4] = Omega_i^2 (scratch)
    w1, w2, w3, w4 = out[0], out[1], out[2], out[3]
    ff = G[G_MOT_FF]
    kn = km * eta * gear
    for i in range(4):
        om = math.sqrt(out[i])
        dom = ff * (om - S[S_OMP + i]) / dt if ff > 0.0 else 0.0
        v = ke * gear * om + res * d * om * om / kn + jtp * res / kn * dom
        v = 0.0 if v < 0.0 else (vbus if v > vbus else v)
        S[S_OMP + i] = om
        out[i] = v
        S[S_LV + i] = v
    Ua0, Ua1, Ua2, Ua3 = _mixer_forward(G, w1, w2, w3, w4)
    o1, o2, o3, o4 = S[S_OM], S[S_OM + 1], S[S_OM + 2], S[S_OM + 3]
    Ub0, Ub1, Ub2, Ub3 = _mixer_forward(G, o1 * o1, o2 * o2, o3 * o3, o4 * o4)
    kv, kw = G[G_KV], G[G_KW]
    for i in range(4):
        w = S[S_OM + i]
        w = (jtp * w + dt * kv * out[i]) / (jtp + dt * (kw + d * w))
        S[S_OM + i] = w if w > 0.0 else 0.0
    o1, o2, o3, o4 = S[S_OM], S[S_OM + 1], S[S_OM + 2], S[S_OM + 3]
    Uc0, Uc1, Uc2, Uc3 = _mixer_forward(G, o1 * o1, o2 * o2, o3 * o3, o4 * o4)

    # ---- feedback of what was achieved
    if kind == 0:
        m1 = 1.0 if 1.0 > U1 else U1
        tol0 = 0.01 * m1
        d0 = U1 - Ua0
        S[S_SATZ] = ((1.0 if d0 > 0 else -1.0) if abs(d0) > tol0 else 0.0)
        for k in range(3):
            dk = (U2 - Ua1) if k == 0 else ((U3 - Ua2) if k == 1 else (U4 - Ua3))
            S[S_SATATT + k] = ((1.0 if dk > 0 else -1.0) if abs(dk) > 1e-4 else 0.0)
    else:
        if G[G_ESO_IN] == 1.0:
            s0, s1, s2, s3 = 0.5 * (Ub0 + Uc0), 0.5 * (Ub1 + Uc1), 0.5 * (Ub2 + Uc2), 0.5 * (Ub3 + Uc3)
        else:
            s0, s1, s2, s3 = Ua0, Ua1, Ua2, Ua3
        S[S_UPREV], S[S_UPREV + 1], S[S_UPREV + 2] = s1, s2, s3
        S[S_UZP] = s0 * S[S_CC]
    S[S_LU], S[S_LU + 1], S[S_LU + 2], S[S_LU + 3] = U1, U2, U3, U4
    S[S_LUA], S[S_LUA + 1], S[S_LUA + 2], S[S_LUA + 3] = Ua0, Ua1, Ua2, Ua3
    out[4], out[5], out[6], out[7] = U1, U2, U3, U4
    out[8], out[9], out[10] = phi_d, th_d, psi_d
