"""Builders: one :class:`autopilot.interface.Telemetry` snapshot -> MAVLink telemetry messages.

Pure functions of (encoder, telemetry, origin, params, wall time); every unit and frame change is a
call into :mod:`gcs_bridge.convert`. Message names are the keys of :data:`BUILDERS`.
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.modes import number_of
from autopilot.interface import LandedState, SystemStatus, Telemetry
from gcs_bridge import convert as C
from gcs_bridge.fence_telemetry import fence_status, geofence_bits
from gcs_bridge.nav_telemetry import ekf_status_report, gps_raw_int
from gcs_bridge.winch import winch_status

# ---- HEARTBEAT ------------------------------------------------------------------------------
SYSTEM_STATUS = {
    SystemStatus.STANDBY: mav.MAV_STATE_STANDBY,
    SystemStatus.ACTIVE: mav.MAV_STATE_ACTIVE,
    SystemStatus.CRITICAL: mav.MAV_STATE_CRITICAL,
    SystemStatus.EMERGENCY: mav.MAV_STATE_EMERGENCY,
}
LANDED_STATE = {
    LandedState.ON_GROUND: mav.MAV_LANDED_STATE_ON_GROUND,
    LandedState.IN_AIR: mav.MAV_LANDED_STATE_IN_AIR,
    LandedState.TAKEOFF: mav.MAV_LANDED_STATE_TAKEOFF,
    LandedState.LANDING: mav.MAV_LANDED_STATE_LANDING,
}
MISSION_STATE = {
    "none": mav.MISSION_STATE_NO_MISSION,
    "not_started": mav.MISSION_STATE_NOT_STARTED,
    "active": mav.MISSION_STATE_ACTIVE,
    "paused": mav.MISSION_STATE_PAUSED,
    "complete": mav.MISSION_STATE_COMPLETE,
}


def base_mode(tel: Telemetry) -> int:
    """ArduCopter's base_mode: CUSTOM_MODE_ENABLED | GUIDED_ENABLED | STABILIZE_ENABLED (+ SAFETY_ARMED)."""
    m = (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_GUIDED_ENABLED
         | mav.MAV_MODE_FLAG_STABILIZE_ENABLED)
    if tel.armed:
        m |= mav.MAV_MODE_FLAG_SAFETY_ARMED
    return m


def heartbeat(enc, tel: Telemetry):
    return enc.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, base_mode(tel),
                                number_of(tel.mode),
                                SYSTEM_STATUS.get(tel.system_status, mav.MAV_STATE_STANDBY))


def load_heartbeat(enc):
    """The canister component: a generic peripheral, autopilot INVALID (so no GCS takes it for a
    vehicle: pymavlink, MAVProxy and MAVSDK ignore MAV_AUTOPILOT_INVALID, QGC ignores compid != 1)."""
    return enc.heartbeat_encode(mav.MAV_TYPE_GENERIC, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE)


# ---- SYS_STATUS -----------------------------------------------------------------------------
SENSOR_BITS = {
    "gyro": mav.MAV_SYS_STATUS_SENSOR_3D_GYRO,
    "accel": mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
    "mag": mav.MAV_SYS_STATUS_SENSOR_3D_MAG,
    "baro": mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE,
    "gps": mav.MAV_SYS_STATUS_SENSOR_GPS,
    "rangefinder": mav.MAV_SYS_STATUS_SENSOR_LASER_POSITION,
    "battery": mav.MAV_SYS_STATUS_SENSOR_BATTERY,
    "prearm": mav.MAV_SYS_STATUS_PREARM_CHECK,
}
CONTROL_BITS = (mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                | mav.MAV_SYS_STATUS_SENSOR_YAW_POSITION | mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
                | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
                | mav.MAV_SYS_STATUS_AHRS)


def sensor_bits(tel: Telemetry) -> tuple[int, int, int]:
    present = CONTROL_BITS
    for bit in SENSOR_BITS.values():
        present |= bit
    enabled = present
    healthy = CONTROL_BITS
    for name, bit in SENSOR_BITS.items():
        if tel.sensors_healthy.get(name, False):
            healthy |= bit
    p, e, h = geofence_bits(tel.fence)
    return present | p, enabled | e, healthy | h


