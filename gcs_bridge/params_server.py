"""PARAM protocol server over an :class:`autopilot.params.ParamStore` (sans-IO).

* PARAM_REQUEST_LIST: the whole table is queued and streamed over wall time (``rate_hz`` per
  second, at most ``burst`` per poll), never in one burst; a new request restarts the stream.
* PARAM_REQUEST_READ: by index (``param_index >= 0``) or by name (``param_index == -1``).
* PARAM_SET: range checked by ``ParamStore.set``; always answered by PARAM_VALUE carrying the value
  in force (the new one, or the old one with a STATUSTEXT saying why the set was refused).
  Unknown names get only the STATUSTEXT (there is no value to report). A parameter read at start
  (``ParamDef.reboot``) is stored, and a STATUSTEXT says that it takes effect at the next start.
* Saving: sets are coalesced; the file is written (atomically) at most every :data:`SAVE_PERIOD_S`
  wall seconds while something changed, and at :meth:`ParamServer.flush` (exit). A flood of sets is
  one write per period, not one fsync per set. A write that fails is said at once
  (STATUSTEXT at ERROR, "Parameters not saved: ..."), marks ``health["parameters"]`` (the vehicle's
  storage health, SYS_STATUS) and is retried every period; a later success clears it and says so.

Values go on the wire "C-cast" as ArduPilot does: a float whose value is the parameter's value;
``param_type`` is MAV_PARAM_TYPE_INT32 for integer parameters and REAL32 for the rest.
"""
from __future__ import annotations

import math
from collections import deque

from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.params import ParamError
from gcs_bridge import convert as C

SAVE_PERIOD_S = 1.0   # wall seconds between two writes of the parameter file


class ParamServer:
    def __init__(self, store, outbox, rate_hz: float = 1000.0, burst: int = 40, health: dict | None = None):
        """``outbox``: the shared :class:`gcs_bridge.outbox.Outbox`; ``rate_hz``: PARAM_VALUEs per wall
        second of a list download, at most ``burst`` per poll; ``health``: the vehicle's storage
        faults (what -> reason), where a failed save is recorded."""
        self.store = store
        self.health = health if health is not None else {}
        self._last_save_wall: float | None = None
        self.out = outbox
        self.rate_hz = float(rate_hz)
        self.burst = int(burst)
        self._queue: deque = deque()  # (peer, index)
        self._tokens = float(self.burst)
        self._last_wall: float | None = None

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
        self._queue = deque(item for item in self._queue if item[0] != peer)
        self._queue.extend((peer, i) for i in range(len(self.store)))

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
        # an accepted change is announced to every GCS (as ArduPilot does)
        self.out.send(self.value_msg(self.store.index(name)), None)
        d = self.store.definition(name)
        if getattr(d, "reboot", False):
            self.out.statustext(f"{name} set to {self.store[name]:g}: takes effect at the next start "
                                f"(read at start, like ArduPilot's RebootRequired)", mav.MAV_SEVERITY_NOTICE, peer)

    # -- saving ---------------------------------------------------------------------------------
    def flush(self) -> None:
        """Write deferred changes now; a failure is reported (STATUSTEXT at ERROR, health)."""
        err = self.store.flush()
        if err:
            if self.health.get("parameters") != err:
                self.out.statustext(f"Parameters not saved: {err}", mav.MAV_SEVERITY_ERROR)
            self.health["parameters"] = err
        elif "parameters" in self.health and not self.store.dirty:
            del self.health["parameters"]
            self.out.statustext("Parameters saved", mav.MAV_SEVERITY_INFO)

    # -- pacing ---------------------------------------------------------------------------------
    def poll(self, wall_time: float, sim_time: float) -> None:
        if self.store.dirty and (self._last_save_wall is None or wall_time - self._last_save_wall >= SAVE_PERIOD_S):
            self._last_save_wall = wall_time
            self.flush()
        if self._last_wall is None:
            self._last_wall = wall_time
        dt = max(0.0, wall_time - self._last_wall)
        self._last_wall = wall_time
        if not self._queue:
            self._tokens = float(self.burst)
            return
        self._tokens = min(float(self.burst), self._tokens + dt * self.rate_hz)
        while self._queue and self._tokens >= 1.0:
            peer, idx = self._queue.popleft()
            if idx < len(self.store):
                self.out.send(self.value_msg(idx), peer)
            self._tokens -= 1.0

    def next_due(self) -> tuple[float, float]:
        """(sim s, wall s) of the next poll with work: while a list download streams, when about
        half a burst of tokens has accrued (at most 20 ms of wall time away)."""
        if not self._queue:
            return math.inf, math.inf
        wait = max(1.0 / self.rate_hz, min(0.5 * self.burst / self.rate_hz, 0.02))
        return math.inf, (self._last_wall or 0.0) + wait

    @property
    def pending(self) -> int:
        return len(self._queue)
