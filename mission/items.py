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
    CONDITION_YAW = 115
    DO_JUMP = 177
    DO_CHANGE_SPEED = 178
    DO_SET_RELAY = 181
    DO_REPEAT_RELAY = 182
    DO_SET_SERVO = 183
    DO_REPEAT_SERVO = 184
    DO_LAND_START = 189
    DO_SET_ROI_LOCATION = 195
    DO_SET_ROI_NONE = 197
    DO_SET_ROI = 201
    DO_FENCE_ENABLE = 207
    DO_GRIPPER = 211
    DO_WINCH = 42600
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


# --- helpers added by mission/ (the fields and values above are the shared contract) --------------

#: Commands that carry a position (x = lat, y = lon, z = alt) the vehicle flies to.
NAV_COMMANDS: frozenset[int] = frozenset({
    Cmd.NAV_WAYPOINT, Cmd.NAV_LOITER_UNLIM, Cmd.NAV_LOITER_TIME, Cmd.NAV_RETURN_TO_LAUNCH,
    Cmd.NAV_LAND, Cmd.NAV_TAKEOFF, Cmd.NAV_DELAY, Cmd.SAMPLE,
})
#: Frames a positional item may use (terrain and local frames are refused at upload).
POSITION_FRAMES: frozenset[int] = frozenset({
    Frame.GLOBAL, Frame.GLOBAL_INT, Frame.GLOBAL_RELATIVE_ALT, Frame.GLOBAL_RELATIVE_ALT_INT,
})
RELATIVE_FRAMES: frozenset[int] = frozenset({Frame.GLOBAL_RELATIVE_ALT, Frame.GLOBAL_RELATIVE_ALT_INT})
#: DO items with a location that is not flown to (0, 0 = none): a region of interest, a landing start.
POINT_COMMANDS: frozenset[int] = frozenset({Cmd.DO_SET_ROI_LOCATION, Cmd.DO_SET_ROI, Cmd.DO_LAND_START})

#: The outputs a DO item may address: SERVO_OUTPUT_RAW's 16 channels, the first four the motors (their
#: SERVOn_FUNCTION is a motor's: ArduCopter refuses DO_SET_SERVO on them), and the relays (0-based).
SERVO_CHANNELS = 16
MOTOR_CHANNELS = 4
#: our motor (1 front, 2 right, 3 rear, 4 left) on ArduPilot's QUAD-PLUS output channel k (1-based): k - 1
MOTOR_OF_CHANNEL = (2, 4, 1, 3)
RELAYS = 6


def motor_channel(channel: int) -> bool:
    """Servo channel ``channel`` (1-based) drives a motor."""
    return 1 <= int(channel) <= MOTOR_CHANNELS


#: Lowest point of the canister below the quad's centre of mass: 0.05 m attachment + 0.25 m cable
#: to the canister's centre + its 0.05 m radius.
LOAD_HANG_M = 0.35
#: Centre of the canister below the quad's centre of mass.
LOAD_CENTRE_M = 0.30
#: Clearance kept between the hanging canister and the ground/water in transit.
TRANSIT_MARGIN_M = 1.0
#: Lowest transit altitude (above home) of a SAMPLE item or a sampling plan.
MIN_TRANSIT_ALT_M = LOAD_HANG_M + TRANSIT_MARGIN_M

# Names of some common MAV_CMDs, so that a refusal can say what was refused.
_OTHER_CMD_NAMES = {
    18: "NAV_LOITER_TURNS", 30: "NAV_CONTINUE_AND_CHANGE_ALT", 31: "NAV_LOITER_TO_ALT",
    82: "NAV_SPLINE_WAYPOINT", 84: "NAV_VTOL_TAKEOFF", 85: "NAV_VTOL_LAND", 92: "NAV_GUIDED_ENABLE",
    94: "NAV_PAYLOAD_PLACE", 113: "CONDITION_CHANGE_ALT", 114: "CONDITION_DISTANCE",
    176: "DO_SET_MODE", 179: "DO_SET_HOME", 193: "DO_PAUSE_CONTINUE",
    203: "DO_DIGICAM_CONTROL", 205: "DO_MOUNT_CONTROL",
    206: "DO_SET_CAM_TRIGG_DIST", 207: "DO_FENCE_ENABLE", 212: "DO_AUTOTUNE_ENABLE",
    2000: "IMAGE_START_CAPTURE", 2500: "VIDEO_START_CAPTURE",
    5000: "NAV_FENCE_RETURN_POINT", 5001: "NAV_FENCE_POLYGON_VERTEX_INCLUSION",
    5002: "NAV_FENCE_POLYGON_VERTEX_EXCLUSION", 5003: "NAV_FENCE_CIRCLE_INCLUSION",
    5004: "NAV_FENCE_CIRCLE_EXCLUSION", 5005: "NAV_FENCE_HOME_CIRCLE_INCLUSION", 5100: "NAV_RALLY_POINT",
}


def command_name(command: int) -> str:
    """``"NAV_WAYPOINT"`` for 16, ``"DO_SET_SERVO"`` for 183, ``"MAV_CMD 12345"`` for unknown numbers."""
    try:
        return Cmd(int(command)).name
    except ValueError:
        return _OTHER_CMD_NAMES.get(int(command), f"MAV_CMD {int(command)}")


