"""Telemetry log writer in pymavlink's ``.tlog`` format: for every frame an 8-byte big-endian
timestamp (µs since the Unix epoch, wall clock) followed by the raw MAVLink frame. Readable by
``mavlogdump.py`` and MAVExplorer. The core hands frames to :meth:`TlogWriter.write`.

A write that fails (a full disk) stops the log for good (what was buffered is lost; a log that
resumed would have a hole) and is told once to ``on_fault(why)`` (the runner makes it the vehicle's
storage health: SYS_STATUS's LOGGING bit and a STATUSTEXT); nothing raises into the link, nor out
of :meth:`TlogWriter.close`."""
from __future__ import annotations

import logging
import struct
import threading
from pathlib import Path

log = logging.getLogger(__name__)


class TlogWriter:
    def __init__(self, path: str | Path, on_fault=None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "ab")
        self._lock = threading.Lock()
        self.frames = 0
        self.error: str | None = None
        self.on_fault = on_fault

    def _failed(self, e: OSError) -> None:
        """Stop the log after ``e`` (under the lock); say why once."""
        self.error = f"{self.path.name}: {e.strerror or e}"
        f, self._f = self._f, None
        try:
            if f is not None:
                f.close()
        except OSError:
            pass                               # the buffer that could not be written is gone
        log.error("telemetry log stopped: %s", self.error)
        if self.on_fault is not None:
            try:
                self.on_fault(self.error)
            except Exception:
                pass

    def write(self, wall_time: float, frame: bytes) -> None:
        if self._f is None:
            return
        with self._lock:
            if self._f is None:
                return
            try:
                self._f.write(struct.pack(">Q", max(0, int(wall_time * 1e6))) + bytes(frame))
            except OSError as e:
                self._failed(e)
                return
            self.frames += 1

    def flush(self) -> None:
        with self._lock:
            if self._f is not None:
                try:
                    self._f.flush()
                except OSError as e:
                    self._failed(e)

    def close(self) -> None:
        with self._lock:
            if self._f is not None:
                try:
                    self._f.close()
                except OSError as e:
                    self._f = None
                    self.error = f"{self.path.name}: {e.strerror or e}"
                    log.error("telemetry log not completed: %s", self.error)
                self._f = None

    def __call__(self, wall_time: float, frame: bytes) -> None:
        self.write(wall_time, frame)
