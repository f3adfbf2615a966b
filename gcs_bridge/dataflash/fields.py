"""The onboard log's fields: what each field of a periodic message holds, as a *term* over a block of
the vehicle's rows (:mod:`autopilot.logrow`): a column of the row, of a quantity computed row by row
(:data:`PER_ROW`: geodetic position, headings, the servo outputs, the canister's sensors ...) or of a
block-wide one (:data:`BLOCKWIDE`), times a multiplier plus an offset, or a constant (:data:`FIELDS`);
and when each is written (:data:`PERIODIC`: its LOG_BITMASK bits, period, fast rate, controller).

The quantities are the ones the GCS's telemetry is made of (:mod:`autopilot.snapshot`: the estimate's
position, velocity, attitude and rates, the accelerometer, the battery, the motors; the plant's
:class:`physics.plant.Outputs` for the canister's sensors), so that ATT says what ATTITUDE says, GPS
what GPS_RAW_INT says and SLNG.Tens what NAMED_VALUE_FLOAT "tension" says; every unit and frame change
is :mod:`gcs_bridge.convert`'s: a linear frame change (ENU -> NED, FLU -> FRD) is a signed choice of
columns taken from ``convert``'s own function (:func:`linear`), degrees a multiplier
(``convert.rad_to_deg(1)``). :mod:`gcs_bridge.dataflash.content` encodes blocks with them.
"""
from __future__ import annotations

import math

import numpy as np

from autopilot import snapshot
from autopilot.layout import E, ESO, LS, OUT, SADRC, SC, SLQR, SPID
from autopilot.logrow import LR
from autopilot.ticks import MODE_FLY, MODE_OFF
from gcs_bridge import convert as C
from gcs_bridge.dataflash.messages import BITS
from physics import layout as Lx
from physics.plant import Outputs

NAN = math.nan
AIR_TEMP_C = 20.0       # degC, as SCALED_PRESSURE reports it (gcs_bridge.telemetry)
GPS_SATS, GPS_HDOP = 10, 1.21   # as GPS_RAW_INT reports them (gcs_bridge.telemetry: 10 satellites, eph 121)
EKF_TYPE = 3            # ATT.AEKF: ArduCopter's EKF3
PID, ADRC, LQR = 0, 1, 2   # CTRL_TYPE (autopilot.control.table)

# ArduPilot's LogEvent and LogErrorSubsystem numbers (libraries/AP_Logger/AP_Logger.h)
EVENT_IDS = {"armed": 10, "disarmed": 11, "land_complete": 18, "not_landed": 28, "set_home": 25}
FAILSAFE_SUBSYS = {"battery_low": 6, "battery_critical": 6, "gcs": 8, "fence": 9}
CRASH_CHECK = 12
FRAME_CLASSES, FRAME_TYPES = {1: "QUAD"}, {0: "PLUS", 1: "X"}    # ArduCopter's names


def linear(fn) -> np.ndarray:
    """The 3x3 matrix of the linear frame change ``fn`` (a function of :mod:`gcs_bridge.convert`): its
    columns are ``fn`` of the unit vectors, so that ``M @ v`` is ``fn(v)``."""
    return np.array([fn(e) for e in np.eye(3)]).T


DEG = C.rad_to_deg(1.0)            # rad -> deg is a multiplier


# ---- the terms a field is made of -----------------------------------------------------------------
# a term: (source, column, multiplier, offset); sources "R" (a row column), "V" (a quantity computed
# row by row), "B" (a block-wide quantity), "0" (a column of zeros: a constant is 0 x 0 + offset).
# An offset "-home_z" is the session's home altitude (ENU z), negated.
def r(off: int, mul: float = 1.0, add=0.0):
    return (("R", off, mul, add),)


def const(c: float):
    return (("0", 0, 0.0, c),)


