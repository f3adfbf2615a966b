"""What the mission protocol moves, one store per MAV_MISSION_TYPE (sans-IO).

:mod:`gcs_bridge.mission_server` is the transfer state machine (requests, retries, time-outs, who may
upload or download when); a *store* is what it reads and writes for one mission type:

* ``mission_type``, ``name`` (``"Mission"``: the texts say "Mission upload timeout"), ``capacity``;
* ``count()`` and ``item(seq)``: what a download serves (``None`` = no such item);
* ``check_item(item)``: the sanity of one uploaded item, ``(MAV_MISSION_ACCEPTED, "")`` or the
  MAV_MISSION_RESULT and the reason;
* ``replace(items)``: the whole uploaded list in place of the stored one, a :class:`mission.status.Result`
  (refused: nothing changes); ``clear()`` is ``replace([])``.

:class:`MissionStore` (MAV_MISSION_TYPE_MISSION) is the vehicle's mission as ArduPilot serves it: item
0 is always the vehicle's current home, in the global frame (``AP_Mission::read_cmd_from_storage(0)``),
whatever was uploaded there, so a download has at least one item even with no mission.
:class:`FenceStore` (MAV_MISSION_TYPE_FENCE) and :class:`RallyStore` (MAV_MISSION_TYPE_RALLY) are the
vehicle's fence and rally points (``check_fence``/``set_fence``/``get_fence``, ``..._rally``), item 0 an
item like any other; their grammar and checks are :mod:`mission.geofence`'s. A type without a store is
refused by the server.
"""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs_bridge import convert as C
from mission.bounds import MISSION_CAPACITY
from mission.geofence import FENCE_CAPACITY, RALLY_CAPACITY, fence_item_problem, rally_item_problem
from mission.items import Cmd, MissionItem, command_name
from mission.status import Result

# Result.code -> MAV_MISSION_RESULT. Besides the generic codes, a vehicle may use the lower-case
# name of any MAV_MISSION_RESULT (e.g. "invalid_param5_x") as Result.code.
_GENERIC = {
    "unsupported": mav.MAV_MISSION_UNSUPPORTED,
    "denied": mav.MAV_MISSION_DENIED,
    "failed": mav.MAV_MISSION_ERROR,
    "temporarily_rejected": mav.MAV_MISSION_DENIED,
}

# commands whose x/y/z are a position (checked here, item by item, before the vehicle sees the list)
_POSITION_COMMANDS = frozenset({16, 17, 18, 19, 21, 22, 31, 82, 192})


def mission_result_for(code: str) -> int:
    if code in _GENERIC:
        return _GENERIC[code]
    v = getattr(mav, "MAV_MISSION_" + str(code).upper(), None)
    if isinstance(v, int) and v != mav.MAV_MISSION_ACCEPTED:
        return v
    return mav.MAV_MISSION_ERROR


def item_from_msg(msg, is_int: bool) -> MissionItem:
    """MISSION_ITEM_INT (x/y degE7 in global frames, 1e4 m in local ones, raw in MAV_FRAME_MISSION) or
    MISSION_ITEM (floats as they are) -> a :class:`MissionItem` (degrees, metres)."""
    frame = int(msg.frame)
    if is_int:
        x, y = C.mission_int_xy_to_float(frame, int(msg.x), int(msg.y))
    else:
        x, y = float(msg.x), float(msg.y)
    frame = C.INT_FRAME_TO_PLAIN.get(frame, frame)
    return MissionItem(seq=int(msg.seq), command=int(msg.command), frame=frame,
                       param1=float(msg.param1), param2=float(msg.param2), param3=float(msg.param3),
                       param4=float(msg.param4), x=x, y=y, z=float(msg.z),
                       autocontinue=bool(msg.autocontinue), current=bool(msg.current),
                       mission_type=int(getattr(msg, "mission_type", 0)))


def check_item(item: MissionItem) -> tuple[int, str]:
    """Bridge-side sanity of one item: ``(MAV_MISSION_ACCEPTED, "")`` or the MAV_MISSION_RESULT to NACK
    with and the reason, naming the item, the field, the value and why. Item 0 (home) is stored, never
    flown: an unknown home altitude (NaN, as a PX4 plan's ``null``) is accepted."""
    where = f"item {item.seq} ({command_name(item.command)})"
    if item.frame not in C.GLOBAL_FRAMES | C.LOCAL_FRAMES | {mav.MAV_FRAME_MISSION}:
        return mav.MAV_MISSION_UNSUPPORTED_FRAME, f"{where} frame: {item.frame} is not a MAV_FRAME this vehicle knows"
    if item.command in _POSITION_COMMANDS and item.frame in C.GLOBAL_FRAMES:
        if not (C.finite(item.x) and -90.0 <= item.x <= 90.0):
            return mav.MAV_MISSION_INVALID_PARAM5_X, f"{where} x: latitude {item.x:g} is outside [-90, 90]"
        if not (C.finite(item.y) and -180.0 <= item.y <= 180.0):
            return mav.MAV_MISSION_INVALID_PARAM6_Y, f"{where} y: longitude {item.y:g} is outside [-180, 180]"
        if not C.finite(item.z) and item.seq != 0:
            return mav.MAV_MISSION_INVALID_PARAM7, f"{where} z: altitude {item.z:g} is not a number"
    return mav.MAV_MISSION_ACCEPTED, ""


