"""The slung-load quadrotor plant: motor voltages in, true state out.

    plant = Plant(PlantParams.from_seed(), environment="thesis", rng=np.random.default_rng(1))
    state, volts = plant.trim_hover(altitude=2.0)
    state = plant.step(state, volts)          # one fixed step (params.integration_dt)
    out = plant.outputs(state)                # named outputs: tension, swing angle, fill, ...
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from physics import dynamics, hull, integrator
from physics import layout as Lx
from physics.environment import Environment
from physics.geometry import rotation
from physics.params import PlantParams
from physics.state import State
from physics.terrain import OFF_WATER, terrain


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
    beyond params.tip_angle), ``events`` (:class:`PlantEvents`, the integrator's registers then)."""

    FIELDS = ("t", "pos", "vel", "euler", "omega", "rotor_speeds", "load_pos", "load_vel", "cable_angle",
              "cable_length", "tension", "taut", "landed", "load_on_ground", "submerged_fraction", "buoyancy",
              "fill_volume", "fill_ml", "load_mass", "battery_voltage", "battery_current", "battery_soc",
              "charge_drawn_mah", "energy_drawn_wh", "motor_voltages", "thrust", "specific_force",
              "water_surface", "ground_z", "wind", "current", "rotor_thrusts", "terrain_z",
              "quad_water_surface", "frame_submerged_fraction", "frame_buoyancy", "frame_in_water",
              "leg_load", "contact_points", "tilt", "tipped_over", "events")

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
    def battery_soc(self): return max(0.0, 1.0 - float(self._x[Lx.X.CHG]) / (self._plant.params.battery_capacity_mah * 3.6))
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
        return self.cable_length > p.cable_length and not self._plant.load_released
    @_lazy
    def tension(self):
        T = float(self._a[Lx.AUX.TENSION])
        if self._plant.params.cable_elastic:
            return T
        return max(0.0, T) if self.taut else 0.0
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


@dataclass(frozen=True)
class PlantEvents:
    """What happened since the plant was made (or :meth:`Plant.clear_events`): counters and the latest
    event's numbers, recorded by the integrator inside every step (also inside the fused loop).

    A new event shows as a counter that went up; the vehicle compares counters between its ticks."""

    touchdowns: int           # first ground contacts after being airborne (a bounce counts again)
    touchdown_speed: float    # m/s, vertical speed at the last touchdown (downwards positive)
    peak_leg_load: float      # N, largest ground force since the last touchdown (seed contact: equivalent)
    hard_landing: bool        # a touchdown exceeded contact.hard_landing_speed or contact.hard_landing_load
    snatches: int             # slack -> taut cable events
    snatch_peak_tension: float  # N, the last snatch's peak (rigid cable: the equivalent peak)
    snatch_impulse: float     # N s, the last snatch's impulse (rigid cable; 0 for the elastic one)
    ditched: bool             # the frame touched the water (seed contact: the quad "landed" on it)
    ditched_at: float         # s, when (nan if not)


