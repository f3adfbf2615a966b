"""The navigation filter's model (autopilot.ekf) and what reads it: EKF3's timeouts and flags when the GPS
is lost, the innovation gate against a glitch, ArduCopter's EKF failsafe (ekf_check.cpp: its thresholds,
its 10 checks at 10 Hz, its texts, FS_EKF_ACTION per mode), the pre-arm reasons, and ArduCopter's
attitude crash check. docs/control.md, "The navigation filter"."""
from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.crash import CrashMonitor
from autopilot.ekf import FLAGS_OK, NavFilter, NavStatus, VARIANCES_OK
from autopilot.failsafe import Failsafes, FailsafeName, Situation, Trip, respond
from autopilot.interface import PositionTarget
from autopilot.layout import SN
from autopilot.modes import Mode
from autopilot.params import ParamStore
from autopilot.sitl import build_vehicle


class _Est:
    pos = np.zeros(3)


def _filter(**faults):
    sn = np.zeros(SN.SIZE)
    f = NavFilter(sn, 0.002, 0.001, np.random.default_rng(1), ParamStore())
    for k, v in faults.items():
        setattr(f, k, v)
    return f, sn


def _run(f, t0, t1, dt=0.02):
    said = []
    t = t0
    while t < t1 - 1e-9:
        said += [(round(t, 2), s) for s, _ in f.step(t, _Est())]
        t += dt
    return said


def test_healthy_the_filter_adds_nothing_and_reports_arducopters_converged_flags():
    f, sn = _filter()
    assert f.report(0.3).flags == ("attitude", "const_pos")      # (before the 0.5 s convergence)
    _run(f, 0.0, 5.0)
    assert not sn[SN.EST] and not sn[SN.EP:SN.EFZ + 2].any()
    st = f.report(5.0)
    assert st.flags == FLAGS_OK and st.variances == VARIANCES_OK and st.gps_fix == 3 and st.position_ok
    assert f.nominal


def test_the_gps_lost_times_out_the_position_after_7_s_and_stops_aiding_after_15_s():
    f, sn = _filter()
    _run(f, 0.0, 2.0)
    f.gps_enabled = False
    said = _run(f, 2.0, 8.9)
    st = f.report(8.9)
    assert st.gps_fix == 1 and st.gps_sats == 3                   # SITL's GPS without a lock
    assert "horiz_pos_abs" in st.flags                            # dead reckoning: still flagged, 6.9 s
    said += _run(f, 8.9, 9.3)
    assert "horiz_pos_abs" not in f.report(9.3).flags and not f.position_ok(9.3)
    # the error grew with the drawn bias, e = b t^2 / 2 (7.3 s of dead reckoning, the kernel's part
    # here done by hand: the filter only set the bias)
    b = sn[SN.EB:SN.EB + 2]
    assert 0.0 < np.linalg.norm(b) < 0.3 and sn[SN.EST_DR] == 1.0 and sn[SN.EST] == 1.0
    said += _run(f, 9.3, 17.5)
    assert (17.02, "EKF3 IMU0 stopped aiding") in said or any(s == "EKF3 IMU0 stopped aiding" and 16.9 < t < 17.1
                                                             for t, s in said)
    st = f.report(17.5)
    assert "const_pos" in st.flags and sn[SN.EFRZ] == 1.0
    f.gps_enabled = True                                          # back: fused again, the error goes
    said = _run(f, 17.5, 30.0)
    assert any(s == "EKF3 IMU0 is using GPS" for _, s in said)
    assert f.position_ok(30.0) and sn[SN.EFRZ] == 0.0


def test_a_glitch_beyond_the_gate_is_rejected_then_reset_onto_and_the_flag_follows():
    f, sn = _filter()
    _run(f, 0.0, 2.0)
    f.glitch = (0.0, 33.0, 0.0)                                   # 33 m north: far outside 5 sigma
    said = _run(f, 2.0, 3.5)
    assert any(s == "GPS Glitch" for _, s in said)
    st = f.report(3.5)
    assert "gps_glitching" in st.flags and st.variances[1] > 1.0 and st.position_ok   # position still "ok"
    assert st.gps_pos_enu[1] == pytest.approx(33.0, abs=0.5)     # the GPS reads 33 m off the estimate
    assert abs(sn[SN.EP + 1]) < 1.0                               # not fused
    _run(f, 3.5, 12.5)
    assert sn[SN.EP + 1] == pytest.approx(33.0)                   # 10 s rejected: reset onto the GPS
    said = _run(f, 12.5, 23.0)
    cleared = [t for t, s in said if s == "GPS Glitch cleared"]
    assert len(cleared) == 1 and 21.9 < cleared[0] < 22.3        # 10 s of innovations passing since the reset


