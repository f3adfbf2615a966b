"""What every controller shares, as numba functions over the flat vectors of :mod:`autopilot.layout`
(the common parts ``SC`` of the state and ``GC`` of the gains), called by each controller's step and
reset kernels (:mod:`autopilot.control.pid`, :mod:`autopilot.control.adrc`) and callable from Python:

* the frame's nominal constants (:class:`Frame`, Python: what a real autopilot knows of its airframe);
* angle wrap, Euler rates T_Theta omega (ERRATA §2);
* the set-point modes: yaw hold/angle/rate, the PIDx/PIDy position loop (ERRATA §2, replaces
  (1.23)-(1.26)) with virtual targets in velocity mode, the climb-rate mode's altitude target, the
  force -> attitude map and the tilt limit;
* the output stage: the mixer (1.21) with saturation inside what the battery allows, the steady-state
  motor inverse (ERRATA §2), the controller's motor model (what the rotors actually deliver) and the
  bookkeeping of the achieved command;
* the common half of the bumpless start / switch.

Conventions (ERRATA §1): ENU world, FLU body, ZYX Euler angles, motors 1 front (+x), 2 right (-y),
3 rear (-x), 4 left (+y); 1 and 3 spin CCW. U1 (N), U2..U4 (N m). The arithmetic keeps Python's
``min``/``max`` semantics (written out as comparisons) so that results are bit-for-bit reproducible.
"""
# slung-sitl: kernel source
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autopilot.layout import E, GC, LG, LS, SC, SP, SPF
from physics.geometry import wrap_pi
from physics.jit import kernel
from physics.params import PlantParams


@dataclass(frozen=True)
class Frame:
    """What the autopilot knows of its airframe: the nominal constants (a real autopilot knows its
    frame the same way: mass, arm, motor/propeller data). Built from :class:`PlantParams`."""

    mass: float          # M_q, kg
    g: float
    arm: float           # l, m
    ixx: float
    iyy: float
    izz: float
    b: float             # thrust factor, N s^2
    d: float             # rotor drag factor, N m s^2
    ke: float
    km: float
    eta: float
    gear: float
    res: float
    j_tp: float
    cells: int
    canister_mass: float
    water_density: float
    cable_length: float = 0.25   # m (the LQR's design model)
    r_pen: float = 0.05          # m, attachment below the CM

    @classmethod
    def from_plant(cls, p: PlantParams | None = None) -> "Frame":
        p = p or PlantParams.from_seed()
        return cls(p.vehicle_mass, p.vehicle_gravity, p.vehicle_arm_length, p.vehicle_ixx,
                   p.vehicle_iyy, p.vehicle_izz, p.vehicle_thrust_factor, p.vehicle_drag_factor,
                   p.motor_ke, p.motor_km, p.motor_efficiency, p.motor_gear_ratio,
                   p.motor_resistance, p.j_tp, p.battery_cells, p.canister_mass, p.water_density,
                   p.cable_length, p.cable_r_pen)

    # motor (1.13): J dOm = -kw Om - d Om^2 + kv V
    @property
    def motor_kv(self) -> float:
        """K_M eta N / R  (N m / V): torque per volt at stall."""
        return self.km * self.eta * self.gear / self.res

    @property
    def motor_kw(self) -> float:
        """K_E K_M eta N^2 / R (N m s): back-EMF damping."""
        return self.ke * self.km * self.eta * self.gear ** 2 / self.res

    def hover_speed(self, m_tot: float) -> float:
        """rad/s per rotor holding ``m_tot`` (kg) in hover."""
        return math.sqrt(m_tot * self.g / (4.0 * self.b))

    def motor_time_constant(self, omega: float) -> float:
        """1/|A_p| of the linearised motor (ERRATA §2, 13): about 44 ms at hover."""
        return self.j_tp / (self.motor_kw + 2.0 * self.d * omega)

    def vector(self, size: int = GC.SIZE) -> np.ndarray:
        """A gain vector of ``size`` (>= ``GC.SIZE``) with the frame's constants in place (``GC.MASS`` ..
        ``GC.KW``), everything else 0: what the numba functions here read."""
        G = np.zeros(size)
        G[GC.MASS:GC.KW + 1] = (self.mass, self.g, self.arm, self.b, self.d, self.ke, self.km, self.eta,
                                self.gear, self.res, self.j_tp, self.motor_kv, self.motor_kw)
        return G


