"""RC input: ArduCopter's radio parameters and what the vehicle's receiver reads.

No transmitter is simulated yet: RC_CHANNELS_OVERRIDE, MANUAL_CONTROL, the flight-mode switch and the
throttle failsafe come with the RC issue. Until then the rows below are ArduCopter 4.5's, with the
values ArduPilot SITL starts with (``Tools/autotest/default_params/copter.parm``), so that a ground
station's radio and flight-mode pages find them set up, and the receiver reads what SITL's does
without a transmitter (:data:`SITL_IDLE_PULSES_US`).

* ``RCMAP_ROLL/PITCH/THROTTLE/YAW`` (``AP_RCMapper``): channels 1-4, read at start.
* ``RC1..RC16_MIN/TRIM/MAX/REVERSED/DZ/OPTION`` (``RC_Channel``): 1100/1500/1900 µs, not reversed, no
  dead zone and no function by default; SITL sets channels 1-8 to 1000/1500/2000 and RC7_OPTION 7
  (Save WP); ArduCopter's dead zones of the sticks (``Copter::default_dead_zones``): roll, pitch and yaw
  20 µs, throttle 30 µs.
* ``FLTMODE1..6`` (SITL: CIRCLE, LAND, RTL, AUTO, LOITER, STABILIZE) and ``FLTMODE_CH`` (channel 5).

Values in the table's units (µs); :func:`idle_pulses` gives the receiver's pulses in seconds.
"""
from __future__ import annotations

from mission.params import P, ParamDef
from physics.schema import to_si

RC_CHANNELS = 16            # ArduPilot's NUM_RC_CHANNELS (RC_CHANNELS reports 18 fields, 17-18 are 0)
STICKS = ("ROLL", "PITCH", "THROTTLE", "YAW")   # RCMAP_* in the order of their default channels 1-4

#: the pulses ArduPilot SITL's receiver reads with no transmitter (``SITL_State::init``: channels 1, 2, 4
#: at 1500 µs, 3, 6, 7 at 1000, 5 and 8 at 1800; 9-16 carry no pulses), µs
SITL_IDLE_PULSES_US = (1500, 1500, 1000, 1500, 1800, 1000, 1000, 1800) + (0,) * 8

_SITL_CALIBRATED = range(1, 9)                 # copter.parm: RC1..8 at 1000 / 1500 / 2000
_STICK_DEAD_ZONE = {1: 20, 2: 20, 3: 30, 4: 20}   # µs, Copter::default_dead_zones (default RCMAP)
_SITL_OPTIONS = {7: 7}                          # copter.parm: RC7_OPTION 7 (Save WP)
_SITL_FLTMODES = (7, 9, 6, 3, 5, 0)             # copter.parm: CIRCLE, LAND, RTL, AUTO, LOITER, STABILIZE
_LATER = "RC input arrives with the RC issue"


def _channel_rows(n: int) -> list[ParamDef]:
    sitl = n in _SITL_CALIBRATED
    lo, hi = (1000, 2000) if sitl else (1100, 1900)
    return [
        P(f"RC{n}_MIN", "int", lo, 800, 2200, "PWM", f"RC{n} minimum pulse width ({_LATER})"),
        P(f"RC{n}_TRIM", "int", 1500, 800, 2200, "PWM", f"RC{n} trim (neutral) pulse width"),
        P(f"RC{n}_MAX", "int", hi, 800, 2200, "PWM", f"RC{n} maximum pulse width"),
        P(f"RC{n}_REVERSED", "int", 0, 0, 1, "", f"RC{n} input reversed (0 normal, 1 reversed)"),
        P(f"RC{n}_DZ", "int", _STICK_DEAD_ZONE.get(n, 0), 0, 200, "PWM", f"RC{n} dead zone around trim (or above minimum)"),
        P(f"RC{n}_OPTION", "int", _SITL_OPTIONS.get(n, 0), 0, 32767, "",
          f"RC{n} auxiliary function (ArduCopter RCx_OPTION numbering; 0 nothing)"),
    ]


RC_PARAMS: list[ParamDef] = [
    *(P(f"RCMAP_{stick}", "int", i + 1, 1, RC_CHANNELS, "", f"RC channel of the {stick.lower()} stick ({_LATER})",
        reboot=True) for i, stick in enumerate(STICKS)),
    *(row for n in range(1, RC_CHANNELS + 1) for row in _channel_rows(n)),
    *(P(f"FLTMODE{i}", "int", mode, 0, 28, "",
        f"Flight mode of switch position {i} (ArduCopter mode number; SITL's; the switch is read once {_LATER})")
      for i, mode in enumerate(_SITL_FLTMODES, start=1)),
    P("FLTMODE_CH", "int", 5, 0, 16, "", f"RC channel of the flight-mode switch (0 none; {_LATER})"),
]


def idle_pulses() -> tuple[float, ...]:
    """The receiver's pulse widths (s, 0 = no pulses) on channels 1..16: SITL's without a transmitter."""
    return tuple(to_si(us, "us") for us in SITL_IDLE_PULSES_US)
