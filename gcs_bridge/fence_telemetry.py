"""The geofence on the wire: SYS_STATUS's MAV_SYS_STATUS_GEOFENCE bits and FENCE_STATUS, from the
vehicle's :class:`autopilot.interface.FenceStatus` (builders of :mod:`gcs_bridge.telemetry`)."""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.interface import FenceStatus, Telemetry
from gcs_bridge import convert as C

GEOFENCE = mav.MAV_SYS_STATUS_GEOFENCE
# FENCE_STATUS breach_type of the breached fences (FENCE_TYPE bits: 8 floor, 1 ceiling, 2 circle, 4
# polygon), in ArduPilot's order: a boundary breach wins over the ceiling, the ceiling over the floor
FENCE_BREACH = ((8, mav.FENCE_BREACH_MINALT), (1, mav.FENCE_BREACH_MAXALT), (6, mav.FENCE_BREACH_BOUNDARY))


def geofence_bits(f: FenceStatus) -> tuple[int, int, int]:
    """(present, enabled, healthy) geofence bits as ArduPilot's AC_Fence::sys_status_*: present when a
    fence is configured, enabled when one is on and the action is not report-only, healthy unless
    breached (MAVProxy says "fence breach" when the health bit clears)."""
    return (GEOFENCE if f.present else 0, GEOFENCE if f.present and f.enabled and f.action else 0,
            0 if f.breached else GEOFENCE)


def fence_status(enc, tel: Telemetry):
    """FENCE_STATUS while a fence is on (GCS_MAVLINK::send_fence_status; None otherwise): breached or
    not, the breaches counted, the type, the boot time (ms) of the breach; mitigation UNKNOWN (no
    avoidance is flown)."""
    f = tel.fence
    if not f.enabled:
        return None
    kind = mav.FENCE_BREACH_NONE
    for bits, k in FENCE_BREACH:
        kind = k if f.breached & bits else kind
    return enc.fence_status_encode(int(bool(f.breached)), C.clamp_int(f.breach_count, 0, 65535), kind,
                                   C.s_to_ms_u32(f.breach_time_s), mav.FENCE_MITIGATE_UNKNOWN)
