"""The simulated vehicle behind :class:`autopilot.interface.VehicleAPI` (what the bridge talks to):
arming, the GCS's commands and missions, over the plant and flight controller.

One fixed-rate clock (``loop``): physics at ``physics_hz``, the controller at ``control_hz`` (an integer
divisor), and this vehicle logic every ``nav_div`` control ticks (the navigation tick). Time is
simulation time only.

The ideas it composes, one module each: the flight modes (:mod:`autopilot.modes`: one class per mode,
which the vehicle enters, exits and steps through the registry), the navigation phases (take-off,
hold, land, RTL: :mod:`autopilot.flight`), the failsafes (:mod:`autopilot.failsafe`), the crash checks
(:mod:`autopilot.crash`), the pre-arm checks (:mod:`autopilot.arming`), the telemetry and mission
snapshots (:mod:`autopilot.snapshot`), the flight recorder and summary, and the watched navigation
periods (:mod:`autopilot.watch`); parts of the facade are mixins: :mod:`autopilot.actions` (yaw, ROI,
outputs, gripper, landing sequence), :mod:`autopilot.preflight` (checks, calibrations, motor test,
parameter reset, restart), :mod:`autopilot.missions`, :mod:`autopilot.sticks` (RC input, the pilot's
sticks, the switches), :mod:`autopilot.health` (faults, the navigation filter), :mod:`autopilot.safety`
(what a failsafe's trip or a crash finding does) and :mod:`autopilot.fencing`
(fence, rally points, where RTL goes). The vehicle is also the :class:`autopilot.modes.ModeContext`: what
a mode may touch (``say``, ``hold_here``, ``begin_*``, ``change_mode``, ``nav_state`` ...).
"""
from __future__ import annotations

import math

import numpy as np

from autopilot import snapshot
from autopilot.actions import Actions
from autopilot.arming import auto_disarm, auto_disarm_due, prearm_failure, throttle_failure
from autopilot.crash import CRASH_ANGLE_DEG, CrashMonitor
from autopilot.failsafe import Failsafes
from autopilot.fencing import Fencing
from autopilot.health import Health
from autopilot.flight import RTL_PHASES, Flight, FlightPhases, Phase
from autopilot.interface import AttitudeTarget, PositionTarget, Telemetry
from autopilot.modes import FlightMode, Mode, guided, make_modes
from autopilot.missions import Missions
from autopilot.navigator import TargetShaper
from autopilot.onboard_log import NO_LOG
from autopilot.params import ParamStore
from autopilot.preflight import Preflight
from autopilot.recorder import FlightRecorder
from autopilot.safety import Safety
from autopilot.sticks import Sticks
from autopilot.summary import flight_summary
from autopilot.watch import WATCH_MAX_PERIODS, NavigationWatch
from mission import bounds
from mission.executor import MissionExecutor
from mission.items import MissionItem
from mission.nav import NavState
from mission.status import Event, EventKind, Result, Severity
from physics.geo import LocalFrame
from physics.lift import LiftLimit

IDLE_VOLTS = 1.2          # motors spinning while armed on the ground (ArduCopter MOT_SPIN_ARM)


