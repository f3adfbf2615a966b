"""The sampling/mission section of the parameter table (see :mod:`autopilot.params`).

Units are SI except where the ``units`` column says otherwise (``SAMPLE_SWING_MAX`` is in degrees
because a person types it into a GCS; code reads it in radians through ``ParamStore.si``). A SAMPLE mission item's
params 1-4 override ``SAMPLE_VOLUME``, ``SAMPLE_DEPTH``, ``SAMPLE_TIME_MAX`` and ``SAMPLE_RADIUS``
when they are > 0 (0 = use the parameter). The geometry behind the defaults: the canister (a 5 cm
radius sphere) hangs with its centre 0.30 m below the quad's centre (0.05 m attachment + 0.25 m cable),
so an immersion depth ``d`` of the canister's centre needs the quad about ``0.30 - d`` m above the water.
"""
from __future__ import annotations

from dataclasses import dataclass

from physics.schema import Field


@dataclass(frozen=True)
class ParamDef(Field):
    """One row of the parameter table (``autopilot.params`` assembles it): a :class:`Field` whose name
    fits MAVLink's 16-character param_id. Defined here, the lowest layer with parameters.

    ``reboot``: the value is read when the vehicle starts (ArduPilot's ``@RebootRequired: True``): a
    change is stored and takes effect at the next start; every other parameter acts at once."""

    reboot: bool = False

    def __post_init__(self) -> None:
        if not (1 <= len(self.name) <= 16):
            raise ValueError(f"parameter name {self.name!r} must have 1..16 characters")
        super().__post_init__()


P = ParamDef  # compact table rows

MISSION_PARAMS: list[ParamDef] = [
    P("SAMPLE_VOLUME", "float", 250, 10, 600, "mL", "Default sample volume to fill (SAMPLE item param1 = 0)"),
    P("SAMPLE_DEPTH", "float", 0.05, 0.0, 0.25, "m",
      "Default immersion depth of the canister's centre below the water surface (param2 = 0)"),
    P("SAMPLE_TIME_MAX", "float", 120, 5, 1800, "s", "Default maximum fill time before climbing out (param3 = 0)"),
    P("SAMPLE_RADIUS", "float", 1.0, 0.2, 20, "m",
      "Default hold radius around the sample point (param4 = 0); no descent while outside it"),
    P("SAMPLE_SWING_MAX", "float", 5.0, 0.5, 45, "deg", "Cable swing angle from vertical below which the approach counts as settled"),
    P("SAMPLE_SETTLE_S", "float", 3.0, 0, 60, "s", "The swing must stay below SAMPLE_SWING_MAX this long before the dip"),
    P("SAMPLE_SETTLE_TO", "float", 60, 0, 600, "s", "Give up the sample if the swing has not settled after this long (0 = wait forever)"),
    P("SAMPLE_DIP_SPEED", "float", 0.3, 0.05, 1.5, "m/s", "Descent speed of the dip and climb speed while the canister is wet"),
    P("SAMPLE_MIN_RNG", "float", 0.25, 0.2, 2.0, "m",
      "Lowest height of the quad above the water (downward rangefinder) the dip may reach"),
    P("SAMPLE_DIP_TO", "float", 60, 5, 600, "s", "Dip phase time-out (no immersion reached) before the sample is abandoned"),
    P("SAMPLE_TENS_MAX", "float", 9.0, 1.0, 50, "N",
      "Cable tension above which the canister counts as snagged (full canister weighs about 6.1 N)"),
    P("SAMPLE_SNAG_S", "float", 0.5, 0.0, 10, "s", "Tension must stay above SAMPLE_TENS_MAX this long to count as a snag"),
    P("SAMPLE_SNAG_ACT", "int", 1, 0, 1, "", "After a snag abort and climb: 0 continue the mission, 1 RTL"),
    P("SAMPLE_LIFT_MARG", "float", 10, 0, 50, "%",
      "Reserve kept below the liftable fill (max_liftable_fill_ml at the present voltage); filling stops there"),
    P("SAMPLE_FS_GCS", "int", 0, 0, 1, "", "GCS link loss during an AUTO mission with a SAMPLE item (FS_GCS_ENABLE not 0): 0 continue the mission, 1 RTL"),
    P("MIS_RESTART", "int", 0, 0, 1, "", "Mission start: 0 resume at the current item, 1 restart from the first item"),
]
