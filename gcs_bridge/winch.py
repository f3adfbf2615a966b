"""The winch on the wire (sans-IO): MAV_CMD_DO_WINCH addressed to the autopilot (ArduCopter's way: its
three actions) and to the winch component (MAV_COMP_ID_WINCH, as MAVSDK's winch plugin addresses it:
its own HEARTBEAT, its own COMMAND_ACK, more of WINCH_ACTIONS), and WINCH_STATUS (a builder of
:mod:`gcs_bridge.telemetry`, ArduCopter's EXTRA3 stream group). All only while the vehicle has a winch
(its telemetry's ``winch``: WINCH_TYPE != 0): without one nothing is sent and the component does not
exist (a command to it is not answered, as no component would); the autopilot refuses DO_WINCH, FAILED
with the reason, as ArduCopter does (``!winch.enabled()``).
"""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.interface import Telemetry, WinchStatus
from gcs_bridge import convert as C
from mission.status import Result

COMPID = mav.MAV_COMP_ID_WINCH       # 169
TEMPERATURE_UNKNOWN = 32767          # INT16_MAX: WINCH_STATUS's "unknown" temperature (ArduPilot's PWM winch)


def status_flags(w: WinchStatus) -> int:
    """MAV_WINCH_STATUS_FLAG bits: HEALTHY (not stalled against a snag), FULLY_RETRACTED (the line at the
    drum's shortest), MOVING (the brake is off), CLUTCH_ENGAGED (the motor drives the drum: not
    RELAXED)."""
    return ((mav.MAV_WINCH_STATUS_HEALTHY if w.healthy else 0)
            | (mav.MAV_WINCH_STATUS_FULLY_RETRACTED if w.fully_retracted else 0)
            | (mav.MAV_WINCH_STATUS_MOVING if w.moving else 0)
            | (mav.MAV_WINCH_STATUS_CLUTCH_ENGAGED if w.driven else 0))


def winch_status(enc, tel: Telemetry):
    """WINCH_STATUS (``AP_Winch_Backend::send_status``), None without a winch: µs since boot, the line
    out (m), its speed (m/s, signed: payout positive, as ArduPilot's rate), the tension (kg of force, as
    the message has it), voltage and current NaN (the drum's motor is not modelled), temperature
    INT16_MAX (unknown), the flags (:func:`status_flags`)."""
    w = tel.winch
    if w is None:
        return None
    return enc.winch_status_encode(C.s_to_us(tel.time_s), w.line_length, w.line_speed,
                                   C.newton_to_kgf(w.tension), float("nan"), float("nan"), TEMPERATURE_UNKNOWN,
                                   status_flags(w))


def heartbeat(enc):
    """The winch component's HEARTBEAT: MAV_TYPE_WINCH, autopilot INVALID (no GCS takes it for the
    vehicle: pymavlink's ``probably_vehicle_heartbeat``, MAVSDK, QGC ignore it as an autopilot)."""
    return enc.heartbeat_encode(mav.MAV_TYPE_WINCH, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE)


class WinchCommands:
    """DO_WINCH's handlers: :meth:`autopilot` (to the autopilot, compid 1) and :meth:`component` (every
    command to MAV_COMP_ID_WINCH: DO_WINCH, else UNSUPPORTED); ``None`` from :meth:`component`: no winch,
    no component, no answer."""

    def __init__(self, vehicle, telemetry):
        self.vehicle = vehicle
        self.telemetry = telemetry

    def autopilot(self, cmd) -> Result:
        p = cmd.p
        return self.vehicle.do_winch(p[0], p[1], p[2], p[3])

    def component(self, cmd) -> Result | None:
        tel = self.telemetry.get()
        if tel is None or tel.winch is None:
            return None
        if cmd.command != mav.MAV_CMD_DO_WINCH:
            return Result.unsupported("")
        p = cmd.p
        return self.vehicle.do_winch(p[0], p[1], p[2], p[3], component=True)
