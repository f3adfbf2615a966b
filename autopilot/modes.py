"""The flight-mode table: every mode the vehicle knows, with ArduCopter's custom_mode number (what a GCS
sends in DO_SET_MODE / SET_MODE and reads in HEARTBEAT.custom_mode). The one place mode numbers live."""
from __future__ import annotations

from enum import Enum


class Mode(str, Enum):
    """Flight modes; the values are ArduCopter's custom_mode numbers (via :data:`MODE_NUMBERS`)."""

    STABILIZE = "STABILIZE"
    ALT_HOLD = "ALT_HOLD"
    AUTO = "AUTO"
    GUIDED = "GUIDED"
    LOITER = "LOITER"
    RTL = "RTL"
    LAND = "LAND"
    BRAKE = "BRAKE"


MODE_NUMBERS: dict[Mode, int] = {
    Mode.STABILIZE: 0,
    Mode.ALT_HOLD: 2,
    Mode.AUTO: 3,
    Mode.GUIDED: 4,
    Mode.LOITER: 5,
    Mode.RTL: 6,
    Mode.LAND: 9,
    Mode.BRAKE: 17,
}
MODES_BY_NUMBER: dict[int, Mode] = {v: k for k, v in MODE_NUMBERS.items()}


def mode_name(number: int) -> str:
    """``"GUIDED"`` for 4; ArduCopter's names for the modes this vehicle does not offer; else "mode N"."""
    m = MODES_BY_NUMBER.get(int(number))
    if m is not None:
        return m.value
    return _OTHER_COPTER_MODES.get(int(number), f"mode {int(number)}")


# ArduCopter modes without an implementation here (named in refusals)
_OTHER_COPTER_MODES = {1: "ACRO", 7: "CIRCLE", 11: "DRIFT", 13: "SPORT", 14: "FLIP", 15: "AUTOTUNE",
                       16: "POSHOLD", 18: "THROW", 19: "AVOID_ADSB", 20: "GUIDED_NOGPS", 21: "SMART_RTL",
                       22: "FLOWHOLD", 23: "FOLLOW", 24: "ZIGZAG", 25: "SYSTEMID", 26: "AUTOROTATE",
                       27: "AUTO_RTL", 28: "TURTLE"}
