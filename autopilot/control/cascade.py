"""What the cascade PID and the PD-ADRC have in common around their inner loops: reading the
estimate, the set-point modes (position, velocity, attitude; yaw hold/angle/rate), the PIDx/PIDy
position loop (ERRATA §2), the mixer with saturation and the motor inverse, the bookkeeping of the
achieved command, and bumpless transfer.

The control step itself (both controllers' channels, the mixer, the motor model, the feedback of the
achieved command and the bumpless first step) is the numba kernel :func:`autopilot.control.fast.update`
over the flat state and gain vectors kept here; the Python attributes (``loop_x``, ``motor``,
``yaw_tgt``, ``last_U``, the subclasses' integrators and observers ...) are views of those vectors.
A subclass provides the resets (``_reset_inner``, ``_reset_z``, ``_transfer_z``) and its gains.
"""
from __future__ import annotations

import math

import numpy as np

from autopilot.control import fast as F
from autopilot.control import params as cparams
from autopilot.control.base import ControlOutput, Estimate, Setpoint
from autopilot.control.common import Frame, MotorModel, PositionLoop


# ---- attributes that live in the flat state/gain vectors (see autopilot.control.fast) -------------

class _Num:
    """A float (``kind`` "f"), int ("i") or optional float ("o": None while the flag at i + 1 is 0)
    in the owner's array ``arr`` ("_S" or "_G") at ``owner.<base> + i``."""

    def __init__(self, arr: str, i: int, kind: str = "f", base: str | None = None):
        self.arr, self.i, self.kind, self.base = arr, i, kind, base

    def _idx(self, obj):
        return self.i + (getattr(obj, self.base) if self.base else 0)

    def __get__(self, obj, cls=None):
        if obj is None:
            return self
        a, j = getattr(obj, self.arr), self._idx(obj)
        if self.kind == "o":
            return float(a[j]) if a[j + 1] != 0.0 else None
        return int(a[j]) if self.kind == "i" else float(a[j])

    def __set__(self, obj, v):
        a, j = getattr(obj, self.arr), self._idx(obj)
        if self.kind == "o":
            if v is None:
                a[j + 1] = 0.0
            else:
                a[j], a[j + 1] = v, 1.0
        else:
            a[j] = v


class _Vec:
    """``n`` values of the owner's array as a tuple (``kind`` "t"), list of floats ("l") or of
    ints ("il"); assignment copies in."""

    def __init__(self, arr: str, i: int, n: int, kind: str = "t", base: str | None = None):
        self.arr, self.i, self.n, self.kind, self.base = arr, i, n, kind, base

    def __get__(self, obj, cls=None):
        if obj is None:
            return self
        j = self.i + (getattr(obj, self.base) if self.base else 0)
        v = getattr(obj, self.arr)[j:j + self.n].tolist()
        if self.kind == "il":
            return [int(x) for x in v]
        return v if self.kind == "l" else tuple(v)

    def __set__(self, obj, v):
        if v is None:        # (LESO._m before the first discretisation)
            return
        j = self.i + (getattr(obj, self.base) if self.base else 0)
        getattr(obj, self.arr)[j:j + self.n] = v


class _LoopView(PositionLoop):
    """A :class:`PositionLoop` whose gains and state live in the controller's vectors."""

    kp = _Num("_G", F.L_KP, base="_go")
    ki = _Num("_G", F.L_KI, base="_go")
    kd = _Num("_G", F.L_KD, base="_go")
    imax = _Num("_G", F.L_IMAX, base="_go")
    umax = _Num("_G", F.L_UMAX, base="_go")
    leash = _Num("_G", F.L_LEASH, base="_go")
    i = _Num("_S", F.L_I, base="_so")
    tgt = _Num("_S", F.L_TGT, "o", base="_so")

    def __init__(self, S, G, so: int, go: int):
        self._S, self._G, self._so, self._go = S, G, so, go
        self.active = False


class _MotorView(MotorModel):
    """The controller's :class:`MotorModel` with the rotor speeds in its state vector."""

    om = _Vec("_S", F.S_OM, 4, "l")

    def __init__(self, fr: Frame, S, omega0: float = 0.0):
        self._S = S
        super().__init__(fr, omega0)

    def step(self, volts, dt: float) -> None:
        om = self.om
        j, d, kv, kw = self.fr.j_tp, self.fr.d, self.kv, self.kw
        for i in range(4):
            w = om[i]
            w = (j * w + dt * kv * volts[i]) / (j + dt * (kw + d * w))
            om[i] = w if w > 0.0 else 0.0
        self.om = om


