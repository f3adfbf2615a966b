"""All conversions between the project's SI / ENU / FLU world and MAVLink's units and frames.

Nothing else in ``gcs_bridge`` multiplies by 1e7, 100 or 1000, or swaps axes: every such step is a
function here with a unit test in ``tests/gcs_bridge/test_bridge_convert.py``.

Frames (ERRATA §1 of docs/thesis.md; each checked numerically in the test file):

* position / velocity:  X_enu = y_N (east),  Y_enu = x_N (north),  Z_enu = -z_N
* body rates / torques: p = p_F,  q = -q_F,  r = -r_F      (FLU <-> FRD)
* Euler angles:         roll = phi,  pitch = -theta,  yaw = pi/2 - psi (wrapped)
* quaternion (w,x,y,z): q_enu = a (x) q_ned (x) b with a = (0, 1/sqrt2, 1/sqrt2, 0), b = (0, 1, 0, 0);
  a and b are pure unit quaternions, so the same formula maps NED -> ENU and ENU -> NED.

All of these maps are involutions (applying one twice gives the input back).

MAVLink units: degE7 (int32 degrees * 1e7), mm, cm, cm/s, cdeg, mV, cA, percent, µs, ms.
Integer outputs are rounded and clamped into the field's range; non-finite inputs give the
field's "unknown" value where MAVLink defines one.
"""
from __future__ import annotations

import math
from typing import Iterable, Sequence

from mission.items import MOTOR_OF_CHANNEL
from physics.geo import heading_to_yaw
from physics.geometry import wrap_pi

Vec3 = tuple[float, float, float]

INT8_MAX, INT16_MIN, INT16_MAX = 127, -32768, 32767
UINT16_MAX = 65535
INT32_MIN, INT32_MAX = -(2 ** 31), 2 ** 31 - 1
UINT32_MAX = 2 ** 32 - 1

_S = 1.0 / math.sqrt(2.0)


# ----------------------------------------------------------------------------------- helpers
def finite(*xs: float) -> bool:
    """True if every value is a finite number."""
    try:
        for x in xs:
            if not math.isfinite(float(x)):
                return False
    except (TypeError, ValueError):
        return False
    return True


def clamp_int(v: float, lo: int, hi: int, unknown: int | None = None) -> int:
    """Round ``v`` to the nearest int inside ``[lo, hi]``; non-finite gives ``unknown`` (or 0)."""
    try:
        v = float(v)
    except (TypeError, ValueError):
        v = math.nan
    if not math.isfinite(v):
        return unknown if unknown is not None else 0
    return int(max(lo, min(hi, round(v))))


def wrap_2pi(a: float) -> float:
    """Wrap an angle (rad) into [0, 2*pi)."""
    r = a % (2.0 * math.pi)
    return 0.0 if r >= 2.0 * math.pi else r


# ------------------------------------------------------------------------------ vector frames
def enu_to_ned(v: Sequence[float]) -> Vec3:
    """World vector ENU -> NED: (x_N, y_N, z_N) = (Y, X, -Z)."""
    return (float(v[1]), float(v[0]), -float(v[2]))


def ned_to_enu(v: Sequence[float]) -> Vec3:
    """World vector NED -> ENU: (X, Y, Z) = (y_N, x_N, -z_N)."""
    return (float(v[1]), float(v[0]), -float(v[2]))


def flu_to_frd(v: Sequence[float]) -> Vec3:
    """Body vector (rates, torques, specific force) FLU -> FRD: (x, -y, -z)."""
    return (float(v[0]), -float(v[1]), -float(v[2]))


def frd_to_flu(v: Sequence[float]) -> Vec3:
    """Body vector FRD -> FLU: (x, -y, -z)."""
    return (float(v[0]), -float(v[1]), -float(v[2]))


# ------------------------------------------------------------------------------------ angles
def yaw_enu_to_ned(psi: float) -> float:
    """Heading psi (rad, from East towards North) -> MAVLink yaw (rad from North towards East),
    wrapped into [-pi, pi) (:func:`physics.geo.heading_to_yaw`: the formula is its own inverse)."""
    return heading_to_yaw(psi)


def yaw_ned_to_enu(yaw: float) -> float:
    """MAVLink yaw (rad from North, clockwise) -> psi (rad from East, anticlockwise), in [-pi, pi)."""
    return heading_to_yaw(yaw)


def yaw_rate_enu_to_ned(r_enu: float) -> float:
    """Yaw rate about +Z up -> about +z down."""
    return -float(r_enu)


