"""Fault injection flown end to end: ``slung-sitl run`` in its own process (the test kit's ``sitl``
fixture), the faults set as a GCS would (PARAM_SET of SIM_*, ``sitl.inject``, MAV_CMD_INJECT_FAILURE) or
by a fault file (the marker's ``faults``: ``--faults``), and what a ground station reads checked: the
STATUSTEXTs, HEARTBEAT's mode and system status, GPS_RAW_INT, EKF_STATUS_REPORT, SYS_STATUS,
BATTERY_STATUS, WIND, the canister's NAMED_VALUE_FLOATs (sent by the vehicle) and its own GLOBAL_POSITION_INT
(its system), and the flight report."""
from __future__ import annotations

import math
import subprocess
import sys

import pytest

from mission.builtin import builtin_mission_items
from mission.items import Cmd, MissionItem
from slung_sitl.testing import mavlink
from slung_sitl.testing.link import SitlError

GPS_BIT = mavlink.MAV_SYS_STATUS_SENSOR_GPS


def _since(c) -> float:
    return c.sim_time or 0.0


def _fly_and_hold(c, alt=6.0, north=0.0, east=0.0):
    c.takeoff(alt)
    if north or east:
        c.fly_to(north, east, alt)


# ---- the GPS ----------------------------------------------------------------------------------------
def test_gps_off_in_loiter_lands_with_arducopters_texts(sitl):
    """SIM_GPS_DISABLE in LOITER: at once GPS_RAW_INT has no fix (3 satellites, SITL's), SYS_STATUS the GPS
    unhealthy; the estimate dead-reckons; 7 s on EKF_STATUS_REPORT loses POS_HORIZ_ABS, 1 s after that
    "EKF variance" and "EKF Failsafe: changed to LAND Mode": the vehicle lands (level, without a position)
    and disarms; on the ground LOITER is refused, arming in it is refused with "Need 3D Fix"."""
    c = sitl.mavlink()
    _fly_and_hold(c)
    c.set_mode("LOITER")
    t0 = _since(c)
    assert sitl.inject("gps", "off") == {"SIM_GPS_DISABLE": 1}
    m = c.wait_for("GPS_RAW_INT without a fix", {"GPS_RAW_INT"}, lambda m: m.fix_type <= 1, 3)
    assert m.satellites_visible == 3 and m.eph == 65535
    c.wait_for("SYS_STATUS with the GPS unhealthy", {"SYS_STATUS"},
               lambda m: not m.onboard_control_sensors_health & GPS_BIT and m.onboard_control_sensors_present & GPS_BIT, 3)
    ek = c.wait_for("EKF_STATUS_REPORT still with POS_HORIZ_ABS", {"EKF_STATUS_REPORT"}, None, 3)
    assert ek.flags & mavlink.EKF_POS_HORIZ_ABS                 # (dead reckoning: 7 s before it times out)
    ek = c.wait_for("EKF_STATUS_REPORT without POS_HORIZ_ABS", {"EKF_STATUS_REPORT"},
                    lambda m: not m.flags & mavlink.EKF_POS_HORIZ_ABS, 15)
    assert ek.flags & mavlink.EKF_ATTITUDE
    c.wait_statustext(r"^EKF variance$", 5, since=t0)
    c.wait_statustext(r"^EKF Failsafe: changed to LAND Mode$", 5, since=t0)
    c.wait_mode("LAND", 5)
    hb = c.wait_for("HEARTBEAT CRITICAL", {"HEARTBEAT"}, lambda m: m.system_status == mavlink.MAV_STATE_CRITICAL, 3)
    assert hb.custom_mode == 9
    c.wait_landed(timeout=60)
    rep = sitl.report()                        # (the vehicle's clock: flat out, the GCS's view lags it)
    t_set = next(f["t"] for f in rep["faults"] if f.get("param") == "SIM_GPS_DISABLE")
    t_trip = next(f["t"] for f in rep["failsafes"] if f["name"] == "ekf")
    assert 7.8 <= t_trip - t_set <= 8.3                         # 7 s to the timeout, 10 checks at 10 Hz
    assert {"param": "SIM_GPS_DISABLE", "value": 1.0} in [{k: f[k] for k in ("param", "value")} for f in rep["faults"]
                                                          if "param" in f]
    with pytest.raises(SitlError, match="requires position"):
        c.set_mode("LOITER")
    c.set_mode("ALT_HOLD")
    c.arm()                                                    # ALT_HOLD needs no position
    c.disarm()