def test_a_small_glitch_inside_the_gate_is_fused_into_the_estimate():
    f, sn = _filter()
    _run(f, 0.0, 2.0)
    f.glitch = (0.5, 0.0, 0.0)
    said = _run(f, 2.0, 12.0)
    assert not said and sn[SN.EP] == pytest.approx(0.5, abs=0.01)    # the vehicle is led 0.5 m off


@pytest.mark.parametrize("gate, fused", [(500, False), (1000, True)])
def test_ek3_pos_i_gate_decides_what_is_a_glitch(gate, fused):
    """4 m off: beyond 5 sigma of the filter's sqrt(P + R) = 0.54 m (2.7 m), inside 10 sigma (5.4 m). (Left
    rejected, the dead-reckoning variance grows until the 4 m pass 5 sigma too, some 2 s on.)"""
    f, sn = _filter()
    f.params.set("EK3_POS_I_GATE", gate, persist=False)
    _run(f, 0.0, 2.0)
    f.glitch = (4.0, 0.0, 0.0)
    said = _run(f, 2.0, 3.5)
    assert bool(sn[SN.EP] > 1.0) is fused and bool(sn[SN.EP] == 0.0) is not fused
    assert any(s == "GPS Glitch" for _, s in said) is not fused


def test_gps_back_to_healthy_the_error_is_exactly_zero_again():
    f, sn = _filter()
    _run(f, 0.0, 2.0)
    f.glitch = (0.5, 0.0, 0.0)
    _run(f, 2.0, 6.0)
    f.glitch = (0.0, 0.0, 0.0)
    _run(f, 6.0, 30.0)
    assert sn[SN.EST] == 0.0 and not sn[SN.EP:SN.EFZ + 2].any() and f.nominal


def test_a_drifting_barometer_drifts_the_height_and_a_failed_compass_the_yaw():
    f, sn = _filter(baro_drift=0.5, mag_enabled=False)
    _run(f, 0.0, 2.0)
    assert sn[SN.EPR + 2] == 0.5 and sn[SN.EPSIR] == 0.001 and sn[SN.EST] == 1.0
    assert not f.report(2.0).mag_ok
    f.baro_enabled = False                                        # the height from the GPS now
    _run(f, 2.0, 3.0)
    assert sn[SN.EPR + 2] == 0.0


def _status(flags=FLAGS_OK, variances=VARIANCES_OK):
    return NavStatus(tuple(sorted(flags)), variances, 3, 10, 1.2, (0.0, 0.0, 0.0), True, True)


def _checks(fs, status, t0, n):
    trips = [fs.ekf(t0 + 0.1 * i, status) for i in range(n)]
    return [tr for tr in trips if tr is not None]


def test_the_ekf_failsafe_trips_after_10_bad_checks_at_10_hz_and_clears_after_as_many_good():
    fs = Failsafes(ParamStore())
    assert _checks(fs, _status(), 0.0, 5) == []
    bad = _status(flags=("attitude", "vert_pos", "vert_vel"))    # no horizontal position
    trips = _checks(fs, bad, 1.0, 9)
    assert trips == [] and fs.ekf_count == 9
    trips = _checks(fs, bad, 1.9, 1)
    assert len(trips) == 1 and trips[0].name == FailsafeName.EKF and trips[0].what == "EKF variance"
    assert FailsafeName.EKF in fs.active and not fs.ekf_idle
    fs.ekf(1.95, bad)                                             # (between two 10 Hz checks: nothing)
    assert fs.ekf_count == 10
    _checks(fs, _status(), 2.1, 9)
    assert FailsafeName.EKF in fs.active and not fs.ekf_cleared
    _checks(fs, _status(), 3.0, 1)
    assert FailsafeName.EKF not in fs.active and fs.ekf_cleared and fs.ekf_idle


@pytest.mark.parametrize("vel,pos,mag,over", [
    (0.9, 0.0, 0.0, False), (1.7, 0.0, 0.0, True), (0.9, 0.0, 0.9, True), (0.0, 0.9, 0.0, False),
    (0.0, 0.9, 0.9, True), (0.9, 0.9, 0.0, True), (0.5, 0.9, 0.0, False), (0.0, 0.0, 0.9, False)])
def test_arducopters_variance_rule(vel, pos, mag, over):
    """ekf_over_threshold (FS_EKF_THRESH 0.8): two of compass, velocity, position over it; the velocity's
    over twice it counts two; the position's counts with one other."""
    fs = Failsafes(ParamStore())
    fs.ekf(0.0, _status())
    st = _status(variances=(vel, pos, 0.0, mag, 0.0))
    trips = _checks(fs, st, 0.1, 10)
    assert bool(trips) == over


