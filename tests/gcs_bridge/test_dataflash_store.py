"""The log directory as ArduPilot's file backend keeps it (gcs_bridge.dataflash.store), on real files:
numbering and LASTLOG.TXT, the reuse of an empty newest log, the wrap at LOG_MAX_FILES (overwriting),
a download's list (id 1 the oldest, through the wrap), byte ranges, erase, LOG_DISARMED 3's discard
marker, LOG_FILE_MB_FREE's pruning."""
from __future__ import annotations

import pytest

from gcs_bridge.dataflash.store import LogStore


def _log(store, data: bytes = b"x", **kw):
    n, path, f = store.new_log(**kw)
    f.write(data)
    f.close()
    store.closed(path)
    return n, path


def test_logs_are_numbered_as_ardupilot_with_lastlog(tmp_path):
    s = LogStore(tmp_path / "logs")
    assert s.entries() == [] and s.last_number() == 0
    n1, p1 = _log(s, b"first")
    n2, p2 = _log(s, b"second")
    assert (n1, p1.name, n2, p2.name) == (1, "00000001.BIN", 2, "00000002.BIN")
    assert (tmp_path / "logs" / "LASTLOG.TXT").read_bytes() == b"2\r\n"
    assert [(e.id, e.number, e.size) for e in s.entries()] == [(1, 1, 5), (2, 2, 6)]
    # an empty newest log is reused (ArduPilot: a log that never got data keeps its number)
    n3, _ = _log(s, b"")
    n4, _ = _log(s, b"fourth")
    assert (n3, n4) == (3, 3) and s.read(3, 0, 100) == b"fourth"


def test_numbers_wrap_at_max_files_overwriting_the_oldest_and_the_list_stays_oldest_first(tmp_path):
    s = LogStore(tmp_path, max_files=3)
    for k in range(1, 4):
        _log(s, f"log{k}".encode())
    n, _ = _log(s, b"log4")                           # 4 > LOG_MAX_FILES: number 1 again, overwritten
    assert n == 1 and s.last_number() == 1
    es = s.entries()
    assert [(e.id, e.number) for e in es] == [(1, 2), (2, 3), (3, 1)]      # oldest (2) first, newest (1) last
    assert [s.read(e.id, 0, 10) for e in es] == [b"log2", b"log3", b"log4"]
    # a store with a smaller LOG_MAX_FILES does not list the numbers above it
    assert [e.number for e in LogStore(tmp_path, max_files=2).entries()] == [2, 1]


def test_a_download_reads_any_byte_range_and_erase_keeps_the_log_being_written(tmp_path):
    s = LogStore(tmp_path)
    _log(s, bytes(range(200)))
    assert s.read(1, 10, 5) == bytes(range(10, 15))
    assert s.read(1, 195, 90) == bytes(range(195, 200)) and s.read(1, 500, 90) == b""
    with pytest.raises(KeyError):
        s.read(7, 0, 1)
    n, path, f = s.new_log()                          # log 2 is being written
    f.write(b"live")
    f.flush()
    assert s.read(2, 0, 90) == b"live"                # readable while it is written
    assert s.erase_all() == 1
    assert [e.number for e in s.entries()] == [2] and (tmp_path / "LASTLOG.TXT").exists()
    f.close()
    s.closed(path)
    assert s.erase_all() == 1 and s.entries() == [] and not (tmp_path / "LASTLOG.TXT").exists()


def test_a_log_marked_discard_is_deleted_at_the_next_start_unless_the_vehicle_armed(tmp_path):
    s = LogStore(tmp_path)
    _log(s, b"kept")
    _log(s, b"never armed", discard=True)
    assert (tmp_path / "LASTLOG.TXT").read_bytes() == b"2D\r\n"
    again = LogStore(tmp_path)
    assert [e.number for e in again.entries()] == [1]
    _, p = _log(again, b"armed", discard=True)
    again.mark(again.last_number())                   # the vehicle armed: the log is kept
    assert [e.number for e in LogStore(tmp_path).entries()] == [1, 2]


def test_the_oldest_logs_go_when_the_disk_is_short_of_log_file_mb_free(tmp_path):
    # the disk's free space grows by 0.6 MB with each log deleted: 1.0 MB with the four logs there
    s = LogStore(tmp_path, disk_free=lambda p: (1.0 + 0.6 * (4 - len(list(tmp_path.glob("*.BIN"))))) * 1e6)
    for _ in range(4):
        _log(s, b"x" * 10)
    assert s.prune(0.5) == []                         # enough free: nothing deleted
    assert [p.name for p in s.prune(2.0)] == ["00000001.BIN", "00000002.BIN"]   # oldest first, until 2.2 MB
    assert [e.number for e in s.entries()] == [3, 4]
    n, path, f = s.new_log(min_free_mb=100.0)         # all go, then the new one opens (never pruned)
    f.close()
    assert [e.number for e in s.entries()] == [n] == [4]   # (the newest number, now empty, is reused)