@pytest.mark.sitl(faults=[{"mode": "LOITER", "after": 3, "gps_glitch": {"lat": 0.0003}}])
def test_a_gps_glitch_from_the_fault_file_is_rejected_then_followed(sitl):
    """33 m north (SIM_GPS_GLITCH_X 0.0003 deg) 3 s into LOITER: GPS_RAW_INT reads 33 m north of the
    estimate (GLOBAL_POSITION_INT), the position test ratio passes 1, EKF_GPS_GLITCHING and "GPS Glitch";
    the EKF failsafe does not trip (the position alone); 10 s on the filter resets onto the GPS: the
    estimate jumps north and LOITER flies the vehicle 33 m south."""
    c = sitl.mavlink()
    _fly_and_hold(c)
    c.set_mode("LOITER")
    t0 = _since(c)
    c.wait_statustext(r"^SIM: SIM_GPS_GLITCH_X 0.0003 \(fault file .*faults.yaml #0\)$", 10, since=t0)
    c.wait_statustext(r"^GPS Glitch$", 5, since=t0)
    ek = c.wait_for("EKF_STATUS_REPORT glitching", {"EKF_STATUS_REPORT"},
                    lambda m: m.flags & mavlink.EKF_GPS_GLITCHING and m.pos_horiz_variance > 1.0, 3)
    assert ek.flags & mavlink.EKF_POS_HORIZ_ABS
    gps = c.wait_for("GPS_RAW_INT", {"GPS_RAW_INT"}, None, 2)
    pos = c.wait_for("GLOBAL_POSITION_INT", {"GLOBAL_POSITION_INT"}, None, 2)
    north = (gps.lat - pos.lat) * 1e-7 * 111_200.0
    assert 28.0 < north < 38.0 and gps.fix_type == 3
    jumped = c.wait_for("the estimate reset onto the glitched GPS", {"GLOBAL_POSITION_INT"},
                        lambda m: (m.lat - pos.lat) * 1e-7 * 111_200.0 > 20.0, 15)
    assert jumped
    assert not any(t == "EKF variance" for ts, _sev, t in c.texts if ts >= t0)


def test_prearm_refuses_a_gps_with_too_few_satellites(sitl):
    c = sitl.mavlink()
    c.set_param("SIM_GPS_NUMSATS", 5)
    c.set_param("SIM_GPS_HDOP", 1.21)
    c.sleep(1.0)
    with pytest.raises(SitlError, match=r"PreArm: GPS numsats 5 \(needs 6\)"):
        c.arm()
    c.set_param("SIM_GPS_NUMSATS", 10)
    c.set_param("SIM_GPS_HDOP", 1.6)                            # above GPS_HDOP_GOOD 140
    c.sleep(0.5)
    with pytest.raises(SitlError, match=r"PreArm: High GPS HDOP"):
        c.arm()
    m = c.wait_for("GPS_RAW_INT eph 160", {"GPS_RAW_INT"}, lambda m: m.eph == 160, 3)
    assert m.satellites_visible == 10


# ---- a motor, the battery -----------------------------------------------------------------------------
def test_one_motor_at_zero_crashes_and_is_reported(sitl):
    """SIM_ENGINE_FAIL 1 (ArduPilot's output 1, the right motor; SIM_ENGINE_MUL's default 0): a quad cannot
    hold its attitude on three: it rolls, falls and crashes; the crash check stops the motors and says
    so; HEARTBEAT MAV_STATE_EMERGENCY; the report names the crash."""
    c = sitl.mavlink()
    _fly_and_hold(c, alt=10.0)
    t0 = _since(c)
    c.set_param("SIM_ENGINE_FAIL", 1)
    att = c.wait_for("ATTITUDE rolled past 30 deg", {"ATTITUDE"}, lambda m: abs(m.roll) > math.radians(30), 3)
    assert att
    crash = c.wait_statustext(r"^Crash: ", 15, since=t0)
    assert any(sev <= mavlink.MAV_SEVERITY_CRITICAL for _, sev, t in c.texts if t == crash)
    c.wait_armed(False, 10)
    c.wait_for("HEARTBEAT EMERGENCY", {"HEARTBEAT"}, lambda m: m.system_status == mavlink.MAV_STATE_EMERGENCY, 3)
    rep = sitl.report()
    assert rep["crash"] in ("tipped over", "crash check", "ditched"), rep["crash"]


