"""The onboard log's writer: the vehicle's log sink (:class:`autopilot.onboard_log.LogSink`) that encodes
and writes off the flight loop.

The vehicle hands over blocks (2 s of simulation time of rows and events) through a queue; one
worker thread encodes them (:class:`gcs_bridge.dataflash.content.Session`) and writes whatever it has
in one ``write``: a process killed with ``kill -9`` loses only the blocks not yet written (the file
holds whole messages up to its last write, which the page cache keeps). It ``fsync``s every
:data:`FSYNC_BYTES` and at close, as ArduPilot's file backend does on a real board (not in its SITL),
for a machine that loses power; an fsync costs ~0.2 ms of CPU and several of wall time here, so not
one per block. Behind, the worker takes everything queued in one go (fewer writes at a high
speed-up). The queue is bounded: when :data:`QUEUE_BLOCKS` blocks wait, a new one is dropped and
counted (written in the next DSF message) rather than the flight loop waiting.

A write error, a disk with less than :data:`MIN_FREE_BYTES` free (ArduPilot's 8 MB) or a log that
cannot be opened stops this log: :attr:`DataflashLog.failure` says why (the vehicle reports it:
SYS_STATUS's logging bit unhealthy, a STATUSTEXT); what was written stays readable; the next log
(next arming) tries again.
"""
from __future__ import annotations

import errno
import logging
import os
import queue
import threading
from pathlib import Path

import numpy as np

from gcs_bridge.dataflash.content import Session, dsf
from gcs_bridge.dataflash.store import LogStore

log = logging.getLogger(__name__)

QUEUE_BLOCKS = 64            # blocks (a couple of seconds of simulation time each) waiting at most
MIN_FREE_BYTES = 8 * 1024 * 1024   # ArduPilot's _free_space_min_avail
FSYNC_BYTES = 64 * 1024      # fsync after this much written (and at the log's close)


