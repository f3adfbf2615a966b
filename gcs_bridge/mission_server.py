"""Mission protocol server (MAVLink mission microservice), sans-IO, wall-clock timeouts.

Upload:   MISSION_COUNT -> MISSION_REQUEST_INT(seq) ... (MISSION_REQUEST if the GCS sent legacy
          MISSION_ITEM) -> MISSION_ITEM_INT / MISSION_ITEM -> MISSION_ACK.
          Items must arrive in order; anything else re-requests the expected one. A silent GCS is
          re-requested every ``retry_s`` wall seconds, ``max_retries`` times, then the transfer is
          cancelled (MAV_MISSION_OPERATION_CANCELLED). The complete list is validated by
          ``vehicle.check_mission``; only then does ``vehicle.set_mission`` replace the stored
          mission. An error ACK leaves the stored mission unchanged. Count 0 clears.
Download: MISSION_REQUEST_LIST -> MISSION_COUNT; MISSION_REQUEST_INT / MISSION_REQUEST(seq) ->
          MISSION_ITEM_INT / MISSION_ITEM; stateless, any seq in range is served.
Fence and rally: not supported. Uploads are refused with MAV_MISSION_UNSUPPORTED; downloads
          report MISSION_COUNT 0 (honest: there is none). MISSION_CLEAR_ALL of them is ACCEPTED.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs_bridge import convert as C
from mission.bounds import MISSION_CAPACITY
from mission.items import MissionItem, command_name

MAX_ITEMS = MISSION_CAPACITY  # the vehicle's (mission.bounds); beyond it MAV_MISSION_NO_SPACE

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


@dataclass
class _Upload:
    peer: object
    sysid: int
    compid: int
    count: int
    legacy: bool
    items: list = field(default_factory=list)
    last_request_wall: float = 0.0
    retries: int = 0


class MissionServer:
    def __init__(self, vehicle, outbox, retry_s: float = 1.5, max_retries: int = 5):
        """``outbox``: the shared :class:`gcs_bridge.outbox.Outbox`; a silent GCS is re-requested every
        ``retry_s`` wall seconds, ``max_retries`` times."""
        self.vehicle = vehicle
        self.out = outbox
        self.retry_s = float(retry_s)
        self.max_retries = int(max_retries)
        self.upload: _Upload | None = None
        self.legacy_peers: set = set()

    # -- helpers --------------------------------------------------------------------------------
    def _preempt(self, peer, sysid, compid) -> None:
        """A new upload (or a clear) replaces one in progress: the GCS of the old one is told
        (MAV_MISSION_OPERATION_CANCELLED and a STATUSTEXT) unless it is the same GCS starting over."""
        up = self.upload
        self.upload = None
        if up is not None and (up.peer, up.sysid, up.compid) != (peer, sysid, compid):
            self._ack(up.peer, up.sysid, up.compid, mav.MAV_MISSION_OPERATION_CANCELLED)
            self.out.statustext("Mission upload cancelled: another upload began", mav.MAV_SEVERITY_WARNING,
                                up.peer)

    def _ack(self, peer, sysid, compid, result, mission_type=0):
        self.out.send(self.out.enc.mission_ack_encode(sysid, compid, result, mission_type), peer)

    def _request(self, up: _Upload, wall_time: float):
        enc = self.out.enc
        seq = len(up.items)
        if up.legacy:
            m = enc.mission_request_encode(up.sysid, up.compid, seq, mav.MAV_MISSION_TYPE_MISSION)
        else:
            m = enc.mission_request_int_encode(up.sysid, up.compid, seq, mav.MAV_MISSION_TYPE_MISSION)
        self.out.send(m, up.peer)
        up.last_request_wall = wall_time

    # -- upload ---------------------------------------------------------------------------------
    def on_count(self, msg, peer, wall_time: float, sim_time: float) -> None:
        sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
        mtype = int(getattr(msg, "mission_type", 0))
        if mtype != mav.MAV_MISSION_TYPE_MISSION:
            self._ack(peer, sysid, compid, mav.MAV_MISSION_UNSUPPORTED, mtype)
            return
        count = int(msg.count)
        if count > MAX_ITEMS:
            self.out.statustext(f"Mission of {count} items exceeds {MAX_ITEMS}", mav.MAV_SEVERITY_WARNING, peer)
            self._ack(peer, sysid, compid, mav.MAV_MISSION_NO_SPACE, mtype)
            return
        self._preempt(peer, sysid, compid)
        if count == 0:
            self._finish([], peer, sysid, compid)
            return
        self.upload = _Upload(peer, sysid, compid, count, legacy=peer in self.legacy_peers)
        self._request(self.upload, wall_time)

    def on_item(self, msg, peer, wall_time: float, sim_time: float) -> None:
        """MISSION_ITEM_INT or (legacy) MISSION_ITEM."""
        is_int = msg.get_type() == "MISSION_ITEM_INT"
        up = self.upload
        if up is None or peer != up.peer or msg.get_srcSystem() != up.sysid:
            return  # not part of a transfer (or a late duplicate): ignore, as the spec allows
        if int(getattr(msg, "mission_type", 0)) != mav.MAV_MISSION_TYPE_MISSION:
            return
        if not is_int and not up.legacy:
            up.legacy = True
            self.legacy_peers.add(peer)
        seq = int(msg.seq)
        expected = len(up.items)
        if seq != expected:
            if seq > expected and seq < up.count:
                self._request(up, wall_time)  # re-request what we need
            return  # seq < expected: duplicate of one we have
        try:
            item = item_from_msg(msg, is_int)
        except (TypeError, ValueError, OverflowError) as e:
            self.out.statustext(f"Mission refused: item {seq}: unreadable ({e})", mav.MAV_SEVERITY_WARNING, peer)
            self._ack(peer, up.sysid, up.compid, mav.MAV_MISSION_ERROR)
            self.upload = None
            return
        err, why = check_item(item)
        if err != mav.MAV_MISSION_ACCEPTED:
            self.out.statustext(f"Mission refused: {why}", mav.MAV_SEVERITY_WARNING, peer)
            self._ack(peer, up.sysid, up.compid, err)
            self.upload = None
            return
        up.items.append(item)
        up.retries = 0
        if len(up.items) < up.count:
            self._request(up, wall_time)
        else:
            self.upload = None
            self._finish(up.items, peer, up.sysid, up.compid)

    def _finish(self, items, peer, sysid, compid):
        try:
            res = self.vehicle.check_mission(items)
            if res.ok:
                res = self.vehicle.set_mission(items)
        except Exception as e:  # a vehicle bug must not kill the link
            self.out.statustext(f"Mission refused: internal error {type(e).__name__}", mav.MAV_SEVERITY_ERROR, peer)
            self._ack(peer, sysid, compid, mav.MAV_MISSION_ERROR)
            return
        if res.ok:
            self._ack(peer, sysid, compid, mav.MAV_MISSION_ACCEPTED)
        else:
            if res.reason:
                self.out.statustext(f"Mission refused: {res.reason}", mav.MAV_SEVERITY_WARNING, peer)
            self._ack(peer, sysid, compid, mission_result_for(res.code))

    def on_ack(self, msg, peer, wall_time: float, sim_time: float) -> None:
        """A GCS ACK during our upload means it gave up (or it acknowledges a download)."""
        up = self.upload
        if up is not None and peer == up.peer and msg.get_srcSystem() == up.sysid:
            self.upload = None

    def poll(self, wall_time: float, sim_time: float) -> None:
        up = self.upload
        if up is None or wall_time - up.last_request_wall < self.retry_s:
            return
        if up.retries >= self.max_retries:
            self._ack(up.peer, up.sysid, up.compid, mav.MAV_MISSION_OPERATION_CANCELLED)
            self.out.statustext("Mission upload timed out", mav.MAV_SEVERITY_WARNING, up.peer)
            self.upload = None
            return
        up.retries += 1
        self._request(up, wall_time)

    def next_due(self) -> tuple[float, float]:
        """(sim s, wall s) of the next poll with work: the re-request of an upload in progress."""
        up = self.upload
        return math.inf, (math.inf if up is None else up.last_request_wall + self.retry_s)

    # -- clear ----------------------------------------------------------------------------------
    def on_clear_all(self, msg, peer, wall_time: float, sim_time: float) -> None:
        sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
        mtype = int(getattr(msg, "mission_type", 0))
        if mtype in (mav.MAV_MISSION_TYPE_MISSION, mav.MAV_MISSION_TYPE_ALL):
            self._preempt(peer, sysid, compid)
            self._finish([], peer, sysid, compid)
        else:  # there is no fence or rally list: clearing it is trivially done
            self._ack(peer, sysid, compid, mav.MAV_MISSION_ACCEPTED, mtype)

    # -- download -------------------------------------------------------------------------------
    def _items(self):
        try:
            return list(self.vehicle.get_mission())
        except Exception:
            return []

    def on_request_list(self, msg, peer, wall_time: float, sim_time: float) -> None:
        sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
        mtype = int(getattr(msg, "mission_type", 0))
        n = len(self._items()) if mtype == mav.MAV_MISSION_TYPE_MISSION else 0
        self.out.send(self.out.enc.mission_count_encode(sysid, compid, n, mtype), peer)

    def on_request(self, msg, peer, wall_time: float, sim_time: float) -> None:
        """MISSION_REQUEST_INT or (legacy) MISSION_REQUEST."""
        is_int = msg.get_type() == "MISSION_REQUEST_INT"
        enc = self.out.enc
        sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
        mtype = int(getattr(msg, "mission_type", 0))
        if not is_int:
            self.legacy_peers.add(peer)
        if self.upload is not None and self.upload.peer == peer:
            return  # a GCS does not download while uploading to us
        items = self._items() if mtype == mav.MAV_MISSION_TYPE_MISSION else []
        seq = int(msg.seq)
        if not (0 <= seq < len(items)):
            self._ack(peer, sysid, compid, mav.MAV_MISSION_INVALID_SEQUENCE, mtype)
            return
        it = items[seq]
        common = dict(target_system=sysid, target_component=compid, seq=seq, frame=int(it.frame),
                      command=int(it.command), current=int(bool(it.current)),
                      autocontinue=int(bool(it.autocontinue)), param1=float(it.param1),
                      param2=float(it.param2), param3=float(it.param3), param4=float(it.param4),
                      z=float(it.z), mission_type=mtype)
        if is_int:
            x, y = C.mission_float_xy_to_int(int(it.frame), it.x, it.y)
            m = enc.mission_item_int_encode(x=x, y=y, **common)
        else:
            m = enc.mission_item_encode(x=float(it.x), y=float(it.y), **common)
        self.out.send(m, peer)
