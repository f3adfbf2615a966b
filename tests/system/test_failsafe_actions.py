"""The failsafes' ArduCopter 4.5 values and options on the flying vehicle: FS_GCS_ENABLE 0..7 and
BATT_FS_*_ACT 0..7 with their meanings (SMART_RTL without a path (SRTL_POINTS 0) and AUTO_RTL without
a landing sequence are refused, so their fallbacks fly, with ArduCopter's words), FS_OPTIONS (continue in a pilot-controlled mode, in AUTO, a landing), the
RTL's RTL_ALT_FINAL and FS_CRASH_CHECK. Sim time only."""
from __future__ import annotations

import pytest

from autopilot.interface import PositionTarget
from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from test_vehicle import fly_until, texts


def flying(tmp_path, alt=5.0, **params):
    v = build_vehicle(controller="pid", state_dir=tmp_path)
    for k, val in params.items():
        v.params.set(k, val, persist=False)
    v.advance(1.5)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(alt).ok
    assert fly_until(v, lambda v: v.flight.phase == "hold", 20), "take-off never completed"
    v.gcs_heartbeat(255)
    v.drain_events()
    return v


@pytest.mark.parametrize("enable,mode,fallback,points", [
    (2, Mode.RTL, None, 300),                                   # ArduCopter 4.x: "continue in AUTO" became RTL
    (3, Mode.SMART_RTL, None, 300),                             # the path flown since arming
    (3, Mode.RTL, "SmartRTL Unavailable, Trying RTL Mode", 0),  # no path (SRTL_POINTS 0)
    (4, Mode.LAND, "SmartRTL Unavailable, Using Land Mode", 0),
    (5, Mode.LAND, None, 300),
    (6, Mode.RTL, "Trying RTL Mode", 300),                      # AUTO_RTL needs a DO_LAND_START: refused here
    (7, Mode.BRAKE, None, 300),
])
def test_fs_gcs_enable_values_fly_arducopters_action_and_fallback(enable, mode, fallback, points, tmp_path):
    v = flying(tmp_path, FS_GCS_ENABLE=enable, SRTL_POINTS=points)
    v.gcs_link_lost()
    msgs = texts(v)
    assert v.mode == mode, msgs
    assert any(m.startswith("Failsafe: GCS link lost: ") for m in msgs), msgs
    assert (fallback in msgs) if fallback else not any("Unavailable" in m or m.startswith("Trying") for m in msgs)


def test_gcs_loss_in_a_pilot_controlled_mode_follows_fs_options(tmp_path):
    """FS_OPTIONS 16 (ArduCopter's default): a GCS loss in LOITER carries on; without it, RTL."""
    v = flying(tmp_path / "a")
    assert v.set_mode(Mode.LOITER).ok
    v.gcs_link_lost()
    assert v.mode == Mode.LOITER
    assert "Failsafe: GCS link lost: continuing in LOITER (FS_OPTIONS: pilot-controlled mode)" in texts(v)
    v = flying(tmp_path / "b", FS_OPTIONS=0)
    assert v.set_mode(Mode.LOITER).ok
    v.gcs_link_lost()
    assert v.mode == Mode.RTL


@pytest.mark.parametrize("options,mode", [(16, Mode.RTL), (16 | 8, Mode.LAND)])
def test_a_landing_goes_on_only_with_fs_options_8(options, mode, tmp_path):
    v = flying(tmp_path, alt=8.0, FS_OPTIONS=options)
    assert v.land().ok
    assert fly_until(v, lambda v: v.telemetry().pos_enu[2] - v.home[2] < 6.0, 20)
    v.gcs_link_lost()
    assert v.mode == mode and v.armed


def test_battery_terminate_stops_the_motors_in_flight(tmp_path):
    v = flying(tmp_path, BATT_FS_LOW_ACT=5)
    used = v.telemetry().battery_consumed_mah
    v.params.set("BATT_LOW_MAH", v.params["BATT_CAPACITY"] - used + 1.0, persist=False)
    v.advance(2 * v.nav_dt)
    msgs = texts(v)
    assert not v.armed and not v.landed
    assert any(m.startswith("Failsafe: battery") and m.endswith(": TERMINATE: motors stopped") for m in msgs), msgs
    assert "Disarming motors (failsafe: terminate)" in msgs


def test_rtl_alt_final_ends_the_rtl_hovering_over_home(tmp_path):
    v = flying(tmp_path, RTL_ALT_FINAL=300, RTL_LOIT_TIME=0, RTL_ALT=800)
    h = v.home
    assert v.set_position_target(PositionTarget(pos_enu=(h[0] + 10.0, h[1], h[2] + 5.0))).ok
    v.advance(10.0)
    assert v.rtl().ok
    assert fly_until(v, lambda v: v.flight.phase == "rtl_final", 60)
    assert "RTL: descending to RTL_ALT_FINAL 3.0 m above home" in texts(v)
    v.advance(20.0)                                     # and stays there: no landing
    pos = v.telemetry().pos_enu
    assert v.armed and not v.landed and v.mode == Mode.RTL and v.flight.phase == "rtl_final"
    assert abs(pos[2] - h[2] - 3.0) < 0.3 and abs(pos[0] - h[0]) < 0.5 and abs(pos[1] - h[1]) < 0.5


def test_rtl_alt_final_zero_lands(tmp_path):
    v = flying(tmp_path, RTL_LOIT_TIME=0)
    assert v.rtl().ok
    assert fly_until(v, lambda v: not v.armed, 90)
    assert "RTL: landing at home" in texts(v)
