"""The mission executor: the sequencer of a mission's items, a pure state machine run by the vehicle in
AUTO.

Each navigation tick the vehicle hands :meth:`MissionExecutor.tick` a frozen :class:`NavState` (what it
knows: position, rangefinder, cable, fill, battery) and gets back one :class:`NavCommand` (what to fly;
the kinds are in :mod:`mission.nav`). Progress and messages accumulate as :class:`mission.status.Event` s,
collected with :meth:`MissionExecutor.drain_events` and forwarded to the GCS. No clock is read
(``NavState.time_s`` is the time), no I/O, no controller is touched: the vehicle turns NavCommands into
setpoints. The SAMPLE item's phases are :mod:`mission.sample`; take-off, LAND and RTL are flown by the
vehicle (one implementation each), and failsafes are the vehicle's (``autopilot.failsafe``): it pauses
the mission, asking only :attr:`MissionExecutor.sampling` and :attr:`MissionExecutor.has_samples`.

Frames: ENU metres of the vehicle's local frame (``frame``, a :class:`physics.geo.LocalFrame` whose
origin is the EKF origin); item lat/lon are converted through it. Relative-altitude items are above
``NavState.home_enu``; ``GLOBAL`` items are AMSL (``frame.alt0`` is the origin's AMSL altitude).

Items use ArduPilot numbering: ``items[0]`` is home and is never executed; the mission starts at 1.
Parameters are read in SI through ``params.si`` (a :class:`autopilot.params.ParamStore`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace as with_fields
from typing import Sequence

from mission.items import (LOCATION_COMMANDS, NAV_COMMANDS, RELATIVE_FRAMES, Cmd, MissionItem, command_name,
                           sample_anchor)
from mission.do_items import ACTION_ITEMS, do_action
from mission.nav import DoAction, NavCommand, NavKind, NavState, Vec3, hdist
from mission.sample import ALT_TOL_M, SAMPLE_PHASES, SampleContext, SampleResult, SampleRun
from mission.status import Event, EventKind, Label, Result, Severity

__all__ = ["MissionExecutor", "NavCommand", "NavState", "SampleResult", "SAMPLE_PHASES"]

MAX_CHAIN = 256          # instantaneous items processed in one tick at most

@dataclass
class _Run:
    """Run-time state of the current item (reset whenever an item (re)starts)."""

    seq: int
    t_start: float
    item: MissionItem                    # the item as it was when it started (a new upload keeps it)
    phase: str = ""                      # a NAV_LAND with a position: a LandPhase
    target: Vec3 | None = None
    t_reached: float | None = None
    sample: SampleRun | None = None      # a SAMPLE item's phases


def _dist(a: Sequence[float], b: Sequence[float]) -> float:
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)))


def _upcoming(items: Sequence[MissionItem], seq: int, n: int = 3) -> tuple:
    """The item at ``seq`` and the navigation items after it, ``n`` in all at most, without their
    ``current`` flag: what ArduCopter's ``AP_Mission_ChangeDetector`` compares when a mission changes."""
    out: list[MissionItem] = []
    for it in items[seq:]:
        if len(out) == n:
            break
        if not out or int(it.command) in NAV_COMMANDS:
            out.append(with_fields(it, current=False))
    return tuple(out)


class LandPhase(Label):
    """A NAV_LAND item with a position: fly there, then land."""

    APPROACH = "approach"
    DESCEND = "land"


class MissionState(Label):
    NONE = "none"                  # no mission (home only)
    NOT_STARTED = "not_started"
    ACTIVE = "active"
    PAUSED = "paused"              # left AUTO (or handed over to RTL); resumed by AUTO
    COMPLETE = "complete"


