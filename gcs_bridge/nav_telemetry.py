"""Builders of what a GCS reads of the navigation: EKF_STATUS_REPORT (the filter's flags and test ratios)
and GPS_RAW_INT (the GPS's own fix and reading), from a :class:`autopilot.interface.Telemetry` snapshot's
``navigation`` (:class:`autopilot.ekf.NavStatus`). Pure functions; every unit change is
:mod:`gcs_bridge.convert`'s. (The SYS_STATUS health bits of the GPS, compass and barometer follow the
same report through ``Telemetry.sensors_healthy``.)
"""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.interface import Telemetry
from gcs_bridge import convert as C

#: EKF3's filter status flags (AP_NavEKF3_Outputs.cpp send_status_report) by the names of autopilot.ekf
EKF_FLAG_BITS = {
    "attitude": mav.EKF_ATTITUDE, "horiz_vel": mav.EKF_VELOCITY_HORIZ, "vert_vel": mav.EKF_VELOCITY_VERT,
    "horiz_pos_rel": mav.EKF_POS_HORIZ_REL, "horiz_pos_abs": mav.EKF_POS_HORIZ_ABS, "vert_pos": mav.EKF_POS_VERT_ABS,
    "terrain_alt": mav.EKF_POS_VERT_AGL, "const_pos": mav.EKF_CONST_POS_MODE,
    "pred_horiz_pos_rel": mav.EKF_PRED_POS_HORIZ_REL, "pred_horiz_pos_abs": mav.EKF_PRED_POS_HORIZ_ABS,
    "uninitialized": mav.EKF_UNINITIALIZED, "gps_glitching": mav.EKF_GPS_GLITCHING,
}
#: without a navigation report (a snapshot made without one): converged flags once the GPS is healthy
EKF_OK_FLAGS = (mav.EKF_ATTITUDE | mav.EKF_VELOCITY_HORIZ | mav.EKF_VELOCITY_VERT | mav.EKF_POS_HORIZ_REL
                | mav.EKF_POS_HORIZ_ABS | mav.EKF_POS_VERT_ABS | mav.EKF_POS_VERT_AGL | mav.EKF_PRED_POS_HORIZ_REL
                | mav.EKF_PRED_POS_HORIZ_ABS)
EKF_INIT_FLAGS = mav.EKF_ATTITUDE | mav.EKF_CONST_POS_MODE
EKF_VARIANCES_OK = (0.02, 0.02, 0.02, 0.02, 0.0)    # velocity, pos horiz, pos vert, compass, terrain (test ratios)
EKF_VARIANCES_INIT = (1.0, 1.0, 1.0, 1.0, 0.0)
GPS_FIX = {0: mav.GPS_FIX_TYPE_NO_GPS, 1: mav.GPS_FIX_TYPE_NO_FIX, 2: mav.GPS_FIX_TYPE_2D_FIX,
           3: mav.GPS_FIX_TYPE_3D_FIX}


def ekf_flags(names) -> int:
    """The EKF_STATUS_FLAGS bits of the filter's flag names."""
    bits = 0
    for n in names:
        bits |= EKF_FLAG_BITS[n]
    return bits


def ekf_status_report(enc, tel: Telemetry):
    """ArduPilot's EKF_STATUS_REPORT: flags and the test ratios (sqrt; < 0.5 good, >= 1 rejected). dronekit's
    ``ekf_ok``/``is_armable`` read EKF_POS_HORIZ_ABS / EKF_PRED_POS_HORIZ_ABS; MAVProxy's EKF status the ratios."""
    nav = tel.navigation
    if nav is None:
        ok = bool(tel.sensors_healthy.get("gps", False))
        return enc.ekf_status_report_encode(EKF_OK_FLAGS if ok else EKF_INIT_FLAGS,
                                            *(EKF_VARIANCES_OK if ok else EKF_VARIANCES_INIT), 0.0)
    return enc.ekf_status_report_encode(ekf_flags(nav.flags), *(float(v) for v in nav.variances), 0.0)


def gps_raw_int(enc, tel: Telemetry, origin):
    """GPS_RAW_INT: the GPS's fix type, satellites, HDOP (eph, cm: x 100; unknown UINT16_MAX) and what it
    reads (the estimate's position plus the GPS's difference from it: a glitch shows here)."""
    nav = tel.navigation
    if nav is None:
        ok = bool(tel.sensors_healthy.get("gps", False))
        fix, sats, eph, off = (3 if ok else 1), (10 if ok else 0), 121, (0.0, 0.0, 0.0)
    else:
        fix, sats, off = nav.gps_fix, nav.gps_sats, nav.gps_pos_enu
        eph = C.hdop_to_eph(nav.gps_hdop)
    p = tel.pos_enu
    lat, lon, alt = origin.to_geodetic(float(p[0] + off[0]), float(p[1] + off[1]), float(p[2] + off[2]))
    return enc.gps_raw_int_encode(
        C.s_to_us(tel.time_s), GPS_FIX.get(fix, mav.GPS_FIX_TYPE_NO_FIX), C.deg_to_e7(lat), C.deg_to_e7(lon),
        C.m_to_mm(alt), eph, 200, C.mps_to_cms_u16(tel.groundspeed), C.ground_course_cdeg(tel.vel_enu), sats,
        C.m_to_mm(alt), 300, 500, 100, 0, 0)