def test_a_sagging_battery_trips_the_battery_failsafe_rtl(sitl):
    """SIM_BATT_VOLTAGE 10.7 V (ArduPilot's way to test it): the pack's state of charge re-initialised there;
    under the hover load it reads about 10.4 V, below BATT_LOW_VOLT 10.5 V: after BATT_LOW_TIMER 5 s the
    low-battery failsafe flies RTL."""
    c = sitl.mavlink()
    _fly_and_hold(c, alt=6.0, north=15.0)
    t0 = _since(c)
    c.set_param("SIM_BATT_VOLTAGE", 10.7)
    ss = c.wait_for("SYS_STATUS below 10.5 V", {"SYS_STATUS"}, lambda m: 0 < m.voltage_battery < 10500, 5)
    assert ss.voltage_battery > 10000
    text = c.wait_statustext(r"^Failsafe: battery [\d.]+ V below BATT_LOW_VOLT 10.5 V: RTL$", 12, since=t0)
    assert text
    c.wait_mode("RTL", 3)
    bs = c.wait_for("BATTERY_STATUS", {"BATTERY_STATUS"}, None, 3)
    assert 10000 < bs.voltages[0] < 10500                        # mV (the pack: no cell monitor)
    c.wait_landed(timeout=90)
    rep = sitl.report()                                          # (the vehicle's clock: flat out, the GCS's lags)
    t_set = next(f["t"] for f in rep["faults"] if f.get("param") == "SIM_BATT_VOLTAGE")
    t_trip = next(f["t"] for f in rep["failsafes"] if f["name"] == "battery_low")
    assert 5.0 <= t_trip - t_set <= 5.4                          # BATT_LOW_TIMER 5 s below BATT_LOW_VOLT


# ---- the canister -------------------------------------------------------------------------------------
def _mission(c, items=None):
    c.upload_mission(items or builtin_mission_items())
    c.start_mission()


@pytest.mark.sitl(faults=[{"item": 3, "after": 3, "cable": "break"}])
def test_the_cable_parting_in_transit_fails_the_sample_and_the_vehicle_returns(sitl):
    """3 s into the leg to the sample point the cable parts: the canister falls (its own GLOBAL_POSITION_INT
    to the grass), the tension reads 0, "Payload lost"; the mission's SAMPLE fails with the reason and the
    vehicle returns (RTL) and lands at home; the report says so."""
    c = sitl.mavlink()
    _mission(c)
    t0 = _since(c)
    c.wait_statustext(r"^Payload lost: the canister is off the cable$", 40, since=t0)
    c.wait_statustext(r"^SAMPLE 4: failed: the canister is off the cable \(lost\) before the sample$", 3, since=t0)
    c.wait_mode("RTL", 5)
    ten = c.wait_for("NAMED_VALUE_FLOAT tension 0", {"NAMED_VALUE_FLOAT"},
                     lambda m: m.name == "tension" and m.value == 0.0, 5)
    assert ten
    load = c.wait_for("the canister on the ground", {"GLOBAL_POSITION_INT"},
                      lambda m: m.relative_alt / 1000.0 < 0.3, 10, system=c.load_system)
    assert load
    c.wait_landed(timeout=90)
    rep = sitl.report()
    assert [s["outcome"] for s in rep["samples"]] == ["load_lost"], rep["samples"]
    assert rep["final_distance_from_home_m"] < 1.5
    assert any(f.get("event") == "payload lost" for f in rep["faults"])


@pytest.mark.sitl(faults=[{"phase": "dip", "clog": 1.0}], params={"SAMPLE_TIME_MAX": 20})
def test_a_clogged_inlet_ends_the_fill_at_sample_time_max_and_the_mission_goes_on(sitl):
    """The inlet blocked from the dip: nothing enters; after SAMPLE_TIME_MAX (20 s: the item's param3 0) the
    executor climbs out ("fill time limit"), the SAMPLE ends "timeout" with 0 mL and the mission returns."""
    c = sitl.mavlink()
    items = [MissionItem(**{**i.__dict__, "param3": 0.0}) if i.command == Cmd.SAMPLE else i
             for i in builtin_mission_items()]
    _mission(c, items)
    t0 = _since(c)
    c.wait_statustext(r"^SAMPLE 4: fill: ", 80, since=t0)
    t_fill = _since(c)
    c.wait_statustext(r"^SAMPLE 4: ascend: fill time limit 20 s reached with 0 mL of 250 mL", 40, since=t0)
    assert 18.0 < _since(c) - t_fill < 24.0
    c.wait_landed(timeout=120)
    rep = sitl.report()
    assert [(s["outcome"], round(s["volume_ml"])) for s in rep["samples"]] == [("timeout", 0)]