def _signed(M: np.ndarray, src: str, cols, mul: float = 1.0):
    """The terms of the components of ``M @ v`` (``M`` a signed permutation, as every linear frame
    change here) for ``v`` in the columns ``cols`` of ``src``."""
    out = []
    for j in range(M.shape[0]):
        (i,), = np.nonzero(M[j])
        if abs(abs(M[j, i]) - 1.0) > 1e-12:
            raise ValueError("not a signed permutation")
        out.append((src, int(cols[i]), mul * float(M[j, i]), 0.0))
    return tuple(out)


ENU_NED = linear(C.enu_to_ned)
FLU_FRD = linear(C.flu_to_frd)
# roll and pitch are linear in (phi, theta): the matrix of convert.euler_enu_to_ned's first two components
_E0 = np.array(C.euler_enu_to_ned((0.0, 0.0, 0.0))[:2])
RP = np.array([np.array(C.euler_enu_to_ned(e)[:2]) - _E0 for e in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))]).T


def _cols(src: str, off: int, n: int = 3):
    return [off + i for i in range(n)] if src == "R" else [_at(src, off) + i for i in range(n)]


def _at(src: str, name):
    return PER_ROW[name][0] if src == "V" else BLOCKWIDE[name][0]


def ned(off, src: str = "R"):
    """North, East, Down of the ENU vector at ``off`` (a row column, or a quantity's name)."""
    return _signed(ENU_NED, src, _cols(src, off))


def frd(off, mul: float = 1.0, src: str = "R", cols=None):
    """Forward, right, down of the FLU vector at ``off`` (or in the columns ``cols``), times ``mul``."""
    return _signed(FLU_FRD, src, cols if cols is not None else _cols(src, off), mul)


def rp_deg(off, src: str = "R"):
    """Roll and pitch (deg, NED/FRD) of the ENU/FLU Euler angles (phi, theta) at ``off``."""
    return _signed(RP, src, _cols(src, off, 2), DEG)


def v(name: str, k: int = 0, mul: float = 1.0, add=0.0):
    return (("V", PER_ROW[name][0] + k, mul, add),)


def vs(name: str, ks):
    return tuple(t for k in ks for t in v(name, k))


def b(name: str, k: int = 0, mul: float = 1.0, add=0.0):
    return (("B", BLOCKWIDE[name][0] + k, mul, add),)


def bs(name: str, ks):
    return tuple(t for k in ks for t in b(name, k))


# ---- the quantities computed row by row: name -> (fn(R, i, session) -> tuple, width) ---------------
def _rl(R, i: int, off: int, n: int = 3) -> list:
    return R[i, off:off + n].tolist()


def _heading(psi: float) -> float:
    return C.rad_to_deg(C.wrap_2pi(C.yaw_enu_to_ned(psi)))


def _headings(R, i, s) -> tuple:
    """The estimate's heading and the controller's desired one (the estimate's while it does not fly), deg."""
    yaw = float(R[i, LR.E + E.EUL + 2])
    des = float(R[i, LR.OUT + OUT.ATT_D + 2]) if R[i, LR.MODE] == MODE_FLY else yaw
    return _heading(yaw), _heading(des)


def _motors(R, i, s) -> tuple:
    """Throttle (0..1) and the 14 servo outputs, as the telemetry's (motor voltages 0 while disarmed)."""
    armed = R[i, LR.MODE] > MODE_OFF      # (-1: no tick yet)
    mv = _rl(R, i, LR.AUX + Lx.AUX.VM, 4) if armed else [0.0] * 4
    vbus = float(R[i, LR.AUX + Lx.AUX.VBUS])
    p = s.params
    return ((snapshot.throttle(armed, mv, vbus),)
            + tuple(C.servo_outputs(mv, vbus, int(p.get("MOT_PWM_MIN", 1000)), int(p.get("MOT_PWM_MAX", 2000)),
                                    channels=14)))


def _range(R, i, s) -> tuple:
    return (snapshot.range_down(float(R[i, LR.X + Lx.X.POS + 2]), float(R[i, LR.AUX + Lx.AUX.GROUND]),
                                float(R[i, LR.E + E.EUL]), float(R[i, LR.E + E.EUL + 1])),)