# ---- small pieces ----------------------------------------------------------------------------------

@kernel
def euler_rates(phi, theta, p, q, r):
    """(phi_dot, theta_dot, psi_dot) = T_Theta omega (ERRATA §2); cos theta kept off 0."""
    sf, cf = math.sin(phi), math.cos(phi)
    ct = math.cos(theta)
    if abs(ct) < 1e-6:
        ct = 1e-6 if ct >= 0.0 else -1e-6
    tt = math.sin(theta) / ct
    return p + sf * tt * q + cf * tt * r, cf * q - sf * r, (sf * q + cf * r) / ct


@kernel
def payload_weight(G, est):
    """N, the weight the feed-forward holds besides the quad's own: the estimate's apparent load
    weight (weight - buoyancy, canister depth sensor) if it has one, else its payload mass (or
    CTRL_LOAD_MASS) times g."""
    if est[E.HAS_LOAD_W] != 0.0:
        return est[E.LOAD_W]
    return (est[E.MASS] if est[E.HAS_MASS] != 0.0 else G[GC.LOAD_MASS]) * G[GC.G]


@kernel
def clamp(x, lo, hi):
    """``lo if x < lo else (hi if x > hi else x)``."""
    return lo if x < lo else (hi if x > hi else x)


# ---- set-point modes -------------------------------------------------------------------------------

@kernel
def position_loop(S, G, s, g, x, v, has_xd, xd, has_vd, vd, ad, dt, saturated):
    """One axis of the outer loop (ERRATA §2): u = kp (Xd - X) + ki int(Xd - X) + kd (Vd - V) + ad,
    limited to +-UMAX (m/s^2). State at ``S[s + LS.*]``, gains at ``G[g + LG.*]``. Without ``xd``
    (velocity mode) a virtual target integrates ``vd`` and stays within LEASH of ``x``. The integrator
    is clamped to +-IMAX and frozen while the output is clipped in the direction of the error or the
    downstream loop could not follow (``saturated``: its sign, 0 = not saturated)."""
    if not has_xd:
        if not has_vd:
            vd = 0.0
        if S[s + LS.HAS_TGT] == 0.0:
            S[s + LS.TGT] = x
            S[s + LS.HAS_TGT] = 1.0
        tgt = S[s + LS.TGT] + vd * dt
        lo, hi = x - G[g + LG.LEASH], x + G[g + LG.LEASH]
        tgt = lo if tgt < lo else (hi if tgt > hi else tgt)
        S[s + LS.TGT] = tgt
        xd = tgt
    else:
        S[s + LS.HAS_TGT] = 0.0
        if not has_vd:
            vd = 0.0
    if ad == 0.0:     # (ad or 0.0)
        ad = 0.0
    e = xd - x
    m = G[g + LG.UMAX]
    kp, ki, kd, imax = G[g + LG.KP], G[g + LG.KI], G[g + LG.KD], G[g + LG.IMAX]
    u = kp * e + S[s + LS.I] + kd * (vd - v) + ad
    clipped = (u > m and e > 0.0) or (u < -m and e < 0.0)
    if not clipped and not (saturated != 0.0 and (e > 0.0) == (saturated > 0.0)):
        i = S[s + LS.I] + ki * e * dt
        i = -imax if i < -imax else (imax if i > imax else i)
        S[s + LS.I] = i
        u = kp * e + i + kd * (vd - v) + ad
    return -m if u < -m else (m if u > m else u)


@kernel
def z_target(S, z, has_zd, zd, has_vzd, vzd, dt, leash):
    """(altitude target, climb-rate feed-forward): ``zd`` if given, else (climb-rate mode) a virtual
    target in ``S[SC.ZTGT]`` integrating ``vzd`` and kept within ``leash`` of ``z``."""
    if has_zd:
        S[SC.HAS_ZTGT] = 0.0
        return zd, (vzd if has_vzd else 0.0)
    if not has_vzd:
        vzd = 0.0
    t = S[SC.ZTGT] if S[SC.HAS_ZTGT] != 0.0 else z
    t += vzd * dt
    lo = z - leash
    t = lo if lo > t else t              # max(t, z - leash)
    hi = z + leash
    t = hi if hi < t else t              # min(., z + leash)
    S[SC.ZTGT] = t
    S[SC.HAS_ZTGT] = 1.0
    return t, vzd


