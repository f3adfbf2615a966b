"""Onboard logs (issue 27, parts 1 and 3), with a real ``slung-sitl run`` over real UDP and the real
files it writes in ``STATE_DIR/logs``: pymavlink's DFReader and ``mavlogdump.py`` read a flight's log
with no error, and its ATT, GPS, MODE and SLNG agree with what the bridge sent at the same instants
(ATTITUDE, GLOBAL_POSITION_INT, HEARTBEAT, NAMED_VALUE_FLOAT "tension"); a ``kill -9`` in flight leaves
a log readable up to its last block, whole messages only; a write error (a file-size limit) stops the
log with SYS_STATUS's logging bit unhealthy and a STATUSTEXT while the flight goes on and the partial
log stays readable; logs are numbered and rotate as ArduPilot's (LOG_MAX_FILES, LOG_FILE_DSRMROT)."""
from __future__ import annotations

import math
import os
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink import DFReader, mavutil

from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from slung_sitl.run import attach_onboard_log, detach_onboard_log
from slung_sitl.testing.vehicle import SitlVehicle

mav = mavutil.mavlink
MAVLOGDUMP = Path(sys.executable).with_name("mavlogdump.py")


def _messages(path) -> dict:
    """Every message of the log at ``path`` by type (DFReader: MAVExplorer's and mavlogdump's reader)."""
    r = DFReader.DFReader_binary(str(path))
    out: dict = {}
    while True:
        m = r.recv_msg()
        if m is None:
            return out
        out.setdefault(m.get_type(), []).append(m)


def _walk(path) -> int:
    """Bytes of ``path`` that are whole messages, walked with the lengths its FMT messages give."""
    data = Path(path).read_bytes()
    lengths = {128: 89}
    ofs = 0
    while ofs + 3 <= len(data):
        assert data[ofs:ofs + 2] == b"\xa3\x95", f"no message header at byte {ofs}"
        t = data[ofs + 2]
        n = lengths[t]
        if ofs + n > len(data):
            break
        if t == 128:
            typ, length = struct.unpack_from("<BB", data, ofs + 3)
            lengths[typ] = length
        ofs += n
    return ofs


def _by_ms(msgs, field="time_boot_ms") -> dict:
    return {int(getattr(m, field)): m for m in msgs}


def _near(log_msgs, tel: dict, since: float = 0.0, ms_of=lambda m: m.TimeUS / 1000.0):
    """(log message, telemetry message) pairs at the same instant (within a millisecond), from ``since`` s."""
    out = []
    for m in log_msgs:
        if m.TimeUS < since * 1e6:
            continue
        ms = ms_of(m)
        for k in (math.floor(ms), math.floor(ms) - 1, math.ceil(ms)):
            if k in tel and abs(k - ms) <= 1.0:
                out.append((m, tel[k]))
                break
    return out