class Plant:
    """Pure dynamics. ``environment`` is an :class:`Environment` or a preset name ("calm", "thesis").

    ``rng`` (a seeded ``numpy.random.Generator``) drives the angular-acceleration noise; the same
    generator state gives the same flight. ``hold_quad`` pins the quad (fixed pivot), ``hold_attitude``
    freezes only its attitude; both are for analysis and tests.
    """

    def __init__(self, params: PlantParams | None = None, environment: Environment | str = "calm",
                 rng: np.random.Generator | None = None, hold_quad: bool = False,
                 hold_attitude: bool = False, water: Sequence = ()):
        self.params = params or PlantParams.from_seed()
        if isinstance(environment, str):
            environment = Environment.preset(environment, water)
        self.environment = environment
        self.dt = self.params.integration_dt
        self._p = self.params.vector()
        self._p[Lx.P.HOLD_QUAD] = 1.0 if hold_quad else 0.0
        self._p[Lx.P.HOLD_ATT] = 1.0 if hold_attitude else 0.0
        self._env, self.water_table = environment.pack(self.params.contact_ground_z)
        self._water = tuple(self.water_table)   # (as the kernels take it: a plain tuple's call is cheaper)
        self._rng = rng if rng is not None else np.random.default_rng(0)
        self._noise_samples: list[np.ndarray] = []
        self._aux = np.zeros(Lx.AUX.SIZE)
        self._events_cache = None     # (the registers as a list, their PlantEvents)
        self._xout = np.zeros(Lx.X.SIZE)
        self._dx = np.zeros(Lx.X.SIZE)
        self._env_src = environment          # what self._env was packed from (see outputs)

    # ---- options --------------------------------------------------------------------------------
    def set_option(self, name: str, enabled: bool) -> None:
        """Switch modelling terms: "gyro" (rotor gyroscopic torque), "rotor_reaction" (-J dOmega_r/dt
        yaw reaction, J = params.j_gyro), "added_mass". Used by the seed-reference comparison."""
        idx = {"gyro": Lx.P.GYRO, "rotor_reaction": Lx.P.ROTOR_REACTION, "added_mass": Lx.P.ADDED_MASS}[name]
        self._p[idx] = (self.params.canister_added_mass if name == "added_mass" else 1.0) if enabled else 0.0

    # ---- the load's attachment --------------------------------------------------------------------
    @property
    def load_released(self) -> bool:
        """The load is detached from the quad (:meth:`release_load`): it falls, floats and drifts on its
        own and the cable carries nothing."""
        return bool(self._p[Lx.P.LOAD_FREE] > 0.5)

    def release_load(self) -> None:
        """Detach the load from the quad from now on (a gripper's release, a cable that parts): the
        cable's tension is zero and it never snaps taut again; the load keeps its state and moves under
        gravity, buoyancy, drag and the ground alone. One flag of the parameter vector the kernels honour
        (``layout.P.LOAD_FREE``), so that a caller stepping the plant in its own kernel (the control
        loop: :attr:`kernel_vectors`) sees it at its next step. There is no re-attaching."""
        self._p[Lx.P.LOAD_FREE] = 1.0

    # ---- event registers ------------------------------------------------------------------------
    def events(self) -> PlantEvents:
        """The integrator's event registers (touchdowns, snatches, ditching); see :class:`PlantEvents`.
        (Built again only when a register changed: they are read every navigation tick.)"""
        return self._events_of(self._aux)

    def _events_of(self, a: np.ndarray) -> PlantEvents:
        """The :class:`PlantEvents` of the registers in ``a`` (an ``aux`` vector or a copy of one)."""
        key = a[Lx.EV_FIRST:].tolist()
        cached = self._events_cache
        if cached is not None and cached[0] == key:
            return cached[1]
        ev = PlantEvents(
            touchdowns=int(a[Lx.AUX.TD_N]), touchdown_speed=float(a[Lx.AUX.TD_V]),
            peak_leg_load=float(a[Lx.AUX.TD_F]), hard_landing=bool(a[Lx.AUX.TD_HARD] > 0.5),
            snatches=int(a[Lx.AUX.SN_N]), snatch_peak_tension=float(a[Lx.AUX.SN_F]),
            snatch_impulse=float(a[Lx.AUX.SN_J]), ditched=bool(a[Lx.AUX.DITCHED] > 0.5),
            ditched_at=float(a[Lx.AUX.DITCH_T]) if a[Lx.AUX.DITCHED] > 0.5 else math.nan)
        self._events_cache = (key, ev)
        return ev

    def registers(self) -> np.ndarray:
        """The plant's output vector (``layout.AUX``: the derivative's outputs and, from ``EV_FIRST`` on,
        the event registers), for a caller that steps the plant inside its own kernel and passes this
        array as the kernels' ``aux``, so that :meth:`events` sees what happened there."""
        return self._aux

    def clear_events(self) -> None:
        """Reset the event registers (counters to 0, no ditching)."""
        self._aux[Lx.EV_FIRST:] = 0.0

    # ---- noise ----------------------------------------------------------------------------------
    def noise_at(self, t: float) -> np.ndarray:
        """The held measurement-noise sample at ``t`` (3; the plant's own array: read, never write)."""
        nz = self.environment.noise
        if nz.power <= 0.0:
            return _ZERO3
        k = integrator.noise_index(float(t), nz.sample_time)
        while len(self._noise_samples) <= k:
            self._noise_samples.append(self._rng.normal(0.0, nz.sigma, 3))
        return self._noise_samples[k]

    def noise_window(self, t0: float, t1: float) -> tuple[int, np.ndarray]:
        """``(k0, samples)``: the held noise samples for every time in [t0, t1] (``samples[j]`` holds
        from index ``k0 + j`` on, see :func:`physics.integrator.noise_index`), drawing any not yet drawn
        from the plant's generator in order (the same samples :meth:`noise_at` gives). For a caller that
        steps the plant inside its own kernel. Without noise: ``(0, one row of zeros)``."""
        nz = self.environment.noise
        if nz.power <= 0.0:
            return 0, np.zeros((1, 3))
        if t0 < 0.0:
            raise ValueError(f"angular-acceleration noise is defined for t >= 0 only (t = {t0:g} s)")
        k0 = integrator.noise_index(float(t0), nz.sample_time)
        self.noise_at(t1)
        k1 = integrator.noise_index(float(t1), nz.sample_time)
        return k0, np.array(self._noise_samples[k0:k1 + 1])

    @property
    def kernel_vectors(self) -> tuple:
        """``(p, env, water)``: the packed parameter, environment and water vectors
        the kernels of :mod:`physics.dynamics` and :mod:`physics.integrator` take, for a caller that steps the plant inside its own
        kernel (the autopilot's control loop). The plant's own arrays: read them, do not modify them."""
        return self._p, self._env, self._water

    # ---- dynamics -------------------------------------------------------------------------------
    def derivatives(self, t: float, state: State, voltages) -> State:
        """The time derivative of the integrated fields (as a State whose fields are rates)."""
        dx = np.zeros(Lx.X.SIZE)
        dynamics.derivatives(float(t), state.as_array(), np.asarray(voltages, dtype=np.float64), self._p,
                             self._env, self._water, self.noise_at(t),
                             dx, self._aux)
        return State(t, dx)

    def step(self, state: State, voltages, dt: float | None = None) -> State:
        dt = self.dt if dt is None else float(dt)
        xout = np.empty(Lx.X.SIZE)
        integrator.rk4_step(state.t, state._x, np.asarray(voltages, dtype=np.float64), dt, self._p,
                            self._env, self._water,
                            self.noise_at(state.t), xout, self._aux)
        return State(state.t + dt, xout)

    def steps(self, state: State, voltages, n: int, dt: float | None = None) -> State:
        """``n`` steps with constant voltages (noise held per step as in :meth:`step`)."""
        dt = self.dt if dt is None else float(dt)
        V = np.asarray(voltages, dtype=np.float64)
        if self.environment.noise.power > 0.0:
            for _ in range(n):
                state = self.step(state, V, dt)
            return state
        xout = np.empty(Lx.X.SIZE)
        # (the kernel copies x into xout first and never writes x: the state's own vector is passed)
        integrator.rk4_steps(state.t, state._x, V, dt, int(n), self._p, self._env, self._water, _ZERO3, xout, self._aux)
        return State(state.t + n * dt, xout)

    # ---- cheap views for the sensors step ----------------------------------------------------------
    def kinematics(self, state: State) -> np.ndarray:
        """A copy of (pos, vel, euler, omega, rotor_speeds) as 16 values: what the sensors step reads
        every control tick (one copy instead of five)."""
        return state._x[Lx.X.POS:Lx.X.ROT + 4].copy()

    def battery_voltage(self, state: State, voltages=None) -> float:
        """``outputs(state, voltages).battery_voltage`` without the rest of the outputs."""
        V = _ZERO4 if voltages is None else np.asarray(voltages, dtype=np.float64)
        t = state.t
        dynamics.derivatives(float(t), state._x, V, self._p, self._env, self._water, self.noise_at(t), self._dx, self._aux)
        return float(self._aux[Lx.AUX.VBUS])

    # ---- outputs --------------------------------------------------------------------------------
    def outputs(self, state: State, voltages=None) -> Outputs:
        """The plant's outputs at ``state`` under ``voltages`` (V, 4; None: unloaded): the derivative
        evaluated there, its outputs and the state copied into an :class:`Outputs`."""
        V = _ZERO4 if voltages is None else (voltages if type(voltages) is np.ndarray and voltages.dtype == np.float64
                                             else np.asarray(voltages, dtype=np.float64))
        return self.outputs_of(float(state.t), state._x, V)

    def outputs_of(self, t: float, x: np.ndarray, V: np.ndarray) -> Outputs:
        """:meth:`outputs` at time ``t`` (float) of the state vector ``x`` (copied) under ``V`` (V, 4 floats)."""
        dynamics.derivatives(t, x, V, self._p, self._env, self._water, self.noise_at(t), self._dx, self._aux)
        return Outputs(t, x.copy(), self._aux.copy(), self)

    def energy(self, state: State) -> float:
        """Total mechanical energy of quad and canister (J): kinetic + gravitational potential.
        (Rotor kinetic energy and contact springs are not included.)"""
        p = self.params
        m_load = p.canister_mass + p.water_density * state.fill_volume
        w = state.omega
        ke = 0.5 * p.vehicle_mass * float(state.vel @ state.vel)
        ke += 0.5 * (p.vehicle_ixx * w[0] ** 2 + p.vehicle_iyy * w[1] ** 2 + p.vehicle_izz * w[2] ** 2)
        ke += 0.5 * m_load * float(state.load_vel @ state.load_vel)
        pe = p.vehicle_gravity * (p.vehicle_mass * state.pos[2] + m_load * state.load_pos[2])
        return ke + pe

    # ---- equilibria -----------------------------------------------------------------------------
    def hover_speed(self, load_mass: float | None = None) -> float:
        p = self.params
        m = p.vehicle_mass + (p.canister_mass if load_mass is None else load_mass)
        return math.sqrt(m * p.vehicle_gravity / (4.0 * p.vehicle_thrust_factor))

    def surface_below(self, x: float, y: float, z: float) -> float:
        """Height (m) of what is below (x, y): the water surface over water, else the ground (banks
        resolved within 2 m of their top); what the rotors' ground effect and a rangefinder see."""
        _pen, _nx, _ny, _nz, zt, zs, _c = terrain(float(x), float(y), float(z), 0.0, dynamics.REACH_QUAD,
                                                  self._water, self.params.contact_ground_z)
        return zs if zs > OFF_WATER else zt

    def body_clearance(self, x: float, y: float, z: float) -> float:
        """m between a level quad at (x, y, z) and the ground or a bank, any heading (< 0: it would touch;
        :func:`physics.hull.body_clearance`)."""
        return hull.body_clearance(float(x), float(y), float(z), self.params, self._water)

    def trim_hover(self, pos=(0.0, 0.0, 2.0), yaw: float = 0.0, fill_volume: float = 0.0):
        """Hover equilibrium in calm air with the load hanging still below the attachment point.

        Returns ``(state, voltages)``: the four motor voltages of the steady-state motor inverse that
        hold the rotors at Omega_H, where 4 b Omega_H^2 G = (M_q + m_load) g, G the ground-effect factor
        at the rotors' height (1 with ``rotor.ground_effect`` off). An elastic cable hangs stretched by
        m_load g / (EA / L).
        """
        p = self.params
        m_load = p.canister_mass + p.water_density * fill_volume
        om = self.hover_speed(m_load)
        pos = np.asarray(pos, dtype=np.float64)
        if p.rotor_ground_effect:
            om /= math.sqrt(p.ground_effect_factor(float(pos[2]) - self.surface_below(*pos)))
        v = p.motor_steady_voltage(om)
        hang = p.cable_length
        if p.cable_elastic:
            hang += m_load * p.vehicle_gravity / p.cable_stiffness
        load = pos + np.array([0.0, 0.0, -p.cable_r_pen - hang])
        state = State.make(pos=pos, euler=(0.0, 0.0, yaw), rotor_speeds=(om,) * 4, load_pos=load,
                           fill_volume=fill_volume, taut=True)
        return state, np.full(4, v)

    def on_ground(self, xy=(0.0, 0.0), yaw: float = 0.0, load_offset=(-0.2, 0.0)) -> State:
        """Quad landed at ``xy`` (motors stopped), canister resting on the ground beside it. With
        compliant legs the feet are compressed by their static sag (params.leg_rest_sag)."""
        p = self.params
        gz = p.contact_ground_z
        pos = np.array([xy[0], xy[1], gz + p.vehicle_leg_height - (p.leg_rest_sag if p.contact_legs else 0.0)])
        load = np.array([xy[0] + load_offset[0], xy[1] + load_offset[1],
                         gz + p.canister_radius - p.canister_mass * p.vehicle_gravity / p.contact_load_stiffness])
        s = State.make(pos=pos, euler=(0.0, 0.0, yaw), load_pos=load, landed=True, load_resting=True,
                       charge_drawn=(1.0 - p.battery_initial_soc) * p.battery_capacity_mah * 3.6)
        if np.linalg.norm(load - (pos + np.array([0, 0, -p.cable_r_pen]))) > p.cable_length:
            raise ValueError("load_offset puts the canister beyond the cable's reach")
        return s


_ZERO3 = np.zeros(3)
_ZERO4 = np.zeros(4)
_ZERO3 = np.zeros(3)     # noise_at's "no noise" (shared; the kernels only read it; a read-only array
                         # would be another numba type, another compiled version)




def rotation_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    R = np.empty((3, 3))
    rotation(float(phi), float(theta), float(psi), R)
    return R
