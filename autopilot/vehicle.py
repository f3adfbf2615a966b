"""The simulated vehicle behind :class:`autopilot.interface.VehicleAPI` (what the bridge talks to): the
mode table's behaviour, arming, the GCS's commands and missions, over the plant and flight controller.

One fixed-rate clock (``loop``): physics at ``physics_hz``, the controller at ``control_hz`` (an integer
divisor), and this vehicle logic every ``nav_div`` control ticks. Time is simulation time only.

The ideas it composes, one module each: the navigation phases (take-off, hold, land, RTL:
:mod:`autopilot.flight`), the failsafes (:mod:`autopilot.failsafe`), the pre-arm checks
(:mod:`autopilot.arming`), the telemetry and mission snapshots (:mod:`autopilot.snapshot`), the flight
summary (:mod:`autopilot.summary`) and, in AUTO, the mission executor (:mod:`mission.executor`).
"""
from __future__ import annotations

import functools
import math
from typing import Sequence

import numpy as np

from autopilot import snapshot
from autopilot.arming import LANDED_DISARM_S, prearm_failure
from autopilot.crash import CrashMonitor
from autopilot.failsafe import Failsafes, Situation, Trip, respond
from autopilot.flight import RTL_PHASES, STILL_PHASES, Flight, FlightPhases
from autopilot.interface import PositionTarget, Telemetry
from autopilot.layout import NW, NW_EPS_T
from autopilot.loop import WATCH_DUE
from autopilot.modes import Mode
from autopilot.navigator import TargetShaper
from autopilot.params import ParamStore
from autopilot.recorder import FlightRecorder
from autopilot.summary import flight_summary
from mission import bounds, validate
from mission.executor import MissionExecutor
from mission.nav import NavCommand
from mission.items import NAV_COMMANDS, POSITION_FRAMES, Cmd, MissionItem, command_name, sample_anchor
from mission.status import Event, Result, Severity
from physics.geo import LocalFrame
from physics.geometry import wrap_pi
from physics.lift import max_fill_function

WATCH_MAX_PERIODS = 50    # navigation periods in one watched call at most (1 s: bounds the noise drawn ahead)
IDLE_VOLTS = 1.2          # motors spinning while armed on the ground (ArduCopter MOT_SPIN_ARM)
AUTO_NO_TAKEOFF = "Auto: Missing Takeoff Cmd"   # ArduCopter's refusal of AUTO on the ground (mode_auto.cpp)


def _command(fn):
    """A :class:`Vehicle` command (from outside the flight): after it the navigation tick runs in full
    (the last watch is not resumed: see :meth:`Vehicle.advance`)."""
    @functools.wraps(fn)
    def command(self, *args, **kwargs):
        self._input()
        return fn(self, *args, **kwargs)
    return command


