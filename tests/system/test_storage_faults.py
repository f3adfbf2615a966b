"""Every storage failure is told to the GCS, exit stays clean, an answered parameter is on disk
(issue 30, part 7), against `slung-sitl run` in its own process with a real full disk (a 64 kB tmpfs
mounted by the test; skipped with the reason where it cannot mount one).

Before: the tlog stopped at a full disk with no STATUSTEXT and SYS_STATUS logging healthy; a flight
report's failure reached only the console; SIGTERM on a full disk ended in a traceback (exit 1) from
``tlog.close()`` and skipped the report writer's close; a kill -9 right after a burst of 50 ACKed
PARAM_SETs lost all 50."""
from __future__ import annotations

import json
import math
import struct
import subprocess
import time

import pytest
from gcs_view import GcsView
from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.params import ParamStore
from slung_sitl.testing import SitlVehicle

LOGGING = mav.MAV_SYS_STATUS_LOGGING


@pytest.fixture
def full_disk(tmp_path):
    """A 64 kB tmpfs (a disk that fills in seconds of telemetry log)."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs (root needed): {r.stderr.strip()}")
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def _logging_unhealthy(view):
    ss = [m for _, m in view.other if m.get_type() == "SYS_STATUS"]
    return ss and ss[-1].onboard_control_sensors_present & LOGGING and not ss[-1].onboard_control_sensors_health & LOGGING


def _error_text(view, start):
    return [txt for _, sev, txt in view.texts if sev == mav.MAV_SEVERITY_ERROR and txt.startswith(start)]


def test_a_full_disk_stops_the_tlog_says_so_and_sigterm_still_exits_cleanly(tmp_path, full_disk):
    vehicle = SitlVehicle(tmp_path / "state", args=["--tlog", str(full_disk / "flight.tlog")])
    vehicle.start()
    try:
        with GcsView(vehicle.port) as view:
            view.keep = {"SYS_STATUS"}
            view.wait_vehicle()
            texts = view.wait(lambda: _error_text(view, "Telemetry log stopped"), 30.0, "the tlog's STATUSTEXT")
            assert texts[0] == "Telemetry log stopped: flight.tlog: No space left on device", texts
            view.wait(lambda: _logging_unhealthy(view), 5.0, "SYS_STATUS with LOGGING unhealthy")
            c = vehicle.mavlink()                 # a flight (arm, disarm): its report is being written at exit
            c.set_mode("GUIDED")
            c.arm()
            c.disarm()
    finally:
        status = vehicle.stop(timeout=120)   # (SIGTERM; the report being written is waited for, which on
                                             # a busy machine takes longer than the kit's default 10 s)
    log = vehicle.log_text()
    assert status == 0 and "Traceback" not in log, log[-3000:]
    assert (tmp_path / "state" / "reports" / "flight-1.json").exists(), log[-2000:]


def test_a_flight_report_that_cannot_be_written_is_told_to_the_gcs(tmp_path):
    (tmp_path / "not-a-folder").write_text("a file where the report folder should be")
    vehicle = SitlVehicle(tmp_path / "state", report_dir=tmp_path / "not-a-folder" / "reports")
    vehicle.start()
    try:
        with GcsView(vehicle.port) as view:
            view.keep = {"SYS_STATUS"}
            view.wait_vehicle()
            c = vehicle.mavlink()
            c.set_mode("GUIDED")
            c.arm()
            c.disarm()
            texts = view.wait(lambda: _error_text(view, "Flight report not written"), 60.0,
                              "the report's STATUSTEXT")
            assert "Not a directory" in texts[0] or "not-a-folder" in texts[0], texts
            view.wait(lambda: _logging_unhealthy(view), 5.0, "SYS_STATUS with LOGGING unhealthy")
    finally:
        assert vehicle.stop() == 0


def _fifty_settable():
    """50 parameters that act at once and do not change the pace, each with a value other than its default."""
    out = []
    for d in ParamStore().defs:
        if d.type != "float" or d.reboot or d.name.startswith(("SIM_", "SYSID", "CTRL")) \
                or not (math.isfinite(d.min) and math.isfinite(d.max)) or d.min >= d.max:
            continue
        v = struct.unpack("<f", struct.pack("<f", d.min + 0.37 * (d.max - d.min)))[0]   # as the wire carries it
        if v != d.default and d.min <= v <= d.max:
            out.append((d.name, v))
    assert len(out) >= 50, len(out)
    return out[:50]


def test_answered_parameter_sets_survive_a_kill_9_right_after(tmp_path):
    state = tmp_path / "state"
    vehicle = SitlVehicle(state)
    vehicle.start()
    want = dict(_fifty_settable())
    try:
        with GcsView(vehicle.port) as view:
            view.keep = {"PARAM_VALUE"}
            view.wait_vehicle()
            first = time.monotonic()           # a set just before: the burst comes while a save is recent
            view.send(view.mav.param_set_encode(1, 1, b"WPNAV_SPEED", 450, mav.MAV_PARAM_TYPE_REAL32))
            view.wait(lambda: [m for t, m in view.other if t >= first and m.param_id == "WPNAV_SPEED"], 5.0,
                      "the first set's answer")
            sent = time.monotonic()
            for name, value in want.items():
                view.send(view.mav.param_set_encode(1, 1, name.encode(), value, mav.MAV_PARAM_TYPE_REAL32))

            def answered():
                got = {m.param_id: m.param_value for t, m in view.other if t >= sent and m.param_id in want}
                return len(got) == len(want) and all(got[n] == v for n, v in want.items()) and got
            view.wait(answered, 10.0, "the 50 PARAM_VALUEs")
            vehicle.proc.kill()                       # at once: kill -9
            vehicle.proc.wait(10)
    finally:
        vehicle.stop()
    saved = json.loads((state / "params.json").read_text())
    lost = {n: v for n, v in want.items() if saved.get(n) != v}
    assert not lost, f"{len(lost)} answered values not on disk: {lost}"
