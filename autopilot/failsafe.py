"""The vehicle's failsafes: what trips them and what each one does in each mode (one owner).

:class:`Failsafes` watches the battery (ArduPilot's ``AP_BattMonitor`` rules: a voltage below
``BATT_LOW_VOLT`` / ``BATT_CRT_VOLT`` for longer than ``BATT_LOW_TIMER`` s, or remaining capacity below
``BATT_LOW_MAH`` / ``BATT_CRT_MAH`` at once; the level only escalates), the geofence (its rules are
:mod:`autopilot.fence`'s: a trip for the fences newly breached, with FENCE_ACTION, LAND beyond 100 m),
the GCS link (the bridge judges the link; the vehicle reports loss and regain), the radio
(:class:`autopilot.rc.Radio` judges the throttle and the RC input, ``FS_THR_ENABLE``) and the EKF
(ArduCopter's ekf_check: the navigation filter's test ratios against FS_EKF_THRESH, or no position). Each trip is a
:class:`Trip` carrying the action its parameter asks for, read through the one table :data:`ACTIONS`
(ArduCopter 4.5 numbering).

:func:`respond` is the one place that decides what a requested action becomes in the present situation:
ArduCopter's rules for the GCS, battery and radio failsafes (``FS_OPTIONS``: continue a landing, the AUTO
mission, a pilot-controlled mode, GUIDED on RC loss; a landing kept when the battery failsafe lands; the
radio failsafe disarms on the ground, with ArduCopter's texts), and this vehicle's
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
    EKF = "ekf"
    RADIO = "radio"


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
    ALT_HOLD = "alt_hold"    # ALT_HOLD, else LAND (the EKF failsafe's FS_EKF_ACTION 2)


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
    # ArduCopter's FS_EKF_ACTION (ekf_check.cpp): 3 is LAND even in modes that need no position
    "FS_EKF_ACTION": {1: _A.LAND, 2: _A.ALT_HOLD, 3: _A.LAND},
    # FS_THR_ENABLE (radio.cpp / events.cpp failsafe_radio_on_event): 2, the old "continue in AUTO", is RTL
    "FS_THR_ENABLE": {0: _A.NONE, 1: _A.RTL, 2: _A.RTL, 3: _A.SMART_RTL, 4: _A.SMART_RTL_LAND, 5: _A.LAND,
                      6: _A.AUTO_LAND_START, 7: _A.BRAKE},
}

# the modes each flying action tries in turn until one accepts (ArduCopter's set_mode_X_or_Y chains:
# SMART_RTL without a path and AUTO_RTL without a landing sequence are refused, so their fallback flies)
ACTION_MODES = {
    Action.RTL: (Mode.RTL, Mode.LAND),
    Action.LAND: (Mode.LAND,),
    Action.BRAKE: (Mode.BRAKE, Mode.LAND),
    Action.SMART_RTL: (Mode.SMART_RTL, Mode.RTL, Mode.LAND),
    Action.SMART_RTL_LAND: (Mode.SMART_RTL, Mode.LAND),
    Action.AUTO_LAND_START: (Mode.AUTO_RTL, Mode.RTL, Mode.LAND),
    Action.ALT_HOLD: (Mode.ALT_HOLD, Mode.LAND),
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


EKF_CHECK_S = 0.1            # s, ArduCopter's ekf_check runs at 10 Hz
EKF_CHECK_ITERATIONS = 10    # EKF_CHECK_ITERATIONS_MAX: 1 s of bad checks trips the EKF failsafe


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
    requires_position: bool = True   # the mode needs a position estimate (ArduCopter requires_GPS)
    armed: bool = True
    manual_throttle: bool = False  # the mode's throttle is the pilot's (STABILIZE: ArduCopter has_manual_throttle)
    throttle_zero: bool = False    # the pilot's throttle stick is at its bottom


@dataclass(frozen=True)
class Response:
    """What the vehicle does: switch to the first of ``modes`` that accepts (none = stay), or stop the
    motors (``disarm``), and the message's tail."""

    modes: tuple
    outcome: str             # e.g. "RTL", "LAND", "reported only", "continuing the mission ..."
    critical: bool
    disarm: bool = False
    text: str | None = None  # what is said instead of "Failsafe: <what>: <outcome>" (ArduCopter's own words)
    after: str | None = None  # said once the mode has changed ("{mode}": its name)
    announce: str = ""       # ArduCopter's words for it (the radio failsafe: "Radio Failsafe - Disarming")
    disarm_why: str = "failsafe: terminate"   # the disarm's reason
    notice: str = ""                     # said first: the trip's own words (a fence's), unless on the ground

    @property
    def mode(self) -> Mode | None:
        """The mode asked for first (None: the vehicle stays in its mode)."""
        return self.modes[0] if self.modes else None


