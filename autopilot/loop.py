"""The control loop: plant, sensors and controller on one fixed-rate clock. Sim time only; no wall clock.

One control tick = the sensors step (noise, bias, battery refresh, latency queue), the set-point,
the controller step (the one ``CTRL_TYPE`` selects; a pending switch first, with its bumpless
transfer) or motors off / idle voltage, then ``physics_hz / control_hz`` plant steps holding the
voltages (zero-order hold). :func:`autopilot.ticks.ticks` (numba) runs k >= 1 such ticks;
:class:`ControlLoop` owns the plant, the sensors and the controller(s) and is the only caller of it:

* :meth:`ControlLoop.tick` / :meth:`ControlLoop.run`: a given set-point every tick (the harness of the
  experiments, tuning and tests);
* :meth:`ControlLoop.fly`: k ticks as the vehicle commands them (motors off while disarmed, idle voltage
  while armed on the ground before take-off, else the target shaper's input-shaped reference with the
  anti-swing term, or ALT_HOLD's level attitude).

    loop = ControlLoop(plant, controller, sensors, physics_hz=1000, control_hz=500)
    loop.reset(state, volts)                 # default: plant.trim_hover()
    loop.tick(Setpoint(pos=np.array([0, 0, 2.0])))
    rec = loop.run(lambda t: setpoint, duration=10.0)   # dict of numpy arrays

The plant's angular-acceleration noise is held per plant step as in :meth:`physics.Plant.step`; the
held samples a call needs are drawn from the plant's generator before it (in order, so the stream is
the plant's), the sensors' draws of the k ticks in one call to their generator (the same stream as k
draws of 13). A controller whose observers must be discretised for the period (``S[SC.PREP_DT]``) makes
the kernel stop before its step; the loop prepares it (Python) and the kernel resumes there.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from autopilot.control import table
from autopilot.control.base import ControlOutput, Estimate, Setpoint
from autopilot.control.sensors import sense
from autopilot.control.switching import SwitchingController
from autopilot.layout import CMD, E, IO, OUT, SH, SP
from autopilot.logrow import LR, write_row
from autopilot.ticks import MODE_FLY, ticks
from autopilot.watch import NW, WATCH_MAX_PERIODS, watched_ticks
from physics import layout as Lx
from physics.plant import Outputs
from physics.state import State


class RateError(ValueError):
    """The control rate is not an integer divisor of the physics rate (or is not positive)."""


def check_rates(physics_hz: float, control_hz: float) -> int:
    """The number of physics steps per control tick, or :class:`RateError`."""
    if not (physics_hz > 0 and control_hz > 0):
        raise RateError(f"rates must be positive (physics {physics_hz} Hz, control {control_hz} Hz)")
    ratio = physics_hz / control_hz
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-9:
        raise RateError(f"control rate {control_hz:g} Hz must be an integer divisor of the physics rate "
                        f"{physics_hz:g} Hz (ratio {ratio:g}); e.g. {physics_hz / max(n, 1):g} Hz")
    return n


RECORD_FIELDS = ("t", "pos", "vel", "euler", "omega", "volts", "U", "attitude_d", "pos_d",
                 "load_pos", "cable_angle", "tension", "vbus", "taut")


# ---- the class ----------------------------------------------------------------------------------

class ControlLoop:
    """``plant`` + ``sensors`` (of that plant) + ``controller`` (one controller of
    :mod:`autopilot.control.table`, or a :class:`SwitchingController`) at ``control_hz`` (an integer
    divisor of ``physics_hz``, which must match the plant's step). Starts from ``state`` (default: the
    plant's hover trim) with a bumpless controller start."""

    def __init__(self, plant, controller, sensors, physics_hz: float = 1000.0, control_hz: float = 500.0,
                 state=None):
        self.n = check_rates(physics_hz, control_hz)
        if abs(plant.dt - 1.0 / physics_hz) > 1e-12:
            raise RateError(f"physics_hz {physics_hz:g} disagrees with the plant step {plant.dt:g} s "
                            f"(PlantParams integration.dt)")
        if sensors.plant is not plant:
            raise ValueError("the sensors must measure the loop's plant (Sensors(plant, ...))")
        self.plant, self.sensors, self._controller = plant, sensors, controller
        self.physics_hz, self.control_hz = float(physics_hz), float(control_hz)
        self.dt = 1.0 / control_hz
        self._switching = isinstance(controller, SwitchingController)
        if self._switching:
            ctrls = controller.controllers
        else:
            table.type_of(controller)                     # a controller of the table
            ctrls = (controller,) * len(table.TABLE)      # (one compiled kernel for every set-up)
        self._ctrls = ctrls
        self._kinds = np.array([table.type_of(c) for c in ctrls], dtype=np.int64)
        self._Ss = tuple(c.S for c in ctrls)
        self._Gs = tuple(c.G for c in ctrls)
        self._pv = plant.kernel_vectors
        self._x = np.zeros(Lx.X.SIZE)
        self._V = np.zeros(4)
        self._io = np.zeros(IO.SIZE)
        self._cmd = np.zeros(CMD.SIZE)
        self._sp = np.zeros(SP.SIZE)
        self._est = np.zeros(E.SIZE)
        self._out = np.zeros(OUT.SIZE)
        self._u0 = np.zeros(4)
        self._xb = np.zeros(Lx.X.SIZE)
        self._dx = np.zeros(Lx.X.SIZE)
        self._aux = plant.registers()    # the plant's: the events recorded in the kernel are the plant's
        self._vectors = (self._cmd, self._sp, self._est, self._x, self._V, self._io, self._out,   # ticks' L
                         self._u0, self._xb, self._dx, self._aux)
        # the crash check's cheap read (tilt_error_bound): Python floats from the vectors without numpy scalars
        self._tilt_views = (memoryview(self._io), memoryview(self._out), memoryview(self._est),
                            IO.MODE, float(MODE_FLY), OUT.ATT_D, E.EUL)
        self._xs = np.zeros(Lx.X.SIZE)   # a watched run's snapshot at its last navigation boundary
        self._auxs = np.zeros_like(self._aux)
        self._rows = np.zeros((WATCH_MAX_PERIODS, LR.SIZE))   # a watched run's onboard-log rows
        self._no_shaper = np.zeros(SH.SIZE)
        self._sh = self._no_shaper          # the shaper vector of the last call (a log row reads it)
        self._no_noise = np.zeros((1, 3))
        self._cache: dict = {}
        self.reset(state)

    # ---- start ---------------------------------------------------------------------------------
    def reset(self, state=None, volts=None) -> None:
        """Start from ``state`` (default: calm-air hover trim at 2 m with its voltages) holding
        ``volts`` (V, 4; default: the trim's, or the voltages held so far) with a bumpless controller
        start."""
        if state is None:
            state, v = self.plant.trim_hover()
            self._V[:] = v
        if volts is not None:
            self._V[:] = volts
        self._x[:] = state.as_array()
        io = self._io
        io[:] = 0.0
        io[IO.T] = state.t
        io[IO.MODE] = -1.0                     # no controller output yet
        self.sensors.reset()
        self._sense()
        self._reset_active()

    def reset_controller(self) -> None:
        """A fresh measurement and a bumpless restart of the active controller from it."""
        self._sense()
        self._reset_active()

    def _sense(self) -> None:
        s = self.sensors
        s.refresh()
        t = float(self._io[IO.T])
        sense(t, self._x, self._V, s.vector, s.queue, s.draw(1), *self._pv, self.plant.noise_at(t),
              self._dx, self._aux, self._est)
        self._cache.clear()

    def _active(self) -> int:
        c = self._controller
        return c.active if isinstance(c, SwitchingController) else 0

    def _reset_active(self) -> None:
        a = self._active()
        c = self._ctrls[a]
        table.reset(int(self._kinds[a]), c.S, c.G, self._est, self._u0, False, c.S, False)

    # ---- ticks ---------------------------------------------------------------------------------
    def tick(self, setpoint: Setpoint) -> None:
        """One control period with ``setpoint``: sensors, controller, then ``n`` plant steps."""
        cmd = self._cmd
        cmd[CMD.GIVEN] = 1.0
        cmd[CMD.GIVEN_FLAGS] = setpoint.pack(self._sp)
        self._run(1, self._no_shaper)

    def fly(self, k: int, *, armed: bool, idle: bool, idle_volts: float, shaper, speeds, swing: float,
            yaw: float | None, yaw_rate: float | None, alt_hold: bool, watch: np.ndarray | None = None,
            attitude: tuple[float, float] = (0.0, 0.0), test_volts=None, a_z: float = 2.0,
            thrust: float | None = None) -> int:
        """``k`` control periods as the vehicle commands them: motors off unless ``armed``; the idle
        voltage ``idle_volts`` (V) while ``idle`` and landed; else the target ``shaper``
        (:class:`autopilot.navigator.TargetShaper`, advanced every tick with ``speeds`` = (v_xy, v_up,
        v_dn, a_xy), m/s and m/s^2, and input-shaped at the pendulum frequency) as the set-point with the
        anti-swing gain ``swing`` (1/s), the yaw
        ``yaw`` (rad) or ``yaw_rate`` (rad/s) or holding it; ``alt_hold``: the ``attitude`` (roll,
        pitch, rad; default level) with the altitude flown instead; ``thrust`` (N): that vertical force
        instead of the altitude loop's (a pilot's throttle); ``a_z`` (m/s^2): the shaper's vertical
        acceleration limit; ``test_volts`` (V, 4, armed): the motor test's voltages on the ground
        instead of anything else.
        With a navigation ``watch`` (:data:`autopilot.watch.NW`; ``k`` starts a navigation period) the
        run stops at the first period boundary outside its bounds (:func:`autopilot.watch.watched_ticks`).
        Returns the ticks run."""
        cmd = self._cmd
        cmd[CMD.GIVEN] = 0.0
        cmd[CMD.ARMED] = 1.0 if armed else 0.0
        cmd[CMD.IDLE] = 1.0 if idle else 0.0
        cmd[CMD.IDLE_VOLTS] = idle_volts
        cmd[CMD.ALT_HOLD] = 1.0 if alt_hold else 0.0
        cmd[CMD.SWING] = swing
        cmd[CMD.V_XY], cmd[CMD.V_UP], cmd[CMD.V_DN], cmd[CMD.A_XY] = speeds
        cmd[CMD.YAW], cmd[CMD.HAS_YAW] = (0.0, 0.0) if yaw is None else (yaw, 1.0)
        cmd[CMD.YAW_RATE], cmd[CMD.HAS_YAW_RATE] = (0.0, 0.0) if yaw_rate is None else (yaw_rate, 1.0)
        cmd[CMD.ROLL], cmd[CMD.PITCH] = attitude
        cmd[CMD.A_Z] = a_z
        cmd[CMD.THRUST], cmd[CMD.HAS_THRUST] = (0.0, 0.0) if thrust is None else (thrust, 1.0)
        if test_volts is None:
            cmd[CMD.TEST] = 0.0
        else:
            cmd[CMD.TEST] = 1.0
            cmd[CMD.TEST_V:CMD.TEST_V + 4] = test_volts
        return self._run(int(k), shaper.vector, watch)

    def _run(self, k: int, sh: np.ndarray, watch: np.ndarray | None = None) -> int:
        c, io, s, plant = self._controller, self._io, self.sensors, self.plant
        self._sh = sh
        switching = self._switching
        io[IO.ACTIVE], io[IO.WANT] = (c.active, c.wanted) if switching else (0, 0)
        s.refresh()
        N = s.draw(k)
        t0, pdt = float(io[IO.T]), plant.dt
        nz = plant.environment.noise
        noisy = nz.power > 0.0
        if noisy:
            k0, NZ = plant.noise_window(t0, t0 + (k * self.n + 1) * pdt)
            ts = nz.sample_time
        else:
            k0, NZ, ts = 0, self._no_noise, 1.0
        L = self._vectors
        T = (self._Ss, self._Gs, self._kinds, s.vector, s.queue, N, *self._pv, NZ, k0, ts, noisy, pdt,   # ticks' T
             self.n, self.dt)
        i = 0
        io[IO.NAV_T] = np.nan
        while True:
            if watch is None:
                ticks(i, k, L, T, sh)
            else:
                watched_ticks(i, k, watch, L, T, sh, self._xs, self._auxs, self._rows)
            if io[IO.SWITCHED] != 0.0:
                io[IO.SWITCHED] = 0.0
                c.switched(float(io[IO.SW_T]))
            if io[IO.NEED_PREP] == 0.0:
                break
            io[IO.NEED_PREP] = 0.0
            self._ctrls[int(io[IO.ACTIVE])].prepare(self.dt)
            i = int(io[IO.DONE])
        self._cache.clear()
        done = int(io[IO.DONE])
        if done < k:                   # a watched run stopped early: the draws of the ticks not run
            s.give_back(k - done)      # are the next ticks' (the plant's noise samples are by time)
        return done

    def run(self, setpoint_fn: Callable[[float], Setpoint], duration: float, record: bool | int = True,
            on_tick: Callable | None = None, stop: Callable | None = None) -> dict[str, np.ndarray]:
        """Tick for ``duration`` s of sim time. ``setpoint_fn(t)`` gives the set-point; ``record``
        True (every tick), an int k (every k-th tick) or False. ``on_tick(loop)`` is called after
        each tick (e.g. to change the environment or switch controllers); ``stop(loop)`` True ends
        early. Returns arrays (see :data:`RECORD_FIELDS`); ``load_pos`` etc. are plant truth.
        The plant's derived outputs (cable angle, tension, vbus) are sampled at the recorded ticks."""
        every = int(record) if not isinstance(record, bool) else (1 if record else 0)
        n = int(round(duration * self.control_hz))
        rows: dict[str, list] = {k: [] for k in RECORD_FIELDS}
        for k in range(n):
            sp = setpoint_fn(self.t)
            if every and k % every == 0:
                self._record(rows, sp)
            self.tick(sp)
            if on_tick is not None:
                on_tick(self)
            if stop is not None and stop(self):
                break
        if every:
            self._record(rows, setpoint_fn(self.t))
        return {k: np.array(v) for k, v in rows.items()}

    def _record(self, rows, sp: Setpoint) -> None:
        s = self.state
        out = self.last_output
        volts = self.volts
        rows["t"].append(s.t)
        rows["pos"].append(s.pos)
        rows["vel"].append(s.vel)
        rows["euler"].append(s.euler)
        rows["omega"].append(s.omega)
        rows["volts"].append(volts)
        rows["U"].append(out.U if out is not None else np.full(4, np.nan))
        rows["attitude_d"].append(out.attitude_d if out is not None else np.full(3, np.nan))
        rows["pos_d"].append(np.asarray(sp.pos, dtype=float) if sp.pos is not None else np.full(3, np.nan))
        rows["load_pos"].append(s.load_pos)
        o = self.plant.outputs(s, volts)
        rows["cable_angle"].append(o.cable_angle)
        rows["tension"].append(o.tension)
        rows["vbus"].append(o.battery_voltage)
        rows["taut"].append(float(s.taut))

    # ---- what it shows -------------------------------------------------------------------------
    @property
    def controller(self):
        return self._controller

    @property
    def t(self) -> float:
        """s, plant time."""
        return float(self._io[IO.T])

    @property
    def state(self) -> State:
        """The plant state (truth) now."""
        s = self._cache.get("state")
        if s is None:
            s = self._cache["state"] = State(self._io[IO.T], self._x.copy())
        return s

    @property
    def estimate(self) -> Estimate:
        """What the controller got at the last tick (or measurement)."""
        e = self._cache.get("estimate")
        if e is None:
            e = self._cache["estimate"] = Estimate._owning(self._est.copy())
        return e

    @property
    def last_output(self) -> ControlOutput | None:
        """The controller's output of the last tick (None: it did not run: motors off / idle, or
        nothing since the reset)."""
        if int(self._io[IO.MODE]) != MODE_FLY:
            return None
        o = self._cache.get("output")
        if o is None:
            v = self._out
            o = self._cache["output"] = ControlOutput(v[OUT.VOLTS:OUT.VOLTS + 4].copy(), v[OUT.U:OUT.U + 4].copy(),
                                                      v[OUT.ATT_D:OUT.ATT_D + 3].copy())
        return o

    def tilt_error_bound(self) -> float:
        """rad, an upper bound of the angle between the thrust axis the controller's last tick asked for
        and the estimate's (|roll error| + |pitch error|; 0 when the controller did not run): cheap, for a
        check to skip its work below a threshold."""
        io, o, e, mode, fly, d, a = self._tilt_views
        if io[mode] != fly:
            return 0.0
        return abs(o[d] - e[a]) + abs(o[d + 1] - e[a + 1])

    @property
    def volts(self) -> np.ndarray:
        """V, the motor voltages held over the plant steps (a copy)."""
        return self._V.copy()

    def outputs(self):
        """The plant's outputs (truth: tension, battery, ...) now, under the held voltages."""
        return self.plant.outputs_of(float(self._io[IO.T]), self._x, self._V)

    @property
    def landed(self) -> bool:
        """The plant's landed flag now (``state.landed`` without the state's copy)."""
        return bool(self._x[Lx.X.LANDED] > 0.5)

    @property
    def quad_z(self) -> float:
        """m, the quad's true height now (``state.pos[2]`` without the state's copy)."""
        return float(self._x[Lx.X.POS + 2])

    def watched_rows(self, watch: np.ndarray) -> np.ndarray:
        """The onboard log's rows (:data:`autopilot.logrow.LR`) the last watched run wrote at the
        boundaries it passed (``watch[NW.ROWS_ON]``), oldest first: a view of the loop's buffer, valid
        until the next run (copy what is kept)."""
        return self._rows[:int(watch[NW.ROWS_N])]

    def log_row(self, rows: np.ndarray, j: int, truth) -> None:
        """Row ``j`` of ``rows`` (:data:`autopilot.logrow.LR`) at the present navigation boundary, with
        the plant's outputs ``truth`` there (:meth:`outputs`): what a watched run writes at a boundary."""
        a = self._active()
        write_row(rows, j, float(self._io[IO.T]), self._x, truth.output_vector, self._est, self._out, self._V,
                  self._sp, self._sh, self._ctrls[a].S, float(self._kinds[a]), float(self._io[IO.MODE]), self._pv[0],
                  self._pv[1], self._cmd)

    def set_rc(self, pulses) -> None:
        """What RC channels 1..14 read now (s; the onboard log's RCIN, :mod:`autopilot.logrow`)."""
        self._cmd[CMD.RC:CMD.RC + 14] = pulses[:14]

    def boundary_outputs(self):
        """The plant's outputs at the last navigation boundary the last watched run passed (what
        :meth:`outputs` gave there), or None if it passed none."""
        t = float(self._io[IO.NAV_T])
        if math.isnan(t):
            return None
        return Outputs(t, self._xs.copy(), self._auxs.copy(), self.plant)