class Vehicle:
    """The emulated ArduCopter-like vehicle. ``loop`` steps plant + sensors + controller (see
    :mod:`autopilot.sitl`); ``params`` is the one parameter table's store (read in SI with
    ``params.si``)."""

    def __init__(self, loop, params: ParamStore, origin: LocalFrame, nav_hz: float = 50.0,
                 plant_params=None, water=()):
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
        self.mode = Mode.LOITER  # no RC: boot in a mode that holds position
        self._events: list[Event] = []
        self.recorder: FlightRecorder | None = None
        frame = loop.controller.frame       # what the autopilot knows of the pendulum (cable, masses)
        self.shaper = TargetShaper(self.loop.estimate.pos, length=frame.cable_length + frame.r_pen,
                                   g=frame.g, dt=loop.dt, kind=int(params["SWING_SHAPE"]))
        self.nav = FlightPhases(self.shaper, params, self._say)
        self.fs = Failsafes(params)
        self.crash = CrashMonitor()
        self._gravity = loop.plant.params.vehicle_gravity   # (m/s^2: weighs the load for the crash monitor)
        self.home = tuple(float(v) for v in self.loop.estimate.pos)
        self._mission_items: list[MissionItem] = []
        self.executor: MissionExecutor | None = None
        self.speed_override: float | None = None
        self.storage_faults: dict[str, str] = {}   # what could not be saved ("parameters", "mission") -> why
        self._landed_since: float | None = 0.0
        self._armed_at = 0.0
        self._tel: Telemetry | None = None
        self._truth = None
        self._max_fill_cache = (None, math.inf)
        self._max_fill_fn = None          # (the plant parameters, their physics.lift.max_fill_function)
        self.flights: list[dict] = []          # summaries of finished flights (arm -> disarm)
        self.flight_end_hooks: list = []       # fn(vehicle, recorder, summary) after each disarm
        self._speeds_cache = None
        params.on_change(self._param_changed)
        #: run the navigation periods in which the navigation tick has nothing to do in one call of the
        #: loop (see :meth:`advance`); False: one call per period (the same flight, for checking that)
        self.watch_periods = True
        self._watch_vec = np.zeros(NW.SIZE)
        self._watch_vec[NW.PERIOD] = self.nav_div
        self._tip_angle = float(loop.plant.params.tip_angle)
        self._due_other = math.inf
        self._inputs = 0               # inputs so far (see _input)
        self._quiet = -1               # the last watch holds on at the next boundary while _inputs is this ...
        self._quiet_end = False        # ... where the last run ended (not stopped)
        self._quiet_sample = False     # ... where the recorder takes its sample
        self._refresh()

    def _param_changed(self, name: str, value: float) -> None:
        self._speeds_cache = None
        self._input()

    # ------------------------------------------------------------------ state
    @property
    def flight(self) -> Flight:
        """The navigation phase the present mode is flying (:class:`autopilot.flight.Flight`)."""
        return self.nav.flight

    @flight.setter
    def flight(self, f: Flight) -> None:
        self.nav.flight = f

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

    def advance(self, dt_s: float) -> None:
        """Advance simulation time by ``dt_s`` (rounded to whole control ticks): the navigation tick
        every ``nav_div`` control ticks. When the navigation tick has nothing to do until something
        happens (:meth:`_watch`: no phase, mission or velocity target to step, no rule due), the periods
        after it run in one call of the loop, which stops at the first period boundary where one of the
        rules' bounds is left and the navigation tick runs there: the same flight as one call per
        period, in one compiled call instead of several (the real-time loop's wake, docs/performance.md).

        A watch outlives the run that checked it: where a run stops (or ends, here or in the last call)
        inside every bound, or outside none but the flight recorder's next sample, the navigation tick
        there would do nothing but that sample; so the recorder samples and the watch goes on, unless
        something from outside the flight happened since (a command, a parameter, an attribute set:
        :meth:`_input`), which makes the navigation tick run in full."""
        n = int(round(dt_s * self.loop.control_hz))
        nd = self.nav_div
        W = self._watch_vec
        d = self.__dict__           # (the private counters below bypass __setattr__'s input hook)
        while n > 0:
            watch = None
            if self._ticks % nd == 0:
                if self._quiet == self._inputs:
                    watch = W
                    self._resume()
                else:
                    self._navigate()
                    if n > nd and self.watch_periods:
                        watch = self._watch()
            m = min(n, WATCH_MAX_PERIODS * nd) if watch is not None else min(n, nd - self._ticks % nd)
            inputs = self._inputs
            done = self._control_tick(m, watch)
            d["_ticks"] += done
            n -= done
            d["_quiet"] = -1
            if watch is not None:
                tr = self.loop.boundary_outputs()
                if tr is not None:           # the plant's outputs at the last boundary passed
                    self._truth = tr
                if done < m:                 # stopped at a boundary: its verdict, its outputs in _truth
                    self._quiet_at(int(W[NW.WHY]), False, inputs)
                elif W[NW.END_WHY] >= 0.0:   # ended on one, checked there
                    self._quiet_at(int(W[NW.END_WHY]), True, inputs)

    def _quiet_at(self, why: int, end: bool, inputs: int) -> None:
        """After a watched run, at the boundary it stopped or ended on (``end``), inside the bounds
        (``why`` 0) or outside none but the recorder's sample: the watch may resume there while the
        count of inputs stays ``inputs`` (its value when the run began: none came in meanwhile)."""
        if why == 0 or (why == WATCH_DUE and self._recorder_due_only()):
            self._quiet, self._quiet_end, self._quiet_sample = inputs, end, why == WATCH_DUE

    def _resume(self) -> None:
        """The navigation tick of a boundary where the watch resumes: what it would do there."""
        if self._quiet_end:             # (the plant's outputs here, as the tick's refresh gives them)
            self._truth = self.loop.end_outputs()
        self._tel = None
        if self._quiet_sample:
            rec = self.recorder
            rec.sample(self)
            self._watch_vec[NW.T_DUE] = min(self._due_other, rec.next_due)

    def _recorder_due_only(self) -> bool:
        """At a watched run's stop for a timer: the timer is the flight recorder's sample alone."""
        t = self.time_s + NW_EPS_T
        rec = self.recorder
        return rec is not None and self.armed and t < self._due_other and t >= rec.next_due

    def __setattr__(self, name: str, value) -> None:
        if name[0] != "_":            # a public attribute set (from outside too: mode, armed, home, ...)
            self._input()
        object.__setattr__(self, name, value)

    def _input(self) -> None:
        """Something from outside the flight happened (a command, a parameter, a public attribute
        set; from any thread): the next navigation tick runs in full, the last watch is not resumed."""
        d = self.__dict__
        d["_inputs"] = d.get("_inputs", 0) + 1

    # ------------------------------------------------------------------ helpers
    def _say(self, text: str, severity: int = Severity.INFO) -> None:
        self._events.append(Event("statustext", text=text[:200], severity=severity))
        if self.recorder is not None:
            self.recorder.note(self.time_s, severity, text)

    def drain_events(self) -> list[Event]:
        ev, self._events = self._events, []
        if self.executor is not None:
            mev = self.executor.drain_events()
            if self.recorder is not None:
                for e in mev:
                    if e.kind == "statustext":
                        self.recorder.note(self.time_s, e.severity, e.text)
            ev += mev
        return ev

    @property
    def landed(self) -> bool:
        return self.loop.landed

    def _speeds(self):
        c = self._speeds_cache
        key = (self.speed_override, self.flight.phase in RTL_PHASES)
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

    # ------------------------------------------------------------------ the loop
    def _control_tick(self, ticks: int = 1, watch=None) -> int:
        """``ticks`` control ticks (no navigation between them, unless ``watch``: see :meth:`advance`)
        in one call of the loop: motors off while disarmed, the idle voltage while armed on the ground
        before take-off, else the target shaper's input-shaped reference (SWING_SHAPE; ALT_HOLD: level
        attitude, altitude held; otherwise with the anti-swing term SWING_DAMP). Returns the ticks run."""
        return self.loop.fly(ticks, armed=self.armed, idle=self.flight.phase == "idle", idle_volts=IDLE_VOLTS,
                             shaper=self.shaper, speeds=self._speeds() if self.armed else (0.0,) * 4,
                             swing=self._swing_gain, yaw=self.flight.yaw, yaw_rate=self.flight.yaw_rate,
                             alt_hold=self._alt_hold_active(), watch=watch)

    def _watch(self):
        """The navigation watch (``autopilot.layout.NW``) for the periods after this navigation tick,
        filled by the rules the tick runs: the failsafes' and the crash checks' bounds, and the first
        time a timer falls due (a battery timer, the recorder's next sample, the auto-disarm); None
        when the tick has work at every period (a phase that steps, a running mission, a velocity
        target to keep inside the envelope, a touchdown to report)."""
        armed = self.armed
        if armed and (self.flight.phase not in STILL_PHASES or self.shaper.vel_goal is not None
                      or (self.mode == Mode.AUTO and self.executor is not None and self.executor.state == "active")):
            return None
        W = self._watch_vec
        due = self.fs.watch(W, armed, self.home)
        tr = self._truth
        if not self.crash.watch(W, tr.events, self._tip_angle):
            return None
        landed = self.landed
        W[NW.LANDED] = 1.0 if landed else 0.0
        if armed:
            delay = self.params.si("DISARM_DELAY")
            if landed and self.flight.phase == "idle" and delay > 0 and self._landed_since is not None:
                due = min(due, max(self._landed_since, self._armed_at) + delay)
        self._due_other = due                # (the timers but the recorder's: see advance)
        if self.armed and self.recorder is not None:
            due = min(due, self.recorder.next_due)
        W[NW.T_DUE] = due
        return W

    def _alt_hold_active(self) -> bool:
        return self.mode == Mode.ALT_HOLD and self.armed and self.flight.phase in ("hold", "fly")


    def _refresh(self) -> None:
        d = self.__dict__          # (private: past __setattr__'s input hook)
        d["_truth"] = self.loop.outputs()
        si = self.params.si        # (the one cached lookup the navigation tick's checks use too)
        d["_swing_gain"] = si("SWING_DAMP")
        self.shaper.request(int(si("SWING_SHAPE")))

    def _navigate(self) -> None:
        self._refresh()
        t = self.time_s
        est = self.loop.estimate
        landed = self.landed
        # landed bookkeeping
        if landed:
            if self._landed_since is None:
                self._landed_since = t
        else:
            self._landed_since = None
        self._check_failsafes()
        self._check_crash(t)
        if self.recorder is not None and self.armed:
            self.recorder.sample(self)
        if self.armed:
            self.nav.step(est, landed, t, self.home, self._range_down)
            self._keep_in_envelope()
            if self.mode == Mode.AUTO and self.executor is not None:
                self._auto_step(est, landed, t)
            # auto-disarm
            if landed and self._landed_since is not None:
                lt = t - self._landed_since
                delay = self.params.si("DISARM_DELAY")
                if self.flight.phase in ("land",) and lt > LANDED_DISARM_S:
                    self._disarm("landed")
                elif self.flight.phase == "idle" and lt > delay > 0 and t - self._armed_at > delay:
                    self._disarm("auto-disarm: no take-off")
        self.__dict__["_tel"] = None

    def _keep_in_envelope(self) -> None:
        """A velocity target flies only inside the envelope (mission.bounds): at its edge the target
        stops there and the vehicle holds (no sequence of accepted commands flies it away)."""
        if self.shaper.vel_goal is None:
            return
        pos = tuple(float(v) for v in self.shaper.pos)
        if not bounds.target_problem(pos, self.home, self.params):
            return
        self.shaper.set_goal(bounds.clip_to_envelope(pos, self.home, self.params))
        self._say("Velocity target stopped at the flight envelope's limit", Severity.WARNING)

    # ------------------------------------------------------------------ navigation phases
    def _begin_takeoff(self, alt: float) -> None:
        est = self.loop.estimate
        z = self.home[2] + alt
        self.loop.reset_controller()
        self.nav.takeoff(est, z, alt, self.time_s)

    def _hold_here(self, phase: str = "hold") -> None:
        self.nav.hold(self.loop.estimate, self.landed, self.time_s, phase)

    def _begin_land(self, xy=None) -> None:
        self.nav.land(self.loop.estimate, self.landed, self.time_s, xy)

    def _begin_rtl(self) -> None:
        self.nav.rtl(self.loop.estimate, self.landed, self.time_s, self.home)

    # ------------------------------------------------------------------ AUTO: the mission executor
    def _auto_step(self, est, landed: bool, t: float) -> None:
        ex = self.executor
        if ex.state not in ("active",):
            return
        v = float(self._truth.battery_voltage)
        cmd = ex.tick(snapshot.nav_state(t=t, est=est, truth=self._truth, home=self.home, armed=self.armed,
                                         landed=landed, range_m=self._range_down(),
                                         max_liftable_fill_ml=self._max_fill(v)))
        self._apply_nav(cmd)

    def _apply_nav(self, cmd: NavCommand) -> None:
        """Fly what the executor asks (see :mod:`mission.nav` for the kinds)."""
        k = cmd.kind
        if k == "idle":
            return
        if cmd.speed_xy is not None and cmd.speed_xy != self.speed_override:   # (every tick: set on a change)
            self.speed_override = cmd.speed_xy
        if k == "takeoff":
            if self.landed and self.flight.phase in ("idle", "land"):
                self._begin_takeoff(cmd.pos_enu[2] - self.home[2])
                self.shaper.set_goal(cmd.pos_enu)
            elif self.flight.phase != "takeoff":
                self.shaper.set_goal(cmd.pos_enu)
                self.flight = Flight("fly", self.time_s, yaw=cmd.yaw if cmd.yaw is not None else self.flight.yaw)
            return
        if k in ("position", "hold"):
            if self.landed and self.flight.phase in ("idle", "land"):
                return
            self.shaper.set_goal(cmd.pos_enu)
            yaw = cmd.yaw if cmd.yaw is not None else self.flight.yaw
            if self.flight.phase not in ("fly",):
                self.flight = Flight("fly", self.time_s, yaw=yaw)
            else:
                self.flight.yaw = yaw
            return
        if k == "land":
            if self.flight.phase != "land":
                xy = cmd.pos_enu[:2] if cmd.pos_enu is not None else None
                self._begin_land(xy)
            return
        if k == "return":
            if self.flight.phase not in RTL_PHASES + ("land",):
                self._begin_rtl()           # the same RTL as RTL mode, flown in AUTO
            return
        if k == "rtl":
            self._say(f"Mission: RTL ({cmd.reason})" if cmd.reason else "Mission: RTL", Severity.WARNING)
            self._set_mode(Mode.RTL)
            return
        if k == "disarm":
            if self.landed:
                self._disarm("mission complete")

    def _max_fill(self, v: float) -> float:
        key = round(v, 2)
        if self._max_fill_cache[0] != key:
            fn = self._max_fill_fn
            if fn is None or fn[0] is not self.plant_params:
                fn = self._max_fill_fn = (self.plant_params, max_fill_function(self.plant_params))
            self._max_fill_cache = (key, fn[1](v))
        return self._max_fill_cache[1]

    def _check_crash(self, t: float) -> None:
        """The plant's events since the last tick (autopilot.crash): a crash stops the motors."""
        tr = self._truth
        for f in self.crash.check(t, tr.events, tr, self._gravity):
            self._say(f.text, f.severity)
            if f.crash and self.armed:
                self._disarm(f"crash: {f.kind.replace('_', ' ')}")

    # ------------------------------------------------------------------ failsafes
    def _check_failsafes(self) -> None:
        tr = self._truth
        for trip in (self.fs.battery(self.time_s, float(tr.battery_voltage), float(tr.charge_drawn_mah)),
                     self.fs.fence(self.armed, self.loop.estimate.pos, self.home)):
            if trip is not None:
                self._failsafe(trip)

    def _failsafe(self, trip: Trip) -> None:
        """Announce a tripped failsafe and do what :func:`autopilot.failsafe.respond` decides for the
        present mode (in AUTO the mission is paused by the mode change)."""
        ex = self.executor
        mission = self.mode == Mode.AUTO and ex is not None and ex.state == "active"
        sit = Situation(mode=self.mode, flying=self._flying(), mission_active=mission,
                        sampling_mission=mission and ex.has_samples,
                        over_water=(mission and ex.sampling) or self._over_water(self.loop.estimate.pos))
        r = respond(trip, sit, self.params)
        self._say(f"Failsafe: {trip.what}: {r.outcome}", Severity.CRITICAL if r.critical else Severity.WARNING)
        if r.mode is not None:
            self._set_mode(r.mode)

    def gcs_heartbeat(self, sysid: int) -> None:
        if self.fs.gcs_regained():
            self._input()
            self._say("GCS link regained", Severity.NOTICE)

    def gcs_link_lost(self) -> None:
        self._input()
        trip = self.fs.gcs_lost()
        if trip is not None:
            self._failsafe(trip)

    # ------------------------------------------------------------------ VehicleAPI: arming and modes
    def _prearm(self) -> str:
        return prearm_failure(self.time_s, self.landed, self.mode, self.params,
                              float(self._truth.battery_voltage), self.fs.battery_failsafe, self.crash.crashed)

    def prearm_ok(self) -> bool:
        return self._prearm() == ""

    @_command
    def arm(self, force: bool = False) -> Result:
        if self.armed:
            return Result.accepted()
        why = "" if force else self._prearm()
        if why:   # the GCS hears the reason with the refusal (one STATUSTEXT, not two)
            return Result.failed(why)
        self.armed = True
        self._armed_at = self.time_s
        self.recorder = FlightRecorder()
        self.crash.start_flight()
        self.recorder.sample(self)
        self.flight = Flight("idle", self.time_s, yaw=float(self.loop.estimate.euler[2]))
        self.shaper.reset(self.loop.estimate.pos)
        self._events.append(Event("armed"))
        self._say("Arming motors", Severity.INFO)
        return Result.accepted()

    def _disarm(self, why: str) -> None:
        self.armed = False
        self.flight = Flight("idle", self.time_s)
        self._events.append(Event("disarmed"))
        self._say(f"Disarming motors ({why})", Severity.INFO)
        rec = self.recorder
        if rec is not None:
            self._tel = None
            rec._next = -1.0
            rec.sample(self)
            summary = self.flight_summary(rec)
            self.flights.append(summary)
            for hook in self.flight_end_hooks:
                hook(self, rec, summary)

    def flight_summary(self, rec: FlightRecorder | None = None) -> dict:
        s = flight_summary(rec or self.recorder, home=self.home,
                           controller=getattr(self.loop.controller, "name", "?"), seed=getattr(self, "seed", 0),
                           samples=self.executor.samples if self.executor is not None else None)
        s.update(self.crash.summary())
        return s

    @_command
    def disarm(self, force: bool = False) -> Result:
        if not self.armed:
            return Result.accepted()
        if not force and not self.landed:
            return Result.denied("Disarm: vehicle is flying (use force)")
        self._disarm("forced" if force and not self.landed else "commanded")
        return Result.accepted()

    def _set_mode(self, mode: Mode) -> Result:
        prev = self.mode
        if mode == Mode.STABILIZE:
            # without RC there is no pilot throttle: refuse rather than fall
            return Result.unsupported("STABILIZE needs RC input; not offered (use ALT_HOLD)")
        if mode == Mode.AUTO and len(self._mission_items) <= 1:
            return Result.failed("Mode change to AUTO failed: no mission loaded")
        if mode == Mode.AUTO and not self._auto_can_start():
            return Result.failed(AUTO_NO_TAKEOFF)
        self.mode = mode
        self._events.append(Event("mode", data={"mode": mode.value}))
        if not self.armed:
            return Result.accepted()
        if mode in (Mode.GUIDED, Mode.LOITER, Mode.ALT_HOLD, Mode.BRAKE):
            if prev == Mode.AUTO and self.executor is not None and self.executor.state == "active":
                self.executor.pause()
            if not self.landed or self.flight.phase not in ("idle",):
                if prev == Mode.ALT_HOLD and mode != Mode.ALT_HOLD:
                    # it drifted in ALT_HOLD: hold where it is now, not where it entered ALT_HOLD
                    est = self.loop.estimate
                    self.shaper.reset((est.pos[0], est.pos[1], self.shaper.pos[2]))
                if mode == Mode.BRAKE:
                    self.shaper.set_goal(self.shaper.pos)
                    self.shaper.vel = [0.0, 0.0, 0.0]
                self._hold_here()
        elif mode == Mode.RTL:
            if self.executor is not None and self.executor.state == "active":
                self.executor.pause()
            self._begin_rtl()
        elif mode == Mode.LAND:
            if self.executor is not None and self.executor.state == "active":
                self.executor.pause()
            self._begin_land()
        elif mode == Mode.AUTO:
            self._start_mission()
        return Result.accepted()

    @_command
    def set_mode(self, mode: Mode) -> Result:
        if not isinstance(mode, Mode):
            return Result.unsupported(f"unknown mode {mode!r}")
        return self._set_mode(mode)

    # ------------------------------------------------------------------ VehicleAPI: navigation
    @_command
    def takeoff(self, alt_m: float) -> Result:
        if not math.isfinite(alt_m):
            return Result.denied("take-off altitude is not a number")
        if self.mode != Mode.GUIDED:
            return Result.denied(f"Takeoff needs GUIDED mode (now {self.mode.value})")
        if not self.armed:
            return Result.denied("Takeoff: not armed")
        if not self.landed or self.flight.phase != "idle":
            return Result.denied("Takeoff: already flying")
        # ArduCopter (Mode::do_user_takeoff): param7 is the altitude above home, flown as given; one at or
        # below the vehicle is refused (PILOT_TKOFF_ALT is the pilot's throttle take-off, not this)
        alt = float(alt_m)
        here = float(self.loop.estimate.pos[2]) - self.home[2]
        if alt <= here:
            return Result.failed(f"Takeoff: altitude {alt:g} m is not above the vehicle ({here:.1f} m above home)")
        problem = bounds.altitude_problem(alt, self.params)
        if problem:
            return Result.denied(f"Takeoff refused: {problem}")
        self._begin_takeoff(alt)
        self._say(f"Takeoff to {alt:.1f} m")
        return Result.accepted()

    @_command
    def land(self) -> Result:
        return self._set_mode(Mode.LAND)

    @_command
    def rtl(self) -> Result:
        return self._set_mode(Mode.RTL)

    def _flying(self) -> bool:
        return self.armed and not (self.landed and self.flight.phase == "idle")

    @_command
    def set_position_target(self, target: PositionTarget) -> Result:
        if self.mode != Mode.GUIDED:
            return Result.denied(f"Position target ignored: needs GUIDED mode (now {self.mode.value})")
        if not self._flying():
            return Result.temporarily_rejected("Position target ignored: not flying (take off first)")
        vals = [v for v in (target.pos_enu or ()) + (target.vel_enu or ())]
        if any(not math.isfinite(v) for v in vals):
            return Result.denied("target has NaN or infinite values")
        problem = ""
        if target.pos_enu is not None:
            problem = bounds.target_problem(target.pos_enu, self.home, self.params)
        elif target.vel_enu is not None:
            problem = bounds.velocity_problem(target.vel_enu)
        if problem:
            return Result.denied(f"target refused: {problem}")
        if target.pos_enu is not None:
            self.shaper.set_goal(target.pos_enu)
        elif target.vel_enu is not None:
            self.shaper.set_velocity(target.vel_enu)
        self.flight.phase = "fly"
        if target.yaw is not None and math.isfinite(target.yaw):
            self.flight.yaw = float(wrap_pi(target.yaw))
            self.flight.yaw_rate = None
        elif target.yaw_rate is not None and math.isfinite(target.yaw_rate):
            self.flight.yaw_rate = target.yaw_rate
            self.flight.yaw = None
        return Result.accepted()

    @_command
    def reposition(self, pos_enu, yaw: float | None = None) -> Result:
        if not self._flying():
            return Result.temporarily_rejected("not flying")
        if self.mode != Mode.GUIDED:
            self._set_mode(Mode.GUIDED)
        return self.set_position_target(PositionTarget(pos_enu=tuple(pos_enu), yaw=yaw))

    @_command
    def set_speed(self, speed_mps: float) -> Result:
        if not bounds.finite(speed_mps) or not (bounds.SPEED_MIN_MPS <= speed_mps <= bounds.SPEED_MAX_MPS):
            return Result.denied(f"speed {speed_mps:g} m/s outside {bounds.SPEED_MIN_MPS:g}..{bounds.SPEED_MAX_MPS:g} m/s")
        self.speed_override = float(speed_mps)
        return Result.accepted()

    @_command
    def set_home(self, pos_enu=None) -> Result:
        if pos_enu is None:
            pos_enu = tuple(map(float, self.loop.estimate.pos))
        problem = bounds.home_problem(tuple(pos_enu))
        if problem:
            return Result.denied(f"home refused: {problem}")
        self.home = tuple(map(float, pos_enu))
        self._say("Home set")
        return Result.accepted()

    # ------------------------------------------------------------------ VehicleAPI: missions
    def check_mission(self, items: Sequence[MissionItem]) -> Result:
        """Whole-mission validation before it replaces the stored one: supported commands and
        frames, sane parameters, lift margin at the present battery voltage, and every SAMPLE point
        over one of the plant's water bodies."""
        v = float(self._truth.battery_voltage)
        r = validate.check_mission(list(items), self.params, self._max_fill(v), v)
        if not r.ok:
            return r
        items = list(items)
        for it in items[1:]:
            if int(it.command) in NAV_COMMANDS and int(it.command) not in (Cmd.NAV_DELAY, Cmd.NAV_RETURN_TO_LAUNCH) \
                    and int(it.frame) in POSITION_FRAMES and (it.x != 0.0 or it.y != 0.0):
                e, n, _ = self.origin.to_enu(it.x, it.y, self.origin.alt0)
                problem = bounds.range_problem(e, n)
                if problem:
                    return Result(False, f"item {it.seq} ({command_name(int(it.command))}) x: "
                                         f"position {problem}", "invalid_param5_x")
            at = sample_anchor(items, it.seq) if int(it.command) == Cmd.SAMPLE else None
            if at is not None:
                e, n, _ = self.origin.to_enu(at.x, at.y, self.origin.alt0)
                if not self._over_water((e, n)):
                    return Result(False, f"item {at.seq} ({command_name(at.command)}) x: the SAMPLE "
                                  f"at item {it.seq} dips here, {e:.1f} m E, {n:.1f} m N of the origin, "
                                  f"which is not over water", "invalid_param5_x")
        return Result.accepted()

    @_command
    def set_mission(self, items: Sequence[MissionItem]) -> Result:
        r = self.check_mission(items)
        if not r.ok:
            return r
        self._mission_items = list(items)
        self.executor = MissionExecutor(self._mission_items, self.params, self.origin) if len(items) > 1 else None
        return Result.accepted()

    def get_mission(self) -> list:
        return list(self._mission_items)

    def _start_mission(self, first: int | None = None) -> Result:
        if self.executor is None:
            return Result.failed("no mission loaded")
        if self.executor.state == "paused":
            return self.executor.resume()
        return self.executor.start(first)   # on the ground, the mission's take-off item lifts off

    def _auto_can_start(self, first: int | None = None) -> bool:
        """ArduCopter's rule for entering AUTO: armed on the ground, the mission must start with a
        NAV_TAKEOFF (else it would disarm there); disarmed or flying, any mission may start."""
        if not (self.armed and self.landed) or self.executor is None:
            return True
        if self.executor.state == "paused" and first is None:
            return self.executor.starts_with_takeoff(self.executor.current_seq)
        return self.executor.starts_with_takeoff(first)

    @_command
    def mission_start(self, first: int = 0, last: int = 0) -> Result:
        if self.executor is None:
            return Result.failed("MISSION_START: no mission loaded")
        if not self.armed:
            return Result.denied("MISSION_START: not armed")
        if not self._auto_can_start(first or None):
            return Result.failed(AUTO_NO_TAKEOFF)
        self.mode = Mode.AUTO
        self._events.append(Event("mode", data={"mode": Mode.AUTO.value}))
        return self.executor.start(first or None)

    @_command
    def set_mission_current(self, seq: int) -> Result:
        if self.executor is None:
            return Result.failed("no mission loaded")
        return self.executor.set_current(int(seq))

    # ------------------------------------------------------------------ telemetry
    def telemetry(self) -> Telemetry:
        if self._tel is not None:
            return self._tel
        self._tel = snapshot.telemetry(
            t=self.time_s, est=self.loop.estimate, truth=self._truth, state=self.loop.state, armed=self.armed,
            mode=self.mode, phase=self.flight.phase, landed=self.landed, failsafes=self.fs.active,
            home=self.home, quad_z=self.loop.quad_z, prearm=self.armed or self.prearm_ok(),
            fence_enabled=self.params.si("FENCE_ENABLE") >= 1, executor=self.executor,
            mission_count=len(self._mission_items), crashed=bool(self.crash.crashed))
        return self._tel

    @property
    def truth(self):
        """Plant outputs at the last navigation tick (for reports and tests)."""
        return self._truth
