"""The log download as ArduPilot serves it (``libraries/AP_Logger/AP_Logger_MAVLinkLogTransfer.cpp``),
sans-IO, over the log directory (:class:`gcs_bridge.dataflash.store.LogStore`).

* **LOG_REQUEST_LIST** (start, end): one LOG_ENTRY (id, num_logs, last_log_num = the last id of this
  listing, time_utc, size) for each log from ``max(start, 1)`` to ``min(end, num_logs)``, the ids
  ArduPilot's (1 = the oldest log, :meth:`LogStore.entries`); with no log, one LOG_ENTRY with id 0 and
  num_logs 0 (MAVProxy's "No logs", MAVSDK's NoLogfiles). A range with no log in it is refused with a
  STATUSTEXT that says so (ArduPilot counts on through the uint16 ids).
* **LOG_REQUEST_DATA** (id, ofs, count): LOG_DATA packets of :data:`DATA_LEN` bytes from ``ofs`` (the
  packet's ``count`` the bytes in it, the rest zeros), ``min(count, size - ofs)`` bytes in all, ``size``
  the log's when asked; the range ends with a short packet (count < 90: where MAVProxy and QGC see the
  log end) or when ``count`` is reached; a request at or past the end gets one LOG_DATA with count 0.
  Any offset: a download resumes where it asks (QGroundControl and MAVSDK ask chunk by chunk and ask
  again for the bins they missed, MAVProxy asks for everything and then for its gaps).
* **One transfer at a time** (a listing or a download), as ArduPilot has one, **owned by the peer that
  asked**: another peer's LOG_REQUEST_LIST / _DATA is refused with ArduPilot's STATUSTEXT "Log download
  in progress", its LOG_REQUEST_END ends nothing (deliberate: MAVSDK sends one when it starts, which
  ends ArduPilot's transfer to whoever is downloading). The owner's request of the log being sent is
  queued (up to :data:`QUEUE` ranges; a range the running one still covers is not sent twice), where
  ArduPilot drops it (MAVProxy asks for up to 20 gaps at once: one a retry); any other request of the
  owner's (another log, a listing) replaces the transfer; its LOG_REQUEST_END ends it.
* **Armed**: every request is refused, STATUSTEXT "Disarm for log download" (once, until a request
  while disarmed), and a transfer pauses (ArduPilot's ``handle_log_message`` / ``handle_log_send``).
* **LOG_ERASE** (disarmed): every log but the one being written is deleted (ArduPilot: all, then a new
  log), a transfer ends, and a STATUSTEXT says how many went (ArduPilot says nothing).
* **Paced by the link** (:class:`gcs_bridge.pacing.Pacer`): at most :data:`RATE_HZ` frames a wall
  second and :data:`PER_POLL` a poll, while the link has room (a TCP client's queue), so a 1 MB log
  takes about 1.2 s over loopback and the heartbeat, telemetry and commands keep their pace; a transfer
  that could send nothing for :data:`STALL_S` wall seconds (a TCP client that stopped reading, the
  vehicle armed) is dropped. ArduPilot SITL sends 40 LOG_DATA a call of its GCS update while the
  channel has room.
* An unknown id ends the transfer with a STATUSTEXT naming the id and the logs there are (ArduPilot
  ends it silently).
"""
from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs_bridge.outbox import REPEAT_S
from gcs_bridge.pacing import Pacer

log = logging.getLogger(__name__)

DATA_LEN = 90            # bytes of one LOG_DATA (MAVLINK_MSG_LOG_DATA_FIELD_DATA_LEN)
RATE_HZ = 10000.0        # LOG_DATA (and LOG_ENTRY) frames a wall second: 900 kB/s of log
PER_POLL = 100           # ... at most this many a poll
MIN_SPACE = 4 * 122      # bytes the link must be able to take for a transfer to go on (4 signed frames)
QUEUE = 32               # ranges of the log being sent its owner may queue
STALL_S = 10.0           # wall s a transfer may send nothing before it is dropped


@dataclass
class _Listing:
    peer: object
    entries: list            # LogEntry, id 1 first (as they were when asked)
    next: int                # the next id to send (0: the one "no logs" entry)
    last: int


@dataclass
class _Download:
    peer: object
    log_id: int
    view: object             # the log's contents (store.FileView), its size as when asked
    offset: int = 0
    remaining: int = 0
    queue: deque = field(default_factory=deque)

    def start(self, ofs: int, count: int) -> None:
        size = len(self.view)
        self.offset = ofs
        self.remaining = 0 if ofs >= size else min(size - ofs, count)

    def covers(self, ofs: int, count: int) -> bool:
        """The running range still sends all of [ofs, ofs + count) (of what the log has)."""
        end = min(ofs + count, len(self.view))
        return ofs < end and self.offset <= ofs and end <= self.offset + self.remaining


