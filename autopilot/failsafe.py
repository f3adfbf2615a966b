"""The vehicle's failsafes: what trips them and what each one does in each mode (one owner).

:class:`Failsafes` watches the battery (ArduPilot's ``AP_BattMonitor`` rules: a voltage below
``BATT_LOW_VOLT`` / ``BATT_CRT_VOLT`` for longer than ``BATT_LOW_TIMER`` s, or remaining capacity below
``BATT_LOW_MAH`` / ``BATT_CRT_MAH`` at once; the level only escalates), the geofence (its rules are
:mod:`autopilot.fence`'s: a trip for the fences newly breached, with FENCE_ACTION, LAND beyond 100 m)
and the GCS link (the bridge judges the link; the vehicle reports loss and regain). Each trip is a
:class:`Trip` carrying the action its parameter asks for, read through the one table :data:`ACTIONS`
(ArduCopter 4.5 numbering).

:func:`respond` is the one place that decides what a requested action becomes in the present situation:
ArduCopter's rules for the GCS and battery failsafes (``FS_OPTIONS``: continue a landing, the AUTO
mission, a pilot-controlled mode; a landing kept when the battery failsafe lands), and this vehicle's
own (report only on the ground, a LAND over water flown as RTL, ``SAMPLE_FS_GCS`` in a sampling
mission, the fence never interrupting a landing; a fence breach armed on the ground disarms, as
ArduCopter's). :func:`apply` does the answer on the vehicle: the first mode of the action's chain that
accepts (SMART_RTL, then RTL, then LAND ...), or the motors stopped. In AUTO the mission executor has
no failsafes of its own: it is paused by the mode change and asked only whether a SAMPLE item runs
(over water) and whether the mission samples.

Pure: simulation time is passed in, SI units (parameters read with ``ParamStore.si``).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from enum import Enum, IntFlag

from autopilot.fence import GIVE_UP_M, Fence
from autopilot.modes import Mode
from mission.status import Label, Severity
from physics.schema import to_si


class FailsafeName(Label):
    """The failsafes (``Failsafes.active``, ``Telemetry.failsafes``)."""

    BATTERY_LOW = "battery_low"
    BATTERY_CRITICAL = "battery_critical"
    FENCE = "fence"
    GCS = "gcs"


class Action(str, Enum):
    NONE = "none"            # report only
    CONTINUE = "continue"    # carry on with the AUTO mission (elsewhere: RTL)
    RTL = "rtl"              # RTL, else LAND
    LAND = "land"
    BRAKE = "brake"          # BRAKE, else LAND
    SMART_RTL = "smart_rtl"  # SMART_RTL, else RTL, else LAND
    SMART_RTL_LAND = "smart_rtl_land"    # SMART_RTL, else LAND
    TERMINATE = "terminate"  # stop the motors
    AUTO_LAND_START = "auto_land_start"  # AUTO from the mission's DO_LAND_START (AUTO_RTL), else RTL, else LAND


_A = Action
# What each action parameter's values mean: ArduCopter 4.5's numbering (FailsafeAction for the battery,
# FS_GCS_ENABLE's table in events.cpp, AC_Fence's FENCE_ACTION). A value missing from a row (refused by
# the table's range) is NONE.
ACTIONS: dict[str, dict[int, Action]] = {
    "BATT_FS_LOW_ACT": {0: _A.NONE, 1: _A.LAND, 2: _A.RTL, 3: _A.SMART_RTL, 4: _A.SMART_RTL_LAND, 5: _A.TERMINATE,
                        6: _A.AUTO_LAND_START, 7: _A.BRAKE},
    "BATT_FS_CRT_ACT": {0: _A.NONE, 1: _A.LAND, 2: _A.RTL, 3: _A.SMART_RTL, 4: _A.SMART_RTL_LAND, 5: _A.TERMINATE,
                        6: _A.AUTO_LAND_START, 7: _A.BRAKE},
    "FENCE_ACTION": {0: _A.NONE, 1: _A.RTL, 2: _A.LAND, 3: _A.SMART_RTL, 4: _A.BRAKE, 5: _A.SMART_RTL_LAND},
    # 2 ("continue the mission in AUTO") is RTL since ArduCopter 4.0: FS_OPTIONS bit 1 continues instead
    "FS_GCS_ENABLE": {0: _A.NONE, 1: _A.RTL, 2: _A.RTL, 3: _A.SMART_RTL, 4: _A.SMART_RTL_LAND, 5: _A.LAND,
                      6: _A.AUTO_LAND_START, 7: _A.BRAKE},
    "SAMPLE_FS_GCS": {0: _A.CONTINUE, 1: _A.RTL},
}

# the modes each flying action tries in turn until one accepts (ArduCopter's set_mode_X_or_Y chains;
# SMART_RTL and AUTO_RTL are refused on this vehicle, so their fallback flies)
ACTION_MODES = {
    Action.RTL: (Mode.RTL, Mode.LAND),
    Action.LAND: (Mode.LAND,),
    Action.BRAKE: (Mode.BRAKE, Mode.LAND),
    Action.SMART_RTL: (Mode.SMART_RTL, Mode.RTL, Mode.LAND),
    Action.SMART_RTL_LAND: (Mode.SMART_RTL, Mode.LAND),
    Action.AUTO_LAND_START: (Mode.AUTO_RTL, Mode.RTL, Mode.LAND),
}
# what ArduCopter says when the first mode of a chain is refused (events.cpp)
FALLBACK_TEXT = {
    (Mode.SMART_RTL, Mode.RTL): "SmartRTL Unavailable, Trying RTL Mode",
    (Mode.SMART_RTL, Mode.LAND): "SmartRTL Unavailable, Using Land Mode",
    (Mode.AUTO_RTL, Mode.RTL): "Trying RTL Mode",
    (Mode.BRAKE, Mode.LAND): "Trying Land Mode",
}


class FsOption(IntFlag):
    """FS_OPTIONS bits (ArduCopter's Copter::FailsafeOption)."""

    RC_CONTINUE_IF_AUTO = 1
    GCS_CONTINUE_IF_AUTO = 2
    RC_CONTINUE_IF_GUIDED = 4
    CONTINUE_IF_LANDING = 8
    GCS_CONTINUE_IF_PILOT_CONTROL = 16
    RELEASE_GRIPPER = 32


def action(params, name: str) -> Action:
    """The action parameter ``name``'s present value as an :class:`Action`."""
    return ACTIONS[name].get(int(params[name]), Action.NONE)


def battery_lands(fs: "Failsafes", params) -> bool:
    """The battery failsafe in force asks for a landing (LAND or terminate: ArduCopter's
    FAILSAFE_LAND_PRIORITY and above, which a GCS failsafe during the landing does not interrupt)."""
    if fs.level == 0:
        return False
    return action(params, "BATT_FS_CRT_ACT" if fs.level == 2 else "BATT_FS_LOW_ACT") in (Action.LAND,
                                                                                         Action.TERMINATE)


@dataclass(frozen=True)
class Trip:
    """A failsafe that has just tripped: ``name`` (as in ``Telemetry.failsafes``), what happened
    (``what``, for the message) and the ``action`` its parameter asks for."""

    name: FailsafeName
    what: str
    action: Action
    notice: str = ""         # ArduCopter's own words, said first (a fence's "Polygon fence breached")


@dataclass(frozen=True)
class Situation:
    """What :func:`respond` needs to know about the vehicle when a failsafe trips."""

    mode: Mode
    flying: bool             # armed and not sitting idle on the ground
    mission_active: bool     # AUTO with the mission executor running
    sampling_mission: bool   # ... and the mission has a SAMPLE item (SAMPLE_FS_GCS applies)
    over_water: bool         # a SAMPLE item runs, or the vehicle is over a water body
    landing: bool = False    # descending to land (LAND, RTL's or a mission's landing: ArduCopter is_landing)
    autopilot_mode: bool = True   # the mode is flown by the autopilot, not a pilot (ArduCopter is_autopilot)
    battery_lands: bool = False   # the battery failsafe in force asks for a landing (or to terminate)


@dataclass(frozen=True)
class Response:
    """What the vehicle does: switch to the first of ``modes`` that accepts (none = stay), or stop the
    motors (``disarm``), and the message's tail."""

    modes: tuple
    outcome: str             # e.g. "RTL", "LAND", "reported only", "continuing the mission ..."
    critical: bool
    disarm: bool = False
    why: str = "failsafe: terminate"     # the disarm's reason
    notice: str = ""                     # said first: the trip's own words (a fence's), unless on the ground

    @property
    def mode(self) -> Mode | None:
        """The mode asked for first (None: the vehicle stays in its mode)."""
        return self.modes[0] if self.modes else None


def respond(trip: Trip, sit: Situation, params) -> Response:
    """The one decision of what failsafe ``trip`` does in situation ``sit``: ArduCopter's rules for the
    GCS and battery failsafes (events.cpp, with FS_OPTIONS), this vehicle's own where it differs
    (report only on the ground; a LAND over water flies RTL; SAMPLE_FS_GCS in a sampling mission; a
    landing is never interrupted by the fence). The trip's own words (``notice``) go with it in flight."""
    r = _decide(trip, sit, params)
    return replace(r, notice=trip.notice) if trip.notice and sit.flying else r


def _decide(trip: Trip, sit: Situation, params) -> Response:
    act = trip.action
    gcs = trip.name == FailsafeName.GCS
    if gcs and act != Action.NONE and sit.mission_active and sit.sampling_mission:
        act = action(params, "SAMPLE_FS_GCS")
        if act == Action.CONTINUE:
            return Response((), "continuing the mission (SAMPLE_FS_GCS 0)", False)
    if act == Action.NONE:
        return Response((), "reported only", False)
    if not sit.flying:
        if trip.name == FailsafeName.FENCE:   # (ArduCopter's fence_check: landed and armed, disarm)
            return Response((), "disarming on the ground", True, disarm=True, why="fence breach")
        return Response((), "no action on the ground", False)
    note = ""
    if trip.name != FailsafeName.FENCE:
        opts = FsOption(int(params["FS_OPTIONS"]) & 63)
        if sit.landing and gcs and sit.battery_lands:
            act, note = Action.LAND, " (continuing the landing: battery failsafe)"
        elif sit.landing and FsOption.CONTINUE_IF_LANDING in opts:
            act, note = Action.LAND, " (continuing the landing: FS_OPTIONS)"
        elif gcs and sit.mode == Mode.AUTO and FsOption.GCS_CONTINUE_IF_AUTO in opts:
            return Response((), "continuing the mission (FS_OPTIONS)", False)
        elif gcs and not sit.autopilot_mode and FsOption.GCS_CONTINUE_IF_PILOT_CONTROL in opts:
            return Response((), f"continuing in {sit.mode.value} (FS_OPTIONS: pilot-controlled mode)", False)
    if act == Action.CONTINUE:
        if sit.mission_active:
            return Response((), "continuing the mission", False)
        act = Action.RTL
    if act == Action.TERMINATE:
        return Response((), "TERMINATE: motors stopped", True, disarm=True)
    modes = ACTION_MODES[act]
    if sit.over_water and Mode.LAND in modes:     # (a landing over water is a ditching)
        if modes[0] == Mode.LAND:
            note += " (over water: RTL instead of LAND)"
        modes = tuple(dict.fromkeys(Mode.RTL if m == Mode.LAND else m for m in modes))
    first = modes[0]
    if sit.mode == first or (trip.name == FailsafeName.FENCE and (
            sit.mode == Mode.LAND or (sit.mode == Mode.RTL and first != Mode.LAND))):
        return Response((), f"{first.value} (already in {sit.mode.value}){note}", True)
    return Response(modes, first.value + note, True)


def apply(r: Response, v) -> None:
    """Do what :func:`respond` decided on the vehicle ``v`` (its mode context): stop the motors, or
    switch to the first mode of ``r.modes`` that accepts, saying ArduCopter's words for a refused one."""
    if r.disarm:
        v.disarm_now(r.why)
        return
    for i, mode in enumerate(r.modes):
        if v.change_mode(mode).ok:
            return
        text = FALLBACK_TEXT.get((mode, r.modes[i + 1])) if i + 1 < len(r.modes) else None
        if text:
            v.say(text, Severity.WARNING)


class Failsafes:
    """The failsafe monitor of one vehicle. ``active`` holds the names that have tripped (battery
    ones stay latched, as in ArduPilot; fence and GCS clear when the condition does). ``level`` is
    the battery's (0 none, 1 low, 2 critical; it only escalates), ``low_since`` / ``crt_since`` when
    the voltage went below BATT_LOW_VOLT / BATT_CRT_VOLT (None: above it)."""

    LEVELS = ("", FailsafeName.BATTERY_LOW, FailsafeName.BATTERY_CRITICAL)

    def __init__(self, params, fence: Fence | None = None):
        self.params = params
        self.geofence = fence if fence is not None else Fence(params)   # (autopilot.fence)
        self.active: set[str] = set()
        self.level = 0                                  # 0 none, 1 low, 2 critical (only escalates)
        self.low_since: float | None = None
        self.crt_since: float | None = None

    # -- battery -------------------------------------------------------------------------------
    def battery(self, t: float, voltage: float, consumed_mah: float) -> Trip | None:
        """Check the battery at time ``t`` (s); a :class:`Trip` when it reaches a higher level.
        (Every navigation tick: the reasons are only formatted for a trip.)"""
        p = self.params
        si = p.si
        low_v, crt_v = si("BATT_LOW_VOLT"), si("BATT_CRT_VOLT")
        if low_v > 0 and voltage < low_v:
            if self.low_since is None:
                self.low_since = t
        else:
            self.low_since = None
        if crt_v > 0 and voltage < crt_v:
            if self.crt_since is None:
                self.crt_since = t
        else:
            self.crt_since = None
        if self.level >= 2:
            return None                                   # (only escalates: nothing higher to trip)
        timer = si("BATT_LOW_TIMER")
        left = si("BATT_CAPACITY") - to_si(consumed_mah, "mAh")          # C
        crt_c, low_c = si("BATT_CRT_MAH"), si("BATT_LOW_MAH")
        # a voltage below its threshold for longer than BATT_LOW_TIMER (ArduPilot: 0 = off); a
        # capacity threshold > 0 that the charge left is below
        crt_volts = timer > 0 and self.crt_since is not None and t - self.crt_since > timer
        low_volts = timer > 0 and self.low_since is not None and t - self.low_since > timer
        level = (2 if crt_volts or (crt_c > 0 and left < crt_c) else
                 1 if low_volts or (low_c > 0 and left < low_c) else 0)
        if level <= self.level:
            return None
        left_mah = float(p["BATT_CAPACITY"]) - consumed_mah
        if crt_volts:
            what = f"battery {voltage:.2f} V below BATT_CRT_VOLT {float(p['BATT_CRT_VOLT']):g} V"
        elif level == 2:
            what = f"battery {left_mah:.0f} mAh left, below BATT_CRT_MAH {float(p['BATT_CRT_MAH']):g} mAh"
        elif low_volts:
            what = f"battery {voltage:.2f} V below BATT_LOW_VOLT {float(p['BATT_LOW_VOLT']):g} V"
        else:
            what = f"battery {left_mah:.0f} mAh left, below BATT_LOW_MAH {float(p['BATT_LOW_MAH']):g} mAh"
        self.level = level
        name = self.LEVELS[level]
        self.active.add(name)
        return Trip(name, what, action(p, "BATT_FS_CRT_ACT" if level == 2 else "BATT_FS_LOW_ACT"))

    # -- geofence ------------------------------------------------------------------------------
    def fence(self, armed: bool, pos, home, t: float = 0.0, landing: bool = False) -> Trip | None:
        """Check the geofence (:mod:`autopilot.fence`) at the estimated position ``pos`` (ENU m) around
        ``home`` at time ``t``; ``landing``: landing or landed. A :class:`Trip` for the fences newly
        breached while armed: FENCE_ACTION, or LAND more than 100 m outside (as ArduCopter)."""
        g = self.geofence
        b = g.check(t, pos, home, landing or not armed)
        if g.breached:
            self.active.add(FailsafeName.FENCE)
        else:
            self.active.discard(FailsafeName.FENCE)
        if b is None or not armed:
            return None
        act, what = action(self.params, "FENCE_ACTION"), b.what
        if act != Action.NONE and b.distance > GIVE_UP_M:
            act, what = Action.LAND, f"{what}; {b.distance:.0f} m out, more than {GIVE_UP_M:g} m"
        return Trip(FailsafeName.FENCE, what, act, notice=b.text)

    # -- GCS link ------------------------------------------------------------------------------
    def gcs_lost(self) -> Trip | None:
        """The bridge judged the GCS link lost: a trip (once until the link is back)."""
        if FailsafeName.GCS in self.active:
            return None
        self.active.add(FailsafeName.GCS)
        return Trip(FailsafeName.GCS, "GCS link lost", action(self.params, "FS_GCS_ENABLE"))

    def gcs_regained(self) -> bool:
        """The link is back: True if it had been lost."""
        if FailsafeName.GCS not in self.active:
            return False
        self.active.discard(FailsafeName.GCS)
        return True

    @property
    def battery_failsafe(self) -> bool:
        return self.level > 0
