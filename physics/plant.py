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
from physics.faults import FaultInputs
from physics.geometry import rotation
from physics.params import PlantParams
from physics.state import State
from physics.outputs import Outputs
from physics.terrain import OFF_WATER, terrain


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
    snags: int = 0            # times an armed snag caught the canister (Plant.snag)
    snag_breaks: int = 0      # times it broke free
    snag_broke_at: float = math.nan   # s, the last break
    snag_break_pull: float = 0.0      # N, the pull on the snag when it broke


class Plant(FaultInputs):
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

    # ---- the winch's command --------------------------------------------------------------------
    @property
    def winch_rate(self) -> float:
        """The line speed (m/s, payout positive) the winch is commanded: held until changed, as the
        motor voltages are over a step."""
        return float(self._p[Lx.P.WINCH_CMD])

    def winch(self, rate: float) -> None:
        """Command the winch's drum to pay out (``rate`` > 0) or reel in (< 0) the cable at ``rate`` m/s, or
        to stop and brake (0), from the next step on (the actuator input beside the motor voltages: one
        entry of the parameter vector, ``layout.P.WINCH_CMD``, so that a caller stepping the plant in its own
        kernel sees it at its next step). The drum limits it: the rate to +-winch.rate_max, the length to
        [winch.min_length, winch.max_length]; reeling in against more than winch.max_tension stalls it
        (it stops and brakes until the command changes: ``Outputs.winch_stalled``).
        Refused (ValueError, naming the value) without a winch or for a rate that is not a finite number."""
        if not self.params.winch_enabled:
            raise ValueError("no winch fitted (plant parameter 'winch.enabled' is 0): the cable's length is fixed")
        r = float(rate)
        if not math.isfinite(r):
            raise ValueError(f"winch rate {rate!r} is not a finite number of m/s")
        if r != self._p[Lx.P.WINCH_CMD]:
            self._aux[Lx.AUX.WSTALL] = 0.0      # a new command re-arms a stalled drum
        self._p[Lx.P.WINCH_CMD] = r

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
            ditched_at=float(a[Lx.AUX.DITCH_T]) if a[Lx.AUX.DITCHED] > 0.5 else math.nan,
            snags=int(a[Lx.AUX.SNAG_E]), snag_breaks=int(a[Lx.AUX.SNAG_N]),
            snag_broke_at=float(a[Lx.AUX.SNAG_AT]) if a[Lx.AUX.SNAG_N] > 0.5 else math.nan,
            snag_break_pull=float(a[Lx.AUX.SNAG_PK]))
        self._events_cache = (key, ev)
        return ev

    def registers(self) -> np.ndarray:
        """The plant's output vector (``layout.AUX``: the derivative's outputs and, from ``EV_FIRST`` on,
        the event registers), for a caller that steps the plant inside its own kernel and passes this
        array as the kernels' ``aux``, so that :meth:`events` sees what happened there."""
        return self._aux

    def clear_events(self) -> None:
        """Reset the event registers (counters to 0, no ditching; a stalled winch stays stalled)."""
        self._aux[Lx.EV_FIRST:Lx.AUX.WSTALL] = 0.0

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
        (Rotor kinetic energy and contact springs are not included.) With the winch, its work on the pair
        is ``state.winch_work``: with no other forces E(t) - E(0) equals it."""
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
                           fill_volume=fill_volume, taut=True, line_length=p.cable_length, winch_brake=True)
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
                       charge_drawn=(1.0 - p.battery_initial_soc) * p.battery_capacity_mah * 3.6,
                       line_length=p.cable_length, winch_brake=True)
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