def sys_status(enc, tel: Telemetry, storage_ok: bool = True):
    """SYS_STATUS; ``storage_ok`` False (a parameter or mission save failed) clears the health of
    MAV_SYS_STATUS_LOGGING, the bit ArduPilot uses for its storage/logging."""
    present, enabled, healthy = sensor_bits(tel)
    present |= mav.MAV_SYS_STATUS_LOGGING
    enabled |= mav.MAV_SYS_STATUS_LOGGING
    if storage_ok:
        healthy |= mav.MAV_SYS_STATUS_LOGGING
    return enc.sys_status_encode(present, enabled, healthy, 100, C.volts_to_mv(tel.battery_voltage),
                                 C.amps_to_ca(tel.battery_current), C.fraction_to_percent(tel.battery_remaining),
                                 0, 0, 0, 0, 0, 0)


# ---- position -------------------------------------------------------------------------------
class SnapshotFrame:
    """The geodetic frame as the builders of one telemetry snapshot see it: ``to_geodetic`` of each
    position converted once per snapshot (a navigation tick), however many messages carry it
    (GLOBAL_POSITION_INT, GPS_RAW_INT, VFR_HUD, SCALED_PRESSURE, ...). :meth:`at` starts a new
    snapshot; every other attribute is the wrapped frame's (:class:`physics.geo.LocalFrame`)."""

    def __init__(self, origin):
        self.origin = origin
        self._tel = None
        self._memo: dict = {}

    def at(self, tel) -> "SnapshotFrame":
        """This frame for the snapshot ``tel`` (the memo is emptied when the snapshot changes)."""
        if tel is not self._tel:
            self._tel = tel
            self._memo.clear()
        return self

    def to_geodetic(self, e: float, n: float, u: float) -> tuple[float, float, float]:
        key = (e, n, u)
        r = self._memo.get(key)
        if r is None:
            r = self._memo[key] = self.origin.to_geodetic(e, n, u)
        return r

    def __getattr__(self, name):
        return getattr(self.origin, name)


def _geo(origin, enu):
    """(lat deg, lon deg, alt m AMSL) of the ENU position ``enu`` (m) in ``origin``'s frame."""
    return origin.to_geodetic(float(enu[0]), float(enu[1]), float(enu[2]))


def global_position_int(enc, tel: Telemetry, origin, pos=None, vel=None, psi=None):
    pos = tel.pos_enu if pos is None else pos
    vel = tel.vel_enu if vel is None else vel
    psi = tel.euler[2] if psi is None else psi
    lat, lon, alt = _geo(origin, pos)
    vn = C.enu_to_ned(vel)
    return enc.global_position_int_encode(
        C.s_to_ms_u32(tel.time_s), C.deg_to_e7(lat), C.deg_to_e7(lon), C.m_to_mm(alt),
        C.m_to_mm(pos[2] - tel.home_enu[2]), C.mps_to_cms_i16(vn[0]), C.mps_to_cms_i16(vn[1]),
        C.mps_to_cms_i16(vn[2]), C.heading_cdeg(psi))


def local_position_ned(enc, tel: Telemetry):
    p = C.enu_to_ned(tel.pos_enu)
    v = C.enu_to_ned(tel.vel_enu)
    return enc.local_position_ned_encode(C.s_to_ms_u32(tel.time_s), *p, *v)


