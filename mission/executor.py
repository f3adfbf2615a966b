"""The mission executor: a pure state machine run by the vehicle in AUTO.

Each control tick the vehicle hands :meth:`MissionExecutor.tick` a frozen :class:`NavState` (what it
knows: position, rangefinder, cable, fill, battery, links) and gets back one :class:`NavCommand` (what to
fly). Progress and messages accumulate as :class:`autopilot.interface.Event` s, collected with
:meth:`MissionExecutor.drain_events` and forwarded to the GCS. No clock is read (``NavState.time_s`` is
the time), no I/O, no controller is touched: the vehicle turns NavCommands into setpoints.

Frames: ENU metres of the vehicle's local frame (``frame``, a :class:`physics.geo.LocalFrame` whose
origin is the EKF origin); item lat/lon are converted through it. Relative-altitude items are above
``NavState.home_enu``; ``GLOBAL`` items are AMSL (``frame.alt0`` is the origin's AMSL altitude).

Items use ArduPilot numbering: ``items[0]`` is home and is never executed; the mission starts at 1.

NavCommand kinds (the vehicle's side of the contract)::

    idle     nothing to fly: stay as you are (on the ground, or the mission is not running)
    takeoff  climb vertically over pos_enu[:2] to pos_enu[2] (ENU z) at speed_up; take off if landed
    position fly to pos_enu, speeds limited to speed_xy / speed_up / speed_down (m/s)
    hold     stay at pos_enu (same as position; the mission is waiting)
    land     descend over pos_enu[:2] and land (LAND_SPEED etc. are the vehicle's)
    rtl      switch to RTL mode (a failsafe or SAMPLE_SNAG_ACT decided it; ``reason``, ``failsafe``)
             -- the executor is then "paused"; back in AUTO call resume() or start()
    disarm   landed at the end of the mission (or of a LAND item that is the last): disarm now
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

from mission.status import Event, Result, Severity
from mission.items import NAV_COMMANDS, RELATIVE_FRAMES, Cmd, MissionItem, command_name

Vec3 = tuple[float, float, float]

ALT_TOL_M = 0.3          # a climb/take-off counts as done within this of the target altitude
DEPTH_TOL_M = 0.01       # immersion reached within this of the requested depth
FLOOR_TOL_M = 0.05       # "at the lowest safe height" within this of SAMPLE_MIN_RNG
DEPTH_GAIN = 2.0         # 1/s, depth keeping during the fill: climb/descent rate per metre of depth error
SURFACE_TAU_S = 1.0      # s, filter of the water-surface estimate from the rangefinder
RANGE_LOST_S = 5.0       # s without a rangefinder reading before a dip is abandoned
MAX_CHAIN = 256          # instantaneous items processed in one tick at most


SAMPLE_PHASES = ("approach", "settle", "dip", "fill", "ascend", "abort")


@dataclass(frozen=True)
class NavState:
    """What the vehicle knows at one tick. SI units, local ENU metres, radians."""

    time_s: float
    pos_enu: Vec3
    vel_enu: Vec3 = (0.0, 0.0, 0.0)
    yaw: float = 0.0                         # rad, ENU (from East towards North)
    home_enu: Vec3 = (0.0, 0.0, 0.0)
    armed: bool = True
    landed: bool = False
    range_down: float = math.nan             # m, downward rangefinder: quad above ground/water (nan = none)
    swing_angle: float = 0.0                 # rad, cable from vertical
    cable_tension: float = 0.0               # N
    cable_taut: bool = True
    load_pos_enu: Vec3 | None = None
    load_submerged_fraction: float = 0.0     # 0..1, canister wet sensor (volume fraction under water)
    load_immersion_depth: float = 0.0        # m, canister pressure sensor: depth of its centre (0 when dry)
    fill_ml: float = 0.0                     # mL, canister fill sensor
    battery_voltage: float = 12.6            # V
    max_liftable_fill_ml: float = math.inf   # mL the vehicle can lift at the present voltage (vehicle computes)
    gcs_ok: bool = True                      # GCS link alive (the bridge judges)
    fence_ok: bool = True                    # inside the geofence (or the fence is off)


@dataclass(frozen=True)
class NavCommand:
    """What the vehicle should fly now (see the module docstring for the kinds)."""

    kind: str                                # idle | takeoff | position | hold | land | rtl | disarm
    pos_enu: Vec3 | None = None              # m, ENU target
    speed_xy: float | None = None            # m/s horizontal limit
    speed_up: float | None = None            # m/s climb limit
    speed_down: float | None = None          # m/s descent limit
    yaw: float | None = None                 # rad ENU, None = keep the present yaw
    reason: str = ""
    failsafe: str = ""                       # "" | "gcs" | "battery_low" | "battery_critical" | "fence" | "snag"


@dataclass(frozen=True)
class SampleResult:
    seq: int
    volume_ml: float          # fill when the canister left the water (fill sensor)
    target_ml: float
    outcome: str              # "filled" | "timeout" | "lift_limit" | "snag" | "not_settled" | "no_water" | "no_range"
    text: str


@dataclass
class _Run:
    """Run-time state of the current item (reset whenever an item (re)starts)."""

    seq: int
    t_start: float
    phase: str = ""
    t_phase: float = 0.0
    target: Vec3 | None = None
    t_reached: float | None = None
    # SAMPLE
    volume: float = 0.0
    depth: float = 0.0
    time_max: float = 0.0
    radius: float = 0.0
    transit_z: float = 0.0
    settle_since: float | None = None
    snag_since: float | None = None
    surface_z: float | None = None
    h_cmd: float = 0.0
    h_start: float = 0.0
    range_seen: float = 0.0
    outcome: str = ""
    outcome_text: str = ""
    after: str = ""           # "rtl" after an abort climb when SAMPLE_SNAG_ACT = 1
    drift_warned: bool = False
    lift_checked: bool = False


def _dist(a: Sequence[float], b: Sequence[float]) -> float:
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)))


def _hdist(a: Sequence[float], b: Sequence[float]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


class MissionExecutor:
    """Runs ``items`` (seq 0 = home) with ``params`` (name -> value, e.g. a ParamStore; read live,
    missing names fall back to the table defaults) in the local ``frame``.

    Public state: ``state`` ("none" | "not_started" | "active" | "paused" | "complete"),
    ``current_seq``, ``sample_phase`` ("" or one of :data:`SAMPLE_PHASES`), ``samples`` (results).
    """

    def __init__(self, items: Sequence[MissionItem], params: Mapping[str, float], frame):
        self.items: list[MissionItem] = list(items)
        self.params = params
        self.frame = frame
        self.state = "none" if len(self.items) <= 1 else "not_started"
        self.current_seq = 1 if len(self.items) > 1 else 0
        self.samples: list[SampleResult] = []
        self._events: list[Event] = []
        self._run: _Run | None = None
        self._jumps: dict[int, int] = {}
        self._next_seq: int | None = None
        self._speed_xy: float | None = None
        self._speed_up: float | None = None
        self._speed_dn: float | None = None
        self._hold_pos: Vec3 | None = None
        self._last_target: Vec3 | None = None
        self._t_last: float | None = None
        self._fs_latched: set[str] = set()
        self._batt_since: dict[str, float | None] = {"battery_low": None, "battery_critical": None}
        self._ground_warned = False
        self._handover: NavCommand | None = None  # rtl/land given to the vehicle by a failsafe

    # -- parameters ----------------------------------------------------------------------------
    def _p(self, name: str) -> float:
        return float(self.params[name])

    # -- public control ----------------------------------------------------------------------------
    @property
    def sample_phase(self) -> str:
        r = self._run
        if r is None or self.state not in ("active", "paused") or r.seq >= len(self.items):
            return ""
        return r.phase if int(self.items[r.seq].command) == Cmd.SAMPLE else ""

    def drain_events(self) -> list[Event]:
        out, self._events = self._events, []
        return out

    def start(self, first: int | None = None) -> Result:
        """MISSION_START / entering AUTO. ``first`` > 0 starts there; otherwise a finished mission (or
        MIS_RESTART = 1) restarts at item 1 and an interrupted one resumes at its current item."""
        if len(self.items) <= 1:
            return Result.denied("no mission loaded")
        if first:
            if not (1 <= first < len(self.items)):
                return Result.denied(f"mission start item {first} is not in 1..{len(self.items) - 1}")
            self.current_seq = first
        elif self.state == "complete" or int(self._p("MIS_RESTART")) == 1:
            self.current_seq = 1
        if self.state == "complete" or self.current_seq == 1:
            self._jumps.clear()
        self.state = "active"
        self._run = None
        self._hold_pos = None
        self._handover = None
        self._fs_latched.clear()
        self._say(f"Mission: started at item {self.current_seq}", Severity.INFO)
        self._events.append(Event("mission_current", seq=self.current_seq))
        return Result.accepted()

    def set_current(self, seq: int) -> Result:
        """MISSION_SET_CURRENT: (re)start item ``seq``; in AUTO the vehicle flies there at once."""
        if not (1 <= seq < len(self.items)):
            return Result.denied(f"item {seq} is not in 1..{len(self.items) - 1}")
        self.current_seq = seq
        self._run = None
        self._handover = None
        if self.state == "complete":
            self.state = "not_started"
        self._events.append(Event("mission_current", seq=seq))
        return Result.accepted()

    def pause(self) -> Result:
        """DO_PAUSE_CONTINUE 0 (or leaving AUTO): hold where the vehicle is."""
        if self.state != "active":
            return Result.denied(f"mission is {self.state}, not active")
        self.state = "paused"
        self._hold_pos = None
        self._say(f"Mission: paused at item {self.current_seq}", Severity.INFO)
        return Result.accepted()

    def resume(self) -> Result:
        """DO_PAUSE_CONTINUE 1 (or back in AUTO): restart the current item from its beginning (a
        SAMPLE item re-approaches at transit altitude; the canister keeps what it holds)."""
        if self.state != "paused":
            return Result.denied(f"mission is {self.state}, not paused")
        self.state = "active"
        self._run = None
        self._handover = None
        self._say(f"Mission: resumed at item {self.current_seq}", Severity.INFO)
        return Result.accepted()

    # -- the tick ----------------------------------------------------------------------------------
    def tick(self, s: NavState) -> NavCommand:
        dt = 0.0 if self._t_last is None else max(0.0, s.time_s - self._t_last)
        self._t_last = s.time_s
        if self.state in ("none", "not_started"):
            return NavCommand("idle")
        if self.state == "complete":
            return self.tick_complete(s)
        if self.state == "paused":
            return self._handover or self._hold(s)
        # active
        fs = self._failsafes(s)
        if fs is not None:
            return fs
        for _ in range(MAX_CHAIN):
            if self._run is None:
                self._run = _Run(self.current_seq, s.time_s, t_phase=s.time_s)
                self._begin(s)
            cmd = self._step(s, dt)
            if cmd is not None:
                if cmd.pos_enu is not None and cmd.kind in ("position", "takeoff", "hold"):
                    self._last_target = cmd.pos_enu
                return cmd
            if self.state != "active":      # a SAMPLE abort handed over to RTL
                return self._handover or self._hold(s)
            if not self._advance(s):
                return self.tick_complete(s)
        self._say("Mission: too many items without navigation in a row; holding", Severity.ERROR)
        self.pause()
        return self._hold(s)

    def tick_complete(self, s: NavState) -> NavCommand:
        if self._handover is not None and s.armed and not s.landed:
            return self._handover
        if s.armed and s.landed:
            return NavCommand("disarm", reason="mission complete")
        if not s.armed or s.landed:
            return NavCommand("idle")
        return self._hold(s)

    # -- helpers -----------------------------------------------------------------------------------
    def _say(self, text: str, severity: int = Severity.INFO, **data) -> None:
        self._events.append(Event("statustext", text=text[:250], severity=severity, seq=self.current_seq, data=data))

    def _hold(self, s: NavState) -> NavCommand:
        if self._hold_pos is None:
            self._hold_pos = tuple(s.pos_enu)
        if not s.armed or s.landed:
            return NavCommand("idle")
        return NavCommand("hold", pos_enu=self._hold_pos, **self._speeds())

    def _speeds(self) -> dict:
        return dict(speed_xy=self._speed_xy or self._p("WPNAV_SPEED") / 100.0,
                    speed_up=self._speed_up or self._p("WPNAV_SPEED_UP") / 100.0,
                    speed_down=self._speed_dn or self._p("WPNAV_SPEED_DN") / 100.0)

    def _pos_cmd(self, kind: str, pos: Vec3, **over) -> NavCommand:
        kw = self._speeds()
        kw.update(over)
        return NavCommand(kind, pos_enu=tuple(float(v) for v in pos), **kw)

    def _item_z(self, it: MissionItem, s: NavState) -> float:
        if int(it.frame) in RELATIVE_FRAMES:
            return s.home_enu[2] + it.z
        return it.z - self.frame.alt0

    def _item_xy(self, it: MissionItem, s: NavState) -> tuple[float, float]:
        if it.x == 0.0 and it.y == 0.0:
            return float(s.pos_enu[0]), float(s.pos_enu[1])  # ArduPilot: 0,0 = here
        e, n, _ = self.frame.to_enu(it.x, it.y, self.frame.alt0)
        return e, n

    def _wp_radius(self, it: MissionItem | None = None) -> float:
        if it is not None and it.command == Cmd.NAV_WAYPOINT and it.param2 > 0:
            return float(it.param2)
        return self._p("WPNAV_RADIUS") / 100.0

    def _set_phase(self, s: NavState, phase: str, text: str = "", severity: int = Severity.INFO) -> None:
        r = self._run
        r.phase, r.t_phase = phase, s.time_s
        it = self.items[r.seq]
        if int(it.command) == Cmd.SAMPLE:
            self._say(f"SAMPLE {r.seq}: {phase}" + (f": {text}" if text else ""), severity,
                      sample_phase=phase)
        elif text:
            self._say(text, severity)

    def _advance(self, s: NavState) -> bool:
        """The current item is finished: report it and move on. False when the mission is complete."""
        r = self._run
        it = self.items[r.seq]
        if int(it.command) in NAV_COMMANDS:
            self._events.append(Event("item_reached", seq=r.seq))
        nxt = self._next_seq if self._next_seq is not None else r.seq + 1
        self._next_seq = None
        self._run = None
        if nxt >= len(self.items):
            self.state = "complete"
            self._hold_pos = None
            self._say("Mission: complete", Severity.INFO)
            return False
        self.current_seq = nxt
        self._events.append(Event("mission_current", seq=nxt))
        return True

    # -- failsafes ---------------------------------------------------------------------------------
    def _failsafes(self, s: NavState) -> NavCommand | None:
        if not s.armed or s.landed:
            return None
        over_water = self._run is not None and int(self.items[self._run.seq].command) == Cmd.SAMPLE
        # GCS link
        if s.gcs_ok:
            self._fs_latched.discard("gcs")
        elif "gcs" not in self._fs_latched and int(self._p("FS_GCS_ENABLE")) != 0:
            self._fs_latched.add("gcs")
            if int(self._p("SAMPLE_FS_GCS")) == 1:
                return self._fs_action(2, "gcs", "GCS link lost", over_water)
            self._say("Failsafe: GCS link lost: continuing the mission (SAMPLE_FS_GCS 0)", Severity.WARNING,
                      failsafe="gcs")
        # battery (critical first: it may escalate a low-battery RTL to LAND)
        timer = self._p("MIS_BATT_TIMER")
        for name, volt_p, act_p in (("battery_critical", "BATT_CRT_VOLT", "BATT_FS_CRT_ACT"),
                                    ("battery_low", "BATT_LOW_VOLT", "BATT_FS_LOW_ACT")):
            limit = self._p(volt_p)
            if limit <= 0 or not (s.battery_voltage < limit):
                self._batt_since[name] = None
                continue
            if self._batt_since[name] is None:
                self._batt_since[name] = s.time_s
            if name in self._fs_latched or s.time_s - self._batt_since[name] < timer:
                continue
            self._fs_latched.add(name)
            if name == "battery_critical":
                self._fs_latched.add("battery_low")
            what = f"battery {s.battery_voltage:.2f} V below {volt_p} {limit:g} V"
            cmd = self._fs_action(int(self._p(act_p)), name, what, over_water)
            if cmd is not None:
                return cmd
        # geofence
        if s.fence_ok:
            self._fs_latched.discard("fence")
        elif "fence" not in self._fs_latched:
            self._fs_latched.add("fence")
            act = int(self._p("FENCE_ACTION"))
            return self._fs_action({0: 0, 2: 1}.get(act, 2), "fence", "geofence breached", over_water)
        return None

    def _fs_action(self, action: int, name: str, what: str, over_water: bool) -> NavCommand | None:
        """action: 0 report only, 1 LAND, else RTL (ArduPilot's BATT_FS_*_ACT numbering)."""
        if action == 0:
            self._say(f"Failsafe: {what}: reported only", Severity.WARNING, failsafe=name)
            return None
        kind = "land" if action == 1 else "rtl"
        note = ""
        if kind == "land" and over_water:
            kind, note = "rtl", " (over water: RTL instead of LAND)"
        self._say(f"Failsafe: {what}: {kind.upper()}{note}", Severity.CRITICAL, failsafe=name)
        self.state = "paused"
        self._hold_pos = None
        self._handover = NavCommand(kind, reason=what + note, failsafe=name)
        return self._handover

    # -- items -------------------------------------------------------------------------------------
    def _begin(self, s: NavState) -> None:
        r = self._run
        it = self.items[r.seq]
        cmd = int(it.command)
        if cmd in NAV_COMMANDS:
            self._say(f"Mission: item {r.seq} {command_name(cmd)}", Severity.INFO)
        if cmd in (Cmd.NAV_WAYPOINT, Cmd.NAV_LOITER_TIME, Cmd.NAV_LOITER_UNLIM):
            r.target = (*self._item_xy(it, s), self._item_z(it, s))
        elif cmd == Cmd.NAV_TAKEOFF:
            r.target = (float(s.pos_enu[0]), float(s.pos_enu[1]), self._item_z(it, s))
        elif cmd == Cmd.NAV_LAND:
            if it.x == 0.0 and it.y == 0.0:
                r.target = tuple(s.pos_enu)
                r.phase = "land"
            else:
                r.target = (*self._item_xy(it, s), float(s.pos_enu[2]))
                r.phase = "approach"
        elif cmd == Cmd.NAV_RETURN_TO_LAUNCH:
            rtl_alt = self._p("RTL_ALT") / 100.0
            z = max(float(s.pos_enu[2]), s.home_enu[2] + rtl_alt) if rtl_alt > 0 else float(s.pos_enu[2])
            r.target = (float(s.pos_enu[0]), float(s.pos_enu[1]), z)
            r.phase = "climb"
        elif cmd in (Cmd.NAV_DELAY, Cmd.CONDITION_DELAY):
            r.target = self._last_target if (self._last_target and cmd == Cmd.CONDITION_DELAY) else tuple(s.pos_enu)
        elif cmd == Cmd.SAMPLE:
            self._begin_sample(s, it)

    def _step(self, s: NavState, dt: float) -> NavCommand | None:
        r = self._run
        it = self.items[r.seq]
        cmd = int(it.command)
        needs_air = cmd in (Cmd.NAV_WAYPOINT, Cmd.NAV_LOITER_TIME, Cmd.NAV_LOITER_UNLIM, Cmd.SAMPLE)
        if not s.armed:
            return NavCommand("idle", reason="disarmed")
        if needs_air and s.landed:
            if not self._ground_warned:
                self._ground_warned = True
                self._say(f"Mission: on the ground and item {r.seq} ({command_name(cmd)}) is not a TAKEOFF",
                          Severity.WARNING)
            return NavCommand("idle", reason="on the ground: a TAKEOFF item must come first")
        self._ground_warned = False

        if cmd == Cmd.NAV_TAKEOFF:
            if not s.landed and s.pos_enu[2] >= r.target[2] - ALT_TOL_M:
                return None
            return self._pos_cmd("takeoff", r.target)
        if cmd == Cmd.NAV_WAYPOINT or cmd == Cmd.NAV_LOITER_TIME or cmd == Cmd.NAV_LOITER_UNLIM:
            if r.t_reached is None and _dist(s.pos_enu, r.target) <= self._wp_radius(it):
                r.t_reached = s.time_s
            if r.t_reached is not None:
                if cmd == Cmd.NAV_LOITER_UNLIM:
                    return self._pos_cmd("hold", r.target)
                wait = it.param1 if cmd == Cmd.NAV_WAYPOINT else it.param1
                if s.time_s - r.t_reached >= wait:
                    return None
                return self._pos_cmd("hold", r.target)
            return self._pos_cmd("position", r.target)
        if cmd in (Cmd.NAV_DELAY, Cmd.CONDITION_DELAY):
            if s.time_s - r.t_start >= it.param1:
                return None
            if s.landed or not s.armed:
                return NavCommand("idle", reason="delay")
            return self._pos_cmd("hold", r.target)
        if cmd == Cmd.DO_CHANGE_SPEED:
            self._change_speed(it)
            return None
        if cmd == Cmd.DO_JUMP:
            self._jump(it)
            return None
        if cmd == Cmd.NAV_LAND:
            return self._step_land(s, it)
        if cmd == Cmd.NAV_RETURN_TO_LAUNCH:
            return self._step_rtl(s)
        if cmd == Cmd.SAMPLE:
            return self._step_sample(s, dt, it)
        # validate_items refuses everything else; an unvalidated list gets a loud skip
        self._say(f"Mission: item {r.seq} {command_name(cmd)} not supported: skipped", Severity.ERROR)
        return None

    def _step_land(self, s: NavState, it: MissionItem) -> NavCommand | None:
        r = self._run
        if s.landed:
            return None
        if r.phase == "approach":
            if _hdist(s.pos_enu, r.target) <= self._wp_radius():
                r.phase = "land"
            else:
                return self._pos_cmd("position", r.target)
        return NavCommand("land", pos_enu=(r.target[0], r.target[1], float(s.pos_enu[2])))

    def _step_rtl(self, s: NavState) -> NavCommand | None:
        r = self._run
        if s.landed:
            return None
        home = s.home_enu
        if r.phase == "climb":
            if s.pos_enu[2] >= r.target[2] - ALT_TOL_M:
                r.phase, r.t_phase = "return", s.time_s
                r.target = (home[0], home[1], r.target[2])
            else:
                return self._pos_cmd("position", r.target)
        if r.phase == "return":
            if _hdist(s.pos_enu, r.target) <= self._wp_radius():
                r.phase, r.t_phase = "loiter", s.time_s
            else:
                rtl_speed = self._p("RTL_SPEED") / 100.0
                return self._pos_cmd("position", r.target, **({"speed_xy": rtl_speed} if rtl_speed > 0 else {}))
        if r.phase == "loiter":
            if s.time_s - r.t_phase < self._p("RTL_LOIT_TIME") / 1000.0:
                return self._pos_cmd("hold", r.target)
            r.phase = "land"
        return NavCommand("land", pos_enu=(home[0], home[1], float(s.pos_enu[2])))

    def _change_speed(self, it: MissionItem) -> None:
        kind, v = int(it.param1), float(it.param2)
        attr = {0: "_speed_xy", 1: "_speed_xy", 2: "_speed_up", 3: "_speed_dn"}.get(kind)
        if attr is None:
            return
        if v > 0:
            setattr(self, attr, v)
            self._say(f"Mission: {('speed', 'speed', 'climb speed', 'descent speed')[kind]} {v:g} m/s", Severity.INFO)
        elif v == -2:
            setattr(self, attr, None)

    def _jump(self, it: MissionItem) -> None:
        seq = it.seq
        left = self._jumps.get(seq, int(it.param2))
        if left == -1 or left > 0:
            if left > 0:
                left -= 1
            self._jumps[seq] = left
            self._next_seq = int(it.param1)
            rep = "forever" if left == -1 else f"{left} more"
            self._say(f"Mission: jump to item {int(it.param1)} ({rep})", Severity.INFO)
        else:
            self._jumps[seq] = left

    # -- SAMPLE ------------------------------------------------------------------------------------
    def _begin_sample(self, s: NavState, it: MissionItem) -> None:
        r = self._run
        r.volume = it.param1 if it.param1 > 0 else self._p("SAMPLE_VOLUME")
        r.depth = it.param2 if it.param2 > 0 else self._p("SAMPLE_DEPTH")
        r.time_max = it.param3 if it.param3 > 0 else self._p("SAMPLE_TIME_MAX")
        r.radius = it.param4 if it.param4 > 0 else self._p("SAMPLE_RADIUS")
        r.transit_z = self._item_z(it, s)
        r.target = (*self._item_xy(it, s), r.transit_z)
        self._set_phase(s, "approach", f"{r.volume:g} mL at {r.depth:g} m, up to {r.time_max:g} s")

    def _lift_limit(self, s: NavState) -> float:
        liftable = s.max_liftable_fill_ml
        if liftable is None or math.isnan(liftable):
            return math.inf
        return liftable * (1.0 - self._p("SAMPLE_LIFT_MARG") / 100.0)

    def _abort(self, s: NavState, outcome: str, text: str, severity: int = Severity.WARNING, after: str = "") -> None:
        r = self._run
        r.outcome, r.outcome_text, r.after = outcome, text, after
        self._set_phase(s, "abort", text, severity)

    def _sample_target(self, s: NavState) -> Vec3:
        r = self._run
        return (r.target[0], r.target[1], r.surface_z + r.h_cmd)

    def _step_sample(self, s: NavState, dt: float, it: MissionItem) -> NavCommand | None:
        r = self._run
        dip_v = self._p("SAMPLE_DIP_SPEED")
        floor = self._p("SAMPLE_MIN_RNG")
        rng_ok = s.range_down is not None and math.isfinite(s.range_down)
        if rng_ok:
            r.range_seen = s.time_s
            meas = s.pos_enu[2] - s.range_down
            if r.surface_z is None:
                r.surface_z = meas
            else:
                r.surface_z += (meas - r.surface_z) * min(1.0, dt / SURFACE_TAU_S)

        # snag: in the water or climbing out of it
        if r.phase in ("dip", "fill", "ascend"):
            if s.cable_tension > self._p("SAMPLE_TENS_MAX"):
                if r.snag_since is None:
                    r.snag_since = s.time_s
                if s.time_s - r.snag_since >= self._p("SAMPLE_SNAG_S"):
                    act = int(self._p("SAMPLE_SNAG_ACT"))
                    self._abort(s, "snag", f"cable tension {s.cable_tension:.1f} N > SAMPLE_TENS_MAX "
                                           f"{self._p('SAMPLE_TENS_MAX'):g} N (snag): dip aborted, climbing"
                                           + (", then RTL" if act == 1 else ""), Severity.CRITICAL,
                                after="rtl" if act == 1 else "")
            else:
                r.snag_since = None

        if r.phase == "approach":
            if _hdist(s.pos_enu, r.target) <= r.radius and abs(s.pos_enu[2] - r.transit_z) <= ALT_TOL_M:
                self._set_phase(s, "settle", f"over the sample point, waiting for the swing < "
                                             f"{self._p('SAMPLE_SWING_MAX'):g} deg")
            return self._pos_cmd("position", r.target)

        if r.phase == "settle":
            swing_max = math.radians(self._p("SAMPLE_SWING_MAX"))
            if s.swing_angle < swing_max and _hdist(s.pos_enu, r.target) <= r.radius:
                if r.settle_since is None:
                    r.settle_since = s.time_s
                if s.time_s - r.settle_since >= self._p("SAMPLE_SETTLE_S"):
                    return self._start_dip(s)
            else:
                r.settle_since = None
            to = self._p("SAMPLE_SETTLE_TO")
            if to > 0 and s.time_s - r.t_phase > to and r.phase == "settle":
                self._abort(s, "not_settled", f"swing {math.degrees(s.swing_angle):.1f} deg did not settle "
                                              f"below {self._p('SAMPLE_SWING_MAX'):g} deg in {to:g} s: sample skipped")
                return self._step_sample(s, 0.0, it)
            return self._pos_cmd("hold", r.target)

        if r.phase in ("dip", "fill"):
            inside = _hdist(s.pos_enu, r.target) <= r.radius
            if not rng_ok and s.time_s - r.range_seen > RANGE_LOST_S:
                self._abort(s, "no_range", f"no rangefinder reading for {RANGE_LOST_S:g} s: sample abandoned")
                return self._step_sample(s, 0.0, it)
            if r.phase == "dip":
                if s.load_immersion_depth >= r.depth - DEPTH_TOL_M:
                    self._start_fill(s, f"canister immersed {s.load_immersion_depth:.2f} m, filling")
                elif r.h_cmd <= floor + 1e-9 and rng_ok and s.range_down <= floor + FLOOR_TOL_M:
                    if s.load_submerged_fraction > 0.0:
                        self._start_fill(s, f"lowest safe height {floor:g} m reached with the canister "
                                            f"{100 * s.load_submerged_fraction:.0f}% submerged "
                                            f"({s.load_immersion_depth:.2f} m), filling")
                    else:
                        self._abort(s, "no_water", f"canister still dry at the lowest safe height {floor:g} m: "
                                                   f"sample abandoned")
                        return self._step_sample(s, 0.0, it)
                elif s.time_s - r.t_phase > self._p("SAMPLE_DIP_TO"):
                    self._abort(s, "no_water", f"immersion {s.load_immersion_depth:.2f} m of {r.depth:g} m not "
                                               f"reached in {self._p('SAMPLE_DIP_TO'):g} s: sample abandoned")
                    return self._step_sample(s, 0.0, it)
                elif inside and rng_ok:
                    r.h_cmd = max(floor, r.h_cmd - dip_v * dt)
            if r.phase == "fill":
                done = self._fill_done(s)
                if done is not None:
                    return self._step_sample(s, 0.0, it)
                if inside and rng_ok:
                    rate = max(-dip_v, min(dip_v, DEPTH_GAIN * (s.load_immersion_depth - r.depth)))
                    r.h_cmd = min(r.h_start, max(floor, r.h_cmd + rate * dt))
                if not inside and not r.drift_warned:
                    r.drift_warned = True
                    self._say(f"SAMPLE {r.seq}: drifted {_hdist(s.pos_enu, r.target):.1f} m from the sample "
                              f"point (hold radius {r.radius:g} m)", Severity.WARNING, sample_phase="fill")
            if r.phase in ("dip", "fill"):
                return self._pos_cmd("position", self._sample_target(s), speed_down=dip_v, speed_up=dip_v)

        if r.phase in ("ascend", "abort"):
            if not r.lift_checked:
                r.lift_checked = True
                liftable = s.max_liftable_fill_ml
                if liftable is not None and math.isfinite(liftable) and s.fill_ml > liftable:
                    self._say(f"SAMPLE {r.seq}: fill {s.fill_ml:.0f} mL exceeds the {liftable:.0f} mL liftable "
                              f"at {s.battery_voltage:.1f} V: climbing anyway", Severity.CRITICAL,
                              sample_phase=r.phase)
            if s.pos_enu[2] >= r.transit_z - ALT_TOL_M:
                return self._finish_sample(s)
            wet = s.load_submerged_fraction > 0.0 or (r.surface_z is not None
                                                      and s.pos_enu[2] < r.surface_z + 1.0)
            up = dip_v if wet else self._speeds()["speed_up"]
            return self._pos_cmd("position", r.target, speed_up=up)
        return self._pos_cmd("hold", r.target)  # pragma: no cover - every phase returns above

    def _start_dip(self, s: NavState) -> NavCommand:
        r = self._run
        limit = self._lift_limit(s)
        if limit < 10.0:
            self._abort(s, "lift_limit", f"the vehicle cannot lift a sample at {s.battery_voltage:.1f} V "
                                         f"({s.max_liftable_fill_ml:.0f} mL less {self._p('SAMPLE_LIFT_MARG'):g}%"
                                         f" reserve): sample skipped")
            return self._step_sample(s, 0.0, self.items[r.seq])
        if r.volume > limit:
            self._say(f"SAMPLE {r.seq}: target {r.volume:g} mL reduced to {limit:.0f} mL (the vehicle can lift "
                      f"{s.max_liftable_fill_ml:.0f} mL at {s.battery_voltage:.1f} V, "
                      f"{self._p('SAMPLE_LIFT_MARG'):g}% reserve)", Severity.WARNING, sample_phase="settle")
            r.volume = float(math.floor(limit))
        if r.surface_z is None:
            if s.time_s - r.t_phase > RANGE_LOST_S:
                self._abort(s, "no_range", "no rangefinder reading over the sample point: sample skipped")
                return self._step_sample(s, 0.0, self.items[r.seq])
            return self._pos_cmd("hold", r.target)
        r.h_start = r.h_cmd = max(float(s.pos_enu[2]) - r.surface_z, self._p("SAMPLE_MIN_RNG"))
        self._set_phase(s, "dip", f"descending at {self._p('SAMPLE_DIP_SPEED'):g} m/s to immerse "
                                  f"{r.depth:g} m (rangefinder {s.range_down:.1f} m)")
        return self._pos_cmd("position", self._sample_target(s), speed_down=self._p("SAMPLE_DIP_SPEED"))

    def _start_fill(self, s: NavState, text: str) -> None:
        self._set_phase(s, "fill", text)

    def _fill_done(self, s: NavState) -> str | None:
        r = self._run
        limit = self._lift_limit(s)
        t = s.time_s - r.t_phase
        if s.fill_ml >= r.volume:
            r.outcome, r.outcome_text = "filled", f"filled {s.fill_ml:.0f} mL of {r.volume:g} mL in {t:.0f} s"
        elif s.fill_ml >= limit:
            r.outcome = "lift_limit"
            r.outcome_text = (f"fill stopped at {s.fill_ml:.0f} mL of {r.volume:g} mL: the vehicle can lift "
                              f"{s.max_liftable_fill_ml:.0f} mL at {s.battery_voltage:.1f} V "
                              f"less {self._p('SAMPLE_LIFT_MARG'):g}% reserve")
        elif t >= r.time_max:
            r.outcome = "timeout"
            r.outcome_text = f"fill time limit {r.time_max:g} s reached with {s.fill_ml:.0f} mL of {r.volume:g} mL"
        else:
            return None
        self._set_phase(s, "ascend", r.outcome_text + ", climbing to transit altitude",
                        Severity.INFO if r.outcome == "filled" else Severity.WARNING)
        return r.outcome

    def _finish_sample(self, s: NavState) -> NavCommand | None:
        r = self._run
        res = SampleResult(r.seq, float(s.fill_ml), float(r.volume), r.outcome or "filled", r.outcome_text)
        self.samples.append(res)
        self._say(f"SAMPLE {r.seq}: done, {s.fill_ml:.0f} mL ({res.outcome})",
                  Severity.INFO if res.outcome in ("filled",) else Severity.NOTICE, sample_phase="done",
                  outcome=res.outcome, fill_ml=float(s.fill_ml))
        if r.after == "rtl":
            self._say(f"SAMPLE {r.seq}: RTL after the snag (SAMPLE_SNAG_ACT 1)", Severity.CRITICAL, failsafe="snag")
            self._handover = NavCommand("rtl", reason="snag: dip aborted", failsafe="snag")
            if self._advance(s):
                self.state = "paused"
            self._hold_pos = None
            return self._handover
        return None