class DataflashLog:
    """Logs into ``folder`` (a :class:`gcs_bridge.dataflash.store.LogStore` of ``max_files`` logs,
    LOG_MAX_FILES). ``epoch``: UTC (s since 1970) of simulation time 0, for the GPS message's time
    (None: GPS time 0). ``disk_free`` as the store's; ``store``: the folder's store when one is made
    already (the log download serves the same one: it knows the log being written)."""

    def __init__(self, folder, max_files: int = 500, epoch: float | None = None, disk_free=None,
                 queue_blocks: int = QUEUE_BLOCKS, store: LogStore | None = None):
        self.store = store if store is not None else LogStore(folder, max_files, disk_free=disk_free)
        self.epoch = epoch
        self.failure: str | None = None
        self.failures = 0
        self.dropped = 0            # blocks dropped (queue full)
        self.blocks = 0             # blocks written
        self.number = 0             # the log being written (0: none)
        self._limit = int(queue_blocks)
        self._put = 0               # data blocks queued (counted by the flight loop's thread)
        self._taken = 0             # ... and taken (by the worker)
        self._free_min = self._limit
        self._q: queue.SimpleQueue = queue.SimpleQueue()
        self._f = None
        self._path = None
        self._session: Session | None = None
        self._armed = False
        self._discard = False
        self._bytes = 0
        self._synced = 0
        self._rows: list = []
        self._thread = threading.Thread(target=self._run, name="dataflash-writer", daemon=True)
        self._thread.start()

    # ---- the sink (the flight loop's thread) --------------------------------------------------------
    def open(self, start) -> None:
        self._q.put(("open", start))

    def write(self, items: list) -> None:
        if self._put - self._taken >= self._limit:
            self.dropped += 1
            return
        self._put += 1
        self._q.put(("data", items))

    def armed(self) -> None:
        self._q.put(("armed",))

    def close(self, t: float) -> None:
        self._q.put(("close", t))

    def shutdown(self, timeout: float = 30.0) -> None:
        """Write what is queued, close the log and stop the worker (waits at most ``timeout`` s)."""
        if self._thread.is_alive():
            self._q.put(("stop",))
            self._thread.join(timeout)

    def flush(self, timeout: float = 30.0) -> bool:
        """Wait until everything handed over so far is written (True), at most ``timeout`` s."""
        done = threading.Event()
        self._q.put(("mark", done))
        return done.wait(timeout)

    # ---- the worker ---------------------------------------------------------------------------------
    def _run(self) -> None:
        while True:
            batch = [self._q.get()]
            while True:
                try:
                    batch.append(self._q.get_nowait())
                except queue.Empty:
                    break
            out = bytearray()
            stop = False
            marks = []
            self._rows = []
            for item in batch:
                kind = item[0]
                try:
                    if kind == "data":
                        self._taken += 1
                        self._free_min = min(self._free_min, self._limit - (self._put - self._taken) - 1)
                        self._data(item[1], out)
                    elif kind == "open":
                        self._encode_rows(out)
                        self._write(out)
                        self._open(item[1], out)
                    elif kind == "close":
                        self._encode_rows(out)
                        self._write(out)
                        self._close()
                    elif kind == "armed":
                        self._on_armed()
                    elif kind == "mark":
                        marks.append(item[1])
                    elif kind == "stop":
                        stop = True
                except OSError as e:
                    out.clear()
                    self._fail(e)
                except Exception as e:          # a bug must not kill the writer silently
                    log.exception("onboard log: %s", e)
                    out.clear()
                    self._fail(e)
            try:
                self._encode_rows(out)
                self._stats(out)
                self._write(out)
            except OSError as e:
                self._fail(e)
            if stop:
                try:
                    self._close()
                except OSError as e:
                    self._fail(e)
            for m in marks:
                m.set()
            if stop:
                return

    def _open(self, start, out: bytearray) -> None:
        self._close()
        self._session = None
        self._armed, self._discard = False, bool(start.discard_unless_armed)
        params = {name: value for name, value, _ in start.params}
        n, path, f = self.store.new_log(params.get("LOG_FILE_MB_FREE", 0.0), discard=self._discard)
        self._f, self._path, self.number, self._bytes, self._synced = f, path, n, 0, 0
        self._session = Session(start, self.epoch)
        self.failure = None
        out += self._session.header()

    def _data(self, items, out: bytearray) -> None:
        """A block: its rows wait (all the rows up to the next event are encoded at once), an event
        goes out after the rows before it."""
        s = self._session
        if s is None:
            return
        for it in items:
            if it[0] == "rows":
                self._rows.append(it[1])
            else:
                self._encode_rows(out)
                out += s.event(it[1], it[2], it[3])

    def _encode_rows(self, out: bytearray) -> None:
        rows, self._rows = self._rows, []
        if rows and self._session is not None:
            out += self._session.rows(rows[0] if len(rows) == 1 else np.concatenate(rows))

    def _stats(self, out: bytearray) -> None:
        """A DSF message after what this pass wrote (ArduPilot's logging statistics)."""
        s = self._session
        if s is not None and out:
            out += dsf(s.last_t, self.dropped, self.blocks, self._bytes + len(out), max(0, self._free_min),
                       self._limit, max(0, self._limit - (self._put - self._taken)))

    def _on_armed(self) -> None:
        self._armed = True
        if self._discard and self._f is not None:
            self._discard = False
            self.store.mark(self.number)

    def _write(self, out: bytearray) -> None:
        if self._f is None or not out:
            out.clear()
            return
        if self.store.disk_free(self.store.folder) < MIN_FREE_BYTES:
            raise OSError(errno.ENOSPC, "No space left on device (less than 8 MB free)")
        data = bytes(out)
        out.clear()
        self._f.write(data)
        self._f.flush()
        self._bytes += len(data)
        self.blocks += 1
        if self._bytes - self._synced >= FSYNC_BYTES:
            os.fsync(self._f.fileno())
            self._synced = self._bytes

    def _close(self) -> None:
        f, path = self._f, self._path
        if f is None:
            return
        self._f, self._path = None, None
        self._session = None
        self.store.closed(path)
        try:
            f.flush()
            os.fsync(f.fileno())
        finally:
            f.close()
        if self._discard and not self._armed:     # LOG_DISARMED 3: never armed in it
            try:
                path.unlink()
            except OSError:
                pass

    def _fail(self, e: Exception) -> None:
        path = self._path or (Path(e.filename) if getattr(e, "filename", None) else None)
        why = f"{path.name if path is not None else 'log'}: {getattr(e, 'strerror', None) or e}"
        f, self._f, self._path = self._f, None, None
        self._session = None
        if f is not None:
            self.store.closed(path)
            try:
                f.close()
            except OSError:
                pass
        self.failure = why
        self.failures += 1
        log.warning("onboard log stopped: %s", why)