def home_position(enc, tel: Telemetry, origin):
    lat, lon, alt = _geo(origin, tel.home_enu)
    x, y, z = C.enu_to_ned(tel.home_enu)
    return enc.home_position_encode(C.deg_to_e7(lat), C.deg_to_e7(lon), C.m_to_mm(alt), x, y, z,
                                    [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, C.s_to_us(tel.time_s))


# ---- attitude -------------------------------------------------------------------------------
def attitude(enc, tel: Telemetry):
    roll, pitch, yaw = C.euler_enu_to_ned(tel.euler)
    p, q, r = C.flu_to_frd(tel.omega_body)
    return enc.attitude_encode(C.s_to_ms_u32(tel.time_s), roll, pitch, yaw, p, q, r)


def attitude_quaternion(enc, tel: Telemetry):
    q = C.quat_enu_to_ned(C.quat_from_euler(*tel.euler))
    p, qq, r = C.flu_to_frd(tel.omega_body)
    return enc.attitude_quaternion_encode(C.s_to_ms_u32(tel.time_s), *q, p, qq, r)


def vfr_hud(enc, tel: Telemetry, origin):
    _, _, alt = _geo(origin, tel.pos_enu)
    return enc.vfr_hud_encode(float(tel.airspeed), float(tel.groundspeed), C.heading_deg(tel.euler[2]),
                              C.fraction_to_percent(tel.throttle) if C.finite(tel.throttle) else 0,
                              float(alt), float(tel.vel_enu[2]))


# ---- status ---------------------------------------------------------------------------------
def extended_sys_state(enc, tel: Telemetry):
    return enc.extended_sys_state_encode(mav.MAV_VTOL_STATE_UNDEFINED,
                                         LANDED_STATE.get(tel.landed_state, mav.MAV_LANDED_STATE_UNDEFINED))


def battery_status(enc, tel: Telemetry):
    return enc.battery_status_encode(
        0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LIPO, C.INT16_MAX,
        C.cell_voltages_mv(tel.battery_voltage), C.amps_to_ca(tel.battery_current),
        C.mah_to_int(tel.battery_consumed_mah), C.wh_to_hj(tel.battery_energy_wh),
        C.fraction_to_percent(tel.battery_remaining))


def system_time(enc, tel: Telemetry, wall_time: float):
    unix_us = C.s_to_us(wall_time) if wall_time > 1.0e9 else 0  # only a real epoch clock is a date
    return enc.system_time_encode(unix_us, C.s_to_ms_u32(tel.time_s))


def mission_current(enc, tel: Telemetry):
    total = max(0, int(tel.mission_count) - 1) if tel.mission_count > 0 else C.UINT16_MAX
    return enc.mission_current_encode(max(0, min(C.UINT16_MAX, int(tel.mission_current))), total,
                                      MISSION_STATE.get(tel.mission_state, mav.MISSION_STATE_UNKNOWN), 0)


def servo_output_raw(enc, tel: Telemetry, params):
    pwm_min = int(params.get("MOT_PWM_MIN", 1000))
    pwm_max = int(params.get("MOT_PWM_MAX", 2000))
    out = C.servo_outputs(tel.motor_voltages, tel.motor_max_voltage, pwm_min, pwm_max,
                          servos=tel.servo_outputs)
    return enc.servo_output_raw_encode(C.s_to_us(tel.time_s) & C.UINT32_MAX, 0, *out)


def distance_sensor(enc, tel: Telemetry):
    max_cm = C.m_to_cm_u16(tel.rangefinder_max)
    cur = tel.range_down
    cur_cm = C.m_to_cm_u16(cur) if C.finite(cur) and cur <= tel.rangefinder_max else C.UINT16_MAX
    return enc.distance_sensor_encode(C.s_to_ms_u32(tel.time_s), 20, max_cm, cur_cm,
                                      mav.MAV_DISTANCE_SENSOR_LASER, 0, mav.MAV_SENSOR_ROTATION_PITCH_270, 255)


def raw_imu(enc, tel: Telemetry):
    ax, ay, az = C.accel_to_mg(C.flu_to_frd(tel.accel_body))
    gx, gy, gz = C.gyro_to_mrads(C.flu_to_frd(tel.omega_body))
    mx, my, mz = C.mag_body_mgauss(C.euler_enu_to_ned(tel.euler))
    return enc.raw_imu_encode(C.s_to_us(tel.time_s), ax, ay, az, gx, gy, gz, mx, my, mz)


AIR_TEMPERATURE_C = 20.0   # what the simulated barometer reads


def scaled_pressure(enc, tel: Telemetry, origin):
    _, _, alt = _geo(origin, tel.pos_enu)
    return enc.scaled_pressure_encode(C.s_to_ms_u32(tel.time_s), C.isa_pressure_hpa(alt), 0.0,
                                      C.celsius_to_cdeg(AIR_TEMPERATURE_C))


HIGHRES_IMU_FIELDS = 0x1FFF    # accel, gyro, mag, abs/diff pressure, pressure altitude, temperature updated


def highres_imu(enc, tel: Telemetry, origin):
    """ArduCopter's HIGHRES_IMU (sent on request only): the IMU in SI floats (FRD), the compass in gauss,
    the barometer (hPa; diff_pressure against the pressure at home, as ArduPilot's ground pressure)."""
    _, _, alt = _geo(origin, tel.pos_enu)
    _, _, home_alt = _geo(origin, tel.home_enu)
    p, p0 = C.isa_pressure_hpa(alt), C.isa_pressure_hpa(home_alt)
    return enc.highres_imu_encode(C.s_to_us(tel.time_s), *C.flu_to_frd(tel.accel_body), *C.flu_to_frd(tel.omega_body),
                                  *C.mag_body_gauss(C.euler_enu_to_ned(tel.euler)), p, p - p0, float(alt),
                                  AIR_TEMPERATURE_C, HIGHRES_IMU_FIELDS, 0)


# ---- RC, targets, wind ----------------------------------------------------------------------
RC_CHANNELS_FIELDS = 18


def rc_channels(enc, tel: Telemetry):
    """RC_CHANNELS as ArduPilot sends it: the receiver's channel count, 18 pulse widths (µs, 0 = none) and
    the RSSI (255 = unknown: no RSSI source)."""
    us = [C.pulse_s_to_us(p) for p in tel.rc_pulses][:RC_CHANNELS_FIELDS]
    us += [0] * (RC_CHANNELS_FIELDS - len(us))
    return enc.rc_channels_encode(C.s_to_ms_u32(tel.time_s), len(tel.rc_pulses), *us, C.rssi_to_mavlink(tel.rc_rssi))


#: ArduCopter fills every field of ATTITUDE_TARGET (typemask 0); this vehicle has no body-rate targets
#: (the controllers' inner rates are their own), so the rates are 0 and flagged ignored
ATTITUDE_TARGET_RATES_IGNORED = (mav.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                                 | mav.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                                 | mav.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE)


def attitude_target(enc, tel: Telemetry):
    """ATTITUDE_TARGET: the controller's desired attitude (NED quaternion) and the collective thrust 0..1."""
    q = C.quat_enu_to_ned(C.quat_from_euler(*tel.attitude_target))
    thrust = float(tel.throttle) if C.finite(tel.throttle) else 0.0
    return enc.attitude_target_encode(C.s_to_ms_u32(tel.time_s), ATTITUDE_TARGET_RATES_IGNORED, q, 0.0, 0.0, 0.0,
                                      thrust)


def nav_controller_output(enc, tel: Telemetry):
    """NAV_CONTROLLER_OUTPUT as ArduCopter's: the desired roll, pitch (deg) and yaw (deg, -180..180),
    the bearing and distance to the navigation target, the altitude and cross-track errors (m)."""
    roll, pitch, yaw = C.euler_enu_to_ned(tel.attitude_target)
    bearing, dist, alt_err, xtrack = C.nav_controller_fields(tel.pos_enu, tel.nav_target_enu, tel.nav_reference_enu)
    return enc.nav_controller_output_encode(math.degrees(roll), math.degrees(pitch), C.angle_deg_i16(yaw), bearing,
                                            dist, alt_err, 0.0, xtrack)


def wind(enc, tel: Telemetry):
    """ArduPilot's WIND (168): where the simulated wind at the vehicle comes from (deg), its speed and
    vertical speed (m/s)."""
    return enc.wind_encode(*C.wind_report(tel.wind_enu))


# ---- power, vibration, rangefinder (what ArduCopter streams and clients wait for) ------------------
def rangefinder(enc, tel: Telemetry):
    """ArduPilot's RANGEFINDER (m, V) of the downward rangefinder: out of range reads its maximum."""
    d = tel.range_down if C.finite(tel.range_down) and tel.range_down <= tel.rangefinder_max else tel.rangefinder_max
    return enc.rangefinder_encode(float(d), 0.0)


POWER_VCC_MV = 5000   # board supply as ArduPilot SITL reports it; no servo rail
POWER_FLAGS = mav.MAV_POWER_STATUS_BRICK_VALID


def power_status(enc, tel: Telemetry):
    return enc.power_status_encode(POWER_VCC_MV, 0, POWER_FLAGS)


class Vibration:
    """ArduPilot's vibration estimate (AP_InertialSensor::calc_vibration_and_clipping): the IMU's
    specific force ``a`` (m/s², FLU) against a 5 Hz low-passed floor, the RMS of the difference
    low-passed at 2 Hz. Updated from each telemetry snapshot with its sim-time step."""

    FLOOR_HZ = 5.0
    VIBE_HZ = 2.0

    def __init__(self):
        self.floor = None
        self.sq = [0.0, 0.0, 0.0]
        self.t = None

    def update(self, tel: Telemetry) -> None:
        a = tel.accel_body
        if not C.finite(*a):
            return
        if self.floor is None or self.t is None or tel.time_s < self.t:
            self.floor, self.t = list(map(float, a)), float(tel.time_s)
            return
        dt = float(tel.time_s) - self.t
        if dt <= 0.0:
            return
        self.t = float(tel.time_s)
        kf = 1.0 - math.exp(-2.0 * math.pi * self.FLOOR_HZ * dt)
        kv = 1.0 - math.exp(-2.0 * math.pi * self.VIBE_HZ * dt)
        for i in range(3):
            self.floor[i] += (float(a[i]) - self.floor[i]) * kf
            d = float(a[i]) - self.floor[i]
            self.sq[i] += (d * d - self.sq[i]) * kv

    def levels(self) -> tuple[float, float, float]:
        """m/s² per axis (FRD, as ArduPilot reports: the magnitudes are the same in FLU)."""
        return tuple(math.sqrt(max(0.0, v)) for v in self.sq)


def vibration(enc, tel: Telemetry, vibe: Vibration):
    x, y, z = vibe.levels()
    return enc.vibration_encode(C.s_to_us(tel.time_s), x, y, z, 0, 0, 0)


# ---- compass calibration ----------------------------------------------------------------------
MAG_CAL_STATUS = {
    "not_started": mav.MAG_CAL_NOT_STARTED, "waiting_to_start": mav.MAG_CAL_WAITING_TO_START,
    "running_step_one": mav.MAG_CAL_RUNNING_STEP_ONE, "running_step_two": mav.MAG_CAL_RUNNING_STEP_TWO,
    "success": mav.MAG_CAL_SUCCESS, "failed": mav.MAG_CAL_FAILED,
}
_MAG_RUNNING = {mav.MAG_CAL_WAITING_TO_START, mav.MAG_CAL_RUNNING_STEP_ONE, mav.MAG_CAL_RUNNING_STEP_TWO}


def mag_cal_progress(enc, tel: Telemetry):
    """MAG_CAL_PROGRESS of the compass being calibrated (None: none is), as ArduPilot's
    Compass::send_mag_cal_progress: completion_mask all set, direction 0."""
    for m in tel.mag_cal:
        st = MAG_CAL_STATUS.get(m.status)
        if st in _MAG_RUNNING:
            return enc.mag_cal_progress_encode(m.compass_id, m.cal_mask, st, m.attempt,
                                               C.clamp_int(m.completion_pct, 0, 100), [0xFF] * 10, 0.0, 0.0, 0.0)
    return None


def mag_cal_report(enc, tel: Telemetry):
    """MAG_CAL_REPORT of a finished calibration (None: none has finished), as ArduPilot's
    Compass::send_mag_cal_report: offsets mGauss, unit diagonals, no off-diagonals, orientation
    unchanged (ROTATION_NONE), scale factor 1."""
    for m in tel.mag_cal:
        st = MAG_CAL_STATUS.get(m.status)
        if st in (mav.MAG_CAL_SUCCESS, mav.MAG_CAL_FAILED):
            ox, oy, oz = (float(v) for v in m.offsets)
            return enc.mag_cal_report_encode(m.compass_id, m.cal_mask, st, int(bool(m.autosaved)), float(m.fitness),
                                             ox, oy, oz, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0, 0, 1.0)
    return None


# ---- canister component ---------------------------------------------------------------------
def load_global_position_int(enc, tel: Telemetry, origin):
    return global_position_int(enc, tel, origin, pos=tel.load_pos_enu, vel=tel.load_vel_enu,
                               psi=float("nan"))


def load_named_values(enc, tel: Telemetry):
    t = C.s_to_ms_u32(tel.time_s)
    # canister position relative to the vehicle, NED metres (names <= 10 characters)
    rel = C.enu_to_ned(tuple(a - b for a, b in zip(tel.load_pos_enu, tel.pos_enu)))
    vals = (("tension", tel.cable_tension), ("swing", tel.swing_angle),
            ("submerged", tel.submerged_fraction), ("fill_ml", tel.fill_ml),
            ("load_dn", rel[0]), ("load_de", rel[1]), ("load_dd", rel[2]))
    return [enc.named_value_float_encode(t, name.encode(), float(v) if C.finite(v) else math.nan)
            for name, v in vals]


# name -> (builder(enc, tel, origin, params, wall_time), MAVLink message id)
BUILDERS = {
    "SYS_STATUS": (lambda e, t, o, p, w: sys_status(e, t), mav.MAVLINK_MSG_ID_SYS_STATUS),
    "GPS_RAW_INT": (lambda e, t, o, p, w: gps_raw_int(e, t, o), mav.MAVLINK_MSG_ID_GPS_RAW_INT),
    "GLOBAL_POSITION_INT": (lambda e, t, o, p, w: global_position_int(e, t, o),
                            mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT),
    "LOCAL_POSITION_NED": (lambda e, t, o, p, w: local_position_ned(e, t), mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED),
    "ATTITUDE": (lambda e, t, o, p, w: attitude(e, t), mav.MAVLINK_MSG_ID_ATTITUDE),
    "ATTITUDE_QUATERNION": (lambda e, t, o, p, w: attitude_quaternion(e, t),
                            mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION),
    "VFR_HUD": (lambda e, t, o, p, w: vfr_hud(e, t, o), mav.MAVLINK_MSG_ID_VFR_HUD),
    "HOME_POSITION": (lambda e, t, o, p, w: home_position(e, t, o), mav.MAVLINK_MSG_ID_HOME_POSITION),
    "EXTENDED_SYS_STATE": (lambda e, t, o, p, w: extended_sys_state(e, t), mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE),
    "BATTERY_STATUS": (lambda e, t, o, p, w: battery_status(e, t), mav.MAVLINK_MSG_ID_BATTERY_STATUS),
    "SYSTEM_TIME": (lambda e, t, o, p, w: system_time(e, t, w), mav.MAVLINK_MSG_ID_SYSTEM_TIME),
    "MISSION_CURRENT": (lambda e, t, o, p, w: mission_current(e, t), mav.MAVLINK_MSG_ID_MISSION_CURRENT),
    "SERVO_OUTPUT_RAW": (lambda e, t, o, p, w: servo_output_raw(e, t, p), mav.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW),
    "DISTANCE_SENSOR": (lambda e, t, o, p, w: distance_sensor(e, t), mav.MAVLINK_MSG_ID_DISTANCE_SENSOR),
    "RAW_IMU": (lambda e, t, o, p, w: raw_imu(e, t), mav.MAVLINK_MSG_ID_RAW_IMU),
    "SCALED_PRESSURE": (lambda e, t, o, p, w: scaled_pressure(e, t, o), mav.MAVLINK_MSG_ID_SCALED_PRESSURE),
    "EKF_STATUS_REPORT": (lambda e, t, o, p, w: ekf_status_report(e, t), mav.MAVLINK_MSG_ID_EKF_STATUS_REPORT),
    "RANGEFINDER": (lambda e, t, o, p, w: rangefinder(e, t), mav.MAVLINK_MSG_ID_RANGEFINDER),
    "POWER_STATUS": (lambda e, t, o, p, w: power_status(e, t), mav.MAVLINK_MSG_ID_POWER_STATUS),
    # the compass calibration's (a builder may return None: nothing to say now)
    "MAG_CAL_PROGRESS": (lambda e, t, o, p, w: mag_cal_progress(e, t), mav.MAVLINK_MSG_ID_MAG_CAL_PROGRESS),
    "MAG_CAL_REPORT": (lambda e, t, o, p, w: mag_cal_report(e, t), mav.MAVLINK_MSG_ID_MAG_CAL_REPORT),
    "RC_CHANNELS": (lambda e, t, o, p, w: rc_channels(e, t), mav.MAVLINK_MSG_ID_RC_CHANNELS),
    "NAV_CONTROLLER_OUTPUT": (lambda e, t, o, p, w: nav_controller_output(e, t),
                              mav.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT),
    "WIND": (lambda e, t, o, p, w: wind(e, t), mav.MAVLINK_MSG_ID_WIND),
    "ATTITUDE_TARGET": (lambda e, t, o, p, w: attitude_target(e, t), mav.MAVLINK_MSG_ID_ATTITUDE_TARGET),
    "HIGHRES_IMU": (lambda e, t, o, p, w: highres_imu(e, t, o), mav.MAVLINK_MSG_ID_HIGHRES_IMU),
    "FENCE_STATUS": (lambda e, t, o, p, w: fence_status(e, t), mav.MAVLINK_MSG_ID_FENCE_STATUS),
    "WINCH_STATUS": (lambda e, t, o, p, w: winch_status(e, t), mav.MAVLINK_MSG_ID_WINCH_STATUS),
    # VIBRATION needs the filter state of the streams service: built there (streams.TelemetryStreams)
    "VIBRATION": (None, mav.MAVLINK_MSG_ID_VIBRATION),
}
NAME_BY_ID = {mid: name for name, (_, mid) in BUILDERS.items()}

# Default rates (Hz) streamed without any request, so QGC, MAVSDK and dronekit work out of the box.
# (ArduCopter's SRn_* default to 0 on a SITL port: it streams nothing until a GCS asks; MAVProxy then
# asks 4 Hz for every group, QGC its own rates.) Every default rate divides 10 Hz, so that the streams
# fall due on the one 0.1 s grid (streams.next_slot) and a real-time vehicle wakes 10 times a second.
DEFAULT_RATES_HZ = {
    "SYS_STATUS": 2.0, "GPS_RAW_INT": 2.0, "GLOBAL_POSITION_INT": 5.0, "LOCAL_POSITION_NED": 5.0,
    "ATTITUDE": 10.0, "ATTITUDE_QUATERNION": 10.0, "VFR_HUD": 5.0, "HOME_POSITION": 0.5,
    "EXTENDED_SYS_STATE": 2.0, "BATTERY_STATUS": 1.0, "SYSTEM_TIME": 1.0, "MISSION_CURRENT": 1.0,
    "SERVO_OUTPUT_RAW": 2.0, "DISTANCE_SENSOR": 2.0, "RAW_IMU": 2.0, "SCALED_PRESSURE": 1.0,
    "EKF_STATUS_REPORT": 2.0, "RANGEFINDER": 2.0, "POWER_STATUS": 1.0, "VIBRATION": 1.0,
    "MAG_CAL_PROGRESS": 2.0, "MAG_CAL_REPORT": 2.0,
    "RC_CHANNELS": 2.0, "NAV_CONTROLLER_OUTPUT": 2.0, "WIND": 1.0, "FENCE_STATUS": 1.0,
    "WINCH_STATUS": 2.0,     # (only with a winch: gcs_bridge.winch)
    # ATTITUDE_TARGET and HIGHRES_IMU: on request only (SET_MESSAGE_INTERVAL, REQUEST_MESSAGE), as ArduCopter
    "ATTITUDE_TARGET": 0.0, "HIGHRES_IMU": 0.0,
}

# REQUEST_DATA_STREAM groups, as ArduCopter assigns its messages to them (GCS_Mavlink.cpp, STREAM_*_msgs).
# HOME_POSITION, EXTENDED_SYS_STATE and ATTITUDE_QUATERNION belong to none there either: they are
# streamed by default and by SET_MESSAGE_INTERVAL only; ATTITUDE_TARGET and HIGHRES_IMU only on request.
STREAM_GROUPS = {
    mav.MAV_DATA_STREAM_RAW_SENSORS: ("RAW_IMU", "SCALED_PRESSURE"),
    mav.MAV_DATA_STREAM_EXTENDED_STATUS: ("SYS_STATUS", "POWER_STATUS", "MISSION_CURRENT", "GPS_RAW_INT",
                                          "NAV_CONTROLLER_OUTPUT", "FENCE_STATUS"),
    mav.MAV_DATA_STREAM_RC_CHANNELS: ("SERVO_OUTPUT_RAW", "RC_CHANNELS"),
    mav.MAV_DATA_STREAM_POSITION: ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"),
    mav.MAV_DATA_STREAM_EXTRA1: ("ATTITUDE",),
    mav.MAV_DATA_STREAM_EXTRA2: ("VFR_HUD",),
    mav.MAV_DATA_STREAM_EXTRA3: ("SYSTEM_TIME", "WIND", "RANGEFINDER", "DISTANCE_SENSOR", "BATTERY_STATUS",
                                 "EKF_STATUS_REPORT", "VIBRATION", "MAG_CAL_REPORT", "MAG_CAL_PROGRESS",
                                 "WINCH_STATUS"),
}
