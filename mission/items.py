"""Mission items as stored, transferred and executed.

A :class:`MissionItem` mirrors one row of a QGC WPL 110 file (and one MISSION_ITEM_INT): the MAVLink
command number, the MAVLink frame number, params 1-4 and x/y/z. Latitude/longitude are degrees
(float; ``gcs_bridge`` converts to/from degE7), altitude metres. ``seq`` 0 is home (ArduPilot).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from enum import IntEnum


class Cmd(IntEnum):
    """MAV_CMD numbers of the mission items the vehicle understands."""

    NAV_WAYPOINT = 16
    NAV_LOITER_UNLIM = 17
    NAV_LOITER_TIME = 19
    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    NAV_DELAY = 93
    CONDITION_DELAY = 112
    DO_JUMP = 177
    DO_CHANGE_SPEED = 178
    SAMPLE = 31010  # MAV_CMD_USER_1: the water-sampling dip (see docs/missions.md)


class Frame(IntEnum):
    """MAV_FRAME numbers used in missions."""

    GLOBAL = 0               # altitude above mean sea level
    LOCAL_NED = 1
    MISSION = 2              # no position
    GLOBAL_RELATIVE_ALT = 3  # altitude above home
    LOCAL_ENU = 4
    GLOBAL_INT = 5
    GLOBAL_RELATIVE_ALT_INT = 6
    GLOBAL_TERRAIN_ALT = 10
    GLOBAL_TERRAIN_ALT_INT = 11


@dataclass(frozen=True)
class MissionItem:
    seq: int
    command: int
    frame: int = Frame.GLOBAL_RELATIVE_ALT
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: float = 0.0   # latitude, degrees (or local x)
    y: float = 0.0   # longitude, degrees (or local y)
    z: float = 0.0   # altitude, metres (frame says relative to what)
    autocontinue: bool = True
    current: bool = False
    mission_type: int = 0  # 0 mission, 1 fence, 2 rally

    def with_seq(self, seq: int) -> "MissionItem":
        return replace(self, seq=seq)
