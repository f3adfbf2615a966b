"""PARAM protocol server over an :class:`autopilot.params.ParamStore` (sans-IO).

* PARAM_REQUEST_LIST: **one stream per link** (:func:`gcs_bridge.outbox.link_of`: a UDP output and the
  GCSs on it, a TCP client), as ArduPilot keeps one per channel, sent to every GCS of the link. A
  request on a link whose stream runs does not restart it: every index is sent once more from where
  it is (the stream wraps), so each requester has the whole table ``len(store) / rate_hz`` wall
  seconds after its request, however many others asked before (1,000 source ports each asking once
  cost one table's worth, not 1,000). The links' streams share ``rate_hz`` values a wall second
  round robin (at most ``burst`` a poll), and a link that cannot take more now (a TCP client's full
  queue, ``Outbox.tx_space``) is skipped until it can.
* PARAM_REQUEST_READ: by index (``param_index >= 0``) or by name (``param_index == -1``).
* PARAM_SET: range checked by ``ParamStore.set``; always answered by PARAM_VALUE carrying the value
  in force (the new one, or the old one with a STATUSTEXT saying why the set was refused).
  Unknown names get only the STATUSTEXT (there is no value to report). A parameter read at start
  (``ParamDef.reboot``) is stored, and a STATUSTEXT says that it takes effect at the next start.
* Saving: **an accepted value is answered once it is on disk**: sets are coalesced, the file is
  written (atomically) at the first poll after a set, then at most every :data:`SAVE_PERIOD_S` wall
  seconds while sets keep coming, and the PARAM_VALUEs of the sets it holds go out after the write
  (one per parameter, however often it was set meanwhile). A flood of sets is ten writes a second,
  not one fsync per set, and a kill -9 after an answer loses nothing answered. A write that fails is
  said at once (STATUSTEXT at ERROR, "Parameters not saved: ...", and the vehicle's storage health:
  :class:`gcs_bridge.storage.StorageHealth`), the values in force are answered anyway, and it is
  retried every period; a later success says so.

Values go on the wire "C-cast" as ArduPilot does: a float whose value is the parameter's value;
``param_type`` is MAV_PARAM_TYPE_INT32 for integer parameters and REAL32 for the rest.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.params import ParamError
from gcs_bridge import convert as C
from gcs_bridge.outbox import link_of
from gcs_bridge.pacing import Pacer
from gcs_bridge.storage import StorageHealth

SAVE_PERIOD_S = 0.1   # wall seconds between two writes of the parameter file while sets keep coming
MAX_STREAMS = 64      # links with a list download at once (outputs and TCP clients: a handful)
MIN_SPACE = 1024      # bytes a link must be able to take for its stream to go on


@dataclass
class _Stream:
    dest: object          # the link, as a peer to send to
    cursor: int = 0       # the next index
    remaining: int = 0    # values still owed to the link


class ParamServer:
    def __init__(self, store, outbox, rate_hz: float = 1000.0, burst: int = 40, health: dict | None = None):
        """``outbox``: the shared :class:`gcs_bridge.outbox.Outbox`; ``rate_hz``: PARAM_VALUEs per wall
        second of the list downloads, at most ``burst`` per poll; ``health``: the vehicle's storage
        faults (what -> why), where a failed save is recorded."""
        self.store = store
        self.storage = StorageHealth(health if health is not None else {}, outbox)
        self.health = self.storage.faults
        self._last_save_wall: float | None = None
        self.out = outbox
        self.rate_hz = float(rate_hz)
        self.burst = int(burst)
        self._pace = Pacer(outbox, self.rate_hz, self.burst, MIN_SPACE)
        self._streams: dict = {}      # link -> _Stream, the least recently served first (round robin)
        self._answers: dict = {}      # (peer, index) -> None: PARAM_VALUEs held until the value is saved
        self._wall = 0.0

    # -- encoding -----------------------------------------------------------------------------
    def value_msg(self, index: int):
        """PARAM_VALUE of the parameter at ``index``, with the value in force."""
        enc = self.out.enc
        d = self.store.by_index(index)
        ptype = mav.MAV_PARAM_TYPE_INT32 if d.type == "int" else mav.MAV_PARAM_TYPE_REAL32
        return enc.param_value_encode(d.name.encode("ascii"), float(self.store[d.name]), ptype,
                                      len(self.store), index)

    # -- requests -----------------------------------------------------------------------------
    def on_request_list(self, msg, peer, wall_time: float, sim_time: float) -> None:
        link = link_of(peer)
        s = self._streams.get(link)
        if s is None:
            if len(self._streams) >= MAX_STREAMS:
                return
            s = self._streams[link] = _Stream(link)
        s.remaining = len(self.store)

    def on_request_read(self, msg, peer, wall_time: float, sim_time: float) -> None:
        idx = int(msg.param_index)
        if idx >= 0:
            if idx < len(self.store):
                self.out.send(self.value_msg(idx), peer)
            return
        name = C.param_id_to_str(msg.param_id)
        if name in self.store:
            self.out.send(self.value_msg(self.store.index(name)), peer)

    def on_set(self, msg, peer, wall_time: float, sim_time: float) -> None:
        name = C.param_id_to_str(msg.param_id)
        if name not in self.store:
            self.out.statustext(f"Unknown parameter {name}", mav.MAV_SEVERITY_WARNING, peer)
            return
        try:
            self.store.set(name, float(msg.param_value), defer=True)
        except (ParamError, ValueError, TypeError) as e:
            self.out.statustext(f"Param set refused: {e}", mav.MAV_SEVERITY_WARNING, peer)
            self.out.send(self.value_msg(self.store.index(name)), peer)
            return
        # an accepted change is announced to every GCS (as ArduPilot does), once it is saved
        self._answers[(None, self.store.index(name))] = None
        d = self.store.definition(name)
        if getattr(d, "reboot", False):
            self.out.statustext(f"{name} set to {self.store[name]:g}: takes effect at the next start "
                                f"(read at start, like ArduPilot's RebootRequired)", mav.MAV_SEVERITY_NOTICE, peer)

    # -- saving ---------------------------------------------------------------------------------
    def flush(self) -> None:
        """Write deferred changes now; a failure is reported (STATUSTEXT at ERROR, health)."""
        self._report(self.store.flush())

    def _report(self, err: str | None) -> None:
        if err:
            self.storage.fault("parameters", f"Parameters not saved: {err}")
        elif not self.store.dirty:
            self.storage.cleared("parameters", "Parameters saved")

    def _save(self, wall_time: float) -> None:
        """Write what changed when a write is due; then release the answers it holds (the values are
        on disk, or the write failed: the answers first, then the text that says so)."""
        err, wrote = None, False
        if self.store.dirty and (self._last_save_wall is None or wall_time - self._last_save_wall >= SAVE_PERIOD_S):
            self._last_save_wall = wall_time
            err, wrote = self.store.flush(), True
        if self._answers and (not self.store.dirty or err or "parameters" in self.health):
            answers, self._answers = self._answers, {}
            for peer, index in answers:
                self.out.send(self.value_msg(index), peer)
        if wrote:
            self._report(err)

    # -- pacing ---------------------------------------------------------------------------------
    def poll(self, wall_time: float, sim_time: float) -> None:
        self._wall = wall_time
        if not (self._streams or self._answers or self.store.dirty):
            return                             # (most polls: nothing to stream or to save)
        self._save(wall_time)
        pace = self._pace
        pace.refill(wall_time)
        active = [s for s in self._streams.values() if s.remaining]
        n = len(self.store)
        while active and pace.has_token:
            for s in list(active):
                if not pace.has_token:
                    break
                if s.remaining <= 0 or not pace.take(s.dest):
                    active.remove(s)
                    continue
                if s.cursor >= n:
                    s.cursor = 0
                self.out.send(self.value_msg(s.cursor), s.dest)
                s.cursor += 1
                s.remaining -= 1
                self._streams[s.dest] = self._streams.pop(s.dest)   # served last: last in line
        for link in [k for k, s in self._streams.items() if not s.remaining]:
            del self._streams[link]

    def next_due(self) -> tuple[float, float]:
        """(sim s, wall s) of the next poll with work: a save (or the answers it holds) due; while a
        list download streams, when about half a burst of tokens has accrued (at most 20 ms away)."""
        if not (self._streams or self._answers or self.store.dirty):
            return math.inf, math.inf
        wall = math.inf
        if self.store.dirty:
            wall = self._wall if self._last_save_wall is None else self._last_save_wall + SAVE_PERIOD_S
        elif self._answers:
            wall = self._wall
        if self.pending:
            wall = min(wall, self._pace.next_wall(0.0))
        return math.inf, wall

    @property
    def pending(self) -> int:
        """PARAM_VALUEs the list downloads still owe."""
        return sum(s.remaining for s in self._streams.values())