def pack_estimate(est: Estimate) -> np.ndarray:
    """The estimate as the kernel's flat vector (``fast.E_*``)."""
    E = np.empty(F.NE)
    E[F.E_T] = est.t
    E[F.E_POS:F.E_POS + 3] = est.pos
    E[F.E_VEL:F.E_VEL + 3] = est.vel
    E[F.E_EUL:F.E_EUL + 3] = est.euler
    E[F.E_OMG:F.E_OMG + 3] = est.omega
    E[F.E_VBUS] = est.battery_voltage
    m = est.payload_mass
    E[F.E_MASS] = 0.0 if m is None else m
    E[F.E_HAS_MASS] = 0.0 if m is None else 1.0
    return E


def pack_setpoint(SP: np.ndarray, sp: Setpoint) -> int:
    """``sp``'s values into the kernel's vector (``fast.SP_*``); returns which are given (``fast.F_*``)."""
    f = 0
    v = sp.pos
    if v is not None:
        SP[0:3] = v
        f = 1
    v = sp.vel
    if v is not None:
        SP[3:6] = v
        f |= 2
    v = sp.acc
    if v is not None:
        SP[6:9] = v
        f |= 4
    v = sp.yaw
    if v is not None:
        SP[9] = v
        f |= 8
    v = sp.yaw_rate
    if v is not None:
        SP[10] = v
        f |= 16
    v = sp.attitude
    if v is not None:
        SP[11:13] = v[0], v[1]
        f |= 32
    v = sp.max_tilt
    if v is not None:
        SP[13] = v
        f |= 64
    return f


