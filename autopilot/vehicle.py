"""The simulated vehicle: flight modes, arming, navigation, failsafes and missions over the plant and
flight controller, behind :class:`autopilot.interface.VehicleAPI`.

One fixed-rate clock (``loop``): physics at ``physics_hz``, the controller at ``control_hz`` (an integer
divisor), and this vehicle logic every ``nav_div`` control ticks. Time is simulation time only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from autopilot.modes import Mode
from autopilot.interface import LandedState, PositionTarget, SystemStatus, Telemetry
from mission.status import Event, Result, Severity
from autopilot.navigator import TargetShaper
from autopilot.params import ParamStore
from autopilot.recorder import FlightRecorder
from mission.executor import MissionExecutor, NavCommand, NavState
from mission.items import MissionItem
from physics.geo import LocalFrame

ARMABLE_MODES = {Mode.GUIDED, Mode.LOITER, Mode.ALT_HOLD, Mode.STABILIZE}
FORCE_MAGIC = 21196.0
IDLE_VOLTS = 1.2          # motors spinning while armed on the ground (ArduCopter MOT_SPIN_ARM)
BOOT_READY_S = 0.5        # sim time until the estimator is "converged" and the vehicle armable
RANGEFINDER_MAX = 20.0
LOW_BATT_FILTER_S = 5.0


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class _Flight:
    """What the current mode is doing (navigation sub-state)."""

    phase: str = "idle"            # idle | takeoff | fly | land | rtl_climb | rtl_return | rtl_loiter | hold
    t_phase: float = 0.0
    yaw: float | None = None
    yaw_rate: float | None = None
    takeoff_alt: float = 0.0
    land_xy: tuple[float, float] | None = None


class Vehicle:
    """The emulated ArduCopter-like vehicle. ``loop`` steps plant + sensors + controller (see
    :mod:`autopilot.sitl`); ``params`` is the one parameter table's store."""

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
        self.flight = _Flight()
        self.shaper = TargetShaper(self.loop.estimate.pos)
        self.home = tuple(float(v) for v in self.loop.estimate.pos)
        self._events: list[Event] = []
        self._mission_items: list[MissionItem] = []
        self.executor: MissionExecutor | None = None
        self.speed_override: float | None = None
        self.failsafes: set[str] = set()
        self._gcs_seen = False
        self._gcs_ok = True
        self._batt_low_since: float | None = None
        self._batt_crt_since: float | None = None
        self._landed_since: float | None = 0.0
        self._armed_at = 0.0
        self._tel: Telemetry | None = None
        self._truth = None
        self._max_fill_cache = (None, math.inf)
        self.recorder: FlightRecorder | None = None
        self.flights: list[dict] = []          # summaries of finished flights (arm -> disarm)
        self.flight_end_hooks: list = []       # fn(vehicle, recorder, summary) after each disarm
        self._speeds_cache = None
        params.on_change(lambda name, value: setattr(self, "_speeds_cache", None))
        self._refresh()

    # ------------------------------------------------------------------ time
    @property
    def time_s(self) -> float:
        return self.loop.t

    @property
    def control_dt(self) -> float:
        return 1.0 / self.loop.control_hz

    def advance(self, dt_s: float) -> None:
        """Advance simulation time by ``dt_s`` (rounded to whole control ticks)."""
        n = int(round(dt_s * self.loop.control_hz))
        while n > 0:
            if self._ticks % self.nav_div == 0:
                self._navigate()
            m = min(n, self.nav_div - self._ticks % self.nav_div)   # ticks up to the next navigation
            self._control_tick(m)
            self._ticks += m
            n -= m

    # ------------------------------------------------------------------ helpers
    def _p(self, name: str) -> float:
        return float(self.params[name])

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
        return bool(self.loop.state.landed)

    def _speeds(self):
        c = self._speeds_cache
        if c is None or c[0] != self.speed_override:
            v_xy = self.speed_override or self._p("WPNAV_SPEED") / 100.0
            c = self._speeds_cache = (self.speed_override, (
                v_xy, self._p("WPNAV_SPEED_UP") / 100.0, self._p("WPNAV_SPEED_DN") / 100.0,
                self._p("WPNAV_ACCEL") / 100.0))
        return c[1]

    def _ground_z(self) -> float:
        return float(self._truth.ground_z) if self._truth is not None else 0.0

    def _range_down(self) -> float:
        est = self.loop.estimate
        phi, th = est.euler[0], est.euler[1]
        h = (float(self.loop.state.pos[2]) - self._ground_z()) / max(0.3, math.cos(phi) * math.cos(th))
        return h if 0.0 <= h <= RANGEFINDER_MAX else math.nan

    # ------------------------------------------------------------------ the loop
    def _control_tick(self, ticks: int = 1) -> None:
        """``ticks`` control ticks (no navigation between them) in one call of the loop: motors off
        while disarmed, the idle voltage while armed on the ground before take-off, else the target
        shaper's set-point (ALT_HOLD: level attitude, altitude held; otherwise with the anti-swing
        term SWING_DAMP)."""
        self.loop.fly(ticks, armed=self.armed, idle=self.flight.phase == "idle", idle_volts=IDLE_VOLTS,
                      shaper=self.shaper, speeds=self._speeds() if self.armed else (0.0,) * 4,
                      swing=self._swing_gain, yaw=self.flight.yaw, yaw_rate=self.flight.yaw_rate,
                      alt_hold=self._alt_hold_active())

    def _alt_hold_active(self) -> bool:
        return self.mode == Mode.ALT_HOLD and self.armed and self.flight.phase in ("hold", "fly")

    def _refresh(self) -> None:
        self._truth = self.loop.outputs()
        self._swing_gain = float(self.params.get("SWING_DAMP", 0.0) or 0.0)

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
        if self.recorder is not None and self.armed:
            self.recorder.sample(self)
        if self.armed:
            self._mode_logic(est, landed, t)
            # auto-disarm
            if landed and self._landed_since is not None:
                lt = t - self._landed_since
                if self.flight.phase in ("land",) and lt > 1.0:
                    self._disarm("landed")
                elif self.flight.phase == "idle" and lt > self._p("DISARM_DELAY") > 0 and t - self._armed_at > self._p("DISARM_DELAY"):
                    self._disarm("auto-disarm: no take-off")
        self._tel = None

    # ------------------------------------------------------------------ modes
    def _begin_takeoff(self, alt: float) -> None:
        est = self.loop.estimate
        z = self.home[2] + alt
        self.loop.reset_controller()
        self.shaper.reset(est.pos)
        self.shaper.set_goal((est.pos[0], est.pos[1], z))
        self.flight = _Flight("takeoff", self.time_s, yaw=float(est.euler[2]), takeoff_alt=alt)

    def _hold_here(self, phase: str = "hold") -> None:
        est = self.loop.estimate
        if self.flight.phase in ("idle",) and self.landed:
            return
        self.shaper.set_goal(self.shaper.pos if self.flight.phase != "idle" else est.pos)
        self.flight = _Flight(phase, self.time_s, yaw=self.flight.yaw if self.flight.yaw is not None else float(est.euler[2]))

    def _begin_land(self, xy=None) -> None:
        est = self.loop.estimate
        if self.landed and self.flight.phase == "idle":
            self.flight = _Flight("land", self.time_s, yaw=float(est.euler[2]))
            return
        xy = tuple(xy) if xy is not None else (self.shaper.pos[0], self.shaper.pos[1])
        self.flight = _Flight("land", self.time_s, yaw=self.flight.yaw if self.flight.yaw is not None else float(est.euler[2]), land_xy=xy)
        self.shaper.set_goal((xy[0], xy[1], self.shaper.pos[2]))

    def _begin_rtl(self) -> None:
        est = self.loop.estimate
        if self.landed:
            self.flight = _Flight("land", self.time_s, yaw=float(est.euler[2]))
            return
        rtl_alt = self._p("RTL_ALT") / 100.0
        z = max(self.shaper.pos[2], self.home[2] + rtl_alt) if rtl_alt > 0 else self.shaper.pos[2]
        self.shaper.set_goal((self.shaper.pos[0], self.shaper.pos[1], z))
        self.flight = _Flight("rtl_climb", self.time_s, yaw=self.flight.yaw if self.flight.yaw is not None else float(est.euler[2]))

    def _mode_logic(self, est, landed: bool, t: float) -> None:
        f = self.flight
        if f.phase == "takeoff":
            if abs(self.shaper.pos[2] - self.shaper.goal[2]) < 0.05 and abs(est.pos[2] - self.shaper.goal[2]) < 0.3:
                self._say(f"Takeoff complete at {f.takeoff_alt:.1f} m")
                self.flight = _Flight("hold", t, yaw=f.yaw)
        elif f.phase == "land":
            if landed:
                return
            # descend: LAND_SPEED below LAND_ALT_LOW, faster above
            h = self._range_down()
            low = self._p("LAND_ALT_LOW") / 100.0
            v_low = self._p("LAND_SPEED") / 100.0
            v_high = self._p("LAND_SPEED_HIGH") / 100.0 or self._p("WPNAV_SPEED_DN") / 100.0
            v = v_high if (not math.isnan(h) and h > low) else v_low
            xy = f.land_xy or (self.shaper.pos[0], self.shaper.pos[1])
            self.shaper.set_velocity((0.0, 0.0, -v))
            # hold xy by steering the shaper's horizontal position back
            self.shaper.pos[0] += (xy[0] - self.shaper.pos[0]) * 0.1
            self.shaper.pos[1] += (xy[1] - self.shaper.pos[1]) * 0.1
            self.shaper.vel[0] = self.shaper.vel[1] = 0.0
            # keep the target within reach of the vehicle so that it does not run away below ground
            if self.shaper.pos[2] < est.pos[2] - 1.0:
                self.shaper.pos[2] = est.pos[2] - 1.0
        elif f.phase == "rtl_climb":
            if abs(est.pos[2] - self.shaper.goal[2]) < 0.5 and abs(self.shaper.pos[2] - self.shaper.goal[2]) < 0.05:
                self.shaper.set_goal((self.home[0], self.home[1], self.shaper.goal[2]))
                self.flight = _Flight("rtl_return", t, yaw=f.yaw)
        elif f.phase == "rtl_return":
            if math.hypot(est.pos[0] - self.home[0], est.pos[1] - self.home[1]) < 0.5 and self.shaper.at_goal(0.1):
                self.flight = _Flight("rtl_loiter", t, yaw=f.yaw)
        elif f.phase == "rtl_loiter":
            if t - f.t_phase >= self._p("RTL_LOIT_TIME") / 1000.0:
                self._say("RTL: landing at home")
                self._begin_land((self.home[0], self.home[1]))
        if self.mode == Mode.AUTO and self.executor is not None:
            self._auto_step(est, landed, t)

    def _auto_step(self, est, landed: bool, t: float) -> None:
        ex = self.executor
        if ex.state not in ("active",):
            return
        cmd = ex.tick(self._nav_state(est, landed, t))
        self._apply_nav(cmd)

    def _apply_nav(self, cmd: NavCommand) -> None:
        k = cmd.kind
        if k == "idle":
            return
        if cmd.speed_xy is not None:
            self.speed_override = cmd.speed_xy
        if k == "takeoff":
            if self.landed and self.flight.phase in ("idle", "land"):
                self._begin_takeoff(cmd.pos_enu[2] - self.home[2])
                self.shaper.set_goal(cmd.pos_enu)
            elif self.flight.phase != "takeoff":
                self.shaper.set_goal(cmd.pos_enu)
                self.flight = _Flight("fly", self.time_s, yaw=cmd.yaw if cmd.yaw is not None else self.flight.yaw)
            return
        if k in ("position", "hold"):
            if self.landed and self.flight.phase in ("idle", "land"):
                return
            self.shaper.set_goal(cmd.pos_enu)
            yaw = cmd.yaw if cmd.yaw is not None else self.flight.yaw
            if self.flight.phase not in ("fly",):
                self.flight = _Flight("fly", self.time_s, yaw=yaw)
            else:
                self.flight.yaw = yaw
            return
        if k == "land":
            if self.flight.phase != "land":
                xy = cmd.pos_enu[:2] if cmd.pos_enu is not None else None
                self._begin_land(xy)
            return
        if k == "rtl":
            self._say(f"Mission: RTL ({cmd.reason})" if cmd.reason else "Mission: RTL", Severity.WARNING)
            self._set_mode(Mode.RTL)
            return
        if k == "disarm":
            if self.landed:
                self._disarm("mission complete")

    def _nav_state(self, est, landed: bool, t: float) -> NavState:
        tr = self._truth
        return NavState(
            time_s=t, pos_enu=tuple(map(float, est.pos)), vel_enu=tuple(map(float, est.vel)),
            yaw=float(est.euler[2]), home_enu=self.home, armed=self.armed, landed=landed,
            range_down=self._range_down(), swing_angle=float(tr.cable_angle), cable_tension=float(tr.tension),
            cable_taut=bool(tr.taut), load_pos_enu=tuple(map(float, tr.load_pos)),
            load_submerged_fraction=float(tr.submerged_fraction),
            load_immersion_depth=max(0.0, float(tr.water_surface - tr.load_pos[2])) if not math.isnan(tr.water_surface) else 0.0,
            fill_ml=float(tr.fill_ml), battery_voltage=float(tr.battery_voltage),
            max_liftable_fill_ml=self._max_fill(float(tr.battery_voltage)),
            gcs_ok=self._gcs_ok, fence_ok="fence" not in self.failsafes,
        )

    def _max_fill(self, v: float) -> float:
        key = round(v, 2)
        if self._max_fill_cache[0] != key:
            from physics.lift import max_fill_ml
            self._max_fill_cache = (key, max_fill_ml(v, params=self.plant_params))
        return self._max_fill_cache[1]

    # ------------------------------------------------------------------ failsafes
    def _failsafe(self, name: str, text: str, action: str) -> None:
        if name in self.failsafes:
            return
        self.failsafes.add(name)
        self._say(text, Severity.CRITICAL)
        if not self.armed or self.landed and self.flight.phase == "idle":
            return
        if self.mode == Mode.AUTO and self.executor is not None and self.executor.state == "active":
            return  # in AUTO the mission executor decides (it sees the same battery/fence state)
        if action == "rtl" and self.mode not in (Mode.RTL, Mode.LAND):
            self._set_mode(Mode.RTL)
        elif action == "land" and self.mode != Mode.LAND:
            self._set_mode(Mode.LAND)

    def _check_failsafes(self) -> None:
        tr = self._truth
        t = self.time_s
        v = float(tr.battery_voltage)
        low, crt = self._p("BATT_LOW_VOLT"), self._p("BATT_CRT_VOLT")
        used = float(tr.charge_drawn_mah)
        remaining = self._p("BATT_CAPACITY") - used
        is_low = (low > 0 and v < low) or (self._p("BATT_LOW_MAH") > 0 and remaining < self._p("BATT_LOW_MAH"))
        is_crt = (crt > 0 and v < crt) or (self._p("BATT_CRT_MAH") > 0 and remaining < self._p("BATT_CRT_MAH"))
        self._batt_low_since = (self._batt_low_since if self._batt_low_since is not None else t) if is_low else None
        self._batt_crt_since = (self._batt_crt_since if self._batt_crt_since is not None else t) if is_crt else None
        acts = {0: "none", 1: "land", 2: "rtl"}
        if self._batt_crt_since is not None and t - self._batt_crt_since > LOW_BATT_FILTER_S:
            self._failsafe("battery_critical", f"Battery critical: {v:.2f} V", acts.get(int(self._p("BATT_FS_CRT_ACT")), "land"))
        elif self._batt_low_since is not None and t - self._batt_low_since > LOW_BATT_FILTER_S:
            self._failsafe("battery_low", f"Battery low: {v:.2f} V", acts.get(int(self._p("BATT_FS_LOW_ACT")), "rtl"))
        if self._p("FENCE_ENABLE") >= 1 and self.armed:
            est = self.loop.estimate
            dh = math.hypot(est.pos[0] - self.home[0], est.pos[1] - self.home[1])
            if dh > self._p("FENCE_RADIUS") or est.pos[2] - self.home[2] > self._p("FENCE_ALT_MAX"):
                act = {0: "none", 1: "rtl", 2: "land"}.get(int(self._p("FENCE_ACTION")), "rtl")
                self._failsafe("fence", "Fence breached", act)
            elif "fence" in self.failsafes and dh < 0.9 * self._p("FENCE_RADIUS"):
                self.failsafes.discard("fence")

    def gcs_heartbeat(self, sysid: int) -> None:
        self._gcs_seen = True
        if not self._gcs_ok:
            self._gcs_ok = True
            self.failsafes.discard("gcs")
            self._say("GCS link regained", Severity.NOTICE)

    def gcs_link_lost(self) -> None:
        if not self._gcs_ok:
            return
        self._gcs_ok = False
        en = int(self._p("FS_GCS_ENABLE"))
        if en == 0 or not self.armed or (self.landed and self.flight.phase == "idle"):
            self.failsafes.add("gcs")
            self._say("GCS link lost", Severity.WARNING)
            return
        if self.mode == Mode.AUTO and en != 5:
            # in AUTO the sampling job decides (SAMPLE_FS_GCS: continue or RTL), see docs/missions.md
            self.failsafes.add("gcs")
            self._say("GCS link lost: mission failsafe per SAMPLE_FS_GCS", Severity.WARNING)
            return
        self._failsafe("gcs", "GCS failsafe: link lost", "land" if en == 5 else "rtl")

    # ------------------------------------------------------------------ VehicleAPI: arming and modes
    def _prearm(self) -> str:
        if self.time_s < BOOT_READY_S:
            return "PreArm: waiting for the estimator to converge"
        if not self.landed:
            return "PreArm: not landed"
        if self.mode not in ARMABLE_MODES:
            return f"Arm: mode {self.mode.value} not armable"
        if int(self._p("ARMING_CHECK")) != 0:
            v = float(self._truth.battery_voltage)
            if v < self._p("BATT_ARM_VOLT"):
                return f"PreArm: battery {v:.2f} V below BATT_ARM_VOLT {self._p('BATT_ARM_VOLT'):.2f} V"
            if "battery_critical" in self.failsafes or "battery_low" in self.failsafes:
                return "PreArm: battery failsafe active"
        return ""

    def prearm_ok(self) -> bool:
        return self._prearm() == ""

    def arm(self, force: bool = False) -> Result:
        if self.armed:
            return Result.accepted()
        why = "" if force else self._prearm()
        if why:
            self._say(why, Severity.CRITICAL)
            return Result.failed(why)
        self.armed = True
        self._armed_at = self.time_s
        self.recorder = FlightRecorder()
        self.recorder.sample(self)
        self.flight = _Flight("idle", self.time_s, yaw=float(self.loop.estimate.euler[2]))
        self.shaper.reset(self.loop.estimate.pos)
        self._events.append(Event("armed"))
        self._say("Arming motors", Severity.INFO)
        return Result.accepted()

    def _disarm(self, why: str) -> None:
        self.armed = False
        self.flight = _Flight("idle", self.time_s)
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
        rec = rec or self.recorder
        s = rec.summary(home=self.home) if rec is not None else {}
        s["controller"] = getattr(self.loop.controller, "name", "?")
        s["seed"] = getattr(self, "seed", 0)
        if self.executor is not None:
            s["samples"] = [{"seq": r.seq, "volume_ml": r.volume_ml, "target_ml": r.target_ml,
                             "outcome": r.outcome, "text": r.text} for r in self.executor.samples]
        s["messages"] = [{"t": round(t, 2), "severity": sev, "text": txt} for t, sev, txt in rec.messages] if rec else []
        return s

    def disarm(self, force: bool = False) -> Result:
        if not self.armed:
            return Result.accepted()
        if not force and not self.landed:
            self._say("Disarm: vehicle is flying (use force)", Severity.WARNING)
            return Result.denied("vehicle is flying")
        self._disarm("forced" if force and not self.landed else "commanded")
        return Result.accepted()

    def _set_mode(self, mode: Mode) -> Result:
        prev = self.mode
        if mode == Mode.STABILIZE:
            # without RC there is no pilot throttle: refuse rather than fall
            return Result.unsupported("STABILIZE needs RC input; not offered (use ALT_HOLD)")
        if mode == Mode.AUTO and len(self._mission_items) <= 1:
            self._say("AUTO: no mission", Severity.WARNING)
            return Result.failed("no mission loaded")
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

    def set_mode(self, mode: Mode) -> Result:
        if not isinstance(mode, Mode):
            return Result.unsupported(f"unknown mode {mode!r}")
        return self._set_mode(mode)

    # ------------------------------------------------------------------ VehicleAPI: navigation
    def takeoff(self, alt_m: float) -> Result:
        if not math.isfinite(alt_m):
            return Result.denied("take-off altitude is not a number")
        if self.mode != Mode.GUIDED:
            return Result.denied("take-off needs GUIDED mode")
        if not self.armed:
            return Result.denied("not armed")
        if not self.landed or self.flight.phase != "idle":
            return Result.denied("already flying")
        alt = max(float(alt_m), self._p("PILOT_TKOFF_ALT") / 100.0, 0.5)
        if alt > 500:
            return Result.denied("take-off altitude out of range")
        self._begin_takeoff(alt)
        self._say(f"Takeoff to {alt:.1f} m")
        return Result.accepted()

    def land(self) -> Result:
        return self._set_mode(Mode.LAND)

    def rtl(self) -> Result:
        return self._set_mode(Mode.RTL)

    def _flying(self) -> bool:
        return self.armed and not (self.landed and self.flight.phase == "idle")

    def set_position_target(self, target: PositionTarget) -> Result:
        if self.mode != Mode.GUIDED:
            return Result.denied("position targets need GUIDED mode")
        if not self._flying():
            return Result.temporarily_rejected("not flying")
        vals = [v for v in (target.pos_enu or ()) + (target.vel_enu or ())]
        if any(not math.isfinite(v) for v in vals):
            return Result.denied("target has NaN or infinite values")
        if target.pos_enu is not None:
            self.shaper.set_goal(target.pos_enu)
        elif target.vel_enu is not None:
            self.shaper.set_velocity(target.vel_enu)
        self.flight.phase = "fly"
        if target.yaw is not None and math.isfinite(target.yaw):
            self.flight.yaw = _wrap(target.yaw)
            self.flight.yaw_rate = None
        elif target.yaw_rate is not None and math.isfinite(target.yaw_rate):
            self.flight.yaw_rate = target.yaw_rate
            self.flight.yaw = None
        return Result.accepted()

    def reposition(self, pos_enu, yaw: float | None = None) -> Result:
        if not self._flying():
            return Result.temporarily_rejected("not flying")
        if self.mode != Mode.GUIDED:
            self._set_mode(Mode.GUIDED)
        return self.set_position_target(PositionTarget(pos_enu=tuple(pos_enu), yaw=yaw))

    def set_speed(self, speed_mps: float) -> Result:
        if not math.isfinite(speed_mps) or not (0.1 <= speed_mps <= 20.0):
            return Result.denied("speed out of range 0.1..20 m/s")
        self.speed_override = float(speed_mps)
        return Result.accepted()

    def set_home(self, pos_enu=None) -> Result:
        if pos_enu is None:
            pos_enu = tuple(map(float, self.loop.estimate.pos))
        if any(not math.isfinite(v) for v in pos_enu):
            return Result.denied("home has NaN values")
        self.home = tuple(map(float, pos_enu))
        self._say("Home set")
        return Result.accepted()

    # ------------------------------------------------------------------ VehicleAPI: missions
    def check_mission(self, items: Sequence[MissionItem]) -> Result:
        """Whole-mission validation before it replaces the stored one: supported commands and
        frames, sane parameters, lift margin at the present battery voltage, and every SAMPLE point
        over one of the plant's water bodies."""
        from mission.items import Cmd
        from mission.validate import check_mission

        v = float(self._truth.battery_voltage)
        r = check_mission(list(items), self.params, self._max_fill(v), v)
        if not r.ok:
            return r
        for it in items[1:]:
            if int(it.command) == Cmd.SAMPLE:
                e, n, _ = self.origin.to_enu(it.x, it.y, self.origin.alt0)
                if not any(w.contains(e, n) for w in self.water):
                    return Result.denied(f"item {it.seq} (SAMPLE): sample point {e:.1f} m E, {n:.1f} m N "
                                         f"of the origin is not over water")
        return Result.accepted()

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

    def mission_start(self, first: int = 0, last: int = 0) -> Result:
        if self.executor is None:
            return Result.failed("no mission loaded")
        if not self.armed:
            return Result.denied("not armed")
        self.mode = Mode.AUTO
        self._events.append(Event("mode", data={"mode": Mode.AUTO.value}))
        return self.executor.start(first or None)

    def set_mission_current(self, seq: int) -> Result:
        if self.executor is None:
            return Result.failed("no mission loaded")
        return self.executor.set_current(int(seq))

    # ------------------------------------------------------------------ telemetry
    def telemetry(self) -> Telemetry:
        if self._tel is not None:
            return self._tel
        est = self.loop.estimate
        tr = self._truth
        st = self.loop.state
        landed = self.landed
        if landed:
            ls = LandedState.TAKEOFF if (self.armed and self.flight.phase == "takeoff") else LandedState.ON_GROUND
        elif self.flight.phase == "takeoff":
            ls = LandedState.TAKEOFF
        elif self.flight.phase == "land":
            ls = LandedState.LANDING
        else:
            ls = LandedState.IN_AIR
        if self.failsafes - {"gcs"} or ("gcs" in self.failsafes and self.armed and not landed):
            status = SystemStatus.CRITICAL if self.armed else SystemStatus.STANDBY
        elif self.armed and not (landed and self.flight.phase == "idle"):
            status = SystemStatus.ACTIVE
        else:
            status = SystemStatus.STANDBY
        vbus = float(tr.battery_voltage)
        ex = self.executor
        sf = tr.specific_force
        v_air = np.asarray(est.vel) - np.asarray(tr.wind)
        self._tel = Telemetry(
            time_s=self.time_s, armed=self.armed, mode=self.mode, landed_state=ls, system_status=status,
            pos_enu=tuple(map(float, est.pos)), vel_enu=tuple(map(float, est.vel)),
            euler=tuple(map(float, est.euler)), omega_body=tuple(map(float, est.omega)),
            accel_body=tuple(map(float, sf)), home_enu=self.home,
            battery_voltage=vbus, battery_current=float(tr.battery_current),
            battery_remaining=float(tr.battery_soc), battery_consumed_mah=float(tr.charge_drawn_mah),
            battery_energy_wh=float(tr.energy_drawn_wh),
            motor_voltages=tuple(map(float, tr.motor_voltages)) if self.armed else (0.0,) * 4,
            motor_max_voltage=vbus, rotor_speeds=tuple(map(float, st.rotor_speeds)),
            range_down=self._range_down(), rangefinder_max=RANGEFINDER_MAX,
            airspeed=float(np.linalg.norm(v_air)), groundspeed=float(math.hypot(est.vel[0], est.vel[1])),
            throttle=float(min(1.0, max(0.0, np.mean(tr.motor_voltages) / max(vbus, 1e-3)))) if self.armed else 0.0,
            sensors_healthy={"gyro": True, "accel": True, "mag": True, "baro": True, "gps": self.time_s >= BOOT_READY_S,
                             "rangefinder": True, "battery": "battery_critical" not in self.failsafes,
                             "prearm": self.prearm_ok() or self.armed,
                             "geofence_enabled": self._p("FENCE_ENABLE") >= 1},
            load_pos_enu=tuple(map(float, tr.load_pos)), load_vel_enu=tuple(map(float, tr.load_vel)),
            cable_tension=float(tr.tension), swing_angle=float(tr.cable_angle), cable_taut=bool(tr.taut),
            submerged_fraction=float(tr.submerged_fraction), fill_ml=float(tr.fill_ml),
            mission_current=ex.current_seq if ex is not None else 0,
            mission_count=len(self._mission_items),
            mission_state=ex.state if ex is not None else "none",
            sample_phase=ex.sample_phase if ex is not None else "",
            failsafes=tuple(sorted(self.failsafes)),
        )
        return self._tel

    @property
    def truth(self):
        """Plant outputs at the last navigation tick (for reports and tests)."""
        return self._truth
