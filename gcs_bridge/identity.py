"""Who the vehicle is on the wire: an ArduCopter 4.5.7 quad (system ``sysid``, component 1) and the
canister as a system of its own (``sysid + 100``, component USER11, as ArduPilot's SIM_SlungPayload),
with the version and capability bits a GCS reads from AUTOPILOT_VERSION."""
from __future__ import annotations

import hashlib
from importlib import metadata

from pymavlink.dialects.v20 import ardupilotmega as mav

LOAD_COMPID = mav.MAV_COMP_ID_USER11  # the canister's component (as ArduPilot's SIM_SlungPayload)
LOAD_SYSID_OFFSET = 100              # the canister's own system id: vehicle sysid + 100
FLIGHT_SW_VERSION = (4 << 24) | (5 << 16) | (7 << 8) | mav.FIRMWARE_VERSION_TYPE_OFFICIAL
def _package_version() -> str:
    try:
        return metadata.version("slung-sitl")
    except metadata.PackageNotFoundError:  # running from a source tree that is not installed
        return "0+unknown"


PACKAGE_VERSION = _package_version()
#: AUTOPILOT_VERSION.flight_custom_version: ArduPilot puts the first 8 characters of its git hash there
#: as ASCII (QGC shows them as "git hash"); ours is the first 8 hex digits of sha1("slung-sitl VERSION")
FIRMWARE_HASH = hashlib.sha1(f"slung-sitl {PACKAGE_VERSION}".encode()).hexdigest()[:8]
VERSION_TEXT = f"ArduCopter V4.5.7 ({FIRMWARE_HASH}) slung-sitl {PACKAGE_VERSION}"
CAPABILITIES = (mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | mav.MAV_PROTOCOL_CAPABILITY_FTP
                | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | mav.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY)


def load_sysid_for(sysid: int) -> int:
    """The canister's system id for a vehicle ``sysid`` (1..255, wrapping past 255)."""
    return (int(sysid) + LOAD_SYSID_OFFSET - 1) % 255 + 1
