"""The log directory (``STATE_DIR/logs``) as ArduPilot's file backend keeps it
(``libraries/AP_Logger/AP_Logger_File.cpp``): logs ``00000001.BIN`` .. numbered up to LOG_MAX_FILES and
then from 1 again (the old file is overwritten), ``LASTLOG.TXT`` holding the newest number (``ND``: the
log is discarded at the next start unless the vehicle arms, LOG_DISARMED 3); an empty newest log is
reused; at a log's start the oldest logs are deleted while the disk has less free space than
LOG_FILE_MB_FREE.

For a log download (LOG_REQUEST_LIST / LOG_REQUEST_DATA / LOG_ERASE: :mod:`gcs_bridge.log_server`;
MAVLink FTP ``/APM/LOGS``: :mod:`gcs_bridge.ftp_files`) the store answers :meth:`LogStore.entries`
(ArduPilot's list: id 1 is the oldest log, then in number order through the wrap), :meth:`LogStore.open`
(a log as a :class:`FileView`: any byte range, of a log being written too), :meth:`LogStore.files`
(what the folder shows) and :meth:`LogStore.erase_all`; a protocol server needs nothing else.
"""
from __future__ import annotations

import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

from mission.fileio import atomic_write_text, remove_stale_temporaries

LASTLOG = "LASTLOG.TXT"
_NAME = re.compile(r"^(\d{1,8})\.BIN$")
MB = 1_000_000


class FileView:
    """A real file as a read-only buffer of the size it had when opened: ``len()``, and slices read
    with ``pread`` (a file that shrinks or is deleted meanwhile reads short or as it was, never faults as
    an ``mmap`` of a truncated file would). ``OSError`` if it cannot be opened; :meth:`close` (or
    ``with``) gives the descriptor back."""

    def __init__(self, path):
        self._fd = os.open(path, os.O_RDONLY)
        self.size = os.fstat(self._fd).st_size

    def __len__(self) -> int:
        return self.size

    def __getitem__(self, key) -> bytes:
        if not isinstance(key, slice) or key.step not in (None, 1):
            raise TypeError("a FileView is read by slices")
        start, stop, _ = key.indices(self.size)
        if stop <= start or self._fd < 0:
            return b""
        return os.pread(self._fd, stop - start, start)

    def close(self) -> None:
        fd, self._fd = self._fd, -1
        if fd >= 0:
            os.close(fd)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except OSError:
            pass


@dataclass(frozen=True)
class LogEntry:
    """One log as a download lists it: ``id`` (1 = the oldest), its file number, size (bytes) and
    time (UTC s since 1970: the file's modification time, as ArduPilot's LOG_ENTRY; 0 unknown)."""

    id: int
    number: int
    size: int
    time_utc: int
    path: Path