@kernel
def yaw_target(S, psi, SPv, flags, dt):
    """(psi_d, yaw-rate demand): the set-point's yaw, or the held target advanced by its yaw rate, or
    held (initialised to ``psi``)."""
    if S[SC.HAS_YAWT] == 0.0:
        S[SC.YAWT] = psi
        S[SC.HAS_YAWT] = 1.0
    yaw_rate = SPv[SP.YAW_RATE] if flags & SPF.YAW_RATE else 0.0
    if yaw_rate == 0.0:
        yaw_rate = 0.0
    if flags & SPF.YAW:
        S[SC.YAWT] = SPv[SP.YAW]
    elif flags & SPF.YAW_RATE:
        S[SC.YAWT] = wrap_pi(S[SC.YAWT] + yaw_rate * dt)
    return S[SC.YAWT], yaw_rate


@kernel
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


@kernel
def limit_tilt(phi, theta, max_tilt):
    """(phi, theta) scaled by a common factor so that the body z-axis is at most ``max_tilt`` from
    vertical (bisection; attitude mode only)."""
    c = math.cos(phi) * math.cos(theta)
    cmin = math.cos(max_tilt)
    if not (c >= cmin):
        lo, hi = 0.0, 1.0
        for _ in range(30):
            mm = 0.5 * (lo + hi)
            if math.cos(phi * mm) * math.cos(theta * mm) >= cmin:
                lo = mm
            else:
                hi = mm
        phi, theta = phi * lo, theta * lo
    return phi, theta


@kernel
def horizontal(S, G, x, y, vx, vy, m_tot, fz, psi_d, max_tilt, SPv, flags, dt):
    """The horizontal half of the set-point: attitude mode -> (phi_d, theta_d) tilt-limited and
    U1 = nan (the caller divides its vertical force by the tilt); otherwise the PIDx/PIDy loops, the
    force -> attitude map (U1 = |f|) and the loops' saturation flags. Returns (phi_d, theta_d, U1)."""
    if flags & SPF.ATT:
        phi_d, th_d = limit_tilt(SPv[SP.ATT], SPv[SP.ATT + 1], max_tilt)
        return phi_d, th_d, math.nan
    has_pos, has_vel, has_acc = (flags & SPF.POS) != 0, (flags & SPF.VEL) != 0, (flags & SPF.ACC) != 0
    ux = position_loop(S, G, SC.LX, GC.LX, x, vx, has_pos, SPv[SP.POS], has_vel, SPv[SP.VEL],
                       SPv[SP.ACC] if has_acc else 0.0, dt, S[SC.SATX])
    uy = position_loop(S, G, SC.LY, GC.LY, y, vy, has_pos, SPv[SP.POS + 1], has_vel, SPv[SP.VEL + 1],
                       SPv[SP.ACC + 1] if has_acc else 0.0, dt, S[SC.SATY])
    fx, fy = m_tot * ux, m_tot * uy
    U1f, phi_d, th_d = attitude_from_force(fx, fy, fz, psi_d, max_tilt)
    h2 = fx * fx + fy * fy
    tilt_sat = h2 > 0.0 and h2 > (fz * math.tan(max_tilt)) ** 2 * (1 + 1e-9)
    S[SC.SATX] = ((1.0 if ux > 0 else -1.0) if tilt_sat else 0.0)
    S[SC.SATY] = ((1.0 if uy > 0 else -1.0) if tilt_sat else 0.0)
    return phi_d, th_d, U1f


# ---- mixer, motor inverse, motor model -----------------------------------------------------------

@kernel
def mixer_forward(G, w1, w2, w3, w4):
    """(U1..U4) from the squared rotor speeds Omega_i^2 (ERRATA §2)."""
    b, d = G[GC.B], G[GC.D]
    lb = G[GC.ARM] * b
    return b * (w1 + w2 + w3 + w4), lb * (w4 - w2), lb * (w3 - w1), d * (-w1 + w2 - w3 + w4)


@kernel
def mixer_inverse(G, U1, U2, U3, U4):
    """(1.21), each Omega_i^2 clipped at 0. Returns (Om1^2, .., Om4^2)."""
    b, arm, d = G[GC.B], G[GC.ARM], G[GC.D]
    c = U1 / (4.0 * b)
    r = U2 / (2.0 * b * arm)
    p = U3 / (2.0 * b * arm)
    y = U4 / (4.0 * d)
    a1, a2, a3, a4 = c - p - y, c - r + y, c + p - y, c + r + y
    return (0.0 if 0.0 > a1 else a1, 0.0 if 0.0 > a2 else a2, 0.0 if 0.0 > a3 else a3,
            0.0 if 0.0 > a4 else a4)