def _geo(R, i, s) -> tuple:
    lat, lon, alt = s.origin.to_geodetic(*_rl(R, i, LR.E + E.POS))
    return lat, lon, alt, C.hpa_to_pa(C.isa_pressure_hpa(alt))


def _load(R, i, s) -> tuple:
    """The canister's sensors (the plant's outputs): tension, swing (deg), the direction it is off
    the quad (deg), taut, on the ground, fill (l)."""
    o = Outputs(float(R[i, LR.T]), R[i, LR.X:LR.X + Lx.X.SIZE].copy(), R[i, LR.AUX:LR.AUX + Lx.AUX.SIZE].copy(),
                s.plant)
    lp, p = _rl(R, i, LR.X + Lx.X.LPOS), _rl(R, i, LR.E + E.POS)
    dx, dy = lp[0] - p[0], lp[1] - p[1]
    swdir = _heading(math.atan2(dy, dx)) if math.hypot(dx, dy) > 1e-6 else 0.0
    return (o.tension, C.rad_to_deg(o.cable_angle), swdir, 1.0 if o.taut else 0.0, 1.0 if o.load_on_ground else 0.0,
            C.ml_to_l(o.fill_ml))


def _gps(R, i, s) -> tuple:
    week, sow = s.gps_time(float(R[i, LR.T]))
    course = C.ground_course_cdeg(_rl(R, i, LR.E + E.VEL))
    return week, sow, 0.0 if course == C.UINT16_MAX else course / 100.0


PER_ROW_FNS = (("hdg", _headings, 2), ("mot", _motors, 15), ("rng", _range, 1), ("geo", _geo, 4),
            ("load", _load, 6), ("gps", _gps, 3))


def _layout(entries):
    out, a = {}, 0
    for name, _, w in entries:
        out[name] = (a, w)
        a += w
    return out, a


PER_ROW, PER_ROW_WIDTH = _layout(PER_ROW_FNS)


# ---- the block-wide quantities (vectorised over all its rows): name -> (fn(R, session) -> k x w, w) --
def _des_rp(R, s):
    flying = (R[:, LR.MODE] == MODE_FLY)[:, None]
    return np.where(flying, R[:, LR.OUT + OUT.ATT_D:LR.OUT + OUT.ATT_D + 2], R[:, LR.E + E.EUL:LR.E + E.EUL + 2])


def _rate_des(R, s):
    ok = ((R[:, LR.MODE] == MODE_FLY) & (R[:, LR.KIND] == ADRC))[:, None]
    return np.where(ok, R[:, LR.CS + SADRC.X2D:LR.CS + SADRC.X2D + 3], NAN)


def _u_out(R, s):
    return np.where((R[:, LR.MODE] == MODE_FLY)[:, None], R[:, LR.OUT + OUT.U + 1:LR.OUT + OUT.U + 4], 0.0)


def _gps_fix(R, s):
    ok = R[:, LR.T] >= snapshot.GPS_READY_S
    return np.column_stack([np.where(ok, 3.0, 1.0), np.where(ok, float(GPS_SATS), 0.0),
                            np.hypot(R[:, LR.E + E.VEL], R[:, LR.E + E.VEL + 1])])


def _load_rel(R, s):
    return R[:, LR.X + Lx.X.LPOS:LR.X + Lx.X.LPOS + 3] - R[:, LR.E + E.POS:LR.E + E.POS + 3]


def _water_rel(R, s):
    return R[:, LR.X + Lx.X.LVEL:LR.X + Lx.X.LVEL + 3] - R[:, LR.CUR:LR.CUR + 3]


def _volt_rest(R, s):
    return (R[:, LR.AUX + Lx.AUX.VBUS] + R[:, LR.AUX + Lx.AUX.IBAT] * s.r_int)[:, None]