def yaw_rate_ned_to_enu(r_ned: float) -> float:
    return -float(r_ned)


def euler_enu_to_ned(euler: Sequence[float]) -> Vec3:
    """(phi, theta, psi) ZYX in ENU/FLU -> (roll, pitch, yaw) ZYX in NED/FRD."""
    phi, theta, psi = (float(a) for a in euler)
    return (phi, -theta, yaw_enu_to_ned(psi))


def euler_ned_to_enu(rpy: Sequence[float]) -> Vec3:
    roll, pitch, yaw = (float(a) for a in rpy)
    return (roll, -pitch, yaw_ned_to_enu(yaw))


def heading_cdeg(psi: float) -> int:
    """psi (rad, ENU) -> compass heading in centidegrees 0..35999 (UINT16_MAX if unknown)."""
    if not finite(psi):
        return UINT16_MAX
    deg = math.degrees(wrap_2pi(math.pi / 2.0 - psi))
    c = int(round(deg * 100.0))
    return 0 if c >= 36000 else c


def heading_deg(psi: float) -> int:
    """psi (rad, ENU) -> compass heading in whole degrees 0..359 (VFR_HUD)."""
    if not finite(psi):
        return 0
    d = int(round(math.degrees(wrap_2pi(math.pi / 2.0 - psi))))
    return 0 if d >= 360 else d