@kernel
def mixer_saturating(G, U1, U2, U3, U4, w2max, w2):
    """(1.21) inside 0 <= Omega_i^2 <= ``w2max`` with attitude priority (as autopilots do): roll/pitch
    first (scaled down only if their spread alone exceeds the range), then the collective is shifted
    to fit them, then yaw gets what is left. Writes the four Omega_i^2 into ``w2``."""
    b, arm, d = G[GC.B], G[GC.ARM], G[GC.D]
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


@kernel
def motor_voltage(G, omega, domega):
    """Steady-state inverse of (1.13) (ERRATA §2): V = K_E N Om + R d Om^2/(K_M eta N)
    (+ J_TP R/(K_M eta N) dOm/dt). Not saturated."""
    res, d, km, eta, gear, ke, jtp = G[GC.RES], G[GC.D], G[GC.KM], G[GC.ETA], G[GC.GEAR], G[GC.KE], G[GC.JTP]
    kn = km * eta * gear
    return ke * gear * omega + res * d * omega * omega / kn + jtp * res / kn * domega


@kernel
def motor_speed(G, volts):
    """Steady rotor speed (rad/s) at a constant voltage (positive root of the steady-state (1.13))."""
    res, d, km, eta, gear, ke = G[GC.RES], G[GC.D], G[GC.KM], G[GC.ETA], G[GC.GEAR], G[GC.KE]
    a = res * d / (km * eta * gear)
    bb = ke * gear
    vpos = 0.0 if 0.0 > volts else volts
    return (-bb + math.sqrt(bb * bb + 4.0 * a * vpos)) / (2.0 * a)


@kernel
def motor_model_step(G, om, volts, dt):
    """The controller's copy of the motor law (1.13), integrated with the commanded voltages: what
    the rotors actually do (they lag the command by ~44 ms). Semi-implicit Euler (stable for any dt):
    J dw = kv V - (kw + d w) w, implicit in the damping. ``om`` (4, rad/s) is advanced in place."""
    jtp, d, kv, kw = G[GC.JTP], G[GC.D], G[GC.KV], G[GC.KW]
    for i in range(4):
        w = om[i]
        w = (jtp * w + dt * kv * volts[i]) / (jtp + dt * (kw + d * w))
        om[i] = w if w > 0.0 else 0.0


@kernel
def actuate(S, G, U1, U2, U3, U4, vbus, dt, out):
    """The output stage: the mixer inside what ``vbus`` allows, the motor inverse (with the rotor-
    acceleration feed-forward CTRL_MOT_FF), voltages saturated to [0, vbus] into ``out[0:4]`` and
    ``S[SC.LV]``, the motor model advanced. Returns (Ua, Ub, Uc): the achieved command of the
    saturated mixer, and the motor model's U before and after this step (12 values)."""
    wmax = motor_speed(G, vbus)
    mixer_saturating(G, U1, U2, U3, U4, wmax * wmax, out)      # out[0:4] = Omega_i^2 (scratch)
    w1, w2, w3, w4 = out[0], out[1], out[2], out[3]
    ff = G[GC.MOT_FF]
    for i in range(4):
        om = math.sqrt(out[i])
        dom = ff * (om - S[SC.OMP + i]) / dt if ff > 0.0 else 0.0
        v = motor_voltage(G, om, dom)
        v = 0.0 if v < 0.0 else (vbus if v > vbus else v)
        S[SC.OMP + i] = om
        out[i] = v
        S[SC.LV + i] = v
    Ua0, Ua1, Ua2, Ua3 = mixer_forward(G, w1, w2, w3, w4)
    o1, o2, o3, o4 = S[SC.OM], S[SC.OM + 1], S[SC.OM + 2], S[SC.OM + 3]
    Ub0, Ub1, Ub2, Ub3 = mixer_forward(G, o1 * o1, o2 * o2, o3 * o3, o4 * o4)
    motor_model_step(G, S[SC.OM:SC.OM + 4], out, dt)
    o1, o2, o3, o4 = S[SC.OM], S[SC.OM + 1], S[SC.OM + 2], S[SC.OM + 3]
    Uc0, Uc1, Uc2, Uc3 = mixer_forward(G, o1 * o1, o2 * o2, o3 * o3, o4 * o4)
    return Ua0, Ua1, Ua2, Ua3, Ub0, Ub1, Ub2, Ub3, Uc0, Uc1, Uc2, Uc3


