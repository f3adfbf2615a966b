"""What the plant shows at a state: :class:`Outputs` (``Plant.outputs``), every field computed on its first
read from private copies of the state and the derivative's outputs."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from physics import dynamics
from physics import layout as Lx

if TYPE_CHECKING:
    from physics.plant import Plant


class _lazy:
    """A field of :class:`Outputs` computed on its first read (then an instance attribute)."""

    __slots__ = ("fn", "name")

    def __init__(self, fn):
        self.fn = fn

    def __set_name__(self, owner, name):
        self.name = name

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        v = obj.__dict__[self.name] = self.fn(obj)
        return v


class _scalar:
    """An :class:`Outputs` field: element ``i`` of its private copy ``vec`` ("_x" the state, "_a" the
    derivative's outputs) as a float, computed on its first read (then an instance attribute). The
    first such read of a copy converts it whole to a list (one call: the navigation tick reads about
    ten of these fields)."""

    __slots__ = ("vec", "lst", "i", "name")

    def __init__(self, vec: str, i: int):
        self.vec, self.lst, self.i = vec, vec + "_list", i

    def __set_name__(self, owner, name):
        self.name = name

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        d = obj.__dict__
        lst = d.get(self.lst)
        if lst is None:
            lst = d[self.lst] = d[self.vec].tolist()
        v = d[self.name] = lst[self.i]
        return v


def _view(vec: str, i: int, n: int) -> _lazy:
    """An :class:`Outputs` field: elements ``i`` .. ``i + n - 1`` of its private copy ``vec`` (a view)."""
    return _lazy(lambda self: getattr(self, vec)[i:i + n])


class Outputs:
    """What the plant shows at a state (SI): :meth:`Plant.outputs`. Read-only; every field is computed
    on its first read from private copies of the state and of the derivative's outputs taken when the
    object was made (the navigation reads a handful of the fields 50 times a second, a report all of
    them now and then). :data:`FIELDS` names them in order; ``repr`` and ``==`` go over all of them.

    Fields: ``t``; ``pos``, ``vel``, ``euler``, ``omega``, ``rotor_speeds``, ``load_pos``, ``load_vel``
    (the state's); ``cable_angle`` (rad, from the vertical; 0 = hanging straight down),
    ``cable_length`` (m, attachment to load, = L when taut), ``tension`` (N, 0 when slack), ``taut``,
    ``landed``, ``load_on_ground``, ``submerged_fraction``, ``buoyancy`` (N), ``fill_volume`` (m^3),
    ``fill_ml``, ``load_mass`` (kg, shell + water), ``battery_voltage`` (V, terminal),
    ``battery_current`` (A), ``battery_soc`` (0..1), ``charge_drawn_mah``, ``energy_drawn_wh``,
    ``motor_voltages`` (V applied, after the battery limit), ``thrust`` (U1, N), ``specific_force``
    (body frame, m/s^2: the accelerometer), ``water_surface`` (m, under the load; nan if not over
    water), ``ground_z`` (m, surface under the quad: ground or water), ``wind``, ``current`` (m/s);
    beyond the seed (docs/physics.md, "Outputs for the vehicle"): ``rotor_thrusts`` (N, each rotor:
    ground effect, inflow, submersion included), ``terrain_z`` (m, solid ground under the quad: the
    pool bottom over water), ``quad_water_surface`` (m, nan if not over water),
    ``frame_submerged_fraction`` (0..1 of frame.volume), ``frame_buoyancy`` (N), ``frame_in_water``,
    ``leg_load`` (N, the ground's normal force on the quad), ``contact_points`` (compliant legs
    touching), ``tilt`` (rad, body z from the vertical), ``tipped_over`` (on the ground and tilted
    beyond params.tip_angle), ``events`` (:class:`PlantEvents`, the integrator's registers then); the
    winch's: ``line_length`` (m, the cable's length l: cable.length without a winch), ``line_speed`` (m/s,
    dl/dt, payout positive), ``winch_braked``, ``winch_stalled`` (reeling in against more than
    winch.max_tension), ``winch_work`` (J, the winch's work on quad and canister so far)."""

    FIELDS = ("t", "pos", "vel", "euler", "omega", "rotor_speeds", "load_pos", "load_vel", "cable_angle",
              "cable_length", "tension", "taut", "landed", "load_on_ground", "submerged_fraction", "buoyancy",
              "fill_volume", "fill_ml", "load_mass", "battery_voltage", "battery_current", "battery_soc",
              "charge_drawn_mah", "energy_drawn_wh", "motor_voltages", "thrust", "specific_force",
              "water_surface", "ground_z", "wind", "current", "rotor_thrusts", "terrain_z",
              "quad_water_surface", "frame_submerged_fraction", "frame_buoyancy", "frame_in_water",
              "leg_load", "contact_points", "tilt", "tipped_over", "events",
              "line_length", "line_speed", "winch_braked", "winch_stalled", "winch_work")

    def __init__(self, t: float, x: np.ndarray, aux: np.ndarray, plant: Plant):
        d = self.__dict__
        d["t"], d["_x"], d["_a"], d["_plant"] = t, x, aux, plant

    def __setattr__(self, name, value):
        raise AttributeError(f"Outputs is read-only ({name})")

    def __repr__(self) -> str:
        return "Outputs(" + ", ".join(f"{k}={getattr(self, k)!r}" for k in self.FIELDS) + ")"

    def __eq__(self, other) -> bool:
        if not isinstance(other, Outputs):
            return NotImplemented
        for k in self.FIELDS:
            a, b = getattr(self, k), getattr(other, k)
            if isinstance(a, np.ndarray):
                if not np.array_equal(a, b, equal_nan=True):
                    return False
            elif a != b and not (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)):
                return False
        return True

    __hash__ = None

    # ---- the state ----
    _x_list = _lazy(lambda self: self._x.tolist())        # (what _scalar("_x", i) reads: one conversion)
    pos = _view("_x", Lx.X.POS, 3)
    vel = _view("_x", Lx.X.VEL, 3)
    euler = _view("_x", Lx.X.EUL, 3)
    omega = _view("_x", Lx.X.OMG, 3)
    rotor_speeds = _view("_x", Lx.X.ROT, 4)
    load_pos = _view("_x", Lx.X.LPOS, 3)
    load_vel = _view("_x", Lx.X.LVEL, 3)
    fill_volume = _scalar("_x", Lx.X.FILL)

    @_lazy
    def landed(self): return float(self._x[Lx.X.LANDED]) > 0.5
    @_lazy
    def fill_ml(self): return self.fill_volume * 1e6
    @_lazy
    def load_mass(self):
        p = self._plant.params
        return p.canister_mass + p.water_density * self.fill_volume
    @_lazy
    def battery_soc(self):
        p = self._plant._p          # (the capacity and state-of-charge offset in force: Plant.set_battery)
        return min(1.0, max(0.0, 1.0 - float(self._x[Lx.X.CHG]) / float(p[Lx.P.CAP_C]) - float(p[Lx.P.SOC_OFS])))
    @_lazy
    def charge_drawn_mah(self): return float(self._x[Lx.X.CHG]) / 3.6
    @_lazy
    def energy_drawn_wh(self): return float(self._x[Lx.X.NRG]) / 3600.0

    # ---- the cable geometry and the tilt ----
    @_lazy
    def _geometry(self):
        # the attachment point pos + R s_B, s_B = (0, 0, -r_pen): only R's third column (ERRATA §2,
        # R = Rz(psi) Ry(theta) Rx(phi)), whose z is also cos(tilt)
        X = Lx.X
        x = self._x_list                                    # (the state as a list, shared with the scalars)
        x0, x1, x2 = x[X.POS:X.POS + 3]
        phi, th, psi = x[X.EUL:X.EUL + 3]
        l0, l1, l2 = x[X.LPOS:X.LPOS + 3]
        cf, sf, ct, st, cp, sp = math.cos(phi), math.sin(phi), math.cos(th), math.sin(th), math.cos(psi), math.sin(psi)
        r = -self._plant.params.cable_r_pen
        r02, r12, r22 = cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf
        d0, d1, d2 = l0 - (x0 + r02 * r), l1 - (x1 + r12 * r), l2 - (x2 + r22 * r)
        dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        angle = math.acos(max(-1.0, min(1.0, -d2 / dist))) if dist > 1e-12 else 0.0
        tilt = math.acos(max(-1.0, min(1.0, r22)))
        return dist, angle, tilt

    @_lazy
    def cable_length(self): return self._geometry[0]
    @_lazy
    def cable_angle(self): return self._geometry[1]
    @_lazy
    def tilt(self): return self._geometry[2]
    @_lazy
    def taut(self):
        # rigid cable: the mode flag; elastic: stretched (its tension is the spring's, >= 0); a detached
        # load (Plant.release_load) is on no cable
        p = self._plant.params
        if not p.cable_elastic:
            return float(self._x[Lx.X.TAUT]) > 0.5
        return self.cable_length > self.line_length and not self._plant.load_released
    @_lazy
    def tension(self):
        T = float(self._a[Lx.AUX.TENSION])
        if self._plant.params.cable_elastic:
            return T
        return max(0.0, T) if self.taut else 0.0
    # ---- the winch (docs/physics.md, "The winch") ----
    @_lazy
    def line_length(self):
        return float(self._x[Lx.X.LEN]) if self._plant.params.winch_enabled else self._plant.params.cable_length
    @_lazy
    def line_speed(self):
        return float(self._x[Lx.X.LDOT]) if self._plant.params.winch_enabled else 0.0
    @_lazy
    def winch_braked(self): return bool(self._plant.params.winch_enabled and self._x[Lx.X.WBRAKE] > 0.5)
    @_lazy
    def winch_stalled(self): return bool(self._plant.params.winch_enabled and self._a[Lx.AUX.WSTALL] > 0.5)
    winch_work = _scalar("_x", Lx.X.WWORK)

    @_lazy
    def tipped_over(self):
        return bool((self.landed or self.leg_load > 0.0) and self.tilt > self._plant.params.tip_angle)

    # ---- the derivative's outputs ----
    load_on_ground = _lazy(lambda self: float(self._a[Lx.AUX.LOADGND]) > 0.0)
    submerged_fraction = _scalar("_a", Lx.AUX.SUBFRAC)
    buoyancy = _scalar("_a", Lx.AUX.BUOY)
    battery_voltage = _scalar("_a", Lx.AUX.VBUS)
    battery_current = _scalar("_a", Lx.AUX.IBAT)
    motor_voltages = _view("_a", Lx.AUX.VM, 4)
    thrust = _scalar("_a", Lx.AUX.U1)
    specific_force = _view("_a", Lx.AUX.SF, 3)
    water_surface = _scalar("_a", Lx.AUX.SURF)
    ground_z = _scalar("_a", Lx.AUX.GROUND)
    rotor_thrusts = _view("_a", Lx.AUX.THRUST, 4)
    terrain_z = _scalar("_a", Lx.AUX.TERRAIN)
    quad_water_surface = _scalar("_a", Lx.AUX.QSURF)
    frame_submerged_fraction = _scalar("_a", Lx.AUX.FRAME_SUB)
    frame_buoyancy = _scalar("_a", Lx.AUX.FRAME_BUOY)
    frame_in_water = _lazy(lambda self: float(self._a[Lx.AUX.FRAME_SUB]) > 0.0)
    leg_load = _scalar("_a", Lx.AUX.LEGLOAD)
    contact_points = _lazy(lambda self: int(self._a[Lx.AUX.NCONTACT]))

    @_lazy
    def events(self): return self._plant._events_of(self._a)

    @property
    def output_vector(self) -> np.ndarray:
        """The derivative's outputs this object was made from (layout ``physics.layout.AUX``), for a
        kernel that reads them (the onboard log's row): the object's own copy, read it, never write it."""
        return self._a

    # ---- the environment ----
    def _fluid(self, off, which):
        pl = self._plant
        if pl.environment is pl._env_src:
            out = np.empty(3)
            dynamics.fluid_velocity(pl._env, off, float(self.t), out)
            return out
        return getattr(pl.environment, which).velocity(self.t)
    @_lazy
    def wind(self):
        # the derivative's (the same law at the same time) unless the environment was replaced since
        pl = self._plant
        return self._a[Lx.AUX.WIND:Lx.AUX.WIND + 3] if pl.environment is pl._env_src else self._fluid(Lx.ENV.WIND, "wind")
    @_lazy
    def current(self): return self._fluid(Lx.ENV.CUR, "current")