def test_fs_ekf_thresh_zero_disables_the_check():
    fs = Failsafes(ParamStore(overrides={"FS_EKF_THRESH": 0}))
    fs.ekf(0.0, _status())
    assert _checks(fs, _status(flags=("attitude",)), 0.1, 30) == []


def _sit(mode, requires_position=True, flying=True, over_water=False):
    return Situation(mode=mode, flying=flying, mission_active=False, sampling_mission=False, over_water=over_water,
                     requires_position=requires_position)


@pytest.mark.parametrize("action,mode,needs,modes,text", [
    (1, Mode.LOITER, True, (Mode.LAND,), "LAND"),
    (2, Mode.LOITER, True, (Mode.ALT_HOLD, Mode.LAND), "ALT_HOLD"),
    (1, Mode.ALT_HOLD, False, (), "reported only (ALT_HOLD needs no position)"),
    (3, Mode.ALT_HOLD, False, (Mode.LAND,), "LAND"),
    (1, Mode.LAND, False, (), "LAND (already in LAND, landing without the position)"),
])
def test_fs_ekf_action_per_mode(action, mode, needs, modes, text):
    p = ParamStore(overrides={"FS_EKF_ACTION": action})
    from autopilot.failsafe import action as act
    r = respond(Trip(FailsafeName.EKF, "EKF variance", act(p, "FS_EKF_ACTION")), _sit(mode, needs), p)
    assert r.modes == modes and r.outcome == text and r.text == "EKF variance"
    if modes:
        assert r.after == "EKF Failsafe: changed to {mode} Mode"
    grounded = respond(Trip(FailsafeName.EKF, "EKF variance", act(p, "FS_EKF_ACTION")), _sit(mode, needs, False), p)
    assert grounded.modes == () and grounded.text == "EKF variance"


@pytest.mark.parametrize("action,mode,needs,modes,text", [
    (1, Mode.AUTO, True, (Mode.ALT_HOLD, Mode.LAND), "ALT_HOLD (over water: ALT_HOLD instead of LAND)"),
    (2, Mode.LOITER, True, (Mode.ALT_HOLD, Mode.LAND), "ALT_HOLD"),
    (3, Mode.ALT_HOLD, False, (Mode.ALT_HOLD, Mode.LAND), "ALT_HOLD (over water: ALT_HOLD instead of LAND)"),
    (1, Mode.LAND, False, (), "LAND (already in LAND, landing without the position)"),
])
def test_over_water_the_ekf_failsafe_holds_the_height_instead_of_ditching(action, mode, needs, modes, text):
    """A LAND over water is a ditching and RTL needs the lost position: ALT_HOLD instead (a LAND the GCS
    chose goes on)."""
    p = ParamStore(overrides={"FS_EKF_ACTION": action})
    from autopilot.failsafe import action as act
    r = respond(Trip(FailsafeName.EKF, "EKF variance", act(p, "FS_EKF_ACTION")), _sit(mode, needs, over_water=True), p)
    assert r.modes == modes and r.outcome == text


def test_prearm_reasons_follow_arducopters_gps_checks():
    f, _ = _filter(gps_enabled=False)
    _run(f, 0.0, 2.0)
    assert f.prearm_reason(2.0, True, True) == "PreArm: Need 3D Fix"
    assert f.prearm_reason(2.0, False, True) == ""                # ALT_HOLD needs no position
    f, _ = _filter(numsats=5)
    _run(f, 0.0, 2.0)
    assert f.prearm_reason(2.0, True, True) == "PreArm: GPS numsats 5 (needs 6)"
    f, _ = _filter(hdop=1.8)
    _run(f, 0.0, 2.0)
    assert f.prearm_reason(2.0, True, True) == "PreArm: High GPS HDOP"
    assert f.prearm_reason(2.0, True, False) == ""                # ARMING_CHECK 0
    f, _ = _filter(mag_enabled=False)
    _run(f, 0.0, 2.0)
    assert f.prearm_reason(2.0, False, True) == "PreArm: Compass not healthy"


def test_gps_disabled_at_boot_refuses_loiter_but_arms_in_alt_hold():
    v = build_vehicle(seed=0)
    v.params.set("SIM_GPS_DISABLE", 1, persist=False)
    v.advance(2.0)
    r = v.arm()
    assert not r.ok and r.reason == "PreArm: Need 3D Fix"
    r = v.set_mode(Mode.GUIDED)
    assert not r.ok and "requires position" in r.reason
    assert v.set_mode(Mode.ALT_HOLD).ok and v.arm().ok
    tel = v.telemetry()
    assert not tel.sensors_healthy["gps"] and "const_pos" in tel.navigation.flags