def test_a_flights_log_reads_without_error_and_agrees_with_the_telemetry(tmp_path):
    seen: dict = {"ATTITUDE": [], "GLOBAL_POSITION_INT": [], "tension": [], "modes": []}

    def record(m):
        t = m.get_type()
        if t in ("ATTITUDE", "GLOBAL_POSITION_INT") and m.get_srcSystem() == 1:
            seen[t].append(m)
        elif t == "NAMED_VALUE_FLOAT" and m.name == "tension":
            seen["tension"].append(m)
        elif t == "HEARTBEAT" and m.get_srcSystem() == 1 and m.autopilot != mav.MAV_AUTOPILOT_INVALID:
            if not seen["modes"] or seen["modes"][-1] != m.custom_mode:
                seen["modes"].append(m.custom_mode)

    # at speed-up 1 the telemetry goes out on the 0.1 s grid the log's 10 Hz messages sit on
    with SitlVehicle(tmp_path, speedup=1) as v:
        c = v.mavlink()
        c.on_message = record
        c.takeoff(4.0)
        # (from here on: at the take-off command the controller takes a fresh measurement, which the
        # telemetry snapshot of that instant, taken before the command, does not show yet)
        t_airborne = c.sim_time
        c.fly_to(3.0, 2.0, 4.0, timeout=60.0)
        c.set_mode("LAND")
        c.wait_landed(timeout=120.0)
    logs = tmp_path / "logs"
    assert sorted(p.name for p in logs.iterdir()) == ["00000001.BIN", "LASTLOG.TXT"]
    assert (logs / "LASTLOG.TXT").read_bytes() == b"1\r\n"
    path = logs / "00000001.BIN"
    assert _walk(path) == path.stat().st_size                # whole messages only, nothing else
    log = _messages(path)
    for name in ("FMT", "FMTU", "UNIT", "MULT", "PARM", "MSG", "MODE", "EV", "ATT", "RATE", "CTUN", "PSCN", "PSCE",
                 "PSCD", "GPS", "IMU", "BARO", "BAT", "MOTB", "RCIN", "RCOU", "ORGN", "POS", "XKF1", "SLNG",
                 "WCUR", "ADRC"):
        assert name in log, f"no {name} in the log"
    assert {m.Name for m in log["PARM"]} >= {"LOG_BITMASK", "WPNAV_SPEED", "CTRL_TYPE"}
    assert log["MSG"][0].Message.startswith("ArduCopter V4.5.7")
    # rates as ArduCopter's defaults: ATT 10 Hz, IMU 25 Hz, GPS 5 Hz
    span = (log["ATT"][-1].TimeUS - log["ATT"][0].TimeUS) / 1e6
    assert len(log["ATT"]) == pytest.approx(10 * span, abs=2)
    assert len(log["IMU"]) == pytest.approx(25 * span, abs=3) and len(log["GPS"]) == pytest.approx(5 * span, abs=2)
    # ATT: ArduPilot's frame and units (deg, heading 0..360) = ATTITUDE's (rad, NED) at the same instant
    pairs = _near(log["ATT"], _by_ms(seen["ATTITUDE"]), t_airborne)
    assert len(pairs) >= 30
    for a, m in pairs:
        assert a.Roll == pytest.approx(math.degrees(m.roll), abs=2e-3)
        assert a.Pitch == pytest.approx(math.degrees(m.pitch), abs=2e-3)
        assert (a.Yaw - math.degrees(m.yaw)) % 360.0 == pytest.approx(0.0, abs=2e-3) or \
            (a.Yaw - math.degrees(m.yaw)) % 360.0 == pytest.approx(360.0, abs=2e-3)
    # GPS: the position GLOBAL_POSITION_INT says (degE7, mm AMSL)
    pairs = _near(log["GPS"], _by_ms(seen["GLOBAL_POSITION_INT"]), t_airborne)
    assert len(pairs) >= 15
    for g, m in pairs:
        assert g.Lat == pytest.approx(m.lat * 1e-7, abs=1.5e-7) and g.Lng == pytest.approx(m.lon * 1e-7, abs=1.5e-7)
        assert g.Alt == pytest.approx(m.alt / 1000.0, abs=0.011)
    # SLNG.Tens: NAMED_VALUE_FLOAT "tension", the canister's sensor. The telemetry snapshot pairs the
    # estimate of its instant with the plant's outputs of the navigation tick before (autopilot.snapshot:
    # "truth", up to 20 ms older at this pace), the log each row with its own instant's: they agree to
    # what the tension changes in one navigation period (tests/gcs_bridge/test_dataflash_content.py
    # holds SLNG.Tens to the plant's own value at the row's instant exactly)
    pairs = _near(log["SLNG"], _by_ms(seen["tension"]), t_airborne)
    assert len(pairs) >= 8 and sum(m.value > 0.5 for _, m in pairs) >= 5    # (it carried the canister)
    for s, m in pairs:
        assert s.Tens == pytest.approx(m.value, abs=0.1)
    # MODE: the modes the heartbeats showed while armed (GUIDED at the start, then LAND)
    assert [m.Mode for m in log["MODE"]] == seen["modes"][seen["modes"].index(4):] == [4, 9]
    assert [e.Id for e in log["EV"]][:2] == [10, 28] and log["EV"][-1].Id == 11    # armed, airborne .. disarmed
    # mavlogdump.py (pymavlink's tool) reads it with no error
    out = subprocess.run([sys.executable, str(MAVLOGDUMP), "--types", "ATT,GPS,MODE", str(path)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert sum(" ATT " in x for x in lines) == len(log["ATT"]) and sum(" MODE " in x for x in lines) == 2
    assert "bad header" not in out.stderr and "Skipped" not in out.stderr


def _log_size(path: Path) -> int:
    try:
        return path.stat().st_size
    except OSError:
        return 0


def test_kill_9_in_flight_leaves_the_log_readable_up_to_its_last_block(tmp_path):
    v = SitlVehicle(tmp_path, speedup=2).start()
    try:
        c = v.mavlink()
        c.takeoff(4.0)
        path = tmp_path / "logs" / "00000001.BIN"
        header = _log_size(path)
        deadline = time.monotonic() + 60.0
        while _log_size(path) < header + 60_000 and time.monotonic() < deadline:   # several blocks written
            c.sleep(1.0)
        t_kill = c.sim_time
        v.proc.kill()                                        # SIGKILL: no chance to close anything
        v.proc.wait(10)
    finally:
        v.stop()
    size = path.stat().st_size
    assert size > header + 60_000
    assert _walk(path) == size                               # the file ends at a message's end
    log = _messages(path)
    att = log["ATT"]
    assert len(att) > 50 and att[-1].TimeUS / 1e6 > t_kill - 6.0   # lost at most the block being handed over
    assert all(b.TimeUS > a.TimeUS for a, b in zip(att, att[1:]))


_LIMIT = "import os, resource, sys; resource.setrlimit(resource.RLIMIT_FSIZE, ({n}, {n})); " \
         "os.execv(sys.executable, [sys.executable] + sys.argv[1:])"


class _FileSizeLimited(SitlVehicle):
    """``slung-sitl run`` whose files may not grow beyond ``limit`` bytes (RLIMIT_FSIZE: a write past
    it fails with EFBIG, as a full disk's fails with ENOSPC)."""

    def __init__(self, *a, limit: int, **kw):
        super().__init__(*a, **kw)
        self.limit = limit

    def command_line(self, *a):
        cmd = super().command_line(*a)
        return [cmd[0], "-c", _LIMIT.format(n=self.limit)] + cmd[1:]


def test_a_write_error_stops_the_log_with_the_health_bit_and_a_statustext_and_the_flight_goes_on(tmp_path):
    bit = mav.MAV_SYS_STATUS_LOGGING
    with _FileSizeLimited(tmp_path, speedup=2, limit=90_000) as v:
        c = v.mavlink()
        ss = c.wait_for("SYS_STATUS", {"SYS_STATUS"}, timeout=5.0)
        assert ss.onboard_control_sensors_present & bit and ss.onboard_control_sensors_health & bit
        c.takeoff(4.0)
        text = c.wait_statustext(r"^Logging stopped: 00000001\.BIN: File too large", timeout=120.0)
        assert "the flight goes on" in text
        ss = c.wait_for("SYS_STATUS with the logging bit unhealthy", {"SYS_STATUS"},
                        lambda m: not (m.onboard_control_sensors_health & bit), timeout=5.0)
        assert ss.onboard_control_sensors_present & bit and ss.onboard_control_sensors_enabled & bit
        c.fly_to(3.0, 0.0, 4.0, timeout=60.0)                # the flight goes on
        c.set_mode("LAND")
        c.wait_landed(timeout=120.0)
        assert v.alive
        assert sum("Logging stopped" in x[2] for x in c.texts) == 1     # said once
    path = tmp_path / "logs" / "00000001.BIN"
    size = path.stat().st_size
    assert 30_000 < size <= 90_000
    log = _messages(path)                                    # the partial log stays readable
    assert len(log["ATT"]) > 20 and "PARM" in log


def test_logs_rotate_at_log_max_files_and_one_per_flight_unless_dsrmrot_is_0(tmp_path):
    def flights(n, folder, **params):
        v = build_vehicle(seed=0)
        for k, x in params.items():
            v.params.set(k, x, persist=False)
        sink = attach_onboard_log(v, folder)
        sink.store.max_files = 2                             # (LOG_MAX_FILES is read at start)
        for _ in range(n):
            v.advance(1.0)
            assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(3.0).ok
            v.advance(6.0)
            assert v.land().ok
            for _ in range(40):
                v.advance(1.0)
                if not v.armed:
                    break
            v.advance(1.0)
        detach_onboard_log(v, sink)
        return sorted(p.name for p in Path(folder).iterdir())

    assert flights(3, tmp_path / "a") == ["00000001.BIN", "00000002.BIN", "LASTLOG.TXT"]
    assert (tmp_path / "a" / "LASTLOG.TXT").read_bytes() == b"1\r\n"     # the third overwrote the first
    first = _messages(tmp_path / "a" / "00000001.BIN")
    second = _messages(tmp_path / "a" / "00000002.BIN")
    assert first["ATT"][0].TimeUS > second["ATT"][-1].TimeUS              # log 1 is now the newest flight
    assert flights(2, tmp_path / "b", LOG_FILE_DSRMROT=0) == ["00000001.BIN", "LASTLOG.TXT"]
    both = _messages(tmp_path / "b" / "00000001.BIN")
    assert [e.Id for e in both["EV"]].count(10) == 2                      # two armings, one log