class LogStore:
    """The logs in ``folder`` (created when the first log opens), numbered 1..``max_files``;
    ``disk_free(folder)`` gives the free bytes (replaceable for tests)."""

    def __init__(self, folder: str | Path, max_files: int = 500, disk_free=None):
        self.folder = Path(folder)
        self.max_files = max(2, int(max_files))
        self.disk_free = disk_free or (lambda p: shutil.disk_usage(p).free)
        self.writing: Path | None = None      # the log being written (never pruned nor erased)
        remove_stale_temporaries(self.folder)
        n, discard = self._lastlog()
        if discard and n:
            try:
                self.path(n).unlink()             # LOG_DISARMED 3: the last log never saw an arm
            except OSError:
                pass

    def path(self, number: int) -> Path:
        return self.folder / f"{int(number):08d}.BIN"

    # ---- LASTLOG.TXT ---------------------------------------------------------------------------
    def _lastlog(self) -> tuple[int, bool]:
        try:
            text = (self.folder / LASTLOG).read_text(encoding="ascii", errors="replace").strip()
        except OSError:
            return 0, False
        m = re.match(r"(\d+)(D?)", text)
        return (int(m.group(1)), m.group(2) == "D") if m else (0, False)

    def last_number(self) -> int:
        """The newest log's number (0: none)."""
        return self._lastlog()[0]

    def mark(self, number: int, discard: bool = False) -> None:
        """``LASTLOG.TXT`` := ``number`` (with ArduPilot's ``D`` discard marker), atomically."""
        atomic_write_text(self.folder / LASTLOG, f"{int(number)}{'D' if discard else ''}\r\n")

    # ---- a new log --------------------------------------------------------------------------------
    def new_log(self, min_free_mb: float = 0.0, discard: bool = False):
        """Open the next log for writing (an open binary file); ``LASTLOG.TXT`` names it. The oldest
        logs are deleted first while the disk has less than ``min_free_mb`` MB free. OSError if it
        cannot be opened."""
        self.folder.mkdir(parents=True, exist_ok=True)
        self.prune(min_free_mb)
        n = self.last_number()
        if n == 0 or self._size(n) > 0:
            n += 1
        if n > self.max_files:
            n = 1
        path = self.path(n)
        f = open(path, "wb")                 # (a wrapped number overwrites the old log, as ArduPilot)
        try:
            self.mark(n, discard)
        except BaseException:
            f.close()
            raise
        self.writing = path
        return n, path, f

    def prune(self, min_free_mb: float) -> list[Path]:
        """Delete the oldest logs while the disk has less than ``min_free_mb`` MB free (never the one
        being written); returns what was deleted."""
        removed: list[Path] = []
        if min_free_mb <= 0:
            return removed
        for e in self.entries():
            try:
                if self.disk_free(self.folder) >= min_free_mb * MB:
                    break
            except OSError:
                break
            if e.path == self.writing:
                continue
            try:
                e.path.unlink()
                removed.append(e.path)
            except OSError:
                pass
        return removed

    def closed(self, path: Path) -> None:
        if self.writing == path:
            self.writing = None

    # ---- what a download needs ----------------------------------------------------------------------
    def _numbers(self) -> list[int]:
        try:
            names = os.listdir(self.folder)
        except OSError:
            return []
        out = []
        for name in names:
            m = _NAME.match(name)
            if m and 1 <= int(m.group(1)) <= self.max_files:
                out.append(int(m.group(1)))
        return sorted(out)

    def _size(self, number: int) -> int:
        try:
            return self.path(number).stat().st_size
        except OSError:
            return 0

    def entries(self) -> list[LogEntry]:
        """The logs, oldest first (ArduPilot's order: the numbers after the newest, which a wrap left,
        then 1 .. the newest), with ids 1, 2, ..."""
        nums = self._numbers()
        last = self.last_number()
        order = [n for n in nums if n > last] + [n for n in nums if n <= last]
        out = []
        for i, n in enumerate(order, start=1):
            p = self.path(n)
            try:
                st = p.stat()
            except OSError:
                continue
            out.append(LogEntry(i, n, int(st.st_size), int(st.st_mtime), p))
        return out

    def open(self, log_id: int) -> tuple[LogEntry, FileView]:
        """Log ``log_id`` (of :meth:`entries`) and its contents as they are now (a :class:`FileView`:
        close it). KeyError: no such log (also: it went meanwhile)."""
        for e in self.entries():
            if e.id == log_id:
                try:
                    return e, FileView(e.path)
                except OSError:
                    break
        raise KeyError(log_id)

    def read(self, log_id: int, offset: int, count: int) -> bytes:
        """``count`` bytes of log ``log_id`` from ``offset`` (fewer at its end, none past it).
        KeyError: no such log."""
        _, view = self.open(log_id)
        with view:
            offset = max(0, int(offset))
            return view[offset:offset + max(0, int(count))]

    def files(self) -> list[tuple[str, Path]]:
        """What the folder holds for a GCS to see (MAVLink FTP ``/APM/LOGS``): the logs in number order,
        then ``LASTLOG.TXT``, as (name, path)."""
        out = [(self.path(n).name, self.path(n)) for n in self._numbers()]
        last = self.folder / LASTLOG
        return out + ([(LASTLOG, last)] if last.is_file() else [])

    def erase_all(self) -> int:
        """Delete every log but the one being written, and ``LASTLOG.TXT`` when nothing is; returns how
        many were deleted."""
        n = 0
        for e in self.entries():
            if e.path == self.writing:
                continue
            try:
                e.path.unlink()
                n += 1
            except OSError:
                pass
        if self.writing is None:
            try:
                (self.folder / LASTLOG).unlink()
            except OSError:
                pass
        return n
