"""MAV_CMD_DO_WINCH read as ArduCopter reads it (``GCS_MAVLINK_Copter::handle_MAV_CMD_DO_WINCH``,
``ModeAuto::do_winch``): the one reading of its parameters, for the command (COMMAND_LONG / _INT) and
the mission item (upload check and execution), so that both refuse the same input with the same words.

* param1 instance: 0 or 1 (ArduPilot ignores it: it has one winch; MAVSDK's plugin numbers it 1).
* param2 action (WINCH_ACTIONS): 0 RELAXED (the motor stops driving the drum), 1
  RELATIVE_LENGTH_CONTROL (pay out param3 metres more, negative reels in: ``AP_Winch::release_length``),
  2 RATE_CONTROL (param4 m/s, positive pays out, negative reels in: ``AP_Winch::set_desired_rate``). A
  winch component (MAV_COMP_ID_WINCH, as MAVSDK's plugin addresses one) takes more of the enum:
  :data:`COMPONENT_ACTIONS`.
* param3 length, m: read by RELATIVE_LENGTH_CONTROL only (a finite number).
* param4 rate, m/s: RATE_CONTROL's signed rate (finite); RELATIVE_LENGTH_CONTROL's optional speed
  limit for the move ("optionally using specified rate"): 0 = WINCH_RATE_MAX, > 0 at most that, negative
  or NaN refused (the direction is the length's sign). The other actions ignore params 3 and 4 (MAVSDK
  sends them as NaN).

Pure: what the drum can do (its length, the rate limit) is the vehicle's (:mod:`autopilot.winch`).
"""
from __future__ import annotations

import math
from typing import NamedTuple

# WINCH_ACTIONS (MAVLink common.xml)
RELAXED, RELATIVE_LENGTH_CONTROL, RATE_CONTROL, LOCK, DELIVER, HOLD, RETRACT, LOAD_LINE, ABANDON_LINE, \
    LOAD_PAYLOAD = range(10)
ACTION_NAMES = ("RELAXED", "RELATIVE_LENGTH_CONTROL", "RATE_CONTROL", "LOCK", "DELIVER", "HOLD", "RETRACT",
                "LOAD_LINE", "ABANDON_LINE", "LOAD_PAYLOAD")
#: what ArduCopter's autopilot does (GCS_MAVLink_Copter.cpp, mode_auto.cpp); a mission item takes these
ARDUPILOT_ACTIONS = (RELAXED, RELATIVE_LENGTH_CONTROL, RATE_CONTROL)
#: what the winch component also does (the drum's equivalents: docs/vehicle.md, "The winch"): HOLD the
#: length, RETRACT fully, LOCK (retract fully and brake), LOAD_PAYLOAD (present the hook: the line at
#: its shortest); DELIVER, LOAD_LINE and ABANDON_LINE need a hook, a line spool or a cutter this
#: winch has not
COMPONENT_ACTIONS = ARDUPILOT_ACTIONS + (LOCK, HOLD, RETRACT, LOAD_PAYLOAD)
INSTANCES = (0.0, 1.0)


class WinchRequest(NamedTuple):
    """A DO_WINCH in the vehicle's terms: ``action`` (WINCH_ACTIONS), ``length`` m (RELATIVE_LENGTH_CONTROL:
    more line out, negative in; else 0), ``rate`` m/s (RATE_CONTROL: signed, payout positive;
    RELATIVE_LENGTH_CONTROL: the move's speed limit, 0 = WINCH_RATE_MAX; else 0)."""

    action: int
    length: float = 0.0
    rate: float = 0.0


def action_name(action: float) -> str:
    return ACTION_NAMES[int(action)] if action in range(len(ACTION_NAMES)) else f"{action:g}"


def parse(instance: float, action: float, length: float, rate: float,
          actions: tuple = ARDUPILOT_ACTIONS) -> WinchRequest | str:
    """The request of DO_WINCH's params 1-4, or why it is refused ("DO_WINCH: ..." naming the field,
    the value and why). ``actions``: what the addressee takes (the autopilot's or the component's)."""
    if not (instance in INSTANCES):
        return f"DO_WINCH: instance (param1) {instance:g} must be 0 or 1 (one winch)"
    if not (action == action and action in range(len(ACTION_NAMES)) and int(action) in actions):
        known = ", ".join(f"{a} {ACTION_NAMES[a]}" for a in actions)
        what = f"{action_name(action)} is not supported here" if action in range(len(ACTION_NAMES)) else \
            f"{action:g} is not a WINCH_ACTIONS value"
        return f"DO_WINCH: action (param2) {what} (supported: {known})"
    a = int(action)
    if a == RELATIVE_LENGTH_CONTROL:
        if not math.isfinite(length):
            return f"DO_WINCH: length (param3) {length:g} m is not a finite number"
        if not (math.isfinite(rate) and rate >= 0.0):
            return (f"DO_WINCH: rate (param4) {rate:g} m/s must be 0 (WINCH_RATE_MAX) or a positive speed "
                    f"limit for a length move (its direction is the length's sign)")
        return WinchRequest(a, float(length), float(rate))
    if a == RATE_CONTROL:
        if not math.isfinite(rate):
            return f"DO_WINCH: rate (param4) {rate:g} m/s is not a finite number"
        return WinchRequest(a, 0.0, float(rate))
    return WinchRequest(a)
