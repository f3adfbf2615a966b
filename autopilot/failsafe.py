"""The vehicle's failsafes: what trips them and what each one does in each mode (one owner).

:class:`Failsafes` watches the battery (ArduPilot's ``AP_BattMonitor`` rules: a voltage below
``BATT_LOW_VOLT`` / ``BATT_CRT_VOLT`` for longer than ``BATT_LOW_TIMER`` s, or remaining capacity below
``BATT_LOW_MAH`` / ``BATT_CRT_MAH`` at once; the level only escalates), the geofence (``FENCE_*``: a
circle around home and a ceiling, re-armed once back inside 90 % of the radius) and the GCS link (the
bridge judges the link; the vehicle reports loss and regain). Each trip is a :class:`Trip` carrying
the action its parameter asks for, read through the one table :data:`ACTIONS` (ArduPilot numbering).

:func:`respond` is the one place that decides what a requested action becomes in the present mode
(report only on the ground, no downgrade of a landing, a LAND over water flown as RTL, "continue the
mission" only in AUTO). The vehicle applies the answer; in AUTO the mission executor has no failsafes
of its own: it is paused by the mode change and asked only whether a SAMPLE item runs (over water) and
whether the mission samples (``SAMPLE_FS_GCS``).

Pure: simulation time is passed in, SI units (parameters read with ``ParamStore.si``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from autopilot.modes import Mode
from mission.status import Label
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
    RTL = "rtl"
    LAND = "land"
    BRAKE = "brake"


_A = Action
# What each action parameter's values mean (ArduPilot's numbering; there is no SmartRTL here, so its
# "SmartRTL or X" values fly X). A value missing from a row (refused by the table's range) is NONE.
ACTIONS: dict[str, dict[int, Action]] = {
    "BATT_FS_LOW_ACT": {0: _A.NONE, 1: _A.LAND, 2: _A.RTL, 3: _A.RTL, 4: _A.LAND},
    "BATT_FS_CRT_ACT": {0: _A.NONE, 1: _A.LAND, 2: _A.RTL, 3: _A.RTL, 4: _A.LAND},
    "FENCE_ACTION": {0: _A.NONE, 1: _A.RTL, 2: _A.LAND, 3: _A.RTL, 4: _A.BRAKE, 5: _A.LAND},
    "FS_GCS_ENABLE": {0: _A.NONE, 1: _A.RTL, 2: _A.CONTINUE, 3: _A.RTL, 4: _A.LAND, 5: _A.LAND},
    "SAMPLE_FS_GCS": {0: _A.CONTINUE, 1: _A.RTL},
}

# the mode each flying action switches to
ACTION_MODES = {Action.RTL: Mode.RTL, Action.LAND: Mode.LAND, Action.BRAKE: Mode.BRAKE}

FENCE_CLEAR = 0.9            # the fence failsafe re-arms inside this fraction of FENCE_RADIUS


def action(params, name: str) -> Action:
    """The action parameter ``name``'s present value as an :class:`Action`."""
    return ACTIONS[name].get(int(params[name]), Action.NONE)


@dataclass(frozen=True)
class Trip:
    """A failsafe that has just tripped: ``name`` (as in ``Telemetry.failsafes``), what happened
    (``what``, for the message) and the ``action`` its parameter asks for."""

    name: FailsafeName
    what: str
    action: Action


@dataclass(frozen=True)
class Situation:
    """What :func:`respond` needs to know about the vehicle when a failsafe trips."""

    mode: Mode
    flying: bool             # armed and not sitting idle on the ground
    mission_active: bool     # AUTO with the mission executor running
    sampling_mission: bool   # ... and the mission has a SAMPLE item (SAMPLE_FS_GCS applies)
    over_water: bool         # a SAMPLE item runs, or the vehicle is over a water body


@dataclass(frozen=True)
class Response:
    """What the vehicle does: switch to ``mode`` (None = stay), and the message's tail."""

    mode: Mode | None
    outcome: str             # e.g. "RTL", "LAND", "reported only", "continuing the mission ..."
    critical: bool


def respond(trip: Trip, sit: Situation, params) -> Response:
    """The one decision of what failsafe ``trip`` does in situation ``sit``."""
    act = trip.action
    if trip.name == FailsafeName.GCS and act != Action.NONE and sit.mission_active and sit.sampling_mission:
        act = action(params, "SAMPLE_FS_GCS")
        if act == Action.CONTINUE:
            return Response(None, "continuing the mission (SAMPLE_FS_GCS 0)", False)
    if act == Action.NONE:
        return Response(None, "reported only", False)
    if not sit.flying:
        return Response(None, "no action on the ground", False)
    if act == Action.CONTINUE:
        if sit.mission_active:
            return Response(None, "continuing the mission", False)
        act = Action.RTL
    note = ""
    if act == Action.LAND and sit.over_water:
        act, note = Action.RTL, " (over water: RTL instead of LAND)"
    mode = ACTION_MODES[act]
    # never downgrade: a landing goes on; an RTL is not restarted
    if sit.mode == Mode.LAND or (sit.mode == Mode.RTL and act != Action.LAND) or sit.mode == mode:
        return Response(None, f"{act.name} (already in {sit.mode.value})", True)
    return Response(mode, act.name + note, True)


class Failsafes:
    """The failsafe monitor of one vehicle. ``active`` holds the names that have tripped (battery
    ones stay latched, as in ArduPilot; fence and GCS clear when the condition does). ``level`` is
    the battery's (0 none, 1 low, 2 critical; it only escalates), ``low_since`` / ``crt_since`` when
    the voltage went below BATT_LOW_VOLT / BATT_CRT_VOLT (None: above it)."""

    LEVELS = ("", FailsafeName.BATTERY_LOW, FailsafeName.BATTERY_CRITICAL)

    def __init__(self, params):
        self.params = params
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
    def fence(self, armed: bool, pos, home) -> Trip | None:
        """Check the geofence for the estimated position ``pos`` (ENU m) around ``home``."""
        p = self.params
        if not (armed and p.si("FENCE_ENABLE") >= 1):
            return None
        dh = math.hypot(pos[0] - home[0], pos[1] - home[1])
        radius, ceiling = p.si("FENCE_RADIUS"), p.si("FENCE_ALT_MAX")
        if dh > radius or pos[2] - home[2] > ceiling:
            if FailsafeName.FENCE in self.active:
                return None
            self.active.add(FailsafeName.FENCE)
            what = (f"geofence breached ({dh:.0f} m from home, FENCE_RADIUS {radius:g} m)" if dh > radius else
                    f"geofence breached ({pos[2] - home[2]:.0f} m above home, FENCE_ALT_MAX {ceiling:g} m)")
            return Trip(FailsafeName.FENCE, what, action(p, "FENCE_ACTION"))
        if FailsafeName.FENCE in self.active and dh < FENCE_CLEAR * radius:
            self.active.discard(FailsafeName.FENCE)
        return None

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