def test_arducopters_crash_check_disarms_after_2_s_over_30_deg_unless_accelerating():
    cm = CrashMonitor()
    assert cm.attitude(0.0, True, 45.0, (0.0, 0.0, 0.0)) is None
    assert cm.attitude(1.9, True, 45.0, (0.0, 0.0, 0.0)) is None
    f = cm.attitude(2.0, True, 45.0, (0.0, 0.0, 0.0))
    assert f is not None and f.crash and f.text == "Crash: Disarming: AngErr=45>30, Accel=0.0<3.0"
    cm = CrashMonitor()
    for t in np.arange(0.0, 5.0, 0.02):                           # falling: 1 g off the accelerometer
        assert cm.attitude(float(t), True, 60.0, (0.0, 0.0, -9.8)) is None
    cm = CrashMonitor()
    for t in np.arange(0.0, 5.0, 0.02):                           # within 30 deg: never
        assert cm.attitude(float(t), True, 29.0, None) is None


def test_a_lost_gps_in_loiter_lands_the_vehicle_without_its_position():
    """In-process: GUIDED take-off, LOITER, the GPS lost; 7 s later the position times out and 1 s later
    the EKF failsafe lands (level, without the position) and disarms on the ground."""
    v = build_vehicle(seed=0)
    v.advance(1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(5.0).ok
    v.advance(10.0)
    assert v.set_mode(Mode.LOITER).ok
    v.drain_events()
    t0 = v.time_s
    assert v.inject_fault("gps", "off", "test").ok
    texts = []
    while v.armed and v.time_s < t0 + 60.0:
        v.advance(0.1)
        texts += [(round(v.time_s - t0, 1), e.text) for e in v.drain_events() if e.text]
    said = {t: s for t, s in texts}
    t_var = next(t for t, s in texts if s == "EKF variance")
    assert 7.9 <= t_var <= 8.2
    assert any(s == "EKF Failsafe: changed to LAND Mode" for _, s in texts)
    assert not v.armed and v.landed
    assert any(f["name"] == "ekf" for f in v.flights[-1]["failsafes"]), v.flights[-1]["failsafes"]
    assert said


@pytest.mark.parametrize("seed", range(5))
def test_the_crash_checks_cheap_bound_is_never_below_the_attitude_error(seed):
    """ControlLoop.tilt_error_bound (the check skips its work at or below 30 deg by it) is at least the angle
    between the desired and the estimated thrust axes (health.thrust_angle_deg), for any attitudes."""
    from autopilot.health import thrust_angle_deg
    from autopilot.layout import E, IO, OUT
    from autopilot.ticks import MODE_FLY
    v = build_vehicle(seed=0)
    lp = v.loop
    rng = np.random.default_rng(seed)
    lp._io[IO.MODE] = MODE_FLY
    for _ in range(200):
        fd, td, fe, te = rng.uniform(-1.5, 1.5, 4)
        lp._out[OUT.ATT_D], lp._out[OUT.ATT_D + 1], lp._est[E.EUL], lp._est[E.EUL + 1] = fd, td, fe, te
        assert math.degrees(lp.tilt_error_bound()) >= thrust_angle_deg(fd, td, fe, te) - 1e-9


def test_the_vehicle_runs_the_crash_check_when_the_attitude_is_30_deg_off():
    """Hovering, the controller asking for 46 deg of roll that the estimate does not show (a motor that
    cannot follow) while the acceleration stays under 3 m/s^2: 2 s later the vehicle's crash check finds
    the crash (the cheap bound lets it through); within 30 deg it finds nothing."""
    from autopilot.layout import OUT
    v = build_vehicle(seed=0)
    v.advance(1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(5.0).ok
    v.advance(10.0)
    t0, lp = v.time_s, v.loop
    roll = float(v.loop.estimate.euler[0])
    lp._out[OUT.ATT_D], lp._out[OUT.ATT_D + 1] = roll + 0.4, float(v.loop.estimate.euler[1])
    lp._cache.clear()
    assert all(v._crash_attitude(t0 + k * 0.02) is None for k in range(150))          # 23 deg: never
    lp._out[OUT.ATT_D] = roll + 0.8
    lp._cache.clear()
    found = [v._crash_attitude(t0 + 3.0 + k * 0.02) for k in range(101)]
    assert all(f is None for f in found[:99]) and found[100] is not None
    assert found[100].text.startswith("Crash: Disarming: AngErr=46>30")
