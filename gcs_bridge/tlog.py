"""Telemetry log writer in pymavlink's ``.tlog`` format: for every frame an 8-byte big-endian
timestamp (µs since the Unix epoch, wall clock) followed by the raw MAVLink frame. Readable by
``mavlogdump.py`` and MAVExplorer. The core hands frames to :meth:`TlogWriter.write`."""
from __future__ import annotations

import struct
import threading
from pathlib import Path


class TlogWriter:
    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "ab")
        self._lock = threading.Lock()
        self.frames = 0

    def write(self, wall_time: float, frame: bytes) -> None:
        if self._f is None:
            return
        with self._lock:
            self._f.write(struct.pack(">Q", max(0, int(wall_time * 1e6))) + bytes(frame))
            self.frames += 1

    def flush(self) -> None:
        with self._lock:
            if self._f is not None:
                self._f.flush()

    def close(self) -> None:
        with self._lock:
            if self._f is not None:
                self._f.close()
                self._f = None

    def __call__(self, wall_time: float, frame: bytes) -> None:
        self.write(wall_time, frame)