def respond(trip: Trip, sit: Situation, params) -> Response:
    """The one decision of what failsafe ``trip`` does in situation ``sit``: ArduCopter's rules for the
    GCS, battery and radio failsafes (events.cpp, with FS_OPTIONS), this vehicle's own where it differs
    (report only on the ground; a LAND over water flies RTL; SAMPLE_FS_GCS in a sampling mission; a
    landing is never interrupted by the fence). The trip's own words (``notice``) go with it in flight."""
    r = _decide(trip, sit, params)
    return replace(r, notice=trip.notice) if trip.notice and sit.flying else r


def _decide(trip: Trip, sit: Situation, params) -> Response:
    if trip.name == FailsafeName.EKF:
        return _respond_ekf(trip, sit, params)
    if trip.name == FailsafeName.RADIO:
        return _radio(trip, sit, params)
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
            return Response((), "disarming on the ground", True, disarm=True, disarm_why="fence breach")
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
    return _fly(trip, act, sit, note)


def _fly(trip: Trip, act: Action, sit: Situation, note: str, announce: str = "") -> Response:
    """The action ``act`` in flight: the mode chain (a LAND over water flies RTL), or nothing if the
    vehicle is already in the mode asked for."""
    if act == Action.TERMINATE:
        return Response((), "TERMINATE: motors stopped", True, disarm=True, announce=announce)
    modes = ACTION_MODES[act]
    if sit.over_water and Mode.LAND in modes:     # (a landing over water is a ditching: LAND only if RTL refuses)
        if modes[0] == Mode.LAND:
            note += " (over water: RTL instead of LAND)"
        modes = tuple(dict.fromkeys([*(Mode.RTL if m == Mode.LAND else m for m in modes), Mode.LAND]))
    first = modes[0]
    if sit.mode == first or (trip.name == FailsafeName.FENCE and (
            sit.mode == Mode.LAND or (sit.mode == Mode.RTL and first != Mode.LAND))):
        return Response((), f"{first.value} (already in {sit.mode.value}){note}", True, announce=announce)
    return Response(modes, first.value + note, True, announce=announce)


def _radio(trip: Trip, sit: Situation, params) -> Response:
    """The radio failsafe, as ArduCopter's ``failsafe_radio_on_event``: on the ground (or in STABILIZE
    with the throttle at zero) it disarms; a landing goes on when the battery failsafe asks for it or
    FS_OPTIONS bit 3 is set; FS_OPTIONS bit 0 continues AUTO, bit 2 GUIDED; else FS_THR_ENABLE's action."""
    opts = FsOption(int(params["FS_OPTIONS"]) & 63)
    act = trip.action
    if act == Action.NONE:
        return Response((), "reported only", False, announce="Radio Failsafe")
    if not sit.flying or (sit.manual_throttle and sit.throttle_zero):
        return Response((), "disarming" if sit.armed else "disarmed", False, disarm=sit.armed,
                        announce="Radio Failsafe - Disarming", disarm_why="radio failsafe")
    if sit.landing and sit.battery_lands:
        return _fly(trip, Action.LAND, sit, "", "Radio + Battery Failsafe - Continuing Landing")
    if sit.landing and FsOption.CONTINUE_IF_LANDING in opts:
        return _fly(trip, Action.LAND, sit, "", "Radio Failsafe - Continuing Landing")
    if sit.mode == Mode.AUTO and FsOption.RC_CONTINUE_IF_AUTO in opts:
        return Response((), "continuing the mission (FS_OPTIONS)", False, announce="Radio Failsafe - Continuing Auto")
    if sit.mode == Mode.GUIDED and FsOption.RC_CONTINUE_IF_GUIDED in opts:
        return Response((), "continuing in GUIDED (FS_OPTIONS)", False,
                        announce="Radio Failsafe - Continuing Guided Mode")
    return _fly(trip, act, sit, "", "Radio Failsafe")


def _respond_ekf(trip: Trip, sit: Situation, params) -> Response:
    """ArduCopter's failsafe_ekf_event: "EKF variance" said in any case; on the ground nothing more; in
    LAND it lands on (without the position); a mode that needs no position is kept unless FS_EKF_ACTION is
    3; else LAND, or ALT_HOLD (else LAND); "EKF Failsafe: changed to <MODE> Mode" once changed. Over water
    (this vehicle's rule: a landing there is a ditching, and RTL needs the position the filter lost) ALT_HOLD
    instead of LAND: it holds its height until the GPS is back or the battery failsafe decides."""
    said = "EKF variance"
    if not sit.flying:
        return Response((), "no action on the ground", False, text=said)
    if sit.mode == Mode.LAND:
        return Response((), "LAND (already in LAND, landing without the position)", True, text=said)
    if not sit.requires_position and int(params["FS_EKF_ACTION"]) != 3:
        return Response((), f"reported only ({sit.mode.value} needs no position)", True, text=said)
    wet = sit.over_water and trip.action != Action.ALT_HOLD
    modes = ACTION_MODES[Action.ALT_HOLD if trip.action == Action.ALT_HOLD or wet else Action.LAND]
    note = " (over water: ALT_HOLD instead of LAND)" if wet else ""
    return Response(modes, modes[0].value + note, True, text=said, after="EKF Failsafe: changed to {mode} Mode")


