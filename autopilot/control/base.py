"""What goes into and out of a controller, and the Python half every controller class shares.

Frames and units as everywhere inside: ENU world, FLU body, ZYX Euler angles (phi, theta, psi) in
rad, SI. ``None`` in a set-point field means "not controlled". The numerical work is in numba kernels
over flat vectors (layouts in :mod:`autopilot.layout`); the classes here only hold and name them.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from autopilot.control import params as cparams
from autopilot.control.common import Frame
from autopilot.layout import E, GC, LG, LS, SC, SP, SPF


class Estimate:
    """What the controller knows (the sensors step's output, not the plant truth): a read-only view
    of one estimate vector (layout ``E``), which it owns (a copy of what it is built from)."""

    __slots__ = ("_v",)

    def __init__(self, vector):
        v = (vector.copy() if type(vector) is np.ndarray and vector.dtype == np.float64
             else np.array(vector, dtype=np.float64))
        if v.shape != (E.SIZE,):
            raise ValueError(f"an estimate vector has {E.SIZE} entries (autopilot.layout.E), not {v.shape}")
        v.flags.writeable = False           # (its array fields are views of it: read-only too)
        self._v = v

    @classmethod
    def _owning(cls, v: np.ndarray) -> "Estimate":
        """An estimate that owns ``v`` (a float64 vector of E.SIZE that nobody else holds: the
        control loop's copy of its estimate), without the checks and the copy of ``Estimate(v)``."""
        v.flags.writeable = False
        e = cls.__new__(cls)
        e._v = v
        return e

    @classmethod
    def of(cls, t: float, pos, vel, euler, omega, battery_voltage: float, payload_mass: float | None = None,
           rotor_speeds=None, load_weight: float | None = None) -> "Estimate":
        """An estimate from named values (SI; ``None``: not known)."""
        v = np.zeros(E.SIZE)
        v[E.T] = t
        v[E.POS:E.POS + 3] = pos
        v[E.VEL:E.VEL + 3] = vel
        v[E.EUL:E.EUL + 3] = euler
        v[E.OMG:E.OMG + 3] = omega
        v[E.VBUS] = battery_voltage
        if payload_mass is not None:
            v[E.MASS], v[E.HAS_MASS] = payload_mass, 1.0
        if rotor_speeds is not None:
            v[E.ROT:E.ROT + 4] = rotor_speeds
            v[E.HAS_ROT] = 1.0
        if load_weight is not None:
            v[E.LOAD_W], v[E.HAS_LOAD_W] = load_weight, 1.0
        return cls(v)

    def vector(self) -> np.ndarray:
        """A copy of the flat vector (layout ``E``)."""
        return self._v.copy()

    @property
    def t(self) -> float:
        """s, time of the measurement."""
        return float(self._v[E.T])

    @property
    def pos(self) -> np.ndarray:
        """m, ENU."""
        return self._v[E.POS:E.POS + 3]

    @property
    def vel(self) -> np.ndarray:
        """m/s, ENU."""
        return self._v[E.VEL:E.VEL + 3]

    @property
    def euler(self) -> np.ndarray:
        """rad, (phi, theta, psi)."""
        return self._v[E.EUL:E.EUL + 3]

    @property
    def omega(self) -> np.ndarray:
        """rad/s, body (p, q, r)."""
        return self._v[E.OMG:E.OMG + 3]

    @property
    def battery_voltage(self) -> float:
        """V available to the motors."""
        return float(self._v[E.VBUS])

    @property
    def payload_mass(self) -> float | None:
        """kg hanging on the cable if known (None: the controller uses CTRL_LOAD_MASS)."""
        return float(self._v[E.MASS]) if self._v[E.HAS_MASS] != 0.0 else None

    @property
    def load_weight(self) -> float | None:
        """N, the hanging load's apparent weight (weight - buoyancy from the canister's depth sensor)
        if known (None: the controllers use payload_mass * g)."""
        return float(self._v[E.LOAD_W]) if self._v[E.HAS_LOAD_W] != 0.0 else None

    @property
    def rotor_speeds(self) -> np.ndarray | None:
        """rad/s, motors 1..4 (ESC telemetry) if known."""
        return self._v[E.ROT:E.ROT + 4] if self._v[E.HAS_ROT] != 0.0 else None

    def __repr__(self) -> str:
        return (f"Estimate(t={self.t:.3f}, pos={np.round(self.pos, 4).tolist()}, "
                f"euler={np.round(self.euler, 4).tolist()}, vbus={self.battery_voltage:.2f})")


@dataclass(frozen=True)
class Setpoint:
    """Position mode (default): ``pos`` (+ optional ``vel`` feed-forward); velocity mode: ``pos`` None
    and ``vel`` given; attitude mode (thesis 4.1, X/Y loops off): ``attitude`` = (phi_d, theta_d) with
    ``pos[2]`` (or ``vel[2]``) for Z. ``yaw`` is psi_d (None: hold). ``vel[2]`` alone with ``pos`` None
    in Z means climb-rate control."""

    pos: np.ndarray | None = None
    vel: np.ndarray | None = None
    acc: np.ndarray | None = None
    yaw: float | None = None
    yaw_rate: float | None = None
    attitude: tuple[float, float] | None = None
    max_tilt: float | None = None   # rad, overrides the parameter (e.g. gentle landing)
    thrust: float | None = None     # N, the vertical force instead of the altitude loop's (a pilot's throttle)

    def pack(self, v: np.ndarray) -> int:
        """The given values into the set-point vector ``v`` (layout ``SP``; the others are left as they
        are); returns the flags word (``SPF``) saying which are given."""
        f = 0
        x = self.pos
        if x is not None:
            v[SP.POS:SP.POS + 3] = x
            f = SPF.POS
        x = self.vel
        if x is not None:
            v[SP.VEL:SP.VEL + 3] = x
            f |= SPF.VEL
        x = self.acc
        if x is not None:
            v[SP.ACC:SP.ACC + 3] = x
            f |= SPF.ACC
        x = self.yaw
        if x is not None:
            v[SP.YAW] = x
            f |= SPF.YAW
        x = self.yaw_rate
        if x is not None:
            v[SP.YAW_RATE] = x
            f |= SPF.YAW_RATE
        x = self.attitude
        if x is not None:
            v[SP.ATT], v[SP.ATT + 1] = x[0], x[1]
            f |= SPF.ATT
        x = self.max_tilt
        if x is not None:
            v[SP.TILT] = x
            f |= SPF.TILT
        x = self.thrust
        if x is not None:
            v[SP.THRUST] = x
            f |= SPF.THRUST
        return f


@dataclass
class ControlOutput:
    voltages: np.ndarray                      # V, motors 1..4 (1 front, 2 right, 3 rear, 4 left)
    U: np.ndarray = field(default_factory=lambda: np.zeros(4))  # U1 (N), U2..U4 (N m) commanded
    attitude_d: np.ndarray = field(default_factory=lambda: np.zeros(3))  # desired phi, theta, psi


class ControllerBase:
    """The Python half of a controller: its state vector ``S`` (layout ``S_LAYOUT``, common part
    ``SC``) and gain vector ``G`` (``G_LAYOUT``, common part ``GC``: the frame's constants and the
    gains every controller has) filled from the parameter table (``params``: any ``name -> value``
    mapping, ``overrides`` on top), :meth:`configure` for live changes, :meth:`prepare` for a control
    period, and read-only views. The numerics are the module's ``step`` / ``reset`` kernels, called by
    the control loop (:mod:`autopilot.loop`) through :mod:`autopilot.control.table`."""

    name = "base"
    S_LAYOUT, G_LAYOUT = SC, GC
    _xy_keys = ("PID_P_XY", "PID_I_XY", "PID_D_XY", "PID_IMAX_XY")

    def __init__(self, frame: Frame | None = None, params=None, **overrides):
        self.frame = frame or Frame.from_plant()
        src = dict(cparams.gains(params))
        src.update(overrides)
        self.g: dict[str, float] = src
        self.S = np.zeros(self.S_LAYOUT.SIZE)
        self.G = self.frame.vector(self.G_LAYOUT.SIZE)
        for lg in (GC.LX, GC.LY):
            self.G[lg + LG.UMAX] = self.G[lg + LG.LEASH] = 1.0
        fr = self.frame
        self.S[SC.OM:SC.OM + 4] = fr.hover_speed(fr.mass + fr.canister_mass)
        self._init_state()
        self.configure({})

    def _init_state(self) -> None:
        pass

    def linear_state(self) -> list[int]:
        """Indices of ``S`` that are dynamic states of the step (what a linearisation perturbs:
        integrators, observers, the motor model, held samples), not flags, targets or bookkeeping."""
        return [SC.LX + LS.I, SC.LY + LS.I] + list(range(SC.OM, SC.OM + 4)) + list(range(SC.OMP, SC.OMP + 4))

    # ---- parameters ----------------------------------------------------------------------------
    def configure(self, changes: dict) -> None:
        """Apply parameter changes (names as in CONTROL_PARAMS; ``max_tilt`` in rad) in flight."""
        self.g.update({k: float(v) for k, v in changes.items()})
        g, G = self.g, self.G
        kp, ki, kd, im = (g[k] for k in self._xy_keys)
        for lg in (GC.LX, GC.LY):
            self._set_loop(lg, kp, ki, kd, im)
        G[GC.MOT_FF], G[GC.MAX_TILT] = g["CTRL_MOT_FF"], g["max_tilt"]
        G[GC.LOAD_MASS], G[GC.LEASH] = g["CTRL_LOAD_MASS"], g["CTRL_LEASH"]
        self._configure()

    def _set_loop(self, lg: int, kp, ki, kd, imax) -> None:
        """The gains of the position loop at ``G[lg:]`` (its limits: CTRL_ACC_MAX, CTRL_LEASH)."""
        G = self.G
        G[lg + LG.KP], G[lg + LG.KI], G[lg + LG.KD], G[lg + LG.IMAX] = kp, ki, kd, imax
        G[lg + LG.UMAX], G[lg + LG.LEASH] = self.g["CTRL_ACC_MAX"], self.g["CTRL_LEASH"]

    def _configure(self) -> None:
        pass

    def set_line_length(self, length: float) -> None:
        """The cable's length now (m; a winch's line, each navigation tick while there is one): a law with
        a model of the pendulum re-designs for it (the LQR); the others have none and ignore it."""

    def prepare(self, dt: float) -> None:
        """Make the controller ready to step at the period ``dt`` (s); the loop calls it when a step
        finds ``S[SC.PREP_DT]`` different from its period."""
        self.S[SC.PREP_DT] = dt

    # ---- read-only views -------------------------------------------------------------------------
    @property
    def yaw_target(self) -> float | None:
        """rad, the held yaw target (None before the first step)."""
        S = self.S
        return float(S[SC.YAWT]) if S[SC.HAS_YAWT] != 0.0 else None

    @property
    def altitude_target(self) -> float | None:
        """m, the climb-rate mode's virtual altitude target (None when not in climb-rate mode)."""
        S = self.S
        return float(S[SC.ZTGT]) if S[SC.HAS_ZTGT] != 0.0 else None

    @property
    def last_U(self) -> tuple:
        """Last commanded U1 (N), U2..U4 (N m)."""
        return tuple(self.S[SC.LU:SC.LU + 4].tolist())

    @property
    def last_Ua(self) -> tuple:
        """Last achieved U (after the mixer / battery limits)."""
        return tuple(self.S[SC.LUA:SC.LUA + 4].tolist())

    @property
    def last_volts(self) -> tuple:
        return tuple(self.S[SC.LV:SC.LV + 4].tolist())

    @property
    def motor_speeds(self) -> tuple:
        """rad/s, the controller's motor model."""
        return tuple(self.S[SC.OM:SC.OM + 4].tolist())

    @property
    def position_integrators(self) -> tuple:
        """m/s^2, the x and y position loops' integrators."""
        return float(self.S[SC.LX + LS.I]), float(self.S[SC.LY + LS.I])