# -------------------------------------------------------------------------------- quaternions
def quat_mul(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float, float]:
    """Hamilton product a (x) b, (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def quat_from_euler(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    """ZYX Euler (R = Rz(psi) Ry(theta) Rx(phi)) -> unit quaternion (w, x, y, z), same frames."""
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    return (cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


_QA = (0.0, _S, _S, 0.0)
_QB = (0.0, 1.0, 0.0, 0.0)


def _canonical(q: Sequence[float]) -> tuple[float, float, float, float]:
    w, x, y, z = (float(c) for c in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n == 0.0 or not math.isfinite(n):
        return (1.0, 0.0, 0.0, 0.0)
    if w < 0:  # q and -q are the same rotation; report w >= 0
        w, x, y, z = -w, -x, -y, -z
    return (w / n, x / n, y / n, z / n)


def euler_from_quat(q: Sequence[float]) -> Vec3:
    """Unit quaternion (w, x, y, z) -> ZYX Euler (phi, theta, psi), same frames (the inverse of
    :func:`quat_from_euler`; pitch clipped at +-90 deg)."""
    w, x, y, z = (float(a) for a in q)
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (phi, theta, psi)


def quat_enu_to_ned(q_enu: Sequence[float]) -> tuple[float, float, float, float]:
    """Attitude quaternion (ENU <- FLU) -> (NED <- FRD), ERRATA §1; normalised, w >= 0."""
    return _canonical(quat_mul(quat_mul(_QA, q_enu), _QB))


def quat_ned_to_enu(q_ned: Sequence[float]) -> tuple[float, float, float, float]:
    """Attitude quaternion (NED <- FRD) -> (ENU <- FLU); the same formula as the other way."""
    return _canonical(quat_mul(quat_mul(_QA, q_ned), _QB))


# --------------------------------------------------------------------------- geodetic units
def deg_to_e7(deg: float) -> int:
    """Degrees -> degE7 int32 (0 if not finite)."""
    return clamp_int(float(deg) * 1e7 if finite(deg) else float("nan"), INT32_MIN, INT32_MAX, 0)


def e7_to_deg(e7: int) -> float:
    return float(e7) * 1e-7


def m_to_mm(m: float) -> int:
    """Metres -> mm int32 (0 if not finite)."""
    return clamp_int(float(m) * 1000.0 if finite(m) else float("nan"), INT32_MIN, INT32_MAX, 0)


def mm_to_m(mm: int) -> float:
    return float(mm) / 1000.0


def m_to_cm_u16(m: float) -> int:
    """Distance in metres -> uint16 cm (DISTANCE_SENSOR). Non-finite -> UINT16_MAX."""
    return clamp_int(float(m) * 100.0 if finite(m) else float("nan"), 0, UINT16_MAX, UINT16_MAX)


def mps_to_cms_i16(v: float) -> int:
    """Speed m/s -> cm/s int16 (GLOBAL_POSITION_INT vx/vy/vz)."""
    return clamp_int(float(v) * 100.0 if finite(v) else float("nan"), INT16_MIN, INT16_MAX, 0)


def mps_to_cms_u16(v: float) -> int:
    """Speed m/s -> cm/s uint16 (GPS_RAW_INT vel; UINT16_MAX if unknown)."""
    return clamp_int(float(v) * 100.0 if finite(v) else float("nan"), 0, UINT16_MAX - 1, UINT16_MAX)


def ground_course_cdeg(vel_enu: Sequence[float], min_speed: float = 0.2) -> int:
    """Course over ground (GPS_RAW_INT cog) in cdeg 0..35999; UINT16_MAX when too slow to tell."""
    ve, vn = float(vel_enu[0]), float(vel_enu[1])
    if not finite(ve, vn) or math.hypot(ve, vn) < min_speed:
        return UINT16_MAX
    c = int(round(math.degrees(math.atan2(ve, vn)) % 360.0 * 100.0))
    return 0 if c >= 36000 else c


# ---------------------------------------------------------------------------- electric units
def volts_to_mv(v: float) -> int:
    """Volts -> mV uint16 (UINT16_MAX = unknown)."""
    return clamp_int(float(v) * 1000.0 if finite(v) else float("nan"), 0, UINT16_MAX - 1, UINT16_MAX)


def amps_to_ca(a: float) -> int:
    """Amperes -> cA int16 (-1 = unknown)."""
    return clamp_int(float(a) * 100.0 if finite(a) else float("nan"), -1, INT16_MAX, -1)


def fraction_to_percent(f: float) -> int:
    """0..1 -> 0..100 int8 (-1 = unknown)."""
    return clamp_int(float(f) * 100.0 if finite(f) else float("nan"), 0, 100, -1)


def mah_to_int(mah: float) -> int:
    """Consumed charge mAh -> int32 (-1 unknown)."""
    return clamp_int(mah, -1, INT32_MAX, -1)


def wh_to_hj(wh: float) -> int:
    """Energy Wh -> hJ int32 (BATTERY_STATUS.energy_consumed; -1 unknown). 1 Wh = 36 hJ."""
    return clamp_int(float(wh) * 36.0 if finite(wh) else float("nan"), -1, INT32_MAX, -1)


def cell_voltages_mv(v_total: float, n_cells: int = 10) -> list[int]:
    """BATTERY_STATUS.voltages[10]: total in cell 0 (as ArduPilot without cell monitoring), rest unused."""
    out = [UINT16_MAX] * n_cells
    out[0] = volts_to_mv(v_total)
    return out


# -------------------------------------------------------------------------------- time units
def s_to_ms_u32(t: float) -> int:
    """Seconds since boot -> ms uint32 (wraps like a real autopilot's millis())."""
    if not finite(t) or t < 0:
        return 0
    return int(t * 1000.0) & UINT32_MAX


def s_to_us(t: float) -> int:
    """Seconds -> µs uint64."""
    if not finite(t) or t < 0:
        return 0
    return int(t * 1e6)


def newton_to_kgf(f: float) -> float:
    """A force (N) as MAVLink's kg of force (WINCH_STATUS's tension: N / g0); NaN stays NaN."""
    return float(f) / G0


def interval_us_to_s(us: float) -> float | None:
    """SET_MESSAGE_INTERVAL param2 (µs) -> seconds; -1 -> 0.0 (off); 0 -> None (default)."""
    if not finite(us):
        return None
    us = float(us)
    if us < 0:
        return 0.0
    if us == 0:
        return None
    return us * 1e-6


def rate_hz_to_interval_s(hz: float) -> float:
    """REQUEST_DATA_STREAM rate (Hz) -> interval in seconds (0.0 = off)."""
    if not finite(hz) or hz <= 0:
        return 0.0
    return 1.0 / float(hz)


def cm_to_m(cm: float) -> float:
    return float(cm) / 100.0


def hdop_to_eph(hdop: float) -> int:
    """A GPS's HDOP -> GPS_RAW_INT eph (HDOP x 100, uint16; UINT16_MAX unknown)."""
    return clamp_int(float(hdop) * 100.0 if finite(hdop) else float("nan"), 0, UINT16_MAX - 1, UINT16_MAX)


# ----------------------------------------------------------------------------- motor outputs
# ArduPilot QUAD-PLUS output channel k (1-based) is driven by our motor MOTOR_FOR_AP_CHANNEL[k-1]
# (ours -> AP: 1->3, 2->1, 3->4, 4->2).
MOTOR_FOR_AP_CHANNEL = MOTOR_OF_CHANNEL                                        # (2, 4, 1, 3)
OURS_TO_AP = {m: k + 1 for k, m in enumerate(MOTOR_FOR_AP_CHANNEL)}            # {1: 3, 2: 1, 3: 4, 4: 2}


def motor_voltage_to_pwm(v: float, v_max: float, pwm_min: int, pwm_max: int) -> int:
    """Motor voltage -> PWM µs, linear from ``pwm_min`` at 0 V to ``pwm_max`` at ``v_max``."""
    if not finite(v, v_max) or v_max <= 0:
        return int(pwm_min)
    f = max(0.0, min(1.0, float(v) / float(v_max)))
    return clamp_int(pwm_min + f * (pwm_max - pwm_min), 0, UINT16_MAX)


def pwm_to_throttle(pwm: float, pwm_min: int, pwm_max: int) -> float:
    """A motor's PWM µs -> its throttle 0..1 (the inverse of :func:`motor_voltage_to_pwm`'s line;
    clipped to 0..1)."""
    if pwm_max <= pwm_min:
        return 0.0
    return max(0.0, min(1.0, (float(pwm) - pwm_min) / (pwm_max - pwm_min)))


def servo_outputs(motor_voltages: Sequence[float], v_max: float, pwm_min: int, pwm_max: int,
                  channels: int = 16, servos: Sequence[int] = ()) -> list[int]:
    """Our four motor voltages -> SERVO_OUTPUT_RAW servo1..servoN in ArduPilot channel order; the
    channels after the motors from ``servos`` (PWM µs by channel, DO_SET_SERVO's; 0 = not driven)."""
    out = [0] * channels
    for ch in range(len(MOTOR_FOR_AP_CHANNEL), min(channels, len(servos))):
        out[ch] = clamp_int(servos[ch], 0, UINT16_MAX)
    for ch, motor in enumerate(MOTOR_FOR_AP_CHANNEL):
        out[ch] = motor_voltage_to_pwm(motor_voltages[motor - 1], v_max, pwm_min, pwm_max)
    return out


# ------------------------------------------------------------------------------- mission x/y
GLOBAL_FRAMES = frozenset({0, 3, 5, 6, 10, 11})      # x/y are latitude/longitude
LOCAL_FRAMES = frozenset({1, 4, 7, 8, 9, 20, 21})     # x/y are metres
INT_FRAME_TO_PLAIN = {5: 0, 6: 3, 11: 10}             # *_INT frames stored as their plain twins


def mission_int_xy_to_float(frame: int, x: int, y: int) -> tuple[float, float]:
    """MISSION_ITEM_INT x/y -> MissionItem x/y: degE7 -> deg (global), 1e4*m -> m (local), raw else."""
    if frame in GLOBAL_FRAMES:
        return e7_to_deg(x), e7_to_deg(y)
    if frame in LOCAL_FRAMES:
        return float(x) * 1e-4, float(y) * 1e-4
    return float(x), float(y)


def mission_float_xy_to_int(frame: int, x: float, y: float) -> tuple[int, int]:
    """MissionItem x/y -> MISSION_ITEM_INT x/y (inverse of :func:`mission_int_xy_to_float`)."""
    if frame in GLOBAL_FRAMES:
        return deg_to_e7(x), deg_to_e7(y)
    if frame in LOCAL_FRAMES:
        return (clamp_int(float(x) * 1e4 if finite(x) else float("nan"), INT32_MIN, INT32_MAX, 0),
                clamp_int(float(y) * 1e4 if finite(y) else float("nan"), INT32_MIN, INT32_MAX, 0))
    return clamp_int(x, INT32_MIN, INT32_MAX, 0), clamp_int(y, INT32_MIN, INT32_MAX, 0)


def valid_lat_lon(lat: float, lon: float) -> bool:
    return finite(lat, lon) and -90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0


def lat_lon_problem(lat: float, lon: float) -> str:
    """Why a latitude/longitude a command gives (deg; NaN: not given) is no position, or "" (a COMMAND_INT
    x of INT32_MIN is latitude -214.7483648: refused, not taken as "not given")."""
    if not math.isnan(lat) and not -90.0 <= lat <= 90.0:
        return f"latitude {lat:.7f} is outside [-90, 90]"
    if not math.isnan(lon) and not -180.0 <= lon <= 180.0:
        return f"longitude {lon:.7f} is outside [-180, 180]"
    return ""


# ----------------------------------------------------------------------------------- strings
def param_id_to_str(pid) -> str:
    """PARAM_* param_id (bytes or str, NUL padded, up to 16 chars) -> str."""
    if isinstance(pid, (bytes, bytearray)):
        pid = bytes(pid).split(b"\x00", 1)[0].decode("ascii", errors="replace")
    return str(pid).split("\x00", 1)[0][:16]


def split_statustext(text: str, chunk: int = 50) -> list[str]:
    """Split a status text into STATUSTEXT chunks of at most ``chunk`` bytes (ASCII-safe)."""
    data = text.encode("ascii", errors="replace")
    if not data:
        return [""]
    return [data[i:i + chunk].decode("ascii") for i in range(0, len(data), chunk)]


def as_tuple3(v: Iterable[float]) -> Vec3:
    a = tuple(float(x) for x in v)
    return (a[0], a[1], a[2])


# ------------------------------------------------------------------------------ IMU / baro
G0 = 9.80665  # m/s^2 per g (what MAVLink's mG means)


def accel_to_mg(a_frd: Sequence[float]) -> tuple[int, int, int]:
    """Specific force (m/s^2, FRD) -> RAW_IMU milli-g int16."""
    return tuple(clamp_int(float(a) / G0 * 1000.0 if finite(a) else float("nan"), INT16_MIN, INT16_MAX, 0)
                 for a in a_frd)  # type: ignore[return-value]


def gyro_to_mrads(w_frd: Sequence[float]) -> tuple[int, int, int]:
    """Body rates (rad/s, FRD) -> RAW_IMU mrad/s int16."""
    return tuple(clamp_int(float(w) * 1000.0 if finite(w) else float("nan"), INT16_MIN, INT16_MAX, 0)
                 for w in w_frd)  # type: ignore[return-value]


# A plausible mid-latitude earth field in NED, milligauss.
EARTH_FIELD_NED_MGAUSS = (200.0, 0.0, 430.0)


def mag_body_mgauss(rpy_ned: Sequence[float], field_ned: Sequence[float] = EARTH_FIELD_NED_MGAUSS
                    ) -> tuple[int, int, int]:
    """Earth field seen by a body-mounted compass (FRD, mGauss int16): R_ned<-frd^T * field."""
    return tuple(clamp_int(c, INT16_MIN, INT16_MAX, 0) for c in mag_body_field(rpy_ned, field_ned))  # type: ignore


def mag_body_gauss(rpy_ned: Sequence[float]) -> Vec3:
    """The same field in gauss (HIGHRES_IMU's float fields)."""
    return tuple(c / 1000.0 for c in mag_body_field(rpy_ned))  # type: ignore[return-value]


def mag_body_field(rpy_ned: Sequence[float], field_ned: Sequence[float] = EARTH_FIELD_NED_MGAUSS) -> Vec3:
    """The earth field in the body frame (FRD, mGauss floats; zero for a non-finite attitude)."""
    roll, pitch, yaw = (float(a) for a in rpy_ned)
    if not finite(roll, pitch, yaw):
        return (0.0, 0.0, 0.0)
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    # rows of R (NED <- FRD) = Rz(yaw) Ry(pitch) Rx(roll)
    R = ((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
         (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
         (-sp, cp * sr, cp * cr))
    fx, fy, fz = field_ned
    return tuple(R[0][i] * fx + R[1][i] * fy + R[2][i] * fz for i in range(3))  # type: ignore[return-value]


def isa_pressure_hpa(alt_amsl_m: float) -> float:
    """ISA static pressure (hPa) at an altitude above mean sea level (troposphere formula)."""
    if not finite(alt_amsl_m):
        return 1013.25
    h = max(-500.0, min(11000.0, float(alt_amsl_m)))
    return 1013.25 * (1.0 - 2.25577e-5 * h) ** 5.25588


def celsius_to_cdeg(t: float) -> int:
    return clamp_int(float(t) * 100.0 if finite(t) else float("nan"), INT16_MIN, INT16_MAX, 0)


# ----------------------------------------------------------------------- RC, wind, navigation
def pulse_s_to_us(t: float) -> int:
    """An RC pulse width (s) -> RC_CHANNELS µs (uint16; 0 = no pulses)."""
    return clamp_int(float(t) * 1e6 if finite(t) else 0.0, 0, UINT16_MAX, 0)


def pulse_us_to_s(us: float) -> float:
    """An RC pulse width in µs (RC_CHANNELS_OVERRIDE) -> s."""
    return float(us) * 1e-6


def manual_axis_to_pulse_us(value: int, lo_us: int, hi_us: int, offset: int, scaler: float,
                            reverse: bool = False) -> int:
    """A MANUAL_CONTROL axis onto an RC channel as ArduPilot's ``GCS_MAVLINK::manual_override``:
    RCn_MIN + (RCn_MAX - RCn_MIN) (value + offset) / scaler µs (x, y, r: offset 1000, scaler 2000 for
    -1000..1000; z: offset 0, scaler 1000 for 0..1000), the value negated first when ``reverse`` (x onto
    the pitch channel: forward is a low pulse), truncated to whole µs as ArduPilot's int16."""
    v = -int(value) if reverse else int(value)
    return int(lo_us + (hi_us - lo_us) * (v + offset) / scaler)


def rssi_to_mavlink(f: float) -> int:
    """Receiver signal 0..1 -> RC_CHANNELS.rssi 0..254 (ArduPilot's scale); nan (no RSSI source) -> 255."""
    return 255 if not finite(f) else clamp_int(float(f) * 254.0, 0, 254)


def wind_report(wind_enu: Sequence[float]) -> tuple[float, float, float]:
    """The air's velocity (m/s, ENU) -> ArduCopter's WIND fields: the direction the wind comes *from*
    (deg, -180..180 from north, ``degrees(atan2(-wind.y, -wind.x))`` of the NED vector), its speed (m/s,
    the 3-D length) and its vertical speed (m/s, NED: positive down)."""
    n, e, d = enu_to_ned(wind_enu)
    if not finite(n, e, d):
        return 0.0, 0.0, 0.0
    return math.degrees(math.atan2(-e, -n)), math.sqrt(n * n + e * e + d * d), d


def nav_controller_fields(pos_enu, target_enu, ref_enu) -> tuple[int, int, float, float]:
    """NAV_CONTROLLER_OUTPUT's navigation fields as ArduCopter fills them: the bearing (deg 0..359,
    int16) and horizontal distance (m, uint16) from the vehicle to the navigation target, the altitude
    error (m, the tracked reference minus the vehicle's altitude: positive = below it) and the
    cross-track error (m, off the line from the reference to the target). No target: zeros."""
    if target_enu is None or ref_enu is None or not finite(*pos_enu, *target_enu, *ref_enu):
        return 0, 0, 0.0, 0.0
    de, dn = target_enu[0] - pos_enu[0], target_enu[1] - pos_enu[1]
    bearing = int(round(math.degrees(math.atan2(de, dn)))) % 360 if (de or dn) else 0
    dist = clamp_int(math.hypot(de, dn), 0, UINT16_MAX)
    te, tn = target_enu[0] - ref_enu[0], target_enu[1] - ref_enu[1]
    leg = math.hypot(te, tn)
    xtrack = 0.0 if leg < 0.01 else abs(te * (pos_enu[1] - ref_enu[1]) - tn * (pos_enu[0] - ref_enu[0])) / leg
    return bearing, dist, float(ref_enu[2] - pos_enu[2]), xtrack


def angle_deg_i16(a: float) -> int:
    """An angle (rad) -> int16 degrees, -180..180 (NAV_CONTROLLER_OUTPUT.nav_bearing)."""
    return clamp_int(math.degrees(wrap_pi(float(a))) if finite(a) else 0.0, -180, 180)


# -------------------------------------------------------------------------- body-yaw frames
def body_xy_to_ned(x_fwd: float, y_right: float, yaw_ned: float) -> tuple[float, float]:
    """A horizontal vector in the yaw-aligned body frame (forward, right) -> (north, east)."""
    c, s = math.cos(yaw_ned), math.sin(yaw_ned)
    return (x_fwd * c - y_right * s, x_fwd * s + y_right * c)


def deg_to_rad(d: float) -> float:
    return math.radians(float(d))


# ------------------------------------------------------------------ the onboard log's units
# (DataFlash messages, gcs_bridge.dataflash: degrees, Pa, litres, GPS time)
GPS_EPOCH_UNIX_S = 315964800       # 1980-01-06 00:00:00 UTC
GPS_LEAP_S = 18                    # GPS time - UTC since 2017


def rad_to_deg(r: float) -> float:
    return math.degrees(float(r))


def hpa_to_pa(p: float) -> float:
    return float(p) * 100.0


def ml_to_l(v: float) -> float:
    return float(v) / 1000.0


def unix_to_gps_week_s(unix_s: float) -> tuple[int, float]:
    """UTC seconds since 1970 -> (GPS week, seconds into the week), leap seconds included."""
    g = float(unix_s) - GPS_EPOCH_UNIX_S + GPS_LEAP_S
    week = int(g // 604800)
    return week, g - week * 604800