# -- the SAMPLE item's encoding -------------------------------------------------------------------
# MAV_CMD_USER_1 has no location in MAVLink's command definitions, and every ground station encodes a
# location-less item's params 5/6 its own way (QGC and MAVSDK scale them x 1e7 unless the frame is
# MAV_FRAME_MISSION; MAVProxy/pymavlink send int() of them for a command without a location). So a SAMPLE
# carries no position at all: it is a MISSION-frame item with x = y = z = 0 and dips at the location of
# the navigation item before it (its *anchor*, a NAV_WAYPOINT the plan puts at the sample point at the
# transit altitude), which every client encodes the same way and every map shows.

#: Commands that carry a position the vehicle flies to (x = lat, y = lon, z = alt; 0,0 = here).
LOCATION_COMMANDS: frozenset[int] = frozenset({
    Cmd.NAV_WAYPOINT, Cmd.NAV_LOITER_UNLIM, Cmd.NAV_LOITER_TIME, Cmd.NAV_LAND, Cmd.NAV_TAKEOFF,
})
#: Items that may anchor a SAMPLE: it dips at their position (lat/lon given, not 0,0) and altitude.
SAMPLE_ANCHORS: frozenset[int] = frozenset({Cmd.NAV_WAYPOINT, Cmd.NAV_LOITER_TIME, Cmd.NAV_LOITER_UNLIM})
#: The frames a SAMPLE item may be sent in (it has no position; MISSION is what the plan writes).
SAMPLE_FRAMES: frozenset[int] = frozenset({Frame.MISSION}) | POSITION_FRAMES
#: How the pre-0.2 encoding carried the sample point in the SAMPLE item's x/y: lat/lon x 1e7.
LEGACY_LATLON_SCALE = 1e7
CONVERT_HINT = "convert the file with `slung-sitl plan OLD -o NEW.plan` (or NEW.waypoints)"


def sample_anchor(items: "list[MissionItem]", index: int) -> "MissionItem | None":
    """The item a SAMPLE at ``items[index]`` dips at: the nearest navigation item before it (in list
    order) whose command is in :data:`SAMPLE_ANCHORS`, if that item has a position (lat/lon not 0,0).
    DO items and other SAMPLEs may stand between (several samples at one point); any other navigation
    item in between means there is none."""
    for k in range(index - 1, 0, -1):
        it = items[k]
        if int(it.command) == Cmd.SAMPLE:
            continue
        if int(it.command) in SAMPLE_ANCHORS:
            return it if (it.x != 0.0 or it.y != 0.0) else None
        if int(it.command) in NAV_COMMANDS:
            return None
    return None


def is_legacy_sample(it: MissionItem) -> bool:
    """A SAMPLE item in the pre-0.2 encoding: its own sample point in x/y."""
    return int(it.command) == Cmd.SAMPLE and (it.x != 0.0 or it.y != 0.0)


def legacy_sample_point(x: float, y: float) -> tuple[float, float]:
    """The pre-0.2 SAMPLE x/y (lat/lon x 1e7 in files and MISSION_ITEM_INT; plain degrees when small)
    as degrees."""
    if abs(x) > 1000.0 or abs(y) > 1000.0:
        return x / LEGACY_LATLON_SCALE, y / LEGACY_LATLON_SCALE
    return x, y


def upgrade_legacy_samples(items: "list[MissionItem]") -> "tuple[list[MissionItem], list[str]]":
    """Items in the pre-0.2 encoding (a SAMPLE with its point in x/y, degrees here) -> the present one:
    each such SAMPLE becomes a NAV_WAYPOINT at the point at its transit altitude (its z and frame)
    followed by a location-less SAMPLE with the same params 1-4; DO_JUMP targets are renumbered.
    Returns the items and one note per converted SAMPLE (none: the items are returned unchanged)."""
    if not any(is_legacy_sample(it) for it in items):
        return list(items), []
    new_seq: dict[int, int] = {}
    out: list[MissionItem] = []
    notes: list[str] = []
    for it in items:
        if is_legacy_sample(it):
            out.append(MissionItem(len(out), int(Cmd.NAV_WAYPOINT), int(it.frame), x=it.x, y=it.y, z=it.z,
                                   autocontinue=it.autocontinue, mission_type=it.mission_type))
            new_seq[it.seq] = len(out) - 1        # a jump to the old SAMPLE flies to its point first
            notes.append(f"item {it.seq} (SAMPLE): the old encoding (sample point in params 5/6) converted "
                         f"to a NAV_WAYPOINT at {it.x:.7f}, {it.y:.7f}, {it.z:g} m (item {len(out) - 1}) "
                         f"and a SAMPLE without a position (item {len(out)})")
            out.append(replace(it, seq=len(out), frame=int(Frame.MISSION), x=0.0, y=0.0, z=0.0))
        else:
            new_seq[it.seq] = len(out)
            out.append(it.with_seq(len(out)))
    out = [replace(it, param1=float(new_seq.get(int(it.param1), it.param1)))
           if int(it.command) == Cmd.DO_JUMP and float(it.param1).is_integer() else it for it in out]
    return out, notes