class CascadeBase:
    """State in ``self._S``, gains and frame constants in ``self._G`` (``autopilot.control.fast``);
    the attributes below (integrators, targets, observers, last commands) are views of them. The
    control step is ``fast.update``; resets and bumpless transfer are here."""

    name = "base"
    _kind = -1
    _xy_keys = ("PID_P_XY", "PID_I_XY", "PID_D_XY", "PID_IMAX_XY")

    yaw_tgt = _Num("_S", F.S_YAWT, "o")
    _ztgt = _Num("_S", F.S_ZTGT, "o")

    @property
    def ztgt(self) -> list:
        """[virtual altitude target or None] (climb-rate mode)."""
        return [self._ztgt]

    @ztgt.setter
    def ztgt(self, v) -> None:
        self._ztgt = v[0]
    last_U = _Vec("_S", F.S_LU, 4)          # commanded
    last_Ua = _Vec("_S", F.S_LUA, 4)        # achieved (after mixer / voltage saturation)
    last_volts = _Vec("_S", F.S_LV, 4, "l")
    _om_prev = _Vec("_S", F.S_OMP, 4, "l")
    _sat_xy = _Vec("_S", F.S_SATX, 2)

    @property
    def _pending(self):
        """U to match at the next update (bumpless), or None."""
        S = self._S
        return tuple(S[F.S_PEND:F.S_PEND + 4].tolist()) if S[F.S_HAS_PEND] != 0.0 else None

    @_pending.setter
    def _pending(self, v):
        if v is None:
            self._S[F.S_HAS_PEND] = 0.0
        else:
            self._S[F.S_PEND:F.S_PEND + 4] = v
            self._S[F.S_HAS_PEND] = 1.0

    def __init__(self, frame: Frame | None = None, params=None, **overrides):
        self.frame = frame or Frame.from_plant()
        src = dict(cparams.gains(params))
        src.update(overrides)
        self.g: dict[str, float] = src
        self._S = np.zeros(F.NS)
        self._G = np.zeros(F.NG)
        self._SP = np.zeros(F.NSP)
        self._ready_dt = None
        fr = self.frame
        self._G[:F.G_KW + 1] = (fr.mass, fr.g, fr.arm, fr.b, fr.d, fr.ke, fr.km, fr.eta, fr.gear, fr.res,
                                fr.j_tp, fr.motor_kv, fr.motor_kw)
        self.loop_x = _LoopView(self._S, self._G, F.S_LX, F.G_LX)
        self.loop_y = _LoopView(self._S, self._G, F.S_LY, F.G_LY)
        for lp in (self.loop_x, self.loop_y):     # PositionLoop(0, 0, 0, 0, 1, 1)
            lp.umax = lp.leash = 1.0
        self.motor = _MotorView(fr, self._S, fr.hover_speed(fr.mass + fr.canister_mass))
        self._init_channels()
        self.yaw_tgt = None
        self._started = False
        self.configure({})

    def _init_channels(self) -> None:
        pass

    # ---- parameters ----------------------------------------------------------------------------
    def configure(self, changes: dict) -> None:
        """Apply parameter changes (names as in CONTROL_PARAMS) in flight."""
        self.g.update({k: float(v) for k, v in changes.items()})
        g = self.g
        kp, ki, kd, im = (g[k] for k in self._xy_keys)
        for lp in (self.loop_x, self.loop_y):
            lp.kp, lp.ki, lp.kd, lp.imax = kp, ki, kd, im
            lp.umax, lp.leash = g["CTRL_ACC_MAX"], g["CTRL_LEASH"]
        G = self._G
        G[F.G_MOT_FF], G[F.G_MAX_TILT] = g["CTRL_MOT_FF"], g["max_tilt"]
        G[F.G_LOAD_MASS], G[F.G_LEASH] = g["CTRL_LOAD_MASS"], g["CTRL_LEASH"]
        G[F.G_B0Z] = g["ADRC_B0_Z"]
        self._configure()

    def _configure(self) -> None:
        pass

    # ---- interface -----------------------------------------------------------------------------
    def reset(self, est: Estimate, u_init=None, outer: "CascadeBase | None" = None) -> None:
        """Bumpless start from ``est``: integrators/observers are set so that the first output equals
        ``u_init`` (U1..U4; default: hover trim of the current mass, zero torques). ``outer`` (another
        controller) hands over the position-loop integrators, virtual targets and yaw target."""
        m_tot = self.frame.mass + self._load_mass(est)
        if u_init is None:
            c = max(math.cos(est.euler[0]) * math.cos(est.euler[1]), 0.5)
            u_init = (m_tot * self.frame.g / c, 0.0, 0.0, 0.0)
        self._pending = tuple(float(u) for u in u_init)
        if outer is not None:
            self.loop_x.transfer_from(outer.loop_x)
            self.loop_y.transfer_from(outer.loop_y)
            self.yaw_tgt = outer.yaw_tgt
            self.motor.set(outer.motor.om)
            self._transfer_z(outer)
        else:
            self.loop_x.reset()
            self.loop_y.reset()
            self.yaw_tgt = float(est.euler[2])
            rs = getattr(est, "rotor_speeds", None)
            if rs is not None:
                self.motor.set(rs)
            else:
                w2 = _mix_nominal(self.frame, *self._pending)
                self.motor.set([math.sqrt(w) for w in w2])
            self._reset_z(est)
        self._reset_inner(est)
        self.last_U = self.last_Ua = self._pending
        self._started = True

    def _prepare(self, dt: float) -> None:
        self._ready_dt = dt

    def update(self, est: Estimate, sp: Setpoint, dt: float) -> ControlOutput:
        if not self._started:
            self.reset(est)
        if dt != self._ready_dt:
            self._prepare(dt)
        E = getattr(est, "_flat", None)
        if E is None:
            E = pack_estimate(est)
        SP = self._SP
        flags = pack_setpoint(SP, sp)
        out = np.empty(F.NOUT)
        F.update(self._kind, self._S, self._G, E, SP, flags, float(dt), out)
        if sp.attitude is not None:
            self.loop_x.active = self.loop_y.active = False
        return ControlOutput(out[0:4], out[4:8], out[8:11])

    # ---- helpers -------------------------------------------------------------------------------
    def _load_mass(self, est: Estimate) -> float:
        m = est.payload_mass
        return self.g["CTRL_LOAD_MASS"] if m is None else float(m)

    # subclass hooks (resets / transfer; the control step itself is fast.update)
    def _reset_inner(self, est): ...
    def _reset_z(self, est): ...
    def _transfer_z(self, other): ...


def _mix_nominal(fr: Frame, U1, U2, U3, U4):
    from autopilot.control.common import mixer_inverse

    return mixer_inverse(fr, U1, U2, U3, U4)


def z_target(state: list, z: float, zd, vzd, dt: float, leash: float):
    """Virtual altitude target for climb-rate mode (``zd`` None); ``state`` = [target or None]."""
    if zd is not None:
        state[0] = None
        return zd, (0.0 if vzd is None else vzd)
    vzd = 0.0 if vzd is None else vzd
    t = z if state[0] is None else state[0]
    t += vzd * dt
    t = min(max(t, z - leash), z + leash)
    state[0] = t
    return t, vzd