class MissionStore:
    """MAV_MISSION_TYPE_MISSION over the vehicle (``check_mission``, ``set_mission``, ``get_mission``).

    ``telemetry`` (a :class:`gcs_bridge.snapshot.TelemetrySnapshot`) and ``origin`` (the vehicle's
    :class:`physics.geo.LocalFrame`) give item 0: the home in force, as ArduPilot serves it."""

    mission_type = mav.MAV_MISSION_TYPE_MISSION
    name = "Mission"
    received_text = "Flight plan received"
    capacity = MISSION_CAPACITY   # the vehicle's (mission.bounds); beyond it MAV_MISSION_NO_SPACE
    check_item = staticmethod(check_item)

    def __init__(self, vehicle, telemetry, origin):
        self.vehicle = vehicle
        self.telemetry = telemetry
        self.origin = origin

    def _stored(self) -> list:
        try:
            return list(self.vehicle.get_mission())
        except Exception:   # a vehicle bug must not kill the link: serve home alone
            return []

    def home(self) -> MissionItem | None:
        """Item 0: the vehicle's home, NAV_WAYPOINT in MAV_FRAME_GLOBAL (AMSL), params 0, as
        ArduPilot's ``mission_cmd_to_mavlink_int`` writes it."""
        tel = self.telemetry.get() if self.telemetry is not None else None
        if tel is None or self.origin is None:
            return None
        lat, lon, alt = self.origin.to_geodetic(*tel.home_enu)
        return MissionItem(0, int(Cmd.NAV_WAYPOINT), mav.MAV_FRAME_GLOBAL, x=lat, y=lon, z=alt)

    def count(self) -> int:
        return max(1, len(self._stored()))

    def item(self, seq: int) -> MissionItem | None:
        if seq == 0:
            return self.home()
        stored = self._stored()
        return stored[seq] if 0 < seq < len(stored) else None

    def replace(self, items) -> Result:
        try:
            res = self.vehicle.check_mission(items)
            return self.vehicle.set_mission(items) if res.ok else res
        except Exception as e:  # a vehicle bug must not kill the link
            return Result.failed(f"internal error {type(e).__name__}")

    def clear(self) -> Result:
        return self.replace([])


class _VehicleList:
    """A store over one of the vehicle's item lists: ``check_<kind>``, ``set_<kind>``, ``get_<kind>``;
    each item checked as it arrives by ``problem(item) -> (code, reason) | None``."""

    kind = ""
    problem = None

    def __init__(self, vehicle):
        self.vehicle = vehicle

    def check_item(self, item: MissionItem) -> tuple[int, str]:
        if item.frame not in C.GLOBAL_FRAMES | C.LOCAL_FRAMES | {mav.MAV_FRAME_MISSION}:
            return (mav.MAV_MISSION_UNSUPPORTED_FRAME,
                    f"item {item.seq} ({command_name(item.command)}) frame: {item.frame} is not a MAV_FRAME this "
                    f"vehicle knows")
        p = type(self).problem(item)
        return (mav.MAV_MISSION_ACCEPTED, "") if p is None else (mission_result_for(p[0]), p[1])

    def _stored(self) -> list:
        try:
            return list(getattr(self.vehicle, f"get_{self.kind}")())
        except Exception:   # a vehicle bug must not kill the link
            return []

    def count(self) -> int:
        return len(self._stored())

    def item(self, seq: int) -> MissionItem | None:
        stored = self._stored()
        return stored[seq] if 0 <= seq < len(stored) else None

    def replace(self, items) -> Result:
        try:
            return getattr(self.vehicle, f"set_{self.kind}")(items)
        except Exception as e:  # a vehicle bug must not kill the link
            return Result.failed(f"internal error {type(e).__name__}")

    def clear(self) -> Result:
        return self.replace([])


class FenceStore(_VehicleList):
    """MAV_MISSION_TYPE_FENCE: the vehicle's fence (polygons, circles, the return point)."""

    mission_type = mav.MAV_MISSION_TYPE_FENCE
    name = "Fence"
    received_text = "Fence received"
    capacity = FENCE_CAPACITY
    kind = "fence"
    problem = staticmethod(fence_item_problem)


class RallyStore(_VehicleList):
    """MAV_MISSION_TYPE_RALLY: the vehicle's rally points."""

    mission_type = mav.MAV_MISSION_TYPE_RALLY
    name = "Rally"
    received_text = "Rally points received"   # (ArduPilot's MissionItemProtocol_Rally::complete)
    capacity = RALLY_CAPACITY
    kind = "rally"
    problem = staticmethod(rally_item_problem)
