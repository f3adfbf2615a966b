"""The plant state: named fields in SI units (ENU world, FLU body, ZYX Euler angles)."""
from __future__ import annotations

import numpy as np

from physics import layout as Lx

_FIELDS = {
    "pos": (Lx.X.POS, 3), "vel": (Lx.X.VEL, 3), "euler": (Lx.X.EUL, 3), "omega": (Lx.X.OMG, 3),
    "rotor_speeds": (Lx.X.ROT, 4), "load_pos": (Lx.X.LPOS, 3), "load_vel": (Lx.X.LVEL, 3),
}
_SCALARS = {"fill_volume": Lx.X.FILL, "charge_drawn": Lx.X.CHG, "energy_drawn": Lx.X.NRG,
            "line_length": Lx.X.LEN, "line_speed": Lx.X.LDOT, "winch_work": Lx.X.WWORK,
            "winch_setpoint": Lx.X.WSET}
_FLAGS = {"taut": Lx.X.TAUT, "landed": Lx.X.LANDED, "load_resting": Lx.X.LREST, "winch_brake": Lx.X.WBRAKE}


class State:
    """Plant state at time ``t`` (s).

    Fields (all SI): ``pos`` quad CM (m, ENU), ``vel`` (m/s), ``euler`` = (phi, theta, psi) rad,
    ``omega`` = body rates (p, q, r) rad/s (FLU), ``rotor_speeds`` Omega_1..4 rad/s (1 front, 2 right,
    3 rear, 4 left), ``load_pos``/``load_vel`` canister centre (m, m/s), ``fill_volume`` water in the
    canister (m^3), ``charge_drawn`` (C) and ``energy_drawn`` (J) from the battery, and the mode
    flags ``taut`` (cable on its rigid-rod branch), ``landed`` (quad resting on the ground) and
    ``load_resting`` (canister held by static friction). The winch's (read by the plant only with
    ``winch.enabled``): ``line_length`` l (m, the cable paid out, attachment to the canister's centre),
    ``line_speed`` dl/dt (m/s, payout positive), ``winch_work`` (J done by the winch on quad and
    canister), ``winch_setpoint`` (m/s, the drum's speed set-point: the command after its limits) and the
    flag ``winch_brake``. Vector fields return copies.
    """

    __slots__ = ("t", "_x")

    def __init__(self, t: float, x: np.ndarray):
        self.t = float(t)
        self._x = x if type(x) is np.ndarray and x.dtype == np.float64 else np.asarray(x, dtype=np.float64)
        if self._x.shape != (Lx.X.SIZE,):
            raise ValueError(f"state vector must have {Lx.X.SIZE} entries")

    @classmethod
    def make(cls, t: float = 0.0, **kw) -> "State":
        s = cls(t, np.zeros(Lx.X.SIZE))
        return s.replace(**kw)

    def replace(self, t: float | None = None, **kw) -> "State":
        x = self._x.copy()
        for k, v in kw.items():
            if k in _FIELDS:
                i, n = _FIELDS[k]
                x[i:i + n] = np.asarray(v, dtype=np.float64).reshape(n)
            elif k in _SCALARS:
                x[_SCALARS[k]] = float(v)
            elif k in _FLAGS:
                x[_FLAGS[k]] = 1.0 if v else 0.0
            else:
                raise TypeError(f"unknown state field {k!r}")
        return State(self.t if t is None else t, x)

    def as_array(self) -> np.ndarray:
        """The flat vector (for numerical work inside ``physics``; never index it elsewhere)."""
        return self._x.copy()

    def velocities(self) -> tuple[float, float, float, float, float, float]:
        """(vx, vy, vz) of the quad and of the load as plain floats (cheap: no array copies)."""
        x = self._x
        return (float(x[Lx.X.VEL]), float(x[Lx.X.VEL + 1]), float(x[Lx.X.VEL + 2]),
                float(x[Lx.X.LVEL]), float(x[Lx.X.LVEL + 1]), float(x[Lx.X.LVEL + 2]))

    def copy(self) -> "State":
        return State(self.t, self._x.copy())

    def __repr__(self) -> str:
        return (f"State(t={self.t:.3f}, pos={np.round(self.pos, 4).tolist()}, "
                f"euler={np.round(self.euler, 4).tolist()}, load_pos={np.round(self.load_pos, 4).tolist()}, "
                f"taut={self.taut}, landed={self.landed})")


def _vec(name):
    i, n = _FIELDS[name]
    return property(lambda self: self._x[i:i + n].copy(), doc=f"{name} ({n} values)")


def _sca(name):
    i = _SCALARS[name]
    return property(lambda self: float(self._x[i]))


def _flag(name):
    i = _FLAGS[name]
    return property(lambda self: float(self._x[i]) > 0.5)


for _n in _FIELDS:
    setattr(State, _n, _vec(_n))
for _n in _SCALARS:
    setattr(State, _n, _sca(_n))
for _n in _FLAGS:
    setattr(State, _n, _flag(_n))
