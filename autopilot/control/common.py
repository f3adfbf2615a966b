"""Pieces both controllers share: the frame's nominal constants, the mixer (1.21) and its
saturation, the steady-state motor inverse (ERRATA §2), the motor model that says what torque the
motors actually deliver, and the position loop (ERRATA §2, replaces (1.23)-(1.26)).

Pure scalar Python on purpose: the controller runs at 500 Hz inside a simulation that should go
>= 50x real time, and small numpy arrays cost more than the arithmetic here.

Conventions (ERRATA §1): ENU world, FLU body, ZYX Euler angles, motors 1 front (+x), 2 right (-y),
3 rear (-x), 4 left (+y); 1 and 3 spin CCW. U1 (N), U2..U4 (N m).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from physics.params import PlantParams


def wrap_pi(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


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

    @classmethod
    def from_plant(cls, p: PlantParams | None = None) -> "Frame":
        p = p or PlantParams.from_seed()
        return cls(p.vehicle_mass, p.vehicle_gravity, p.vehicle_arm_length, p.vehicle_ixx,
                   p.vehicle_iyy, p.vehicle_izz, p.vehicle_thrust_factor, p.vehicle_drag_factor,
                   p.motor_ke, p.motor_km, p.motor_efficiency, p.motor_gear_ratio,
                   p.motor_resistance, p.j_tp, p.battery_cells, p.canister_mass, p.water_density)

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
        return math.sqrt(m_tot * self.g / (4.0 * self.b))

    def motor_time_constant(self, omega: float) -> float:
        """1/|A_p| of the linearised motor (ERRATA §2, 13): about 44 ms at hover."""
        return self.j_tp / (self.motor_kw + 2.0 * self.d * omega)


# ---- motor inverse --------------------------------------------------------------------------------

def motor_voltage(fr: Frame, omega: float, domega: float = 0.0) -> float:
    """Steady-state inverse of (1.13) (ERRATA §2): V = K_E N Om + R d Om^2/(K_M eta N)
    (+ J_TP R/(K_M eta N) dOm/dt). Not saturated (see :func:`motor_voltages`)."""
    kn = fr.km * fr.eta * fr.gear
    return fr.ke * fr.gear * omega + fr.res * fr.d * omega * omega / kn + fr.j_tp * fr.res / kn * domega


def motor_speed(fr: Frame, volts: float) -> float:
    """Steady rotor speed at a constant voltage (positive root of the steady-state (1.13))."""
    a = fr.res * fr.d / (fr.km * fr.eta * fr.gear)
    b = fr.ke * fr.gear
    return (-b + math.sqrt(b * b + 4.0 * a * max(volts, 0.0))) / (2.0 * a)


# ---- mixer ---------------------------------------------------------------------------------------

def mixer_forward(fr: Frame, w1: float, w2: float, w3: float, w4: float):
    """(U1..U4) from the squared rotor speeds Omega_i^2 (ERRATA §2)."""
    lb = fr.arm * fr.b
    return (fr.b * (w1 + w2 + w3 + w4), lb * (w4 - w2), lb * (w3 - w1),
            fr.d * (-w1 + w2 - w3 + w4))


def mixer_inverse(fr: Frame, U1: float, U2: float, U3: float, U4: float):
    """(1.21), each Omega_i^2 clipped at 0. Returns (Om1^2, .., Om4^2)."""
    c = U1 / (4.0 * fr.b)
    r = U2 / (2.0 * fr.b * fr.arm)
    p = U3 / (2.0 * fr.b * fr.arm)
    y = U4 / (4.0 * fr.d)
    return (max(c - p - y, 0.0), max(c - r + y, 0.0), max(c + p - y, 0.0), max(c + r + y, 0.0))


def mixer_saturating(fr: Frame, U1: float, U2: float, U3: float, U4: float, w2max: float):
    """(1.21) inside 0 <= Omega_i^2 <= w2max with attitude priority (as autopilots do): roll/pitch
    first (scaled down only if their spread alone exceeds the range), then the collective is shifted
    to fit them, then yaw gets what is left. Returns the four Omega_i^2 (all within limits)."""
    c = U1 / (4.0 * fr.b)
    r = U2 / (2.0 * fr.b * fr.arm)
    p = U3 / (2.0 * fr.b * fr.arm)
    y = U4 / (4.0 * fr.d)
    # roll/pitch parts per motor: 1 -p, 2 -r, 3 +p, 4 +r
    hi = max(abs(p), abs(r))
    lo = -hi
    # spread of the roll/pitch parts: max - min
    span = max(p, -p, r, -r) - min(p, -p, r, -r)
    if span > w2max:
        s = w2max / span
        p *= s
        r *= s
        hi = max(abs(p), abs(r))
        lo = -hi
        y = 0.0
    # collective shifted into [ -lo, w2max - hi ]
    c = min(max(c, -lo), w2max - hi)
    a1, a2, a3, a4 = c - p, c - r, c + p, c + r
    if y != 0.0:
        # largest s in [0, 1] with 0 <= a_i +- s y <= w2max (yaw adds -y to 1,3 and +y to 2,4)
        s = 1.0
        for a, sy in ((a1, -y), (a2, y), (a3, -y), (a4, y)):
            if sy > 0.0:
                room = w2max - a
                if sy > room:
                    s = min(s, max(room, 0.0) / sy)
            elif sy < 0.0:
                if -sy > a:
                    s = min(s, max(a, 0.0) / -sy)
        y *= s
    w1 = min(max(a1 - y, 0.0), w2max)
    w2 = min(max(a2 + y, 0.0), w2max)
    w3 = min(max(a3 - y, 0.0), w2max)
    w4 = min(max(a4 + y, 0.0), w2max)
    return w1, w2, w3, w4


def motor_voltages(fr: Frame, w2s, vbus: float, domega=None):
    """Voltages for the squared speeds ``w2s`` (4), saturated to [0, vbus]."""
    out = []
    for i, w2 in enumerate(w2s):
        om = math.sqrt(w2) if w2 > 0.0 else 0.0
        v = motor_voltage(fr, om, 0.0 if domega is None else domega[i])
        out.append(0.0 if v < 0.0 else (vbus if v > vbus else v))
    return out


class MotorModel:
    """The controller's copy of the motor law (1.13), integrated with the commanded voltages: what
    the rotors actually do (they lag the command by ~44 ms). Its speeds give the achieved U that the
    ESO is fed. Semi-implicit Euler (stable for any dt)."""

    __slots__ = ("fr", "om", "kv", "kw")

    def __init__(self, fr: Frame, omega0: float = 0.0):
        self.fr = fr
        self.kv = fr.motor_kv
        self.kw = fr.motor_kw
        self.om = [omega0] * 4

    def set(self, speeds) -> None:
        self.om = [float(w) for w in speeds]

    def step(self, volts, dt: float) -> None:
        j, d, kv, kw = self.fr.j_tp, self.fr.d, self.kv, self.kw
        om = self.om
        for i in range(4):
            w = om[i]
            # J dw = kv V - (kw + d w) w   -> implicit in the damping
            w = (j * w + dt * kv * volts[i]) / (j + dt * (kw + d * w))
            om[i] = w if w > 0.0 else 0.0

    def U(self):
        o = self.om
        return mixer_forward(self.fr, o[0] * o[0], o[1] * o[1], o[2] * o[2], o[3] * o[3])


# ---- position loop -------------------------------------------------------------------------------

# the position loop's force -> attitude map is the controllers' own numba function (one copy)
from autopilot.control.fast import attitude_from_force  # noqa: E402


def limit_tilt(phi: float, theta: float, max_tilt: float):
    """Scale (phi, theta) so that the body z-axis is at most ``max_tilt`` from vertical."""
    c = math.cos(phi) * math.cos(theta)
    cmin = math.cos(max_tilt)
    if c >= cmin:
        return phi, theta
    # bisection on a common scale factor (rarely used: attitude mode only)
    lo, hi = 0.0, 1.0
    for _ in range(30):
        m = 0.5 * (lo + hi)
        if math.cos(phi * m) * math.cos(theta * m) >= cmin:
            lo = m
        else:
            hi = m
    return phi * lo, theta * lo


def euler_rates(phi: float, theta: float, p: float, q: float, r: float):
    """(phi_dot, theta_dot, psi_dot) = T_Theta omega (ERRATA §2)."""
    sf, cf = math.sin(phi), math.cos(phi)
    ct = math.cos(theta)
    if abs(ct) < 1e-6:
        ct = 1e-6 if ct >= 0.0 else -1e-6
    tt = math.sin(theta) / ct
    return (p + sf * tt * q + cf * tt * r, cf * q - sf * r, (sf * q + cf * r) / ct)


class PositionLoop:
    """Outer loop per ERRATA §2: u = kp (Xd - X) + ki int(Xd - X) + kd (Vd - V) (+ acc ff), per axis.

    Position mode: target ``pos`` (+ optional ``vel``, ``acc`` feed-forward). Velocity mode: a virtual
    target integrates ``vel`` (so the same law holds speed without drift), kept within ``leash`` of
    the vehicle. The integrator is clamped to ``imax`` (m/s^2) and frozen while the output saturates
    in the direction of the error (anti-windup); ``transfer_from`` copies the state for a bumpless
    controller switch."""

    __slots__ = ("kp", "ki", "kd", "imax", "umax", "leash", "i", "tgt", "active")

    def __init__(self, kp: float, ki: float, kd: float, imax: float, umax: float, leash: float):
        self.kp, self.ki, self.kd, self.imax, self.umax, self.leash = kp, ki, kd, imax, umax, leash
        self.i = 0.0
        self.tgt = None      # virtual target (velocity mode)
        self.active = False

    def reset(self, i: float = 0.0) -> None:
        self.i = i
        self.tgt = None

    def transfer_from(self, other: "PositionLoop") -> None:
        self.i = max(-self.imax, min(self.imax, other.i))
        self.tgt = other.tgt

    def update(self, x: float, v: float, xd, vd, ad, dt: float, saturated: int = 0) -> float:
        """One step. ``xd`` None -> velocity mode on ``vd``. ``saturated`` is the sign of the
        direction the downstream loop could not follow last step (0 = not saturated)."""
        if xd is None:
            if vd is None:
                vd = 0.0
            if self.tgt is None:
                self.tgt = x
            self.tgt += vd * dt
            lo, hi = x - self.leash, x + self.leash
            self.tgt = lo if self.tgt < lo else (hi if self.tgt > hi else self.tgt)
            xd = self.tgt
        else:
            self.tgt = None
            if vd is None:
                vd = 0.0
        e = xd - x
        m = self.umax
        u = self.kp * e + self.i + self.kd * (vd - v) + (ad or 0.0)
        clipped = (u > m and e > 0.0) or (u < -m and e < 0.0)
        if not clipped and not (saturated and (e > 0.0) == (saturated > 0)):
            self.i += self.ki * e * dt
            self.i = -self.imax if self.i < -self.imax else (self.imax if self.i > self.imax else self.i)
            u = self.kp * e + self.i + self.kd * (vd - v) + (ad or 0.0)
        return -m if u < -m else (m if u > m else u)