@kernel
def finish(S, U1, U2, U3, U4, Ua0, Ua1, Ua2, Ua3, phi_d, th_d, psi_d, out):
    """Bookkeeping after the output stage: last commanded / achieved U, and ``out[4:11]``."""
    S[SC.LU], S[SC.LU + 1], S[SC.LU + 2], S[SC.LU + 3] = U1, U2, U3, U4
    S[SC.LUA], S[SC.LUA + 1], S[SC.LUA + 2], S[SC.LUA + 3] = Ua0, Ua1, Ua2, Ua3
    out[4], out[5], out[6], out[7] = U1, U2, U3, U4
    out[8], out[9], out[10] = phi_d, th_d, psi_d


# ---- bumpless start / switch (the common half; each controller's reset kernel calls it first) ------

@kernel
def _copy_optional(D, d, Src, s):
    """``D[d], D[d + 1]`` (value, has) = ``Src[s], Src[s + 1]``; the value is left as it is when the
    source has none."""
    if Src[s + 1] != 0.0:
        D[d] = Src[s]
        D[d + 1] = 1.0
    else:
        D[d + 1] = 0.0


@kernel
def reset_common(S, G, est, U0, has_u0, So, outer):
    """Start from the estimate ``est`` so that the first step's output equals ``U0`` (U1..U4; without
    ``has_u0`` the hover trim of the current weight at the current tilt, zero torques): the pending
    command, the last commands. ``outer`` (a controller switch): the position loops' integrators
    (clamped to this controller's limits) and virtual targets, the yaw and altitude targets and the
    motor model are taken over from the outgoing controller's state ``So`` (its common part).
    Otherwise the loops and targets start afresh, the yaw target at the present heading and the motor
    model at the estimate's rotor speeds (or the speeds of the pending command)."""
    if has_u0:
        u0, u1, u2, u3 = U0[0], U0[1], U0[2], U0[3]
    else:
        c = math.cos(est[E.EUL]) * math.cos(est[E.EUL + 1])
        c = 0.5 if 0.5 > c else c
        u0, u1, u2, u3 = (G[GC.MASS] * G[GC.G] + payload_weight(G, est)) / c, 0.0, 0.0, 0.0
    S[SC.PEND], S[SC.PEND + 1], S[SC.PEND + 2], S[SC.PEND + 3] = u0, u1, u2, u3
    S[SC.HAS_PEND] = 1.0
    if outer:
        for s, g in ((SC.LX, GC.LX), (SC.LY, GC.LY)):
            imax = G[g + LG.IMAX]
            i = So[s + LS.I]
            i = i if i < imax else imax                 # min(imax, i)
            S[s + LS.I] = i if i > -imax else -imax     # max(-imax, .)
            _copy_optional(S, s + LS.TGT, So, s + LS.TGT)
        _copy_optional(S, SC.YAWT, So, SC.YAWT)
        for j in range(4):
            S[SC.OM + j] = So[SC.OM + j]
        _copy_optional(S, SC.ZTGT, So, SC.ZTGT)
    else:
        for s in (SC.LX, SC.LY):
            S[s + LS.I] = 0.0
            S[s + LS.HAS_TGT] = 0.0
        S[SC.YAWT] = est[E.EUL + 2]
        S[SC.HAS_YAWT] = 1.0
        if est[E.HAS_ROT] != 0.0:
            for j in range(4):
                S[SC.OM + j] = est[E.ROT + j]
        else:
            w1, w2, w3, w4 = mixer_inverse(G, u0, u1, u2, u3)
            S[SC.OM], S[SC.OM + 1], S[SC.OM + 2], S[SC.OM + 3] = (math.sqrt(w1), math.sqrt(w2),
                                                                  math.sqrt(w3), math.sqrt(w4))
        S[SC.HAS_ZTGT] = 0.0
    S[SC.LU], S[SC.LU + 1], S[SC.LU + 2], S[SC.LU + 3] = u0, u1, u2, u3
    S[SC.LUA], S[SC.LUA + 1], S[SC.LUA + 2], S[SC.LUA + 3] = u0, u1, u2, u3
