"""Mission protocol server (MAVLink mission microservice) as ArduCopter 4.5 speaks it, sans-IO,
wall-clock timeouts (``libraries/GCS_MAVLink/MissionItemProtocol.cpp``, ``GCS_Common.cpp``).

One transfer state machine for every mission type; what a type holds is its *store*
(:mod:`gcs_bridge.mission_store`): MAV_MISSION_TYPE_MISSION is the vehicle's mission, _FENCE its
fence, _RALLY its rally points. A type without a store is refused: uploads MAV_MISSION_UNSUPPORTED
with the reason, downloads MISSION_COUNT 0, MISSION_CLEAR_ALL accepted (there is nothing to clear).
MISSION_CLEAR_ALL of MAV_MISSION_TYPE_ALL clears every store (the mission first: a running mission
refuses, and then nothing is cleared).

Upload:   MISSION_COUNT -> MISSION_REQUEST(seq) ... -> MISSION_ITEM_INT or MISSION_ITEM -> MISSION_ACK.
          The vehicle always requests with MISSION_REQUEST, as ArduPilot (``queued_request_send``), and
          takes either item message in reply (a MISSION_ITEM earns ArduPilot's one warning per upload).
          One upload per type at a time: MISSION_COUNT from another GCS (address, port, system and
          component) is DENIED until the first finishes or times out; the same GCS starts over. The
          expected item is re-requested every ``retry_s`` wall seconds; ``timeout_s`` without a new item
          cancels the upload (MAV_MISSION_OPERATION_CANCELLED, "Mission upload timeout"). An item out of
          order re-requests the expected one (ArduPilot ACKs INVALID_SEQUENCE, which MAVSDK takes as a
          failure). The complete list replaces the stored one only if the store accepts it; every refusal
          names its reason in a STATUSTEXT; an error ACK leaves the stored mission unchanged. Count 0 clears.
Download: MISSION_REQUEST_LIST -> MISSION_COUNT; MISSION_REQUEST_INT / MISSION_REQUEST(seq) ->
          MISSION_ITEM_INT / MISSION_ITEM. Refused (DENIED) while an upload of that type is in progress,
          as ArduPilot. A seq out of range is told the count again, then INVALID_SEQUENCE.

State kept: per mission type, the upload in progress (ended by its time-out) and the one just finished
(forgotten ``timeout_s`` after, so that its late duplicates are not answered as errors); nothing per
peer beyond these.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs_bridge import convert as C
from gcs_bridge.mission_store import MissionStore, item_from_msg, mission_result_for
from gcs_bridge.outbox import REPEAT_S

_W = mav.MAV_SEVERITY_WARNING
_TYPE_NAMES = {mav.MAV_MISSION_TYPE_FENCE: "Fence", mav.MAV_MISSION_TYPE_RALLY: "Rally"}


@dataclass
class _Upload:
    store: object
    peer: object
    sysid: int
    compid: int
    count: int
    started_wall: float
    items: list = field(default_factory=list)
    last_request_wall: float = 0.0
    last_item_wall: float = -math.inf
    warned_float_item: bool = False

    def by(self, peer, sysid: int, compid: int) -> bool:
        return (self.peer, self.sysid, self.compid) == (peer, sysid, compid)

    @property
    def last_progress(self) -> float:
        return max(self.started_wall, self.last_item_wall)


class MissionServer:
    def __init__(self, vehicle, outbox, telemetry=None, origin=None, retry_s: float = 1.0,
                 timeout_s: float = 8.0, stores=None):
        """``outbox``: the shared :class:`gcs_bridge.outbox.Outbox`; ``telemetry`` and ``origin`` give
        item 0 (home). A silent uploader is re-requested every ``retry_s`` wall seconds and cancelled
        ``timeout_s`` after its last item (ArduPilot: 1 s and 8 s). ``stores``: mission type -> store
        (default: the vehicle's mission only)."""
        self.out = outbox
        self.retry_s = float(retry_s)
        self.timeout_s = float(timeout_s)
        if stores is None:
            stores = [MissionStore(vehicle, telemetry, origin if origin is not None else getattr(vehicle, "origin", None))]
        self.stores = {s.mission_type: s for s in stores}
        self.uploads: dict[int, _Upload] = {}      # mission type -> the upload in progress
        self.finished: dict[int, _Upload] = {}     # mission type -> the last one, for timeout_s (its duplicates)
        self._warned_request = False               # ArduPilot's "got MISSION_REQUEST" text, once per upload

    # -- helpers --------------------------------------------------------------------------------
    def _ack(self, peer, sysid, compid, result, mission_type=0):
        self.out.send(self.out.enc.mission_ack_encode(sysid, compid, result, mission_type), peer)

    def _refuse(self, peer, sysid, compid, result, mission_type, text, severity=_W, repeat=True):
        self.out.statustext(text, severity, peer, repeat_s=REPEAT_S if repeat else 0.0)
        self._ack(peer, sysid, compid, result, mission_type)

    def _store(self, msg, peer, what: str):
        """The store of the message's mission type, or None after refusing it (UNSUPPORTED + reason)."""
        mtype = int(getattr(msg, "mission_type", 0))
        store = self.stores.get(mtype)
        if store is None:
            name = _TYPE_NAMES.get(mtype, f"Mission type {mtype}")
            self._refuse(peer, msg.get_srcSystem(), msg.get_srcComponent(), mav.MAV_MISSION_UNSUPPORTED, mtype,
                         f"{name} {what} refused: this vehicle keeps no {name.lower()} items")
        return store

    def _request(self, up: _Upload, wall_time: float):
        m = self.out.enc.mission_request_encode(up.sysid, up.compid, len(up.items), up.store.mission_type)
        self.out.send(m, up.peer)
        up.last_request_wall = wall_time

    def _finish(self, store, items, peer, sysid, compid):
        res = store.replace(items)
        if res.ok:
            self._ack(peer, sysid, compid, mav.MAV_MISSION_ACCEPTED, store.mission_type)
            self.out.statustext(getattr(store, "received_text", f"{store.name} received"), mav.MAV_SEVERITY_INFO, peer)
        else:
            self._refuse(peer, sysid, compid, mission_result_for(res.code), store.mission_type,
                         f"{store.name} refused: {res.reason or res.code}", repeat=False)

    def _busy(self, store, peer, sysid, compid, what: str) -> bool:
        """Another GCS's upload of this type is in progress: DENIED with the reason."""
        up = self.uploads.get(store.mission_type)
        if up is None or up.by(peer, sysid, compid):
            return False
        self._refuse(peer, sysid, compid, mav.MAV_MISSION_DENIED, store.mission_type,
                     f"{store.name} {what} refused: an upload from system {up.sysid}/{up.compid} is in "
                     f"progress ({len(up.items)} of {up.count} items)")
        return True

    # -- upload ---------------------------------------------------------------------------------
    def on_count(self, msg, peer, wall_time: float, sim_time: float) -> None:
        sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
        store = self._store(msg, peer, "upload")
        if store is None or self._busy(store, peer, sysid, compid, "upload"):
            return
        self.uploads.pop(store.mission_type, None)          # the same GCS starting over
        count = int(msg.count)
        if count > store.capacity:
            self._refuse(peer, sysid, compid, mav.MAV_MISSION_NO_SPACE, store.mission_type,
                         f"{store.name} of {count} items refused: only {store.capacity} are supported", repeat=False)
            return
        if count == 0:
            self._finish(store, [], peer, sysid, compid)
            return
        up = _Upload(store, peer, sysid, compid, count, started_wall=wall_time)
        self.uploads[store.mission_type] = up
        self._warned_request = False
        self._request(up, wall_time)

    def on_item(self, msg, peer, wall_time: float, sim_time: float) -> None:
        """MISSION_ITEM_INT or MISSION_ITEM."""
        is_int = msg.get_type() == "MISSION_ITEM_INT"
        sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
        store = self._store(msg, peer, "item")
        if store is None:
            return
        up = self.uploads.get(store.mission_type)
        seq = int(msg.seq)
        if up is None:
            done = self.finished.get(store.mission_type)
            if done is not None and done.by(peer, sysid, compid) and seq < done.count \
                    and wall_time - done.last_item_wall < self.timeout_s:
                return   # a late duplicate of the upload just finished (ArduPilot would ACK it an ERROR)
            self._refuse(peer, sysid, compid, mav.MAV_MISSION_ERROR, store.mission_type,
                         f"{store.name} item {seq} ignored: no upload in progress")
            return
        if not up.by(peer, sysid, compid):
            self._busy(store, peer, sysid, compid, "item")
            return
        if not is_int and not up.warned_float_item:
            up.warned_float_item = True
            self.out.statustext("got MISSION_ITEM; GCS should send MISSION_ITEM_INT", _W, peer)
        expected = len(up.items)
        if seq != expected:
            if expected < seq < up.count:
                self._request(up, wall_time)  # re-request what we need
            return  # seq < expected: a duplicate of one we have
        try:
            item = item_from_msg(msg, is_int)
        except (TypeError, ValueError, OverflowError) as e:
            self.uploads.pop(store.mission_type, None)
            self._refuse(peer, sysid, compid, mav.MAV_MISSION_ERROR, store.mission_type,
                         f"{store.name} refused: item {seq}: unreadable ({e})", repeat=False)
            return
        err, why = store.check_item(item)
        if err != mav.MAV_MISSION_ACCEPTED:
            self.uploads.pop(store.mission_type, None)
            self._refuse(peer, sysid, compid, err, store.mission_type, f"{store.name} refused: {why}", repeat=False)
            return
        up.items.append(item)
        up.last_item_wall = wall_time
        if len(up.items) < up.count:
            self._request(up, wall_time)
        else:
            self.uploads.pop(store.mission_type, None)
            self.finished[store.mission_type] = up
            self._finish(store, up.items, peer, sysid, compid)

    def on_ack(self, msg, peer, wall_time: float, sim_time: float) -> None:
        """The uploader's MISSION_ACK during its upload means it gave up: the transfer ends (ArduPilot
        waits for its time-out)."""
        up = self.uploads.get(int(getattr(msg, "mission_type", 0)))
        if up is not None and up.by(peer, msg.get_srcSystem(), msg.get_srcComponent()):
            del self.uploads[up.store.mission_type]

    def poll(self, wall_time: float, sim_time: float) -> None:
        for mtype, up in list(self.finished.items()):
            if wall_time - up.last_item_wall >= self.timeout_s:
                del self.finished[mtype]
        for mtype, up in list(self.uploads.items()):
            if wall_time - up.last_progress >= self.timeout_s:
                del self.uploads[mtype]
                self._refuse(up.peer, up.sysid, up.compid, mav.MAV_MISSION_OPERATION_CANCELLED, mtype,
                             f"{up.store.name} upload timeout: no item {len(up.items)} of {up.count} "
                             f"for {self.timeout_s:g} s", repeat=False)
            elif wall_time - up.last_request_wall >= self.retry_s:
                self._request(up, wall_time)

    def next_due(self) -> tuple[float, float]:
        """(sim s, wall s) of the next poll with work: a re-request or the time-out of an upload."""
        wall = min((min(up.last_request_wall + self.retry_s, up.last_progress + self.timeout_s)
                    for up in self.uploads.values()), default=math.inf)
        return math.inf, wall

    # -- clear ----------------------------------------------------------------------------------
    def on_clear_all(self, msg, peer, wall_time: float, sim_time: float) -> None:
        sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
        mtype = int(getattr(msg, "mission_type", 0))
        if mtype == mav.MAV_MISSION_TYPE_ALL:   # (the mission first: a running mission refuses the lot)
            stores = sorted(self.stores.values(), key=lambda s: s.mission_type)
        else:
            stores = [self.stores[mtype]] if mtype in self.stores else []
        if any(self._busy(store, peer, sysid, compid, "clear") for store in stores):
            return
        for store in stores:
            self.uploads.pop(store.mission_type, None)       # the uploader's clear cancels its upload
            res = store.clear()
            if not res.ok:   # ArduPilot: MAV_MISSION_ERROR (AP_Mission::clear refuses a running mission)
                self._refuse(peer, sysid, compid, mission_result_for(res.code), mtype,
                             res.reason or f"{store.name} clear refused", repeat=False)
                return
        self._ack(peer, sysid, compid, mav.MAV_MISSION_ACCEPTED, mtype)   # (no store: nothing to clear)

    # -- download -------------------------------------------------------------------------------
    def _download_refused(self, store, msg, peer) -> bool:
        if store.mission_type not in self.uploads:
            return False
        up = self.uploads[store.mission_type]
        self._refuse(peer, msg.get_srcSystem(), msg.get_srcComponent(), mav.MAV_MISSION_DENIED, store.mission_type,
                     f"{store.name} download refused: an upload is in progress ({len(up.items)} of {up.count} "
                     f"items)")
        return True

    def _send_count(self, store, peer, sysid, compid):
        self.out.send(self.out.enc.mission_count_encode(sysid, compid, store.count(), store.mission_type), peer)

    def on_request_list(self, msg, peer, wall_time: float, sim_time: float) -> None:
        sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
        mtype = int(getattr(msg, "mission_type", 0))
        store = self.stores.get(mtype)
        if store is None:   # honest: there is none
            self.out.send(self.out.enc.mission_count_encode(sysid, compid, 0, mtype), peer)
            return
        if not self._download_refused(store, msg, peer):
            self._send_count(store, peer, sysid, compid)

    def on_request(self, msg, peer, wall_time: float, sim_time: float) -> None:
        """MISSION_REQUEST_INT or (legacy) MISSION_REQUEST."""
        is_int = msg.get_type() == "MISSION_REQUEST_INT"
        sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
        mtype = int(getattr(msg, "mission_type", 0))
        seq = int(msg.seq)
        store = self.stores.get(mtype)
        if store is None:
            self._ack(peer, sysid, compid, mav.MAV_MISSION_INVALID_SEQUENCE, mtype)
            return
        if self._download_refused(store, msg, peer):
            return
        it = store.item(seq)
        if it is None:   # tell the GCS the count again, as ArduPilot does
            self._send_count(store, peer, sysid, compid)
            self._ack(peer, sysid, compid, mav.MAV_MISSION_INVALID_SEQUENCE, mtype)
            return
        if not is_int and not self._warned_request:
            self._warned_request = True
            self.out.statustext("got MISSION_REQUEST; use MISSION_REQUEST_INT!", _W, peer)
        common = dict(target_system=sysid, target_component=compid, seq=seq, frame=int(it.frame),
                      command=int(it.command), current=int(bool(it.current)),
                      autocontinue=int(bool(it.autocontinue)), param1=float(it.param1),
                      param2=float(it.param2), param3=float(it.param3), param4=float(it.param4),
                      z=float(it.z), mission_type=mtype)
        enc = self.out.enc
        if is_int:
            x, y = C.mission_float_xy_to_int(int(it.frame), it.x, it.y)
            self.out.send(enc.mission_item_int_encode(x=x, y=y, **common), peer)
        else:
            self.out.send(enc.mission_item_encode(x=float(it.x), y=float(it.y), **common), peer)
