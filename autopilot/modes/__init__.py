"""The flight-mode registry: one row per ArduCopter mode, each a class of its own module (or, for a
mode this vehicle refuses, a row made by :func:`autopilot.modes.base.unavailable`). The one place mode
numbers and names live: :class:`Mode` (the names, the vehicle's and the telemetry's identity of a mode)
is made from the rows.

Adding a mode = its module (a :class:`autopilot.modes.base.FlightMode` subclass) + one row of
:data:`REGISTRY` + its parameter rows (``autopilot/params.py``), and its test file
(``tests/autopilot/modes/``). docs/architecture.md: "How to add a mode".
"""
from __future__ import annotations

from autopilot.modes import (alt_hold, auto, auto_rtl, brake, circle, guided, land, loiter, poshold, rtl, smart_rtl,
                             stabilize)
from autopilot.modes.base import FlightMode, ModeContext, unavailable
from mission.status import Label

_RATES = "rate control is not offered: this vehicle's controllers fly attitudes (use STABILIZE)"

REGISTRY: tuple[type[FlightMode], ...] = (
    stabilize.Stabilize,
    unavailable(1, "ACRO", _RATES, allows_arming=True, requires_position=False),
    alt_hold.AltHold,
    auto.Auto,
    guided.Guided,
    loiter.Loiter,
    rtl.Rtl,
    circle.Circle,
    land.Land,
    unavailable(11, "DRIFT", "not offered on this vehicle (use LOITER or STABILIZE)", allows_arming=True),
    unavailable(13, "SPORT", _RATES, allows_arming=True, requires_position=False),
    unavailable(14, "FLIP", "a flip would wrap the canister's cable round the frame", requires_position=False),
    unavailable(15, "AUTOTUNE", "it tunes ArduCopter's ATC_* gains, which this vehicle's controllers do "
                                "not have (CTRL_TYPE selects PID, PD-ADRC or LQR)", requires_position=False),
    poshold.PosHold,
    brake.Brake,
    unavailable(18, "THROW", "a hand launch is not simulated", allows_arming=True),
    unavailable(19, "AVOID_ADSB", "no ADS-B traffic is simulated"),
    unavailable(20, "GUIDED_NOGPS", "not offered on this vehicle", allows_arming=True, requires_position=False),
    smart_rtl.SmartRtl,
    unavailable(22, "FLOWHOLD", "no optical-flow sensor", allows_arming=True, requires_position=False),
    unavailable(23, "FOLLOW", "no target to follow is simulated"),
    unavailable(24, "ZIGZAG", "not offered on this vehicle", allows_arming=True),
    unavailable(25, "SYSTEMID", "not offered on this vehicle", requires_position=False),
    unavailable(26, "AUTOROTATE", "traditional helicopters only", requires_position=False),
    auto_rtl.AutoRtl,
    unavailable(28, "TURTLE", "needs reversible motors", allows_arming=True, requires_position=False),
)
assert len({c.number for c in REGISTRY}) == len(REGISTRY), "mode numbers are unique"

Mode = Label("Mode", [(c.name, c.name) for c in REGISTRY], module=__name__)
Mode.__doc__ = "A flight mode by name (``Mode.GUIDED``); its class: :func:`mode_class`, its number: :func:`number_of`."

_BY_NAME: dict[str, type[FlightMode]] = {c.name: c for c in REGISTRY}
_BY_NUMBER: dict[int, type[FlightMode]] = {c.number: c for c in REGISTRY}


def mode_class(mode) -> type[FlightMode]:
    """The class of ``mode`` (a :class:`Mode` or its name)."""
    return _BY_NAME[str(mode)]


def number_of(mode) -> int:
    """ArduCopter's custom_mode number of ``mode`` (HEARTBEAT.custom_mode, DO_SET_MODE param2)."""
    return _BY_NAME[str(mode)].number


def mode_by_number(number: int):
    """The :class:`Mode` with ArduCopter's number ``number``, or None."""
    c = _BY_NUMBER.get(int(number))
    return None if c is None else Mode(c.name)


def mode_name(number: int) -> str:
    """``"GUIDED"`` for 4; "mode N" for a number ArduCopter does not have."""
    c = _BY_NUMBER.get(int(number))
    return c.name if c is not None else f"mode {int(number)}"


def make_modes() -> dict:
    """One instance of every mode (a vehicle's own: modes keep per-flight state on themselves)."""
    return {Mode(c.name): c() for c in REGISTRY}


__all__ = ["Mode", "REGISTRY", "FlightMode", "ModeContext", "mode_class", "number_of", "mode_by_number",
           "mode_name", "make_modes"]
