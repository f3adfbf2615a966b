"""Every conversion in gcs_bridge.convert, checked against an independent derivation."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gcs_bridge import convert as C
from physics.geometry import wrap_pi

P = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]], float)
B = np.diag([1.0, -1.0, -1.0])


def rot_zyx(phi, theta, psi):
    cx, sx = math.cos(phi), math.sin(phi)
    cy, sy = math.cos(theta), math.sin(theta)
    cz, sz = math.cos(psi), math.sin(psi)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def rot_from_quat(q):
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def test_vector_frames():
    assert C.enu_to_ned((1.0, 2.0, 3.0)) == (2.0, 1.0, -3.0)  # east 1, north 2, up 3
    assert C.ned_to_enu((2.0, 1.0, -3.0)) == (1.0, 2.0, 3.0)
    assert C.flu_to_frd((0.1, 0.2, 0.3)) == (0.1, -0.2, -0.3)
    assert C.frd_to_flu((0.1, -0.2, -0.3)) == (0.1, 0.2, 0.3)


def test_vector_frames_match_P_and_B():
    rng = np.random.default_rng(1)
    for _ in range(20):
        v = rng.normal(size=3)
        assert np.allclose(C.enu_to_ned(v), P @ v)
        assert np.allclose(C.flu_to_frd(v), B @ v)


@pytest.mark.parametrize("psi,yaw", [
    (math.pi / 2, 0.0),          # facing north
    (0.0, math.pi / 2),          # facing east
    (math.pi, -math.pi / 2),     # facing west
    (-math.pi / 2, -math.pi),    # facing south (wrapped into [-pi, pi))
])
def test_yaw(psi, yaw):
    assert C.yaw_enu_to_ned(psi) == pytest.approx(yaw)
    assert wrap_pi(C.yaw_ned_to_enu(yaw) - psi) == pytest.approx(0.0, abs=1e-12)


def test_heading_units():
    assert C.heading_cdeg(math.pi / 2) == 0
    assert C.heading_cdeg(0.0) == 9000
    assert C.heading_cdeg(-math.pi / 2) == 18000
    assert C.heading_cdeg(math.pi) == 27000
    assert C.heading_cdeg(math.pi / 2 + 1e-9) == 0  # never 36000
    assert C.heading_cdeg(float("nan")) == C.UINT16_MAX
    assert C.heading_deg(0.0) == 90


def test_euler_matches_rotation_matrix():
    rng = np.random.default_rng(2)
    for _ in range(50):
        phi, theta = rng.uniform(-1.2, 1.2, 2)
        psi = rng.uniform(-math.pi, math.pi)
        R_enu = rot_zyx(phi, theta, psi)
        roll, pitch, yaw = C.euler_enu_to_ned((phi, theta, psi))
        R_ned = rot_zyx(roll, pitch, yaw)
        assert np.allclose(R_enu, P @ R_ned @ B, atol=1e-12)
        back = C.euler_ned_to_enu((roll, pitch, yaw))
        assert back[0] == pytest.approx(phi) and back[1] == pytest.approx(theta)
        assert wrap_pi(back[2] - psi) == pytest.approx(0.0, abs=1e-12)


def test_quaternion_matches_rotation_matrix_and_euler():
    rng = np.random.default_rng(3)
    for _ in range(50):
        phi, theta = rng.uniform(-1.2, 1.2, 2)
        psi = rng.uniform(-math.pi, math.pi)
        q_enu = C.quat_from_euler(phi, theta, psi)
        assert np.allclose(rot_from_quat(q_enu), rot_zyx(phi, theta, psi), atol=1e-12)
        q_ned = C.quat_enu_to_ned(q_enu)
        assert q_ned[0] >= 0
        R_ned = rot_from_quat(q_ned)
        assert np.allclose(rot_zyx(phi, theta, psi), P @ R_ned @ B, atol=1e-12)
        q2 = C.quat_from_euler(*C.euler_enu_to_ned((phi, theta, psi)))
        assert abs(abs(np.dot(q2, q_ned)) - 1.0) < 1e-12
        q_back = C.quat_ned_to_enu(q_ned)
        assert abs(abs(np.dot(q_back, q_enu)) - 1.0) < 1e-12


def test_level_north_is_identity_in_ned():
    q = C.quat_enu_to_ned(C.quat_from_euler(0.0, 0.0, math.pi / 2))
    assert np.allclose(q, (1, 0, 0, 0), atol=1e-12)


def test_geodetic_units():
    assert C.deg_to_e7(47.3977419) == 473977419
    assert C.deg_to_e7(-122.0) == -1220000000
    assert C.deg_to_e7(float("nan")) == 0
    assert C.e7_to_deg(473977419) == pytest.approx(47.3977419)
    assert C.m_to_mm(1.2345) == 1234 or C.m_to_mm(1.2345) == 1235
    assert C.m_to_mm(-2.0) == -2000
    assert C.mm_to_m(1500) == 1.5
    assert C.m_to_cm_u16(3.21) == 321
    assert C.m_to_cm_u16(float("nan")) == C.UINT16_MAX
    assert C.m_to_cm_u16(1e9) == C.UINT16_MAX
    assert C.mps_to_cms_i16(-1.5) == -150
    assert C.mps_to_cms_i16(1e6) == C.INT16_MAX
    assert C.mps_to_cms_u16(2.0) == 200
    assert C.cm_to_m(250) == 2.5


def test_course():
    assert C.ground_course_cdeg((0.0, 1.0, 0.0)) == 0       # north
    assert C.ground_course_cdeg((1.0, 0.0, 0.0)) == 9000    # east
    assert C.ground_course_cdeg((-1.0, 0.0, 0.0)) == 27000  # west
    assert C.ground_course_cdeg((0.0, 0.0, 0.0)) == C.UINT16_MAX


def test_electric_units():
    assert C.volts_to_mv(12.6) == 12600
    assert C.volts_to_mv(float("nan")) == C.UINT16_MAX
    assert C.amps_to_ca(10.5) == 1050
    assert C.amps_to_ca(float("nan")) == -1
    assert C.fraction_to_percent(0.873) == 87
    assert C.fraction_to_percent(1.7) == 100
    assert C.fraction_to_percent(float("nan")) == -1
    assert C.wh_to_hj(1.0) == 36
    assert C.mah_to_int(123.4) == 123
    cells = C.cell_voltages_mv(11.1)
    assert cells[0] == 11100 and all(c == C.UINT16_MAX for c in cells[1:]) and len(cells) == 10


def test_time_units():
    assert C.s_to_ms_u32(1.2345) == 1234
    assert C.s_to_ms_u32(2 ** 32 / 1000 + 1.0) == 1000  # wraps
    assert C.s_to_us(0.5) == 500000
    assert C.interval_us_to_s(-1) == 0.0
    assert C.interval_us_to_s(0) is None
    assert C.interval_us_to_s(100000) == pytest.approx(0.1)
    assert C.rate_hz_to_interval_s(4) == 0.25
    assert C.rate_hz_to_interval_s(0) == 0.0


def test_motor_order_and_pwm():
    assert C.MOTOR_FOR_AP_CHANNEL == (2, 4, 1, 3)
    for ours, ap in C.OURS_TO_AP.items():
        assert C.MOTOR_FOR_AP_CHANNEL[ap - 1] == ours
    assert C.motor_voltage_to_pwm(0.0, 12.0, 1000, 2000) == 1000
    assert C.motor_voltage_to_pwm(6.0, 12.0, 1000, 2000) == 1500
    assert C.motor_voltage_to_pwm(20.0, 12.0, 1000, 2000) == 2000
    assert C.motor_voltage_to_pwm(float("nan"), 12.0, 1000, 2000) == 1000
    out = C.servo_outputs((1.0, 2.0, 3.0, 4.0), 4.0, 1000, 2000)
    # AP ch1 = our motor 2, ch2 = our 4, ch3 = our 1, ch4 = our 3
    assert out[:4] == [1500, 2000, 1250, 1750] and out[4:] == [0] * 12


def test_mission_xy():
    assert C.mission_int_xy_to_float(6, 473977419, 85455938) == pytest.approx((47.3977419, 8.5455938))
    assert C.mission_float_xy_to_int(3, 47.3977419, 8.5455938) == (473977419, 85455938)
    assert C.mission_int_xy_to_float(1, 12345, -20000) == pytest.approx((1.2345, -2.0))
    assert C.mission_float_xy_to_int(1, 1.2345, -2.0) == (12345, -20000)
    assert C.mission_int_xy_to_float(2, 7, 8) == (7.0, 8.0)
    assert C.valid_lat_lon(45, 170) and not C.valid_lat_lon(91, 0) and not C.valid_lat_lon(float("nan"), 0)


def test_strings():
    assert C.param_id_to_str(b"RTL_ALT\x00\x00") == "RTL_ALT"
    assert C.param_id_to_str("ABCDEFGHIJKLMNOPQRS") == "ABCDEFGHIJKLMNOP"
    parts = C.split_statustext("x" * 120)
    assert [len(p) for p in parts] == [50, 50, 20]
    assert C.split_statustext("") == [""]


def test_clamp_and_wrap():
    assert C.clamp_int(1e20, 0, 10) == 10
    assert C.clamp_int(float("inf"), 0, 10, unknown=7) == 7
    assert wrap_pi(3 * math.pi) == pytest.approx(-math.pi)
    assert 0 <= C.wrap_2pi(-0.1) < 2 * math.pi
    assert not C.finite("x") and C.finite(1, 2.0)


def test_imu_units():
    assert C.accel_to_mg((0.0, 0.0, -C.G0)) == (0, 0, -1000)
    assert C.gyro_to_mrads((0.1, -0.2, float("nan"))) == (100, -200, 0)


def test_mag_body_level_north_sees_field_in_ned():
    assert C.mag_body_mgauss((0.0, 0.0, 0.0)) == (200, 0, 430)
    # facing east: north component appears on the body's left, i.e. -y in FRD
    bx, by, bz = C.mag_body_mgauss((0.0, 0.0, math.pi / 2))
    assert (bx, by, bz) == (0, -200, 430)


def test_isa_pressure():
    assert C.isa_pressure_hpa(0.0) == pytest.approx(1013.25)
    assert C.isa_pressure_hpa(1000.0) == pytest.approx(898.75, rel=1e-3)
    assert C.celsius_to_cdeg(21.5) == 2150


def test_body_xy_to_ned():
    assert C.body_xy_to_ned(1.0, 0.0, 0.0) == pytest.approx((1.0, 0.0))
    assert C.body_xy_to_ned(1.0, 0.0, math.pi / 2) == pytest.approx((0.0, 1.0))   # facing east
    assert C.body_xy_to_ned(0.0, 1.0, math.pi / 2) == pytest.approx((-1.0, 0.0))  # right is south
    assert C.deg_to_rad(180) == pytest.approx(math.pi)


def test_euler_from_quat_inverts_quat_from_euler():
    for rpy in ((0.3, -0.2, 2.5), (-1.0, 0.7, -3.0), (0.0, 0.0, 0.0), (0.5, 1.2, -0.4)):
        assert C.euler_from_quat(C.quat_from_euler(*rpy)) == pytest.approx(rpy, abs=1e-12)
    # a NED attitude quaternion -> the project's (phi, theta, psi): roll 30, pitch 10 nose up, heading east
    q = C.quat_from_euler(math.radians(30), math.radians(10), math.radians(90))
    assert C.euler_ned_to_enu(C.euler_from_quat(q)) == pytest.approx((math.radians(30), -math.radians(10), 0.0), abs=1e-12)


def test_pwm_to_throttle_inverts_the_motor_pwm_line():
    for f in (0.0, 0.25, 0.5, 1.0):
        pwm = C.motor_voltage_to_pwm(f * 12.0, 12.0, 1000, 2000)
        assert C.pwm_to_throttle(pwm, 1000, 2000) == pytest.approx(f)
    assert C.pwm_to_throttle(800, 1000, 2000) == 0.0 and C.pwm_to_throttle(2200, 1000, 2000) == 1.0
    assert C.pwm_to_throttle(1500, 1000, 1000) == 0.0


def test_servo_outputs_carry_the_servos_after_the_motors():
    servos = [0] * 4 + [1800, 0, 0, 0, 1234] + [0] * 7
    out = C.servo_outputs((6.0, 0.0, 0.0, 0.0), 12.0, 1000, 2000, servos=servos)
    assert out[:4] == [1000, 1000, 1500, 1000]        # our motor 1 (front) is ArduCopter's output 3
    assert out[4] == 1800 and out[8] == 1234 and out[5] == 0
    assert C.servo_outputs((0.0,) * 4, 12.0, 1000, 2000, servos=[3000] * 4 + [70000] * 12)[4] == 65535


def test_mag_in_gauss_is_the_milligauss_field_over_a_thousand():
    assert C.mag_body_gauss((0.0, 0.0, math.pi / 2)) == pytest.approx((0.0, -0.2, 0.43), abs=1e-12)
    assert C.mag_body_gauss((math.nan, 0.0, 0.0)) == (0.0, 0.0, 0.0)


def test_rc_pulse_and_rssi():
    assert C.pulse_s_to_us(0.0015) == 1500 and C.pulse_s_to_us(0.0) == 0
    assert C.pulse_s_to_us(math.nan) == 0 and C.pulse_s_to_us(1.0) == C.UINT16_MAX
    assert C.rssi_to_mavlink(math.nan) == 255                # no RSSI source: unknown
    assert (C.rssi_to_mavlink(1.0), C.rssi_to_mavlink(0.5), C.rssi_to_mavlink(-1.0)) == (254, 127, 0)


@pytest.mark.parametrize("wind_enu,direction", [
    ((3.0, 0.0, 0.0), -90.0),       # towards the east: from the west
    ((0.0, -2.0, 0.0), 0.0),        # towards the south: from the north
    ((0.0, 2.0, 0.0), -180.0),      # from the south (atan2(-0.0, -2) = -180, as ArduCopter's atan2f)
    ((-1.0, -1.0, 0.0), 45.0),      # towards the south-west: from the north-east
])
def test_wind_comes_from_as_arducopter_reports_it(wind_enu, direction):
    d, speed, speed_z = C.wind_report(wind_enu)
    assert d == pytest.approx(direction) and speed == pytest.approx(math.hypot(*wind_enu)) and speed_z == 0.0
    assert C.wind_report((0.0, 0.0, 1.0))[1:] == (1.0, -1.0)   # an updraft: speed_z negative (NED)


def test_nav_controller_fields():
    # target 10 m north-east-ish of the vehicle, the reference 1 m behind on the straight line, 0.5 m below
    pos, target, ref = (0.0, 0.0, 5.0), (6.0, 8.0, 5.0), (-0.6, -0.8, 5.5)
    bearing, dist, alt_err, xtrack = C.nav_controller_fields(pos, target, ref)
    assert bearing == round(math.degrees(math.atan2(6.0, 8.0))) and dist == 10
    assert alt_err == pytest.approx(0.5) and xtrack == pytest.approx(0.0, abs=1e-12)
    # 1 m off to the side of the line
    _, _, _, xtrack = C.nav_controller_fields((0.8, -0.6, 5.0), target, ref)
    assert xtrack == pytest.approx(1.0)
    assert C.nav_controller_fields(pos, (0.0, -5.0, 5.0), (0.0, -5.0, 5.0))[0] == 180   # due south, arrived ref
    assert C.nav_controller_fields(pos, None, None) == (0, 0, 0.0, 0.0)
    assert C.angle_deg_i16(3 * math.pi / 2) == -90 and C.angle_deg_i16(math.nan) == 0