class Vehicle(Actions, Preflight, Missions, Health, Sticks, Fencing, Safety):
    """The emulated ArduCopter-like vehicle. ``loop`` steps plant + sensors + controller (see
    :mod:`autopilot.sitl`); ``params`` is the one parameter table's store (read in SI with
    ``params.si``)."""

    def __init__(self, loop, params: ParamStore, origin: LocalFrame, nav_hz: float = 50.0,
                 plant_params=None, water=(), rng=None, configured_params=(), scenario=None):
        self.loop = loop
        self.water = tuple(water)
        self.params = params
        self.origin = origin
        self.plant_params = plant_params
        self.nav_div = max(1, int(round(loop.control_hz / nav_hz)))
        if abs(loop.control_hz / self.nav_div - nav_hz) > 1e-6 and loop.control_hz % nav_hz:
            raise ValueError(f"navigation rate {nav_hz} Hz must divide the control rate {loop.control_hz} Hz")
        self.nav_dt = self.nav_div / loop.control_hz
        self._ticks = 0
        self.armed = False
        self._modes: dict[Mode, FlightMode] = make_modes()
        self.mode = Mode.LOITER  # boot in a mode that holds position (the mode switch is not read at boot)
        self._events: list[Event] = []
        self.recorder: FlightRecorder | None = None
        frame = loop.controller.frame       # what the autopilot knows of the pendulum (cable, masses)
        pp = loop.plant.params              # (a winch's drum: the ring holds its longest line's period)
        self.shaper = TargetShaper(self.loop.estimate.pos, length=frame.cable_length + frame.r_pen,
                                   g=frame.g, dt=loop.dt, kind=int(params["SWING_SHAPE"]),
                                   longest=(pp.winch_max_length + frame.r_pen) if pp.winch_enabled else None)
        self.nav = FlightPhases(self.shaper, params, self.say)
        self._init_fencing()
        self.fs = Failsafes(params, self.fence)
        self.crash = CrashMonitor(quad_mass=frame.mass)
        self._init_radio()                  # RC input (autopilot.sticks)
        self._gravity = loop.plant.params.vehicle_gravity   # (m/s^2: weighs the load for the crash monitor)
        self.home = tuple(float(v) for v in self.loop.estimate.pos)
        self._mission_items: list[MissionItem] = []
        self.executor: MissionExecutor | None = None
        self.speed_override: float | None = None
        self.storage_faults: dict[str, str] = {}   # what could not be saved ("parameters", "mission") -> why
        self.onboard_log = NO_LOG              # autopilot.onboard_log.OnboardLog when one is composed
        self._landed_since: float | None = 0.0
        self._armed_at = 0.0
        # the telemetry snapshot of this navigation tick: made at the first telemetry() after a tick
        # (the bridge's streams read it many times between two ticks), dropped at the next tick
        self._tel: Telemetry | None = None
        self._truth = None                     # the plant's outputs at the last navigation tick
        self._max_fill = LiftLimit(plant_params)   # mL liftable at a battery voltage (V)
        self.flights: list[dict] = []          # summaries of finished flights (arm -> disarm)
        self.flight_end_hooks: list = []       # fn(vehicle, recorder, summary) after each disarm
        # the shaper's limits (nav.speeds) for (speed override, returning, landing): read at every control
        # call, they change only with those three or a parameter (_param_changed drops them)
        self._speeds_cache = None
        params.on_change(self._param_changed)
        #: run the navigation periods in which the navigation tick has nothing to do in one call of the
        #: loop (see :meth:`advance`); False: one call per period (the same flight, for checking that)
        self.watch_periods = True
        self.watch = NavigationWatch(self.nav_div)
        self._tip_angle = float(loop.plant.params.tip_angle)
        self._init_actions()
        self._init_preflight()
        self._init_health(rng if rng is not None else np.random.default_rng(0), configured_params, scenario)
        self._refresh()

    def _param_changed(self, name: str, value: float) -> None:
        self._speeds_cache = None

    # ------------------------------------------------------------------ state
    @property
    def flight(self) -> Flight:
        """The navigation phase the present mode is flying (:class:`autopilot.flight.Flight`)."""
        return self.nav.flight

    @flight.setter
    def flight(self, f: Flight) -> None:
        self.nav.flight = f

    @property
    def flight_mode(self) -> FlightMode:
        """The present mode's object (:mod:`autopilot.modes`)."""
        return self._modes[self.mode]

    @property
    def failsafes(self) -> set[str]:
        """Names of the failsafes that have tripped (see :class:`autopilot.failsafe.Failsafes`)."""
        return self.fs.active

    @property
    def time_s(self) -> float:
        return self.loop.t

    @property
    def control_dt(self) -> float:
        return 1.0 / self.loop.control_hz

    @property
    def estimate(self):
        """What the controller knows now (:class:`autopilot.control.base.Estimate`)."""
        return self.loop.estimate

    @property
    def landed(self) -> bool:
        return self.loop.landed

    @property
    def truth(self):
        """Plant outputs at the last navigation tick (for reports and tests)."""
        return self._truth

    # ------------------------------------------------------------------ the clock
    def advance(self, dt_s: float) -> None:
        """Advance simulation time by ``dt_s`` (rounded to whole control ticks): the navigation tick
        every ``nav_div`` control ticks. When the navigation tick has nothing to do until something
        happens (:mod:`autopilot.watch`), the periods after it run in one call of the loop, which stops
        at the first period boundary where one of the rules' bounds is left; the navigation tick runs
        there: the same flight as one call per period, in one compiled call instead of several."""
        n = int(round(dt_s * self.loop.control_hz))
        nd = self.nav_div
        while n > 0:
            watch = None
            if self._ticks % nd == 0:
                self._navigate()
                if n > nd and self.watch_periods:
                    watch = self._watch()
            m = min(n, WATCH_MAX_PERIODS * nd) if watch is not None else min(n, nd - self._ticks % nd)
            done = self._control_tick(m, watch)
            self._ticks += done
            n -= done
            if watch is not None:
                rows = self.loop.watched_rows(watch)
                self.onboard_log.watched(rows)
                if self.armed and self.recorder is not None:
                    self.recorder.sample_rows(rows, self)
                tr = self.loop.boundary_outputs()
                if tr is not None:           # the plant's outputs at the last boundary passed
                    self._truth = tr

    def _control_tick(self, ticks: int = 1, watch=None) -> int:
        """``ticks`` control ticks (no navigation between them, unless ``watch``: see :meth:`advance`)
        in one call of the loop: motors off while disarmed, the idle voltage while armed on the ground
        before take-off, else the target shaper's input-shaped reference (SWING_SHAPE; a level-attitude
        mode (ALT_HOLD): level attitude, altitude held; otherwise with the anti-swing term SWING_DAMP).
        Returns the ticks run."""
        f = self.flight
        test = self._motor_test_volts() if self.motor_test_run is not None else None
        return self.loop.fly(ticks, armed=self.armed or test is not None, idle=f.phase == Phase.IDLE,
                             idle_volts=IDLE_VOLTS, shaper=self.shaper,
                             speeds=self._speeds() if self.armed else (0.0,) * 4,
                             swing=self._swing_gain, yaw=f.yaw, yaw_rate=f.yaw_rate,
                             alt_hold=self._level_attitude() or (f.attitude is not None and self.armed),
                             attitude=f.attitude or (0.0, 0.0), test_volts=test, watch=watch,
                             a_z=f.speeds[4] if f.speeds else 2.0, thrust=f.thrust)

    def _level_attitude(self) -> bool:
        """Level attitude, the altitude held: ALT_HOLD's; a LAND without a position (ArduCopter's)."""
        phase = self.flight.phase
        return self.armed and ((self.flight_mode.level_attitude and phase in (Phase.HOLD, Phase.FLY))
                               or (phase == Phase.LAND and not self.position_ok))

    def _watch(self):
        """The navigation watch for the periods after this navigation tick (:mod:`autopilot.watch`), or
        None when the tick has work at every period."""
        if (self._actions_busy or self._preflight_busy or self._radio_busy  # (armed or not: an output, a test,
                or not self._health_quiet()):         # a calibration, a switch, a fault: autopilot.health)
            return None
        armed = self.armed
        land = envelope = takeoff = None
        if armed:
            if not self.flight_mode.watchable(self):
                return None                 # (a mode's step)
            phase = self.nav.watched_phase(self.landed, self.home)
            if phase is None:
                return None                 # (a phase that steps, a velocity target)
            land, envelope, takeoff = phase
        recording = armed and self.recorder is not None      # (its samples come from the run's rows)
        return self.watch.bounds(
            armed=armed, fs=self.fs, crash=self.crash, events=self._truth.events, tip_angle=self._tip_angle,
            watchable=True, landed=self.landed, home=self.home, disarm_due=min(self._disarm_due(), self._health_due()),
            timer_due=self._radio_due(), log_rows=self.onboard_log.recording or recording,
            pos=self.loop.estimate.pos, path=self._path_bound() if recording else None, land=land,
            envelope=envelope, takeoff=takeoff,
            att_err=math.radians(CRASH_ANGLE_DEG) if self.params.si("FS_CRASH_CHECK") >= 1 else math.inf)

    def _refresh(self) -> None:
        self._truth = self.loop.outputs()
        si = self.params.si        # (the one cached lookup the navigation tick's checks use too)
        self._swing_gain = si("SWING_DAMP")
        self.shaper.request(int(si("SWING_SHAPE")))

    def _navigate(self) -> None:
        """The navigation tick: failsafes, crash checks, the recorder, the phases, the mode's step,
        the auto-disarm."""
        self._refresh()
        self.onboard_log.tick(self)
        t = self.time_s
        landed = self.landed
        if landed:
            if self._landed_since is None:
                self._landed_since = t
        else:
            self._landed_since = None
        self._health_step(t)
        self._radio_step(t)
        self._check_failsafes()
        self._check_crash(t)
        self._actions_step(t)
        self._preflight_step(t)
        if self.recorder is not None and self.armed and self.recorder.sample(self):
            self._sample_path()
        if self.armed:
            self.nav.step(self.loop.estimate, landed, t, self.home, self._range_down)
            self._keep_in_envelope()
            self.flight_mode.step(self)
            why = auto_disarm(t, self.flight.phase, self._landed_since, self._armed_at,
                              self.params.si("DISARM_DELAY"), self._throttle_low())
            if why:
                self.disarm_now(why)
        self.onboard_log.navigated(self)
        self._tel = None

    def _disarm_due(self) -> float:
        """s, when the auto-disarm falls due (inf: not counting)."""
        if not (self.armed and self.landed):
            return math.inf
        return auto_disarm_due(self.flight.phase, self._landed_since, self._armed_at, self.params.si("DISARM_DELAY"),
                               self._throttle_low())

    def _keep_in_envelope(self) -> None:
        """A velocity target flies only inside the envelope (mission.bounds): at its edge the target
        stops there and the vehicle holds (no sequence of accepted commands flies it away)."""
        if self.shaper.vel_goal is None:
            return
        pos = tuple(float(v) for v in self.shaper.pos)
        if not bounds.target_problem(pos, self.home, self.params):
            return
        self.shaper.set_goal(bounds.clip_to_envelope(pos, self.home, self.params))
        self.say("Velocity target stopped at the flight envelope's limit", Severity.WARNING)

    def _speeds(self):
        if self.flight.speeds is not None:          # a pilot's (the stick-flown modes)
            return self.flight.speeds[:4]
        c = self._speeds_cache
        key = (self.speed_override, self.flight.phase in RTL_PHASES, self.flight.phase == Phase.LAND)
        if c is None or c[0] != key:
            c = self._speeds_cache = (key, self.nav.speeds(*key))
        return c[1]

    def _ground_z(self) -> float:
        return float(self._truth.ground_z) if self._truth is not None else 0.0

    def _range_down(self) -> float:
        est = self.loop.estimate
        return snapshot.range_down(self.loop.quad_z, self._ground_z(), est.euler[0], est.euler[1])

    def _over_water(self, pos) -> bool:
        return any(w.contains(pos[0], pos[1]) for w in self.water)

    def shore_clearance(self, pos) -> float:
        """m between the quad's frame at ``pos`` (local ENU) and the site's ground or banks (< 0: touching)."""
        return self.loop.plant.body_clearance(*pos)

    def _dip_clearance(self, e: float, n: float) -> float:
        """:meth:`shore_clearance` at the lowest a dip goes over the water at (e, n) (SAMPLE_MIN_RNG)."""
        surf = next((w.surface_z for w in self.water if w.contains(e, n)), None)
        return math.inf if surf is None else self.shore_clearance((e, n, surf + self.params.si("SAMPLE_MIN_RNG")))

    # ------------------------------------------------------------------ the mode context
    def say(self, text: str, severity: int = Severity.INFO) -> None:
        """A STATUSTEXT for the GCS (and a line of the flight report)."""
        self._events.append(Event(EventKind.STATUSTEXT, text=text[:200], severity=severity))
        if self.recorder is not None:
            self.recorder.note(self.time_s, severity, text)

    def begin_takeoff(self, alt: float) -> None:
        est = self.loop.estimate
        z = self.home[2] + alt
        self.loop.reset_controller()
        self.nav.takeoff(est, z, alt, self.time_s)

    def begin_attitude(self, roll: float, pitch: float, yaw: float | None, yaw_rate: float | None,
                       climb: float) -> None:
        """Fly an attitude with a climb rate (GUIDED's angle control); from the ground a take-off."""
        if self.landed and self.flight.phase == Phase.IDLE:
            self.loop.reset_controller()
        self.nav.attitude(self.loop.estimate, self.time_s, roll, pitch, yaw, yaw_rate, climb)

    def hold_here(self, phase: Phase = Phase.HOLD) -> None:
        self.nav.hold(self.loop.estimate, self.landed, self.time_s, phase)

    def begin_land(self, xy=None) -> None:
        self.nav.land(self.loop.estimate, self.landed, self.time_s, xy)

    def begin_rtl(self) -> None:
        self.nav.rtl(self.loop.estimate, self.landed, self.time_s, self.home, self.rtl_destination())

    def nav_state(self) -> NavState:
        """The mission executor's view now (:mod:`mission.nav`)."""
        v = float(self._truth.battery_voltage)
        return snapshot.nav_state(t=self.time_s, est=self.loop.estimate, truth=self._truth, home=self.home,
                                  armed=self.armed, landed=self.landed, range_m=self._range_down(),
                                  max_liftable_fill_ml=self._max_fill(v), load_attached=not self.load_lost)

    def change_mode(self, mode) -> Result:
        """Switch to ``mode`` (a :class:`Mode` or its name) as ArduCopter does: the same mode again
        changes nothing; the new mode may refuse (its reason); else the old one exits and the new one
        starts (both only while armed)."""
        mode = Mode(mode)
        if mode == self.mode:
            return Result.accepted()
        new = self._modes[mode]
        r = new.enter(self)
        if not r.ok:
            return r
        old = self.flight_mode
        if self.armed:
            old.exit(self, new)
        self.mode = mode
        self._events.append(Event(EventKind.MODE, data={"mode": mode.value}))
        if self.armed:
            new.start(self, old)
        return Result.accepted()

    def disarm_now(self, why: str) -> None:
        """Stop the motors (``why`` in the message) and close the flight's record."""
        self.armed = False
        self.flight = Flight(Phase.IDLE, self.time_s)
        self._events.append(Event(EventKind.DISARMED))
        self.say(f"Disarming motors ({why})", Severity.INFO)
        self.fence.disarmed()
        rec = self.recorder
        if rec is not None:
            self._tel = None
            rec.sample(self, force=True)
            summary = self.flight_summary(rec)
            self.flights.append(summary)
            for hook in self.flight_end_hooks:
                hook(self, rec, summary)

    def drain_events(self) -> list[Event]:
        self.onboard_log.events(self)          # (it reads the events before they go)
        ev, self._events = self._events, []
        if self.executor is not None:
            mev = self.executor.drain_events()
            if self.recorder is not None:
                for e in mev:
                    if e.kind == EventKind.STATUSTEXT:
                        self.recorder.note(self.time_s, e.severity, e.text)
            ev += mev
        return ev

    @property
    def flying(self) -> bool:
        """Armed and not sitting idle on the ground."""
        return self.armed and not (self.landed and self.flight.phase == Phase.IDLE)

    # ------------------------------------------------------------------ VehicleAPI: arming and modes
    def _prearm(self, mode_check: bool = True) -> str:
        return prearm_failure(self.time_s, self.landed, self.flight_mode, self.params,
                              float(self._truth.battery_voltage), self.fs.battery_failsafe, self.crash.crashed,
                              mode_check, radio=self.rc,
                              fence=self.fence.prearm(self.loop.estimate.pos, self.home)) or self._nav_prearm()

    def prearm_ok(self) -> bool:
        return self._prearm() == ""

    def arm(self, force: bool = False) -> Result:
        if self.armed:
            return Result.accepted()
        if self.motor_testing:
            return Result.failed("Arm: motor test running")
        why = "" if force else (self._prearm() or throttle_failure(self.pilot, self.flight_mode, self.params))
        if why:   # the GCS hears the reason with the refusal (one STATUSTEXT, not two)
            return Result.failed(why)
        self.armed = True
        self._armed_at = self.time_s
        self.recorder = FlightRecorder()
        self.crash.start_flight()
        self.recorder.sample(self)
        self.flight = Flight(Phase.IDLE, self.time_s, yaw=float(self.loop.estimate.euler[2]))
        self.shaper.reset(self.loop.estimate.pos)
        self.smart_rtl.start(self.loop.estimate.pos)
        self._events.append(Event(EventKind.ARMED))
        self.say("Arming motors", Severity.INFO)
        self.fence.armed()
        return Result.accepted()

    def flight_summary(self, rec: FlightRecorder | None = None) -> dict:
        s = flight_summary(rec or self.recorder, home=self.home,
                           controller=getattr(self.loop.controller, "name", "?"), seed=getattr(self, "seed", 0),
                           samples=self.executor.samples if self.executor is not None else None)
        s.update(self.crash.summary())
        s.update(self.faults.summary())
        return s

    def disarm(self, force: bool = False) -> Result:
        if not self.armed:
            return Result.accepted()
        if not force and not self.landed:
            return Result.denied("Disarm: vehicle is flying (use force)")
        self.disarm_now("forced" if force and not self.landed else "commanded")
        return Result.accepted()

    def set_mode(self, mode) -> Result:
        try:
            mode = Mode(mode)
        except ValueError:
            return Result.unsupported(f"unknown mode {mode!r}")
        return self.change_mode(mode)

    # ------------------------------------------------------------------ VehicleAPI: navigation
    def takeoff(self, alt_m: float) -> Result:
        return guided.takeoff(self, alt_m)

    def land(self) -> Result:
        return self.change_mode(Mode.LAND)

    def rtl(self) -> Result:
        return self.change_mode(Mode.RTL)

    def set_position_target(self, target: PositionTarget) -> Result:
        return guided.fly_target(self, target)

    def set_attitude_target(self, target: AttitudeTarget) -> Result:
        return guided.fly_attitude(self, target)

    def reposition(self, pos_enu, yaw: float | None = None) -> Result:
        if not self.flying:
            return Result.temporarily_rejected("not flying")
        if not self.flight_mode.accepts_guided_targets:
            self.change_mode(Mode.GUIDED)
        return self.set_position_target(PositionTarget(pos_enu=tuple(pos_enu), yaw=yaw))

    def set_speed(self, speed_mps: float) -> Result:
        if not bounds.finite(speed_mps) or not (bounds.SPEED_MIN_MPS <= speed_mps <= bounds.SPEED_MAX_MPS):
            return Result.denied(f"speed {speed_mps:g} m/s outside {bounds.SPEED_MIN_MPS:g}..{bounds.SPEED_MAX_MPS:g} m/s")
        self.speed_override = float(speed_mps)
        return Result.accepted()

    def set_home(self, pos_enu=None) -> Result:
        if pos_enu is None:
            pos_enu = tuple(map(float, self.loop.estimate.pos))
        problem = bounds.home_problem(tuple(pos_enu))
        if problem:
            return Result.denied(f"home refused: {problem}")
        self.home = tuple(map(float, pos_enu))
        self.say("Home set")
        return Result.accepted()

    # ------------------------------------------------------------------ telemetry
    def telemetry(self) -> Telemetry:
        if self._tel is not None:
            return self._tel
        self._tel = snapshot.telemetry(
            t=self.time_s, est=self.loop.estimate, truth=self._truth, state=self.loop.state,
            armed=self.armed or self.motor_testing,
            mode=self.mode, phase=self.flight.phase, landed=self.landed, failsafes=self.fs.active,
            home=self.home, quad_z=self.loop.quad_z, prearm=self.armed or self.prearm_ok(),
            fence_enabled=self.fence.enabled != 0, executor=self.executor,
            mission_count=len(self._mission_items), crashed=bool(self.crash.crashed),
            servo_outputs=tuple(self.outputs.servo), mag_cal=self.mag_cal.state(self.time_s), rc_pulses=self.rc_pulses,
            shaper=self.shaper, control=self.loop.last_output, level=self._level_attitude(),
            navigation=self.nav_status(), accel_offset=self.faults.accel_offset(self.time_s),
            fence=self.fence.status(), winch=self.winch.status(self._truth) if self.winch is not None else None)
        return self._tel
