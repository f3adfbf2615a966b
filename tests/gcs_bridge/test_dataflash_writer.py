"""The onboard log's writer (gcs_bridge.dataflash.writer) on real files: it never makes the flight loop
wait (a full queue drops a block and counts it: the DSF message says so, the vehicle warns), a disk
short of space or a log that cannot be opened stops the log with its reason while what was written
stays readable, the next log tries again, and a LOG_DISARMED 3 log in which the vehicle never armed
is discarded."""
from __future__ import annotations

import threading

import numpy as np
import pytest
from pymavlink import DFReader

from autopilot.modes import Mode
from autopilot.onboard_log import FAULT, OnboardLog
from autopilot.sitl import build_vehicle
from gcs_bridge.dataflash import writer as W


def _read(path) -> dict:
    r = DFReader.DFReader_binary(str(path))
    out: dict = {}
    while True:
        m = r.recv_msg()
        if m is None:
            return out
        out.setdefault(m.get_type(), []).append(m)


def _vehicle(tmp_path, **kw):
    v = build_vehicle(seed=0)
    sink = W.DataflashLog(tmp_path / "logs", **kw)
    v.onboard_log = OnboardLog(v, sink)
    return v, sink


def _arm_and_fly(v, seconds: float):
    v.advance(1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(3.0).ok
    v.advance(seconds)


def test_a_full_queue_drops_blocks_counts_them_and_the_vehicle_warns(tmp_path, monkeypatch):
    gate = threading.Event()
    slow = W.DataflashLog._data

    def held(self, items, out):          # the disk stalls: the worker waits at its first block
        gate.wait(30)
        slow(self, items, out)
    monkeypatch.setattr(W.DataflashLog, "_data", held)
    v, sink = _vehicle(tmp_path, queue_blocks=2)
    _arm_and_fly(v, 24.0)                # 8+ blocks of 2-3 s (a block ends at the run that passes 2 s;
    # a watched hover's run is up to 1 s): the worker holds the first, the queue 2
    assert sink.dropped >= 4
    texts = [e.text for e in v.drain_events()]
    assert any("block(s) of log data dropped so far: the log writer fell behind" in t for t in texts)
    assert v.armed and not v.landed      # the flight loop never waited
    gate.set()
    v.onboard_log.close()
    sink.shutdown()
    log = _read(tmp_path / "logs" / "00000001.BIN")
    assert max(m.Dp for m in log["DSF"]) == sink.dropped      # the log says how much it lost
    assert "ATT" in log


def test_a_disk_short_of_space_stops_the_log_and_the_next_log_tries_again(tmp_path):
    free = {"bytes": 1e9}
    v, sink = _vehicle(tmp_path, disk_free=lambda p: free["bytes"])
    _arm_and_fly(v, 6.0)
    assert sink.flush() and sink.failure is None
    free["bytes"] = 5e6                  # < 8 MB (ArduPilot's minimum): the next write stops the log
    v.advance(4.0)
    assert sink.flush()
    assert sink.failure == "00000001.BIN: No space left on device (less than 8 MB free)"
    v.advance(0.1)
    assert v.storage_faults[FAULT] == sink.failure
    texts = [e.text for e in v.drain_events()]
    assert texts.count(f"Logging stopped: {sink.failure}; the flight goes on") == 1
    written = (tmp_path / "logs" / "00000001.BIN").stat().st_size
    assert len(_read(tmp_path / "logs" / "00000001.BIN")["ATT"]) > 30     # what was written stays readable
    v.advance(4.0)
    assert (tmp_path / "logs" / "00000001.BIN").stat().st_size == written
    assert v.land().ok
    for _ in range(60):
        v.advance(1.0)
        if not v.armed:
            break
    free["bytes"] = 1e9                  # space again: the next flight's log opens, the fault clears
    _arm_and_fly(v, 3.0)
    assert sink.flush() and sink.failure is None and sink.number == 2
    v.advance(0.1)
    assert FAULT not in v.storage_faults
    v.onboard_log.close()
    sink.shutdown()
    assert "ATT" in _read(tmp_path / "logs" / "00000002.BIN")


def test_a_log_that_cannot_be_opened_says_why(tmp_path):
    (tmp_path / "logs").write_text("a file where the folder should be")
    v, sink = _vehicle(tmp_path)
    _arm_and_fly(v, 1.0)
    assert sink.flush()
    assert sink.failure is not None and "logs" in sink.failure
    v.advance(0.1)
    assert any(e.text.startswith("Logging stopped: ") for e in v.drain_events())
    assert v.armed
    sink.shutdown()


def test_log_disarmed_3_discards_a_log_in_which_the_vehicle_never_armed(tmp_path):
    v, sink = _vehicle(tmp_path)
    v.params.set("LOG_DISARMED", 3, persist=False)      # logging disarmed starts: a log opens
    v.advance(3.0)
    assert sink.flush() and (tmp_path / "logs" / "LASTLOG.TXT").read_bytes() == b"1D\r\n"
    v.onboard_log.close()                               # the vehicle stops without having armed
    sink.shutdown()
    assert not (tmp_path / "logs" / "00000001.BIN").exists()
    v, sink = _vehicle(tmp_path)                        # (LOG_DISARMED 3 again, and this time it arms)
    v.params.set("LOG_DISARMED", 3, persist=False)
    _arm_and_fly(v, 2.0)
    assert sink.flush()
    assert (tmp_path / "logs" / "LASTLOG.TXT").read_bytes().endswith(b"\r\n") and \
        b"D" not in (tmp_path / "logs" / "LASTLOG.TXT").read_bytes()
    v.onboard_log.close()
    sink.shutdown()
    assert (tmp_path / "logs" / f"{sink.number:08d}.BIN").exists()