class MissionExecutor:
    """Runs ``items`` (seq 0 = home) with ``params`` (the ParamStore: ``params[name]`` as typed,
    ``params.si(name)`` in SI; read live) in the local ``frame``.

    Public state: ``state`` (a :class:`MissionState`),
    ``current_seq``, ``sample_phase`` ("" or one of :data:`SAMPLE_PHASES`), ``samples`` (results).
    """

    def __init__(self, items: Sequence[MissionItem], params, frame):
        self.items: list[MissionItem] = list(items)
        self.params = params
        self.frame = frame
        self.state = MissionState.NONE if len(self.items) <= 1 else MissionState.NOT_STARTED
        self.current_seq = 1 if len(self.items) > 1 else 0
        self.samples: list[SampleResult] = []
        self._events: list[Event] = []
        self._actions: list[DoAction] = []
        self._run: _Run | None = None
        self._jumps: dict[int, int] = {}
        self._next_seq: int | None = None
        self._speed_xy: float | None = None
        self._speed_up: float | None = None
        self._speed_dn: float | None = None
        self._hold_pos: Vec3 | None = None
        self._last_target: Vec3 | None = None
        self._t_last: float | None = None
        self._ground_warned = False
        self._handover: NavCommand | None = None  # RTL asked of the vehicle after a snag, a lost canister
        self._load_lost = False                   # the canister came off the cable (seen once)
        self._sample_ctx = SampleContext(self.params, self._say, self._pos_cmd,
                                         lambda: self._speeds()["speed_up"])

    # -- public control ----------------------------------------------------------------------------
    @property
    def sample_phase(self) -> str:
        r = self._run
        if r is None or self.state not in (MissionState.ACTIVE, MissionState.PAUSED):
            return ""
        return r.sample.phase if r.sample is not None else ""

    @property
    def sampling(self) -> bool:
        """A SAMPLE item is running (the vehicle is over, or on its way to, the water)."""
        return self.state == MissionState.ACTIVE and self._run is not None and self._run.sample is not None

    @property
    def has_samples(self) -> bool:
        """The mission has a SAMPLE item (a sampling mission: SAMPLE_FS_GCS applies)."""
        return any(int(it.command) == Cmd.SAMPLE for it in self.items[1:])

    def start_seq(self, first: int | None = None) -> int:
        """The item :meth:`start` would run first (``first`` > 0: that one)."""
        if first:
            return int(first)
        if self.state == MissionState.COMPLETE or int(self.params["MIS_RESTART"]) == 1:
            return 1
        return self.current_seq

    def starts_with_takeoff(self, first: int | None = None) -> bool:
        """ArduCopter's rule (AP_Mission::starts_with_takeoff_cmd) for entering AUTO on the ground: the
        first navigation item from where the mission starts is a NAV_TAKEOFF (DO items and NAV_DELAY
        before it skipped; at most 16 items looked at)."""
        k = self.start_seq(first)
        for _ in range(16):
            if not (1 <= k < len(self.items)):
                return False
            cmd = int(self.items[k].command)
            if cmd == Cmd.NAV_TAKEOFF:
                return True
            if cmd in NAV_COMMANDS and cmd != Cmd.NAV_DELAY:
                return False
            k += 1
        return False

    def drain_events(self) -> list[Event]:
        out, self._events = self._events, []
        return out

    def drain_actions(self) -> list[DoAction]:
        """The DO items' actions for the vehicle since the last call, in mission order."""
        out, self._actions = self._actions, []
        return out

    def landing_start(self, pos_enu: Vec3) -> int | None:
        """The DO_LAND_START nearest to ``pos_enu`` (ENU m, horizontally), as ArduPilot picks it
        (AP_Mission::get_landing_sequence_start): its own location, or without one the next navigation
        item's that has one; None if the mission has none."""
        best, best_d = None, math.inf
        for k, it in enumerate(self.items[1:], start=1):
            if int(it.command) != Cmd.DO_LAND_START:
                continue
            at = it if (it.x != 0.0 or it.y != 0.0) else next(
                (n for n in self.items[k + 1:] if int(n.command) in LOCATION_COMMANDS and (n.x != 0.0 or n.y != 0.0)),
                None)
            if at is None:
                continue
            e, n, _ = self.frame.to_enu(at.x, at.y, self.frame.alt0)
            d = math.hypot(e - pos_enu[0], n - pos_enu[1])
            if d < best_d:
                best, best_d = k, d
        return best

    def start(self, first: int | None = None) -> Result:
        """MISSION_START / entering AUTO. ``first`` > 0 starts there; otherwise a finished mission (or
        MIS_RESTART = 1) restarts at item 1 and an interrupted one resumes at its current item."""
        if len(self.items) <= 1:
            return Result.denied("no mission loaded")
        if first:
            if not (1 <= first < len(self.items)):
                return Result.denied(f"mission start item {first} is not in 1..{len(self.items) - 1}")
            self.current_seq = first
        elif self.state == MissionState.COMPLETE or int(self.params["MIS_RESTART"]) == 1:
            self.current_seq = 1
        if self.state == MissionState.COMPLETE or self.current_seq == 1:
            self._jumps.clear()
        self.state = MissionState.ACTIVE
        self._run = None
        self._hold_pos = None
        self._handover = None
        self._say(f"Mission: started at item {self.current_seq}", Severity.INFO)
        self._events.append(Event(EventKind.MISSION_CURRENT, seq=self.current_seq))
        return Result.accepted()

    def set_current(self, seq: int) -> Result:
        """MISSION_SET_CURRENT: (re)start item ``seq``; in AUTO the vehicle flies there at once. As
        ArduPilot (``AP_Mission::set_current_cmd``): 0 restarts the mission at item 1, and 0 or a
        finished mission resets the DO_JUMP counters."""
        if not (0 <= seq < len(self.items)) or len(self.items) <= 1:
            return Result.denied(f"item {seq} is not in 0..{len(self.items) - 1}")
        if seq == 0 or self.state == MissionState.COMPLETE:
            self._jumps.clear()
        seq = max(1, seq)
        self.current_seq = seq
        self._run = None
        self._handover = None
        if self.state == MissionState.COMPLETE:
            self.state = MissionState.NOT_STARTED
        self._events.append(Event(EventKind.MISSION_CURRENT, seq=seq))
        return Result.accepted()

    def replace(self, items: Sequence[MissionItem]) -> None:
        """A new mission (``items``, home included, more than home) replaces this one while it is
        running or paused, and the mission goes on from the current index, as ArduCopter 4.5 does
        (``ModeAuto::run``: ``AP_Mission_ChangeDetector`` then ``restart_current_nav_cmd``):

        * if the item being flown and the navigation items after it (up to three) are the same in
          the new mission, nothing changes;
        * otherwise an item on its way to a point (a waypoint, a loiter, a LAND's approach: ArduCopter's
          WP sub-mode) restarts as the new mission's item at the same index ("Auto mission changed,
          restarted command"); if the new mission has no such index, the leg in progress is finished
          ("Auto mission changed but failed to restart command") and the mission ends after it;
        * any other item in progress (take-off, SAMPLE, LAND's descent, RTL, delay) is finished as it
          started, then the new mission goes on at the next index.

        Paused (AUTO left), the mission resumes at the current index of the new one, or at item 1 if
        it has none (``AP_Mission::resume``). DO_JUMP counters are kept (ArduPilot keeps them by index)."""
        old, new = self.items, list(items)
        seq = self.current_seq
        self.items = new
        if self.state == MissionState.PAUSED and seq >= len(new):
            self.current_seq = 1
            return
        r = self._run
        if self.state != MissionState.ACTIVE:
            return
        if r is None:                       # between two items: the next one is read from the new mission
            if seq >= len(new):
                self.state = MissionState.COMPLETE
                self._hold_pos = None
                self._say("Mission: complete", Severity.INFO)
            return
        if _upcoming(old, r.seq) == _upcoming(new, r.seq):
            return
        cmd = int(r.item.command)
        to_a_point = cmd in (Cmd.NAV_WAYPOINT, Cmd.NAV_LOITER_TIME, Cmd.NAV_LOITER_UNLIM) or \
            (cmd == Cmd.NAV_LAND and r.phase == LandPhase.APPROACH)
        if not to_a_point:
            return
        if r.seq < len(new):
            self._run = None
            self._say("Auto mission changed, restarted command", Severity.CRITICAL)
            self._events.append(Event(EventKind.MISSION_CURRENT, seq=r.seq))
        else:
            self._say("Auto mission changed but failed to restart command", Severity.CRITICAL)

    def pause(self) -> Result:
        """DO_PAUSE_CONTINUE 0 (or leaving AUTO): hold where the vehicle is."""
        if self.state != MissionState.ACTIVE:
            return Result.denied(f"mission is {self.state}, not active")
        self.state = MissionState.PAUSED
        self._hold_pos = None
        self._say(f"Mission: paused at item {self.current_seq}", Severity.INFO)
        return Result.accepted()

    def resume(self) -> Result:
        """DO_PAUSE_CONTINUE 1 (or back in AUTO): restart the current item from its beginning (a
        SAMPLE item re-approaches at transit altitude; the canister keeps what it holds)."""
        if self.state != MissionState.PAUSED:
            return Result.denied(f"mission is {self.state}, not paused")
        self.state = MissionState.ACTIVE
        self._run = None
        self._handover = None
        self._say(f"Mission: resumed at item {self.current_seq}", Severity.INFO)
        return Result.accepted()

    # -- the tick ----------------------------------------------------------------------------------
    def tick(self, s: NavState) -> NavCommand:
        dt = 0.0 if self._t_last is None else max(0.0, s.time_s - self._t_last)
        self._t_last = s.time_s
        if self.state in (MissionState.NONE, MissionState.NOT_STARTED):
            return NavCommand(NavKind.IDLE)
        if self.state == MissionState.COMPLETE:
            return self.tick_complete(s)
        if self.state == MissionState.PAUSED:
            return self._handover or self._hold(s)
        # active
        if not s.load_attached and not self._load_lost and self.has_samples:
            lost = self._lose_load(s)
            if lost is not None:
                return lost
        for _ in range(MAX_CHAIN):
            if self._run is None:
                self._run = _Run(self.current_seq, s.time_s, self.items[self.current_seq])
                self._begin(s)
            cmd = self._step(s, dt)
            if cmd is not None:
                if cmd.pos_enu is not None and cmd.kind in (NavKind.POSITION, NavKind.TAKEOFF, NavKind.HOLD):
                    self._last_target = cmd.pos_enu
                return cmd
            if self.state != MissionState.ACTIVE:      # a SAMPLE abort handed over to RTL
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
            return NavCommand(NavKind.DISARM, reason="mission complete")
        if not s.armed or s.landed:
            return NavCommand(NavKind.IDLE)
        return self._hold(s)

    # -- helpers -----------------------------------------------------------------------------------
    def _say(self, text: str, severity: int = Severity.INFO, **data) -> None:
        self._events.append(Event(EventKind.STATUSTEXT, text=text[:250], severity=severity, seq=self.current_seq, data=data))

    def _hold(self, s: NavState) -> NavCommand:
        if self._hold_pos is None:
            self._hold_pos = tuple(s.pos_enu)
        if not s.armed or s.landed:
            return NavCommand(NavKind.IDLE)
        return NavCommand(NavKind.HOLD, pos_enu=self._hold_pos, **self._speeds())

    def _speeds(self) -> dict:
        p = self.params
        return dict(speed_xy=self._speed_xy or p.si("WPNAV_SPEED"),
                    speed_up=self._speed_up or p.si("WPNAV_SPEED_UP"),
                    speed_down=self._speed_dn or p.si("WPNAV_SPEED_DN"))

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
        return self.params.si("WPNAV_RADIUS")

    def _advance(self, s: NavState) -> bool:
        """The current item is finished: report it and move on. False when the mission is complete."""
        r = self._run
        it = r.item
        if int(it.command) in NAV_COMMANDS:
            self._events.append(Event(EventKind.ITEM_REACHED, seq=r.seq))
        nxt = self._next_seq if self._next_seq is not None else r.seq + 1
        self._next_seq = None
        self._run = None
        if nxt >= len(self.items):
            self.state = MissionState.COMPLETE
            self._hold_pos = None
            self._say("Mission: complete", Severity.INFO)
            return False
        self.current_seq = nxt
        self._events.append(Event(EventKind.MISSION_CURRENT, seq=nxt))
        return True

    # -- items -------------------------------------------------------------------------------------
    def _begin(self, s: NavState) -> None:
        r = self._run
        it = r.item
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
                r.phase = LandPhase.DESCEND
            else:
                r.target = (*self._item_xy(it, s), float(s.pos_enu[2]))
                r.phase = LandPhase.APPROACH
        elif cmd in (Cmd.NAV_DELAY, Cmd.CONDITION_DELAY):
            r.target = self._last_target if (self._last_target and cmd == Cmd.CONDITION_DELAY) else tuple(s.pos_enu)
        elif cmd == Cmd.SAMPLE:
            r.sample = self._begin_sample(s, it)

    def _step(self, s: NavState, dt: float) -> NavCommand | None:
        r = self._run
        it = r.item
        cmd = int(it.command)
        needs_air = cmd in (Cmd.NAV_WAYPOINT, Cmd.NAV_LOITER_TIME, Cmd.NAV_LOITER_UNLIM, Cmd.SAMPLE)
        if not s.armed:
            return NavCommand(NavKind.IDLE, reason="disarmed")
        if needs_air and s.landed:
            if not self._ground_warned:
                self._ground_warned = True
                self._say(f"Mission: on the ground and item {r.seq} ({command_name(cmd)}) is not a TAKEOFF",
                          Severity.WARNING)
            return NavCommand(NavKind.IDLE, reason="on the ground: a TAKEOFF item must come first")
        self._ground_warned = False

        if cmd == Cmd.NAV_TAKEOFF:
            if not s.landed and s.pos_enu[2] >= r.target[2] - ALT_TOL_M:
                return None
            return self._pos_cmd(NavKind.TAKEOFF, r.target)
        if cmd == Cmd.NAV_WAYPOINT or cmd == Cmd.NAV_LOITER_TIME or cmd == Cmd.NAV_LOITER_UNLIM:
            if r.t_reached is None and _dist(s.pos_enu, r.target) <= self._wp_radius(it):
                r.t_reached = s.time_s
            if r.t_reached is not None:
                if cmd == Cmd.NAV_LOITER_UNLIM:
                    return self._pos_cmd(NavKind.HOLD, r.target)
                wait = it.param1 if cmd == Cmd.NAV_WAYPOINT else it.param1
                if s.time_s - r.t_reached >= wait:
                    return None
                return self._pos_cmd(NavKind.HOLD, r.target)
            return self._pos_cmd(NavKind.POSITION, r.target)
        if cmd in (Cmd.NAV_DELAY, Cmd.CONDITION_DELAY):
            if s.time_s - r.t_start >= it.param1:
                return None
            if s.landed or not s.armed:
                return NavCommand(NavKind.IDLE, reason="delay")
            return self._pos_cmd(NavKind.HOLD, r.target)
        if cmd == Cmd.DO_CHANGE_SPEED:
            self._change_speed(it)
            return None
        if cmd == Cmd.DO_JUMP:
            self._jump(it)
            return None
        if cmd in ACTION_ITEMS:
            self._act(it)
            return None
        if cmd == Cmd.DO_LAND_START:
            return None        # a marker: where a landing sequence starts (DO_LAND_START, AUTO_RTL)
        if cmd == Cmd.NAV_LAND:
            return self._step_land(s, it)
        if cmd == Cmd.NAV_RETURN_TO_LAUNCH:
            # the vehicle flies its RTL (climb, return, loiter, land at home) in AUTO; done once landed
            return None if s.landed else NavCommand(NavKind.RETURN, reason="mission RETURN_TO_LAUNCH")
        if cmd == Cmd.SAMPLE:
            return self._step_sample(s, dt)
        # validate_items refuses everything else; an unvalidated list gets a loud skip
        self._say(f"Mission: item {r.seq} {command_name(cmd)} not supported: skipped", Severity.ERROR)
        return None

    def _step_land(self, s: NavState, it: MissionItem) -> NavCommand | None:
        r = self._run
        if s.landed:
            return None
        if r.phase == LandPhase.APPROACH:
            if hdist(s.pos_enu, r.target) <= self._wp_radius():
                r.phase = LandPhase.DESCEND
            else:
                return self._pos_cmd(NavKind.POSITION, r.target)
        return NavCommand(NavKind.LAND, pos_enu=(r.target[0], r.target[1], float(s.pos_enu[2])))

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

    def _act(self, it: MissionItem) -> None:
        """Queue the vehicle's action of a DO item (validated at upload: an item that is not is skipped
        loudly)."""
        action = do_action(it, self.frame)
        if isinstance(action, str):
            self._say(f"Mission: item {it.seq} {action}: skipped", Severity.ERROR)
        else:
            self._actions.append(action)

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

    def _lose_load(self, s: NavState) -> NavCommand | None:
        """The canister came off the cable in a sampling mission: a SAMPLE item running fails by itself
        (:meth:`mission.sample.SampleRun.step`: abort, climb, RTL); otherwise the last sample taken is
        lost with it and the vehicle returns (RTL)."""
        self._load_lost = True
        if self._run is not None and self._run.sample is not None:
            return None
        ahead = next((k for k in range(self.current_seq, len(self.items)) if int(self.items[k].command) == Cmd.SAMPLE),
                     None)
        if ahead is not None:          # the next SAMPLE fails before it starts
            it = self.items[ahead]
            why = "the canister is off the cable (lost) before the sample"
            self.samples.append(SampleResult(ahead, 0.0, it.param1 if it.param1 > 0 else self.params.si("SAMPLE_VOLUME"),
                                             "load_lost", why))
            self._say(f"SAMPLE {ahead}: failed: {why}", Severity.CRITICAL, outcome="load_lost")
        elif self.samples and self.samples[-1].outcome != "load_lost":
            last = self.samples[-1]
            self.samples[-1] = with_fields(last, outcome="load_lost",
                                           text=f"{last.text}; lost with the canister afterwards".lstrip("; "))
            self._say(f"SAMPLE {last.seq}: sample lost: the canister is off the cable", Severity.CRITICAL)
        self._say("Mission: the canister is off the cable: RTL", Severity.CRITICAL, failsafe="load_lost")
        return self._return(s, "canister lost", "load_lost", advance=False)

    # -- SAMPLE ------------------------------------------------------------------------------------
    def _begin_sample(self, s: NavState, it: MissionItem) -> SampleRun:
        """The item's params 1-4 (> 0) override SAMPLE_VOLUME, _DEPTH, _TIME_MAX and _RADIUS; the sample
        point and transit altitude are its anchor's (the waypoint before it, :func:`sample_anchor`;
        validated at upload: without one the dip is where the vehicle is, at its altitude)."""
        p = self.params
        at = sample_anchor(self.items, self._run.seq)
        xy = self._item_xy(at, s) if at is not None else (float(s.pos_enu[0]), float(s.pos_enu[1]))
        z = self._item_z(at, s) if at is not None else float(s.pos_enu[2])
        run = SampleRun(self._run.seq, self._sample_ctx,
                        volume=it.param1 if it.param1 > 0 else p.si("SAMPLE_VOLUME"),
                        depth=it.param2 if it.param2 > 0 else p.si("SAMPLE_DEPTH"),
                        time_max=it.param3 if it.param3 > 0 else p.si("SAMPLE_TIME_MAX"),
                        radius=it.param4 if it.param4 > 0 else p.si("SAMPLE_RADIUS"),
                        target=(*xy, z))
        run.begin(s)
        return run

    def _step_sample(self, s: NavState, dt: float) -> NavCommand | None:
        run = self._run.sample
        cmd = run.step(s, dt)
        if cmd is not None:
            return cmd
        self.samples.append(run.result)
        if run.then_rtl and run.outcome == "load_lost":
            self._say(f"SAMPLE {run.seq}: RTL, the canister is lost", Severity.CRITICAL, failsafe="load_lost")
            return self._return(s, "canister lost", "load_lost")
        if run.then_rtl:
            self._say(f"SAMPLE {run.seq}: RTL after the snag (SAMPLE_SNAG_ACT 1)", Severity.CRITICAL, failsafe="snag")
            return self._return(s, "snag: dip aborted", "snag")
        return None

    def _return(self, s: NavState, reason: str, failsafe: str, advance: bool = True) -> NavCommand:
        """Hand the vehicle over to RTL (``reason``), the mission paused past the item (``advance``) or
        at it."""
        self._handover = NavCommand(NavKind.RTL, reason=reason, failsafe=failsafe)
        if not advance or self._advance(s):
            self.state = MissionState.PAUSED
        self._hold_pos = None
        return self._handover
