"""The contract between the vehicle and the mission executor: each navigation tick in AUTO the vehicle
hands the executor a frozen :class:`NavState` (what it knows) and gets back one :class:`NavCommand`
(what to fly). SI units, local ENU metres, radians, simulation seconds.

NavCommand kinds (the vehicle's side of the contract)::

    idle     nothing to fly: stay as you are (on the ground, or the mission is not running)
    takeoff  climb vertically over pos_enu[:2] to pos_enu[2] (ENU z) at speed_up; take off if landed
    position fly to pos_enu, speeds limited to speed_xy / speed_up / speed_down (m/s)
    hold     stay at pos_enu (same as position; the mission is waiting)
    land     descend over pos_enu[:2] and land (the vehicle's LAND)
    return   fly the vehicle's RTL (climb, return, loiter, land at home) and stay in AUTO: a
             NAV_RETURN_TO_LAUNCH item, complete once landed
    rtl      switch to RTL mode (SAMPLE_SNAG_ACT 1 after a snag: ``reason``, ``failsafe``)
             -- the executor is then "paused"; back in AUTO call resume() or start()
    disarm   landed at the end of the mission (or of a LAND item that is the last): disarm now

Failsafes are not the executor's: the vehicle's failsafe module decides them and pauses the mission.

DO items that act on the vehicle rather than the navigation (CONDITION_YAW, DO_SET_ROI*, DO_SET_SERVO,
DO_SET_RELAY, DO_REPEAT_*, DO_GRIPPER, DO_FENCE_ENABLE) are :class:`DoAction` s the executor queues and the vehicle
carries out (``MissionExecutor.drain_actions``), with the same implementation as the GCS's commands.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from mission.status import Label
from physics.geo import heading_to_yaw

Vec3 = tuple[float, float, float]


def hdist(a, b) -> float:
    """m, the horizontal distance of two ENU points."""
    return math.hypot(a[0] - b[0], a[1] - b[1])


class NavState(NamedTuple):
    """What the vehicle knows at one tick. SI units, local ENU metres, radians. (A named tuple: made
    at every navigation tick in AUTO, where a frozen dataclass's field-by-field set-up costs more
    than the executor's step; ``NavState._replace`` changes fields.)"""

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
    load_attached: bool = True               # the canister hangs on the cable (False: it reports itself off it)


class NavKind(Label):
    """What a :class:`NavCommand` asks (the module docstring says what each means)."""

    IDLE = "idle"
    TAKEOFF = "takeoff"
    POSITION = "position"
    HOLD = "hold"
    LAND = "land"
    RETURN = "return"
    RTL = "rtl"
    DISARM = "disarm"


class NavCommand(NamedTuple):
    """What the vehicle should fly now (see the module docstring for the kinds). A named tuple, as
    :class:`NavState`."""

    kind: NavKind
    pos_enu: Vec3 | None = None              # m, ENU target
    speed_xy: float | None = None            # m/s horizontal limit
    speed_up: float | None = None            # m/s climb limit
    speed_down: float | None = None          # m/s descent limit
    yaw: float | None = None                 # rad ENU, None = keep the present yaw
    reason: str = ""
    failsafe: str = ""                       # "" | "snag"


class YawRequest(NamedTuple):
    """CONDITION_YAW in the vehicle's terms: turn to the yaw psi ``yaw`` (rad, ENU) or, ``relative``, by
    ``yaw`` (rad, positive anticlockwise), at ``rate`` rad/s (0: the fastest), ``turn`` +1
    anticlockwise, -1 clockwise, 0 the shorter way (an absolute target only)."""

    yaw: float
    rate: float = 0.0
    turn: int = 0
    relative: bool = False

    @classmethod
    def from_condition_yaw(cls, angle_deg: float, rate_dps: float, direction: float,
                           relative: float) -> "YawRequest | str":
        """The request of MAV_CMD_CONDITION_YAW's params 1-4 (heading 0..360 deg clockwise from North,
        or with param4 = 1 an offset; deg/s; -1 anticlockwise, +1 clockwise; 0 absolute, 1 relative), as
        ArduCopter reads them (``handle_MAV_CMD_CONDITION_YAW``, ``AutoYaw::set_fixed_yaw``: a relative
        offset is clockwise for direction 0), or the reason they are refused. The one reading of these
        params, for the command and for the mission item."""
        vals = (angle_deg, rate_dps, direction, relative)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in vals):
            bad = ("angle", "rate", "direction", "relative")[next(i for i, v in enumerate(vals)
                                                                  if not math.isfinite(v))]
            return f"CONDITION_YAW: {bad} is not a number"
        if not (0.0 <= angle_deg <= 360.0):
            return f"CONDITION_YAW: angle {angle_deg:g} deg outside 0..360"
        if relative not in (0.0, 1.0):
            return f"CONDITION_YAW: param4 {relative:g} must be 0 (absolute) or 1 (relative)"
        d = int(direction)                       # (ArduCopter casts it to int8)
        sign = -1 if d > 0 else (1 if d < 0 else 0)   # clockwise = negative in ENU
        rate = math.radians(rate_dps) if rate_dps > 0 else 0.0
        if relative:
            return cls(-math.radians(angle_deg) * (d if d else 1), rate, sign, True)
        return cls(heading_to_yaw(math.radians(angle_deg)), rate, sign, False)


class DoAction(NamedTuple):
    """A DO item's effect on the vehicle (see the module doc), in the vehicle's terms: ``kind`` one of
    "yaw" (``value``: a :class:`YawRequest`), "roi" (``value``: the point's (east, north), m, or None to clear it),
    "servo" (channel, PWM us), "relay" (relay 0.., 0 off / 1 on / other: toggle), "repeat_servo"
    (channel, PWM us, count, cycle s), "repeat_relay" (relay, count, cycle s), "gripper" (0 release,
    1 grab), "fence" (DO_FENCE_ENABLE's param1, param2); ``seq`` the item's."""

    kind: str
    value: object
    seq: int = 0