class LogServer:
    def __init__(self, store, outbox, telemetry):
        """``store``: the vehicle's :class:`gcs_bridge.dataflash.store.LogStore` (None: no logs);
        ``outbox``: the shared :class:`gcs_bridge.outbox.Outbox`; ``telemetry``: the router's
        :class:`gcs_bridge.snapshot.TelemetrySnapshot` (whether the vehicle is armed)."""
        self.store = store
        self.out = outbox
        self.telemetry = telemetry
        self._pace = Pacer(outbox, RATE_HZ, PER_POLL, MIN_SPACE)
        self._job: _Listing | _Download | None = None
        self._warned_armed = False
        self._wall = 0.0
        self._progress = 0.0          # wall s the transfer last sent something (or started)

    # ------------------------------------------------------------------------------- requests
    def _armed(self) -> bool:
        tel = self.telemetry.get()
        return bool(tel is not None and tel.armed)

    def _admit(self, peer, wall_time: float, busy_text: bool = True) -> bool:
        """Whether a request of ``peer`` may be served now: not while armed (said once), not while
        another peer's transfer runs (said, at most every REPEAT_S)."""
        self._wall = float(wall_time)
        if self._armed():
            if not self._warned_armed:
                self._warned_armed = True
                self.out.statustext("Disarm for log download", mav.MAV_SEVERITY_ERROR, peer)
            return False
        self._warned_armed = False
        job = self._job
        if job is not None and job.peer != peer:
            if busy_text:
                self.out.statustext("Log download in progress", mav.MAV_SEVERITY_INFO, peer, repeat_s=REPEAT_S)
            return False
        return True

    def _entries(self) -> list:
        return self.store.entries() if self.store is not None else []

    def on_request_list(self, msg, peer, wall_time: float, sim_time: float) -> None:
        if not self._admit(peer, wall_time):
            return
        self._end()
        entries = self._entries()
        first, last = 0, 0
        if entries:
            first, last = max(1, int(msg.start)), min(int(msg.end), len(entries))
            if first > last:
                self.out.statustext(f"Log list refused: no log in {int(msg.start)}..{int(msg.end)} "
                                    f"({len(entries)} logs, ids 1..{len(entries)})", mav.MAV_SEVERITY_WARNING,
                                    peer, repeat_s=REPEAT_S)
                return
        self._begin(_Listing(peer, entries, first, last))

    def on_request_data(self, msg, peer, wall_time: float, sim_time: float) -> None:
        if not self._admit(peer, wall_time):
            return
        log_id, ofs, count = int(msg.id), int(msg.ofs), int(msg.count)
        job = self._job
        if isinstance(job, _Download) and job.log_id == log_id:
            if not job.covers(ofs, count) and (ofs, count) not in job.queue and len(job.queue) < QUEUE:
                job.queue.append((ofs, count))
            return
        self._end()
        try:
            _, view = self.store.open(log_id) if self.store is not None else (None, None)
        except KeyError:
            view = None
        if view is None:
            n = len(self._entries())
            self.out.statustext(f"Log download refused: no log {log_id} ({n} logs"
                                + (f", ids 1..{n})" if n else ")"), mav.MAV_SEVERITY_WARNING, peer,
                                repeat_s=REPEAT_S)
            return
        job = _Download(peer, log_id, view)
        job.start(ofs, count)
        self._begin(job)

    def on_request_end(self, msg, peer, wall_time: float, sim_time: float) -> None:
        if self._admit(peer, wall_time, busy_text=False):
            self._end()

    def on_erase(self, msg, peer, wall_time: float, sim_time: float) -> None:
        if not self._admit(peer, wall_time):
            return
        self._end()
        if self.store is None:
            self.out.statustext("Logs erased: 0 (no logs)", mav.MAV_SEVERITY_INFO, peer)
            return
        n = self.store.erase_all()
        kept = " (the log being written kept)" if self.store.writing is not None else ""
        self.out.statustext(f"Logs erased: {n}{kept}", mav.MAV_SEVERITY_INFO, peer)

    def _begin(self, job) -> None:
        self._job = job
        self._progress = self._wall

    def _end(self) -> None:
        job, self._job = self._job, None
        if isinstance(job, _Download):
            job.view.close()

    # ------------------------------------------------------------------------------- sending
    def poll(self, wall_time: float, sim_time: float) -> None:
        """Send the running transfer's next frames (paced); drop one that has stalled."""
        self._wall = float(wall_time)
        job = self._job
        if job is None:
            return
        if self._armed():
            pass                                      # paused (ArduPilot sends nothing while armed)
        else:
            self._pace.refill(self._wall)
            while self._job is job and self._pace.take(job.peer):
                if isinstance(job, _Listing):
                    self._send_entry(job)
                else:
                    self._send_data(job)
                self._progress = self._wall
        if self._job is job and self._wall - self._progress > STALL_S:
            log.warning("log transfer to %r dropped: nothing could be sent for %g s", job.peer, STALL_S)
            self.out.statustext(f"Log download ended: nothing sent for {STALL_S:g} s",
                                mav.MAV_SEVERITY_WARNING, job.peer)
            self._end()

    def _send_entry(self, job: _Listing) -> None:
        n = len(job.entries)
        e = job.entries[job.next - 1] if job.next >= 1 else None
        self.out.send(self.out.enc.log_entry_encode(job.next, n, job.last, e.time_utc if e else 0,
                                                    e.size if e else 0), job.peer)
        if job.next >= job.last:
            self._end()
        else:
            job.next += 1

    def _send_data(self, job: _Download) -> None:
        part = job.view[job.offset:job.offset + min(job.remaining, DATA_LEN)]
        n = len(part)
        self.out.send(self.out.enc.log_data_encode(job.log_id, job.offset, n, part.ljust(DATA_LEN, b"\x00")),
                      job.peer)
        job.offset += n
        job.remaining -= n
        if n < DATA_LEN or job.remaining <= 0:        # this range is done: the next one asked, or the end
            if job.queue:
                job.start(*job.queue.popleft())
            else:
                self._end()

    def next_due(self) -> tuple[float, float]:
        """(sim s, wall s) of the next poll with work: the transfer's next frames (paused while armed:
        its stall time-out)."""
        if self._job is None:
            return math.inf, math.inf
        stall = self._progress + STALL_S
        if self._armed():
            return math.inf, stall
        return math.inf, min(stall, self._pace.next_wall(self._wall))