BLOCKWIDE_FNS = (("des_rp", _des_rp, 2), ("rate_des", _rate_des, 3), ("u_out", _u_out, 3), ("gps", _gps_fix, 3),
              ("load_rel", _load_rel, 3), ("water_rel", _water_rel, 3), ("volt_rest", _volt_rest, 1))
BLOCKWIDE, BLOCKWIDE_WIDTH = _layout(BLOCKWIDE_FNS)


# ---- every periodic message's fields, as terms --------------------------------------------------------
T = r(LR.T)
HOME = "-home_z"
_ESO = [LR.CS + SADRC.ESO + k * ESO.SIZE for k in range(4)]


def _adrc_terms():
    cs = LR.CS
    x2d = frd(cs + SADRC.X2D) + r(cs + SADRC.X2D + 3)
    x2 = frd(0, cols=[o + ESO.X2 for o in _ESO[:3]]) + r(_ESO[3] + ESO.X2)
    x3 = frd(0, cols=[o + ESO.X3 for o in _ESO[:3]]) + r(_ESO[3] + ESO.X3)
    return T + tuple(t for k in range(4) for t in (x2d[k], x2[k], x3[k])) + r(cs + SADRC.BZ)


def _psc(i: int):
    return (T + ned(LR.REF)[i:i + 1] + ned(LR.E + E.POS)[i:i + 1] + ned(LR.TGT_VEL)[i:i + 1]
            + ned(LR.REF_VEL)[i:i + 1] + ned(LR.E + E.VEL)[i:i + 1] + const(NAN) + const(NAN)
            + ned(LR.ACC)[i:i + 1])


def _rate_terms():
    des, w, u = frd("rate_des", DEG, "B"), frd(LR.E + E.OMG, DEG), frd("u_out", 1.0, "B")
    return (T + tuple(t for k in range(3) for t in (des[k], w[k], u[k])) + const(NAN) + r(LR.ACC + 2) + v("mot", 0)
            + const(NAN))


def _att_terms():
    des, est = rp_deg("des_rp", "B"), rp_deg(LR.E + E.EUL)
    return T + (des[0], est[0], des[1], est[1]) + v("hdg", 1) + v("hdg", 0) + const(EKF_TYPE)