@pytest.mark.sitl(faults=[{"phase": "fill", "wind": {"speed": 8, "direction": 90}},
                          {"phase": "ascend", "wind": {"speed": 0}}])
def test_wind_of_8_mps_during_the_fill_is_held_or_cut_by_the_lift_margin(sitl):
    """8 m/s from the east for the whole fill: WIND shows it, the vehicle leans into it and keeps station;
    the fill ends filled or cut by the lift-margin rule, and the mission returns."""
    c = sitl.mavlink()
    _mission(c)
    t0 = _since(c)
    c.wait_statustext(r"^SAMPLE 4: fill: ", 80, since=t0)
    w = c.wait_for("WIND 8 m/s from the east", {"WIND"}, lambda m: abs(m.speed - 8.0) < 0.2, 5)
    assert abs(((w.direction - 90.0) + 180.0) % 360.0 - 180.0) < 2.0
    tilt = [abs(m.roll) + abs(m.pitch) for m in c.watch({"ATTITUDE"}, 5.0)]
    assert max(tilt) > math.radians(2.0)                          # leaning into the wind
    end = c.wait_statustext(r"^SAMPLE 4: ascend: (filled|fill stopped at)", 150, since=t0)
    assert end
    c.wait_landed(timeout=120)
    rep = sitl.report()
    assert rep["samples"][0]["outcome"] in ("filled", "lift_limit"), rep["samples"]
    assert rep["final_distance_from_home_m"] < 1.5


# speed-up 20: the vehicle polls its streams every 20 ms of wall time; flat out (~270x) the 2 Hz tension
# value goes out ~5 simulated s apart and can miss the 5 s the canister is held after the abort
@pytest.mark.sitl(speedup=20,
                  faults=[{"phase": "fill", "after": 5, "snag": 40}, {"phase": "abort", "after": 5, "snag": 0}])
def test_a_snag_trips_the_sample_snag_rule_and_the_report_names_it(sitl):
    """The canister caught 5 s into the fill (a 40 N snag, more than the quad can pull): at the climb-out the
    tension passes SAMPLE_TENS_MAX for SAMPLE_SNAG_S, the SAMPLE aborts ("snag") and asks RTL; the vehicle
    cannot climb while held; 5 s later the weed lets go (SIM_SLNG_SNAG 0) and it returns home."""
    c = sitl.mavlink()
    _mission(c)
    t0 = _since(c)
    c.wait_statustext(r"^SIM: the canister is snagged", 90, since=t0)
    c.wait_statustext(r"^SAMPLE 4: abort: cable tension [\d.]+ N > SAMPLE_TENS_MAX 9 N \(snag\)", 200, since=t0)
    ten = c.wait_for("NAMED_VALUE_FLOAT tension > 9 N", {"NAMED_VALUE_FLOAT"},
                     lambda m: m.name == "tension" and m.value > 9.0, 5)
    assert ten
    c.wait_mode("RTL", 30)
    c.wait_landed(timeout=200)
    rep = sitl.report()
    assert rep["samples"][0]["outcome"] == "snag", rep["samples"]
    assert {"snagged"} <= {f.get("event") for f in rep["faults"]}


@pytest.mark.sitl(faults=[{"phase": "fill", "after": 10, "gps": "off"}])
def test_gps_lost_10_s_into_the_fill_the_gcs_sees_the_ekf_failsafe_and_the_vehicle_holds_over_the_water(sitl):
    """The issue's example: the GPS lost 10 s into the fill; 8 s later "EKF variance" and the EKF failsafe;
    over the water a LAND would ditch and RTL needs the lost position, so ALT_HOLD: HEARTBEAT ALT_HOLD and
    CRITICAL, EKF_STATUS_REPORT without POS_HORIZ_ABS, still flying 10 s on. The GPS back, RTL lands home."""
    c = sitl.mavlink()
    _mission(c)
    t0 = _since(c)
    c.wait_statustext(r"^SAMPLE 4: fill: ", 80, since=t0)
    c.wait_statustext(r"^SIM: SIM_GPS_DISABLE 1 \(fault file .*faults.yaml #0\)$", 15, since=t0)
    c.wait_for("GPS_RAW_INT without a fix", {"GPS_RAW_INT"}, lambda m: m.fix_type <= 1, 3)
    c.wait_statustext(r"^EKF variance$", 12, since=t0)
    c.wait_statustext(r"^EKF Failsafe: changed to ALT_HOLD Mode$", 3, since=t0)
    hb = c.wait_for("HEARTBEAT ALT_HOLD, CRITICAL", {"HEARTBEAT"},
                    lambda m: m.custom_mode == 2 and m.system_status == mavlink.MAV_STATE_CRITICAL, 3)
    assert hb
    ek = c.wait_for("EKF_STATUS_REPORT", {"EKF_STATUS_REPORT"}, None, 3)
    assert not ek.flags & mavlink.EKF_POS_HORIZ_ABS
    c.sleep(10.0)
    assert c.armed
    assert not any(t.startswith("Crash") for ts, _sev, t in c.texts if ts >= t0)
    sitl.inject("gps", "on")
    c.wait_statustext(r"^EKF3 IMU0 is using GPS$", 10, since=t0)
    for _ in range(20):                                   # (the filter's position back: RTL accepted)
        try:
            c.set_mode("RTL")
            break
        except SitlError:
            c.sleep(0.5)
    c.wait_landed(timeout=120)
    rep = sitl.report()
    assert any(f["name"] == "ekf" for f in rep["failsafes"]), rep["failsafes"]
    assert rep["crash"] is None and rep["final_distance_from_home_m"] < 1.5