def apply(r: Response, v) -> None:
    """Do what :func:`respond` decided on the vehicle ``v`` (its mode context): stop the motors, or
    switch to the first mode of ``r.modes`` that accepts, saying ArduCopter's words for a refused one."""
    if r.disarm:
        v.disarm_now(r.disarm_why)
        return
    for i, mode in enumerate(r.modes):
        if v.change_mode(mode).ok:
            if r.after:
                v.say(r.after.format(mode=v.flight_mode.name), Severity.CRITICAL)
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
        self.ekf_count = 0                              # ArduCopter's ekf_check_state.fail_count
        self.ekf_bad = False                            # ... bad_variance (the EKF failsafe in force)
        self.ekf_cleared = False                        # set once when it clears ("EKF Failsafe Cleared")
        self._ekf_ever = False                          # ... has_ever_passed
        self._ekf_next: float | None = None             # s, the next 10 Hz check
        self.ekf_settled = False                        # passed once, nothing counting: a passing check changes nothing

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

    # -- the EKF (ArduCopter's ekf_check.cpp) ------------------------------------------------------
    def ekf(self, t: float, nav) -> Trip | None:
        """ArduCopter's EKF check at 10 Hz (``nav``: the navigation filter's
        :class:`autopilot.ekf.NavStatus` now, or a function returning it, called at the checks only): its test ratios over FS_EKF_THRESH (two of compass,
        velocity and position, or the velocity's over twice the threshold, or the position's with one
        other) or no position, for 10 checks in a row, trip it ("EKF variance"); as many good checks
        clear it (:attr:`ekf_cleared` says "EKF Failsafe Cleared" once). Counts only once the checks
        have passed once (``has_ever_passed``)."""
        if self._ekf_next is not None and t + 1e-9 < self._ekf_next:
            return None
        self._ekf_next = t + EKF_CHECK_S
        thresh = self.params.si("FS_EKF_THRESH")
        if thresh <= 0.0:
            self.ekf_count, self.ekf_bad = 0, False
            self._ekf_clear()
            return None
        if callable(nav):
            nav = nav()
        vel, pos, _hgt, mag, _terr = nav.variances
        over = 1 if mag >= thresh else 0
        over += 2 if vel >= 2.0 * thresh else (1 if vel >= thresh else 0)
        over_threshold = (pos >= thresh and over >= 1) or over >= 2
        passed = not over_threshold and ("horiz_pos_abs" in nav.flags or "horiz_pos_rel" in nav.flags)
        self._ekf_ever |= passed
        if not self._ekf_ever:
            return None
        if not passed:
            if not self.ekf_bad:
                self.ekf_count += 1
                if self.ekf_count >= EKF_CHECK_ITERATIONS:
                    self.ekf_count, self.ekf_bad = EKF_CHECK_ITERATIONS, True
                    self.active.add(FailsafeName.EKF)
                    return Trip(FailsafeName.EKF, "EKF variance", action(self.params, "FS_EKF_ACTION"))
        elif self.ekf_count > 0:
            self.ekf_count -= 1
            if self.ekf_bad and self.ekf_count == 0:
                self.ekf_bad = False
                self._ekf_clear()
        self.ekf_settled = passed and self.ekf_count == 0 and not self.ekf_bad
        return None

    def _ekf_clear(self) -> None:
        if FailsafeName.EKF in self.active:
            self.active.discard(FailsafeName.EKF)
            self.ekf_cleared = True

    @property
    def ekf_idle(self) -> bool:
        """The EKF check has nothing counting (nothing it could do before the next navigation tick)."""
        return self.ekf_count == 0 and not self.ekf_bad
    # -- radio ---------------------------------------------------------------------------------
    def radio_lost(self, why: str) -> Trip | None:
        """The radio failsafe tripped (:meth:`autopilot.rc.Radio.read` said why): a trip (once until it
        clears), with FS_THR_ENABLE's action."""
        if FailsafeName.RADIO in self.active:
            return None
        self.active.add(FailsafeName.RADIO)
        return Trip(FailsafeName.RADIO, why, action(self.params, "FS_THR_ENABLE"))

    def radio_regained(self) -> bool:
        """The radio failsafe cleared: True if it had tripped."""
        if FailsafeName.RADIO not in self.active:
            return False
        self.active.discard(FailsafeName.RADIO)
        return True

    @property
    def battery_failsafe(self) -> bool:
        return self.level > 0
