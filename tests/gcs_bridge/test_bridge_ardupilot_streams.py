"""What ArduCopter streams and clients rely on (dronekit's is_armable/ekf_ok, rangefinder, QGC's EKF and
vibration indicators), built from the real vehicle behind the router, clocks fired by hand."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from gcs_bridge import telemetry as T
from gcs_bridge.core import MavlinkCore


def _collect(core, vehicle, seconds, dt=0.02):
    parser = mav.MAVLink(None)
    got, wall = [], 1000.0
    for _ in range(int(round(seconds / dt))):
        vehicle.advance(dt)
        wall += dt
        for _peer, frame in core.poll(wall, vehicle.time_s):
            got += [m for m in parser.parse_buffer(frame) or [] if m.get_srcSystem() == 1]
    return got


@pytest.fixture(scope="module")
def flight():
    """0.3 s before the estimator converges, then 2 s on the ground, a take-off and 4 s in the air."""
    v = build_vehicle(controller="adrc", seed=0)
    core = MavlinkCore(v, sysid=1)
    early = _collect(core, v, 0.3)
    prearm_early = v.prearm_ok()
    ground = _collect(core, v, 2.0)
    prearm_ground = v.prearm_ok()
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(3.0).ok
    air = _collect(core, v, 4.0)
    return dict(early=early, ground=ground, air=air, prearm=(prearm_early, prearm_ground))


def _of(msgs, name):
    return [m for m in msgs if m.get_type() == name]


def test_ekf_status_report_flags_follow_the_prearm_check(flight):
    early, ground = _of(flight["early"], "EKF_STATUS_REPORT"), _of(flight["ground"], "EKF_STATUS_REPORT")
    assert early and ground
    assert flight["prearm"] == (False, True)
    # not converged: attitude and constant-position mode only (dronekit: ekf_ok and is_armable False)
    assert all(m.flags == mav.EKF_ATTITUDE | mav.EKF_CONST_POS_MODE for m in early)
    assert all(m.velocity_variance >= 0.5 for m in early)
    # converged: absolute and predicted horizontal position good (dronekit's is_armable), ratios small
    last = ground[-1]
    assert last.flags & mav.EKF_PRED_POS_HORIZ_ABS and last.flags & mav.EKF_POS_HORIZ_ABS
    assert not last.flags & mav.EKF_CONST_POS_MODE
    assert max(last.velocity_variance, last.pos_horiz_variance, last.pos_vert_variance) < 0.5
    assert 3 <= len(ground) <= 5                                       # 2 Hz by default


def test_rangefinder_next_to_distance_sensor(flight):
    for phase in ("ground", "air"):
        rf, ds = _of(flight[phase], "RANGEFINDER"), _of(flight[phase], "DISTANCE_SENSOR")
        assert rf and ds
        assert rf[-1].distance == pytest.approx(ds[-1].current_distance / 100.0, abs=0.05)
    assert _of(flight["air"], "RANGEFINDER")[-1].distance > 2.0        # climbing to 3 m


def test_vibration_small_on_the_ground_and_finite_in_flight(flight):
    ground, air = _of(flight["ground"], "VIBRATION"), _of(flight["air"], "VIBRATION")
    assert ground and air
    for m in ground + air:
        assert all(math.isfinite(v) and v >= 0.0 for v in (m.vibration_x, m.vibration_y, m.vibration_z))
        assert (m.clipping_0, m.clipping_1, m.clipping_2) == (0, 0, 0)
    assert max(m.vibration_z for m in air) > max(m.vibration_z for m in ground[-1:])   # the take-off shakes it
    assert all(m.vibration_z < 30.0 for m in air)                     # ArduPilot calls > 30 m/s/s bad


def test_power_status_and_the_rest_of_arducopters_set(flight):
    names = {m.get_type() for m in flight["ground"]}
    for n in ("POWER_STATUS", "SYSTEM_TIME", "HOME_POSITION", "EXTENDED_SYS_STATE", "BATTERY_STATUS",
              "EKF_STATUS_REPORT", "RANGEFINDER", "DISTANCE_SENSOR", "VIBRATION"):
        assert n in names, n
    ps = _of(flight["ground"], "POWER_STATUS")[-1]
    assert ps.Vcc == 5000 and ps.flags & mav.MAV_POWER_STATUS_BRICK_VALID


def test_the_new_streams_are_in_arducopters_groups():
    g = T.STREAM_GROUPS
    assert {"EKF_STATUS_REPORT", "VIBRATION", "RANGEFINDER", "SYSTEM_TIME", "BATTERY_STATUS",
            "DISTANCE_SENSOR"} <= set(g[mav.MAV_DATA_STREAM_EXTRA3])
    assert "POWER_STATUS" in g[mav.MAV_DATA_STREAM_EXTENDED_STATUS]
    grouped = {n for names in g.values() for n in names}
    assert grouped <= set(T.BUILDERS) and {"HOME_POSITION", "EXTENDED_SYS_STATE"}.isdisjoint(grouped)
