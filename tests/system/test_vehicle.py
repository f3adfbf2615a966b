"""The vehicle (flight modes, arming, failsafes, missions) over the real plant and controllers,
driven through its VehicleAPI in simulation time (no sockets: those are tests/system/test_udp_*)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.modes import Mode
from autopilot.interface import LandedState, PositionTarget, SystemStatus
from autopilot.sitl import build_vehicle
from mission.builtin import builtin_mission_items
from mission.items import Cmd, Frame, MissionItem
from mission.status import Severity


def fly_until(v, cond, limit_s, step=0.1):
    t_end = v.time_s + limit_s
    while v.time_s < t_end:
        v.advance(step)
        if cond(v):
            return True
    return False


def texts(v):
    return [e.text for e in v.drain_events() if e.kind == "statustext"]


@pytest.fixture(params=["adrc", "pid"])
def vehicle(request, tmp_path):
    return build_vehicle(controller=request.param, state_dir=tmp_path)


def takeoff(v, alt=5.0):
    v.advance(1.5)
    assert v.set_mode(Mode.GUIDED).ok
    assert v.arm().ok
    assert v.takeoff(alt).ok
    assert fly_until(v, lambda v: v.flight.phase == "hold", 20), "take-off never completed"


def test_boot_state_and_prearm(vehicle):
    v = vehicle
    tel = v.telemetry()
    assert not tel.armed and tel.landed_state == LandedState.ON_GROUND and tel.system_status == SystemStatus.STANDBY
    # the estimator needs a moment: arming right at boot is refused with a reason
    r = v.arm()
    assert not r.ok and "PreArm" in r.reason
    v.advance(1.5)
    # not armable in AUTO / RTL / LAND
    v.set_mode(Mode.RTL)
    r = v.arm()
    assert not r.ok and "not armable" in r.reason
    v.set_mode(Mode.GUIDED)
    assert v.arm().ok and v.telemetry().armed


def test_takeoff_hover_land_disarm(vehicle):
    v = vehicle
    takeoff(v, 5.0)
    # hover: holds position and altitude
    zs, xs = [], []
    for _ in range(50):
        v.advance(0.1)
        zs.append(v.loop.state.pos[2])
        xs.append(np.hypot(*v.loop.state.pos[:2]))
    assert abs(np.mean(zs) - (5.0 + v.home[2])) < 0.15
    assert max(xs) < 0.2
    assert v.telemetry().landed_state == LandedState.IN_AIR and v.telemetry().system_status == SystemStatus.ACTIVE
    assert v.land().ok
    assert fly_until(v, lambda v: not v.armed, 40), "did not land and disarm"
    st = v.loop.state
    assert st.landed and math.hypot(*st.pos[:2]) < 0.5
    assert v.truth.load_on_ground  # the canister is on the ground too


def test_guided_goto_and_rtl(vehicle):
    v = vehicle
    takeoff(v, 4.0)
    assert v.set_position_target(PositionTarget(pos_enu=(10.0, 5.0, 4.0 + v.home[2]))).ok
    assert fly_until(v, lambda v: math.dist(v.loop.state.pos, (10.0, 5.0, 4.0 + v.home[2])) < 0.3, 30)
    # swing is damped once there (PD-ADRC tuned on the flown plant: 6 deg 5 s after, the others less)
    v.advance(5.0)
    assert math.degrees(v.truth.cable_angle) < 7.0
    assert v.rtl().ok
    assert fly_until(v, lambda v: not v.armed, 80), "RTL did not end landed and disarmed"
    assert math.hypot(*v.loop.state.pos[:2]) < 1.0


def test_guided_refusals(vehicle):
    v = vehicle
    v.advance(1.5)
    assert not v.takeoff(5).ok                      # not armed / not GUIDED
    v.set_mode(Mode.GUIDED)
    v.arm()
    assert not v.set_position_target(PositionTarget(pos_enu=(1, 1, 1))).ok   # not flying
    assert not v.takeoff(float("nan")).ok
    v.set_mode(Mode.LOITER)
    assert not v.takeoff(5).ok
    assert not v.set_mode(Mode.STABILIZE).ok         # no RC: not offered


def test_auto_disarm_when_no_takeoff(tmp_path):
    v = build_vehicle(controller="adrc", state_dir=tmp_path)
    v.params.set("DISARM_DELAY", 3)
    v.advance(1.5)
    v.set_mode(Mode.GUIDED)
    assert v.arm().ok
    assert fly_until(v, lambda v: not v.armed, 6.0)
    assert any("auto-disarm" in t for t in texts(v))


def test_gcs_loss_failsafe_rtl(tmp_path):
    v = build_vehicle(controller="adrc", state_dir=tmp_path)
    takeoff(v, 4.0)
    v.set_position_target(PositionTarget(pos_enu=(8.0, 0.0, 4.0 + v.home[2])))
    v.advance(5)
    v.gcs_heartbeat(255)
    v.gcs_link_lost()
    assert v.mode == Mode.RTL and "gcs" in v.telemetry().failsafes
    assert v.telemetry().system_status == SystemStatus.CRITICAL
    assert fly_until(v, lambda v: not v.armed, 80)
    assert math.hypot(*v.loop.state.pos[:2]) < 1.0


def test_battery_failsafe_rtl(tmp_path):
    v = build_vehicle(controller="pid", state_dir=tmp_path)
    takeoff(v, 3.0)
    v.params.set("BATT_LOW_VOLT", 12.9)   # the battery is "low" at once
    assert fly_until(v, lambda v: v.mode == Mode.RTL, 10.0), "low battery did not trigger RTL"
    assert any(t.startswith("Failsafe: battery") and "below BATT_LOW_VOLT 12.9 V: RTL" in t for t in texts(v))


def test_fence_breach_rtl(tmp_path):
    v = build_vehicle(controller="adrc", state_dir=tmp_path)
    v.params.set("FENCE_ENABLE", 1)
    v.params.set("FENCE_RADIUS", 30)
    takeoff(v, 3.0)
    v.set_position_target(PositionTarget(pos_enu=(40.0, 0.0, 3.0 + v.home[2])))
    assert fly_until(v, lambda v: v.mode == Mode.RTL, 30.0), "fence breach did not trigger RTL"


def test_mission_refused_over_dry_land_and_unsupported(tmp_path):
    v = build_vehicle(controller="adrc", state_dir=tmp_path)
    v.advance(1.0)
    items = builtin_mission_items()
    home = items[0]
    # the SAMPLE dips at the waypoint before it: move that one over dry land
    dry = [it if it.seq != 3 else MissionItem(it.seq, it.command, it.frame, x=home.x, y=home.y + 0.0005, z=it.z)
           for it in items]
    assert items[4].command == Cmd.SAMPLE
    r = v.check_mission(dry)
    assert not r.ok and "not over water" in r.reason and r.code == "invalid_param5_x"
    assert r.reason.startswith("item 3 (NAV_WAYPOINT) x: the SAMPLE at item 4 dips here")
    bad = items[:2] + [MissionItem(2, 205, Frame.MISSION)]  # DO_MOUNT_CONTROL: not supported
    r = v.set_mission(bad)
    assert not r.ok and r.code == "unsupported"
    assert v.get_mission() == []                             # nothing stored


def test_mission_persisted_in_state_dir(tmp_path):
    v = build_vehicle(controller="adrc", state_dir=tmp_path)
    v.advance(0.5)
    assert v.set_mission(builtin_mission_items()).ok
    assert (tmp_path / "mission.json").exists()
    v2 = build_vehicle(controller="adrc", state_dir=tmp_path)
    assert v2.get_mission() == builtin_mission_items()


@pytest.mark.parametrize("controller", ["adrc", "pid"])
def test_builtin_sampling_mission_direct(controller, tmp_path):
    v = build_vehicle(controller=controller, state_dir=tmp_path)
    v.advance(1.5)
    assert v.set_mission(builtin_mission_items()).ok
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.mission_start().ok
    phases = []

    def watch(v):
        p = v.telemetry().sample_phase
        if p and (not phases or phases[-1] != p):
            phases.append(p)
        return not v.armed

    assert fly_until(v, watch, 300, step=0.2), "mission did not end disarmed"
    # the waypoint before the SAMPLE brought the vehicle over the point: its approach ends in its first tick
    assert phases[:4] == ["settle", "dip", "fill", "ascend"]
    s = v.flights[-1]
    assert s["samples"][0]["outcome"] == "filled" and s["samples"][0]["volume_ml"] >= 245
    assert s["final_distance_from_home_m"] < 1.0 and s["landed"] and s["disarmed"]
    assert s["canister_on_ground"]
    assert v.truth.fill_ml >= 245                   # the sample came home


def test_same_seed_same_flight(tmp_path):
    def flight(seed):
        v = build_vehicle(controller="adrc", seed=seed)
        takeoff(v, 3.0)
        v.set_position_target(PositionTarget(pos_enu=(5.0, -3.0, 3.0 + v.home[2])))
        v.advance(5.0)
        return v.loop.state.as_array()

    a, b, c = flight(3), flight(3), flight(4)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)   # the sensor noise differs with the seed


def test_loop_rate_parameter_read_at_start(tmp_path):
    v = build_vehicle(state_dir=tmp_path)
    assert v.loop.control_hz == 500
    v.params.set("SCHED_LOOP_RATE", 250)                     # persisted; takes effect at the next start
    v2 = build_vehicle(state_dir=tmp_path)
    assert v2.loop.control_hz == 250 and v2.nav_div == 5
    takeoff(v2, 3.0)                                          # and it flies at that rate
    assert abs(v2.loop.state.pos[2] - (3.0 + v2.home[2])) < 0.3
    v2.params.set("SCHED_LOOP_RATE", 300)                     # 1000 / 300 is not whole
    v3 = build_vehicle(state_dir=tmp_path)
    assert v3.loop.control_hz == 500 and v3.params["SCHED_LOOP_RATE"] == 500
    assert any("SCHED_LOOP_RATE 300 Hz ignored" in t for t in texts(v3))


def test_alt_hold_drifts_with_the_wind_loiter_holds(tmp_path):
    """ALT_HOLD with no RC input keeps the attitude level and the altitude: the chapter-4 wind pushes
    it away; LOITER holds the position against the same wind."""
    cfg = tmp_path / "windy.yaml"
    cfg.write_text("environment:\n  preset: thesis\n")

    def drift(mode):
        v = build_vehicle(config_path=cfg, controller="adrc")
        takeoff(v, 4.0)
        v.advance(3.0)
        assert v.set_mode(mode).ok
        p0 = v.loop.state.pos
        z = []
        for _ in range(100):
            v.advance(0.1)
            z.append(v.loop.state.pos[2])
        p1 = v.loop.state.pos
        return float(np.hypot(*(p1 - p0)[:2])), max(abs(np.array(z) - (4.0 + v.home[2]))), v

    d_alt, dz_alt, v = drift(Mode.ALT_HOLD)
    assert d_alt > 2.0 and dz_alt < 0.3                      # drifted, altitude held
    assert max(abs(v.loop.state.euler[:2])) < 0.05            # level
    assert v.set_mode(Mode.LOITER).ok                          # holds where it is now
    p = v.loop.state.pos
    v.advance(5.0)
    assert np.hypot(*(v.loop.state.pos - p)[:2]) < 1.0
    d_loiter, _, _ = drift(Mode.LOITER)
    assert d_loiter < 0.3


# -- one failsafe owner, one RTL ---------------------------------------------------------------------

def _mission_vehicle(tmp_path, items=None, controller="adrc", **params):
    v = build_vehicle(controller=controller, state_dir=tmp_path)
    for k, val in params.items():
        v.params.set(k, val, persist=False)
    v.advance(1.5)
    assert v.set_mission(items or builtin_mission_items()).ok
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.mission_start().ok
    return v


def _leg_items(north_deg=0.00018, last=Cmd.NAV_LAND):
    """Take-off to 5 m, a waypoint about 20 m north of home (over land), then ``last``."""
    home = builtin_mission_items()[0]
    return [home, MissionItem(1, Cmd.NAV_TAKEOFF, Frame.GLOBAL_RELATIVE_ALT, z=5.0),
            MissionItem(2, Cmd.NAV_WAYPOINT, Frame.GLOBAL_RELATIVE_ALT, x=home.x + north_deg, y=home.y, z=5.0),
            MissionItem(3, last, Frame.GLOBAL_RELATIVE_ALT)]


def _battery_low_after(v):
    """Make the battery "low" now; (seconds until the failsafe acted, the vehicle's messages)."""
    v.drain_events()
    v.params.set("BATT_LOW_VOLT", 12.9, persist=False)           # above the battery's voltage: low at once
    t0, mode0 = v.time_s, v.mode
    assert fly_until(v, lambda v: v.mode != mode0, 15.0, step=0.02), "the battery failsafe never acted"
    return v.time_s - t0, texts(v)


@pytest.mark.parametrize("where", ["guided", "auto_over_land"])
def test_battery_failsafe_same_timer_and_action_table_in_guided_and_auto(where, tmp_path):
    """BATT_LOW_TIMER (s) and BATT_FS_LOW_ACT (ArduPilot numbering: 1 = LAND) mean the same in GUIDED
    and in an AUTO mission: the vehicle's failsafe decides, the mission is paused."""
    if where == "guided":
        v = build_vehicle(controller="adrc", state_dir=tmp_path)
        v.params.set("BATT_FS_LOW_ACT", 1, persist=False)
        v.params.set("BATT_LOW_TIMER", 3, persist=False)
        takeoff(v, 4.0)
    else:
        v = _mission_vehicle(tmp_path, _leg_items(), BATT_FS_LOW_ACT=1, BATT_LOW_TIMER=3)
        assert fly_until(v, lambda v: v.telemetry().mission_current == 2 and not v.landed, 60), "no leg flown"
        assert not v.executor.sampling
    dt, msgs = _battery_low_after(v)
    assert 3.0 < dt <= 3.0 + 2 * v.nav_dt + 1e-9                  # the timer, to a navigation tick
    assert v.mode == Mode.LAND
    assert any(m.startswith("Failsafe: battery") and m.endswith("below BATT_LOW_VOLT 12.9 V: LAND") for m in msgs), msgs
    assert "battery_low" in v.telemetry().failsafes
    if where != "guided":
        assert v.executor.state == "paused"
    assert fly_until(v, lambda v: not v.armed, 60)


def test_battery_land_over_water_is_rtl(tmp_path):
    """A LAND failsafe while a SAMPLE item runs (over the water) flies RTL instead."""
    v = _mission_vehicle(tmp_path, BATT_FS_LOW_ACT=1, BATT_LOW_TIMER=1)
    assert fly_until(v, lambda v: v.telemetry().sample_phase == "fill", 150), "never filled"
    _, msgs = _battery_low_after(v)
    assert v.mode == Mode.RTL
    assert any(m.startswith("Failsafe: battery") and m.endswith(": RTL (over water: RTL instead of LAND)")
               for m in msgs), msgs
    assert fly_until(v, lambda v: not v.armed, 120)
    assert math.hypot(*v.loop.state.pos[:2]) < 1.0


def test_battery_capacity_failsafe_acts_without_the_timer(tmp_path):
    """ArduPilot applies BATT_LOW_TIMER to the voltage only: remaining mAh below BATT_LOW_MAH acts at once."""
    v = build_vehicle(controller="adrc", state_dir=tmp_path)
    takeoff(v, 3.0)
    v.drain_events()
    used = v.telemetry().battery_consumed_mah
    v.params.set("BATT_LOW_MAH", v.params["BATT_CAPACITY"] - used + 1.0, persist=False)
    v.advance(2 * v.nav_dt)
    assert v.mode == Mode.RTL
    assert any("mAh left, below BATT_LOW_MAH" in t and t.endswith(": RTL") for t in texts(v))


@pytest.mark.parametrize("sample_fs_gcs", [0, 1])
def test_gcs_loss_in_a_sampling_mission_follows_sample_fs_gcs(sample_fs_gcs, tmp_path):
    v = _mission_vehicle(tmp_path, SAMPLE_FS_GCS=sample_fs_gcs)
    v.gcs_heartbeat(255)
    assert fly_until(v, lambda v: v.telemetry().sample_phase == "settle", 150)
    v.drain_events()
    v.gcs_link_lost()
    msgs = [(e.severity, e.text) for e in v.drain_events() if e.kind == "statustext"]
    assert "gcs" in v.failsafes
    if sample_fs_gcs:
        assert v.mode == Mode.RTL and v.executor.state == "paused"
        assert (Severity.CRITICAL, "Failsafe: GCS link lost: RTL") in msgs
    else:
        assert v.mode == Mode.AUTO and v.executor.state == "active"
        assert (Severity.WARNING, "Failsafe: GCS link lost: continuing the mission (SAMPLE_FS_GCS 0)") in msgs


def test_gcs_loss_in_a_mission_without_samples_follows_fs_gcs_enable(tmp_path):
    """FS_GCS_ENABLE and FS_OPTIONS with ArduCopter 4.5's meanings: 1 and 2 RTL even in AUTO, FS_OPTIONS
    bit 1 (2) continues the mission."""
    items = _leg_items()
    for enable, options, mode in ((2, 16 | 2, Mode.AUTO), (1, 16 | 2, Mode.AUTO), (2, 16, Mode.RTL), (1, 16, Mode.RTL)):
        v = _mission_vehicle(tmp_path / f"{enable}-{options}", items, FS_GCS_ENABLE=enable, FS_OPTIONS=options)
        assert fly_until(v, lambda v: v.telemetry().mission_current == 2 and not v.landed, 60)
        v.gcs_heartbeat(255)
        v.gcs_link_lost()
        assert v.mode == mode, (enable, options)


def _rtl_track(v):
    """Fly until disarmed, logging (t, phase, position, the target's horizontal speed) from the RTL's start."""
    rows = []
    while v.armed and len(rows) < 20000:
        v.advance(0.1)
        rows.append((v.time_s, v.flight.phase, tuple(v.loop.state.pos), math.hypot(*v.shaper.vel[:2])))
        if v.landed and v.flight.phase in ("land", "idle"):
            break                                           # touch-down (the disarm rules are not RTL's)
    return rows


def _phases(rows):
    out = []
    for _, ph, _, _ in rows:
        if not out or out[-1] != ph:
            out.append(ph)
    return out


def test_rtl_mode_and_a_missions_return_to_launch_fly_the_same_rtl(tmp_path):
    """One RTL (ArduCopter's rules): climb to home + RTL_ALT, return at RTL_SPEED, reached within
    WPNAV_RADIUS, loiter RTL_LOIT_TIME, land at home: the same in RTL mode and for the mission item."""
    prm = dict(RTL_SPEED=200, RTL_ALT=900, RTL_LOIT_TIME=1000)
    items = _leg_items(last=Cmd.NAV_RETURN_TO_LAUNCH)
    lat, lon = items[2].x, items[2].y
    m = _mission_vehicle(tmp_path / "auto", items, **prm)
    assert fly_until(m, lambda v: v.flight.phase == "rtl_climb", 60), "the mission never began its RTL"
    auto = _rtl_track(m)

    g = build_vehicle(controller="adrc", state_dir=tmp_path / "guided")
    for k, val in prm.items():
        g.params.set(k, val, persist=False)
    takeoff(g, 5.0)
    wp = g.origin.to_enu(lat, lon, g.origin.alt0)
    goal = (wp[0], wp[1], g.home[2] + 5.0)
    assert g.set_position_target(PositionTarget(pos_enu=goal)).ok
    assert fly_until(g, lambda v: math.dist(v.loop.estimate.pos, goal) <= 1.0, 60)    # as the mission's WPNAV_RADIUS
    assert g.rtl().ok
    guided = _rtl_track(g)

    for v, rows in ((m, auto), (g, guided)):
        assert _phases(rows)[:4] == ["rtl_climb", "rtl_return", "rtl_loiter", "land"], _phases(rows)
        top = max(p[2] for _, _, p, _ in rows)
        assert abs(top - (v.home[2] + 9.0)) < 0.3                               # home + RTL_ALT
        ret = [s for _, ph, _, s in rows if ph == "rtl_return"]
        assert max(ret) == pytest.approx(2.0, abs=1e-6)                         # RTL_SPEED 2 m/s
        loiter = [t for t, ph, _, _ in rows if ph == "rtl_loiter"]
        assert loiter[-1] - loiter[0] == pytest.approx(1.0, abs=0.15)            # RTL_LOIT_TIME
        assert math.hypot(rows[-1][2][0] - v.home[0], rows[-1][2][1] - v.home[1]) < 0.5
    # the same path: the same time to touch-down (to a second) and the same landing point (to 0.3 m)
    assert auto[-1][0] - auto[0][0] == pytest.approx(guided[-1][0] - guided[0][0], abs=1.0)
    assert math.dist(auto[-1][2][:2], guided[-1][2][:2]) < 0.3
    m.advance(0.04)     # (the touch-down may fall after the last navigation tick of the 0.1 s step)
    assert m.executor.state == "complete" and m.mode == Mode.AUTO


def _climbing(tmp_path, name):
    v = build_vehicle(controller="adrc", seed=3, state_dir=tmp_path / name)
    takeoff(v, 15.0)
    v.advance(2.0)                         # climbing: the position, the battery, the swing all move
    return v


def test_a_telemetry_snapshot_read_late_still_shows_its_instant(tmp_path):
    """The bridge keeps the last snapshot between polls (a GCS input is judged on what its GCS was
    last shown) and reads its fields when a stream needs them: what it shows must be the instant it
    was taken, however much the vehicle flew and changed since. Two identical flights: one snapshot
    read at once, one read after the climb through a fence's ceiling, the breach and the RTL it starts."""
    import dataclasses
    now = dataclasses.asdict(_climbing(tmp_path, "a").telemetry())
    v = _climbing(tmp_path, "b")
    tel = v.telemetry()
    v.params.set("FENCE_ENABLE", 1, persist=False)
    v.params.set("FENCE_ALT_MAX", 10, persist=False)            # under the take-off's 15 m
    assert fly_until(v, lambda v: v.mode == Mode.RTL, 15.0)
    v.advance(2.0)
    assert "fence" in v.telemetry().failsafes and v.telemetry().pos_enu != now["pos_enu"]
    assert v.telemetry().system_status == SystemStatus.CRITICAL
    late = dataclasses.asdict(tel)
    assert late == now
    assert late["system_status"] == SystemStatus.ACTIVE and late["failsafes"] == ()