FIELDS = {
    "ATT": _att_terms(),
    "RATE": _rate_terms(),
    "CTUN": (T + v("mot", 0) + const(0.0) + v("mot", 0) + const(NAN) + r(LR.REF + 2, add=HOME)
             + r(LR.E + E.POS + 2, add=HOME) + r(LR.E + E.POS + 2, add=HOME) + const(NAN) + v("rng")
             + r(LR.AUX + Lx.AUX.TERRAIN, add=HOME) + r(LR.REF_VEL + 2) + r(LR.E + E.VEL + 2)),
    "PSCN": _psc(0), "PSCE": _psc(1), "PSCD": _psc(2),
    "POS": T + vs("geo", (0, 1, 2)) + r(LR.E + E.POS + 2, add=HOME) + r(LR.E + E.POS + 2),
    "XKF1": (T + const(0) + rp_deg(LR.E + E.EUL) + v("hdg", 0) + ned(LR.E + E.VEL) + ned(LR.E + E.VEL)[2:]
             + ned(LR.E + E.POS) + const(0.0) * 3 + (("0", 0, 0.0, "origin_alt"),)),
    "GPS": (T + const(0) + b("gps", 0) + v("gps", 1) + v("gps", 0) + b("gps", 1) + const(GPS_HDOP)
            + vs("geo", (0, 1, 2)) + b("gps", 2) + v("gps", 2) + ned(LR.E + E.VEL)[2:] + const(0.0) + const(1)),
    "IMU": (T + const(0) + frd(LR.E + E.OMG) + frd(LR.AUX + Lx.AUX.SF) + const(0) * 2 + const(AIR_TEMP_C)
            + const(1) * 2 + (("0", 0, 0.0, "loop_hz"),) * 2),
    "BARO": (T + const(0) + r(LR.E + E.POS + 2, add=HOME) + v("geo", 3) + const(AIR_TEMP_C) + r(LR.E + E.VEL + 2)
             + T + const(0.0) + const(AIR_TEMP_C) + const(1)),
    # charge (C = A.s) and energy (J) drawn: the plant's state
    "BAT": (T + const(0) + r(LR.AUX + Lx.AUX.VBUS) + b("volt_rest") + r(LR.AUX + Lx.AUX.IBAT) + r(LR.X + Lx.X.CHG)
            + r(LR.X + Lx.X.NRG) + const(AIR_TEMP_C) + (("0", 0, 0.0, "r_int"),)),
    "MOTB": T + const(1.0) + (("R", LR.AUX + Lx.AUX.VBUS, "1/v_full", 0.0),) + const(1.0) * 2 + const(2),
    "RCIN": T + const(0) * 14,
    "RCOU": T + vs("mot", range(1, 15)),
    "SLNG": (T + vs("load", (0, 1, 2)) + ned("load_rel", "B") + r(LR.AUX + Lx.AUX.SUBFRAC) + vs("load", (5, 3, 4))),
    "WCUR": T + ned(LR.CUR) + ned("water_rel", "B") + r(LR.AUX + Lx.AUX.SUBFRAC),
    "ADRC": _adrc_terms(),
    "LQRI": T + tuple(t for o in (SLQR.IX, SLQR.IY, SLQR.IZ, SLQR.IPSI) for t in r(LR.CS + o)),
    "PIDI": (T + frd(LR.CS + SPID.IATT) + r(LR.CS + SPID.LZ + LS.I) + r(LR.CS + SC.LX + LS.I)
             + r(LR.CS + SC.LY + LS.I)),
}

# name -> (LOG_BITMASK bits any of which enables it (0: always), period (s), its fast bit and period,
# the controller it needs (None: any))
PERIODIC = {
    "ATT": (BITS["ATTITUDE_MED"] | BITS["ATTITUDE_FAST"], 0.1, BITS["ATTITUDE_FAST"], 0.02, None),
    "RATE": (BITS["ATTITUDE_MED"] | BITS["ATTITUDE_FAST"], 0.1, BITS["ATTITUDE_FAST"], 0.02, None),
    "CTUN": (BITS["CTUN"], 0.1, 0, 0.1, None),
    "PSCN": (BITS["NTUN"], 0.1, 0, 0.1, None),
    "PSCE": (BITS["NTUN"], 0.1, 0, 0.1, None),
    "PSCD": (BITS["NTUN"], 0.1, 0, 0.1, None),
    "POS": (0, 0.1, BITS["ATTITUDE_FAST"], 0.04, None),
    "XKF1": (0, 0.1, BITS["ATTITUDE_FAST"], 0.04, None),
    "GPS": (BITS["GPS"], 0.2, 0, 0.2, None),
    "IMU": (BITS["IMU"] | BITS["IMU_FAST"], 0.04, BITS["IMU_FAST"], 0.02, None),
    "BARO": (BITS["IMU"], 0.1, 0, 0.1, None),
    "BAT": (BITS["CURRENT"], 0.1, 0, 0.1, None),
    "MOTB": (BITS["MOTBATT"], 0.1, 0, 0.1, None),
    "RCIN": (BITS["RCIN"], 0.1, 0, 0.1, None),
    "RCOU": (BITS["RCOUT"], 0.1, 0, 0.1, None),
    "SLNG": (0, 0.1, 0, 0.1, None),
    "WCUR": (0, 0.1, 0, 0.1, None),
    "ADRC": (BITS["CTUN"], 0.1, 0, 0.1, ADRC),
    "LQRI": (BITS["CTUN"], 0.1, 0, 0.1, LQR),
    "PIDI": (BITS["CTUN"], 0.1, 0, 0.1, PID),
}