# ---- bad input ------------------------------------------------------------------------------------------
def test_a_sim_value_out_of_range_is_refused_with_its_range(sitl):
    c = sitl.client()
    with pytest.raises(SitlError, match=r"SIM_WIND_SPD: 80 outside \[0, 50\] m/s"):
        c.set_param("SIM_WIND_SPD", 80)
    assert c.get_param("SIM_WIND_SPD") == 0.0
    with pytest.raises(SitlError, match=r"inject\('motor', 7\): motor: motor must be 1..4"):
        sitl.inject("motor", 7)


def test_a_fault_file_with_an_unknown_key_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("faults:\n  - at: 10\n    gps: 'off'\n  - at: 20\n    wnd: {speed: 8}\n")
    r = subprocess.run([sys.executable, "-m", "slung_sitl.cli", "run", "--faults", str(bad), "--duration", "1"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    lines = [x for x in (r.stdout + r.stderr).splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"slung-sitl run: {bad}: faults[1]: unknown key 'wnd'"), lines


def test_inject_failure_needs_sys_failure_en_and_maps_what_it_can(sitl):
    """MAV_CMD_INJECT_FAILURE as PX4 (MAVSDK's failure plugin): DENIED with the reason until
    SYS_FAILURE_EN 1; GPS OFF then drops the fix; a unit with no counterpart is UNSUPPORTED, saying why."""
    c = sitl.mavlink()
    inj = mavlink.MAV_CMD_INJECT_FAILURE
    n = len(c.texts)
    assert c.command(inj, mavlink.FAILURE_UNIT_SENSOR_GPS, mavlink.FAILURE_TYPE_OFF, 0) == mavlink.MAV_RESULT_DENIED
    c.sleep(0.3)
    assert any("failure injection disabled (set SYS_FAILURE_EN 1)" in t for _, _, t in c.texts[n:]), c.texts[n:]
    c.set_param("SYS_FAILURE_EN", 1)
    assert c.command(inj, mavlink.FAILURE_UNIT_SENSOR_GYRO, mavlink.FAILURE_TYPE_OFF, 0) == mavlink.MAV_RESULT_UNSUPPORTED
    assert c.command(inj, mavlink.FAILURE_UNIT_SENSOR_GPS, mavlink.FAILURE_TYPE_OFF, 0) == mavlink.MAV_RESULT_ACCEPTED
    c.wait_for("GPS_RAW_INT without a fix", {"GPS_RAW_INT"}, lambda m: m.fix_type <= 1, 3)
    assert c.get_param("SIM_GPS_DISABLE") == 1.0
    assert c.command(inj, mavlink.FAILURE_UNIT_SENSOR_GPS, mavlink.FAILURE_TYPE_OK, 0) == mavlink.MAV_RESULT_ACCEPTED
    c.wait_for("GPS_RAW_INT with a 3D fix", {"GPS_RAW_INT"}, lambda m: m.fix_type == 3, 3)
    assert c.command(inj, mavlink.FAILURE_UNIT_SYSTEM_MOTOR, mavlink.FAILURE_TYPE_OFF, 9) == mavlink.MAV_RESULT_DENIED
    c.sleep(0.3)
    assert any("SENSOR_GYRO OFF: one IMU and no IMU failover is simulated" in t for _, _, t in c.texts[n:]), c.texts[n:]
    assert any("instance 9 (0 all, or 1..4)" in t for _, _, t in c.texts[n:]), c.texts[n:]
