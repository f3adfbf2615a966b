"""The navigation filter's model: what the GPS, the barometer and the compass (and their faults) do to the
vehicle's estimate and to what the filter reports, as ArduPilot's EKF3 does it visibly.

The estimate stays what the sensors step makes of the truth (``autopilot.control.sensors``: noise, bias,
latency) plus an **error state** this model keeps in the sensors' vector (layout ``SN.EST`` ...) and the
kernel adds to every measurement (:func:`autopilot.control.sensors.nav_errors`). With every sensor
healthy the error is exactly zero and the kernel adds nothing (the 16 reference flights are unchanged).
The equations are in docs/control.md, "The navigation filter"; in short, per horizontal axis:

* **GPS aiding** (EKF3's AID_ABSOLUTE with GPS fused): the GPS reads the truth plus the glitch offset g
  (SIM_GPS_GLITCH_*); the innovation is nu = g - e_p (e_p the position error), its test ratio
  r = |nu|^2 / (gate^2 (P + R)) with gate = EK3_POS_I_GATE / 100, R = (0.5 m)^2 (EK3_POSNE_M_NSE) and P the
  filter's position variance. r <= 1: fused, e_p += K nu and e_v -> 0 with K = P / (P + R) per GPS sample
  (5 Hz), P shrinks to its floor; r > 1: rejected (a glitch): dead reckoning, below.
* **Dead reckoning** (GPS rejected or lost): the velocity error grows with the accelerometer bias the
  filter had not learned, e_v' = b (b drawn once per episode, 0.05 m/s^2 sd per axis), the position error
  with it, e_p' = e_v; P grows as P_v0 t^2 + q t^3 / 3 (q = EK3_ACC_P_NSE^2, 0.35 m/s^2).
* **Timeouts** (EKF3's): no position fused for 7 s without GPS velocity, 10 s with it: the position has
  timed out (the flags lose POS_HORIZ_ABS: ArduCopter's EKF failsafe counts from there); with the GPS
  still there (a glitch rejected) the filter then resets onto it (e_p = g: the vehicle follows the
  glitched position). No aiding for 15 s: AID_NONE ("EKF3 IMU0 stopped aiding"): the horizontal position
  is held where it was and the velocity reads 0 (CONST_POS_MODE). A GPS back and accepted: "EKF3 IMU0 is
  using GPS", the error fused away.
* **GPS glitching** (the flag, ArduCopter's "GPS Glitch" / "GPS Glitch cleared"): position innovations
  failing for more than 1 s while aided, cleared after 10 s passing (EKF3 judges the velocity innovations
  this way; this GPS has no velocity error, so its position innovations are judged).
* **Height**: the barometer; drifting at SIM_BARO_DRIFT the estimate drifts with it; SIM_BARO_DISABLE:
  the GPS height (the error comes back to 0); both gone: the vertical error dead-reckons too.
* **Compass** failed (SIM_MAG1_FAIL): the yaw error grows at the gyro's z bias (the sensors' drawn bias).

Pure of the wall clock: simulation time is passed in; the random numbers come from the injected generator.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from autopilot.arming import BOOT_READY_S
from autopilot.layout import SN
from mission.params import P, ParamDef
from mission.status import Severity

GATE_R_M = 0.5               # m, EK3_POSNE_M_NSE: the GPS position noise the filter assumes
ACC_NOISE = 0.35             # m/s^2, EK3_ACC_P_NSE: the accelerometer noise its variance grows with
RESIDUAL_BIAS = 0.05         # m/s^2 (sd per axis): the accelerometer bias left when aiding stops
P_FLOOR = 0.04               # m^2, the position variance while the GPS is fused
GPS_HZ = 5.0                 # the GPS's rate (SIM_GPS_HZ's default): fusion strength per second
POS_RETRY_NO_VEL_S = 7.0     # EKF3 posRetryTimeNoVel_ms
POS_RETRY_VEL_S = 10.0       # EKF3 posRetryTimeUseVel_ms (the GPS velocity still fused: a glitch)
TILT_DRIFT_S = 15.0          # EKF3 tiltDriftTimeMax_ms: no aiding at all -> AID_NONE
GLITCH_FAIL_S, GLITCH_PASS_S = 1.0, 10.0   # the glitching flag's hysteresis (EKF3 calcGpsGoodForFlight)
HGT_RETRY_S = 5.0            # EKF3 hgtRetryTime: no height source this long -> the height has timed out
MIN_SATS_FIX, MIN_SATS_ALIGN, MAX_HDOP_ALIGN = 4, 6, 2.5   # a 3D fix; EKF3's GPS checks before it aligns
NOMINAL_HDOP = 1.21          # what ArduPilot SITL's GPS reports (GPS_RAW_INT eph 121)
SNAP_M = 1e-4                # m, m/s, rad: an error this small after aiding returns is zero (back to nominal)
BARO_TAU_S = 1.0             # s, the height estimate follows the barometer (a drift set back to 0)
MAG_TAU_S = 2.0              # s, the yaw error fused away once the compass is back

#: EKF_STATUS_REPORT's flags by name (the bridge maps them to EKF_STATUS_FLAGS bits)
FLAGS_OK = tuple(sorted(("attitude", "horiz_vel", "vert_vel", "horiz_pos_rel", "horiz_pos_abs", "vert_pos",
                          "terrain_alt", "pred_horiz_pos_rel", "pred_horiz_pos_abs")))
FLAGS_INIT = ("attitude", "const_pos")
FLAGS_NO_GPS = ("attitude", "const_pos", "vert_pos", "vert_vel")   # up, but never given a GPS position
VARIANCES_OK = (0.02, 0.02, 0.02, 0.02, 0.0)      # velocity, pos horiz, pos vert, compass, terrain (test ratios)
VARIANCES_INIT = (1.0, 1.0, 1.0, 1.0, 0.0)

NAV_PARAMS: list[ParamDef] = [
    P("EK3_POS_I_GATE", "int", 500, 100, 1000, "",
      "GPS position innovation gate, in hundredths of a standard deviation (ArduPilot's EKF3: 500 = 5 sigma): a "
      "GPS position further from the estimate is rejected (a glitch) and the filter dead-reckons"),
    P("GPS_HDOP_GOOD", "int", 140, 100, 900, "",
      "Pre-arm: the GPS HDOP (x 100) above which arming is refused (\"High GPS HDOP\"), ArduCopter's"),
]


class NavStatus(NamedTuple):
    """What the filter and its sensors report at one navigation tick (for the GCS: EKF_STATUS_REPORT,
    GPS_RAW_INT, SYS_STATUS): EKF3's status ``flags`` by name (sorted), its test ratios
    ``variances`` (velocity, horizontal position, vertical position, compass, terrain), the GPS's
    ``gps_fix`` (0 no GPS, 1 no fix, 3 3D), ``gps_sats``, ``gps_hdop`` (nan: none) and what it reads,
    ``gps_pos_enu`` (m), and whether the barometer and the compass are healthy."""

    flags: tuple[str, ...]
    variances: tuple[float, float, float, float, float]
    gps_fix: int
    gps_sats: int
    gps_hdop: float
    gps_pos_enu: tuple[float, float, float]
    baro_ok: bool
    mag_ok: bool

    @property
    def position_ok(self) -> bool:
        """An absolute horizontal position (ArduCopter's position_ok; EKF3 POS_HORIZ_ABS)."""
        return "horiz_pos_abs" in self.flags


#: the filter's fault inputs (:mod:`autopilot.faults` sets them): setting one ends :attr:`NavFilter.idle`
FAULT_INPUTS = frozenset(("gps_enabled", "glitch", "numsats", "hdop", "baro_enabled", "baro_drift", "mag_enabled"))


class NavFilter:
    """The navigation filter of one vehicle. ``sn`` the sensors' vector it writes its error state into,
    ``dt`` the control period, ``gyro_bias_z`` (rad/s) the sensors' drawn z bias, ``rng`` the generator
    of the dead-reckoning biases, ``params`` the ParamStore, ``nav_dt`` the navigation period (s: while
    nominal the filter is not stepped at every navigation tick, :mod:`autopilot.watch`; its first step
    after counts from the tick before).

    The faults are its attributes (set by :mod:`autopilot.faults`): ``gps_enabled``, ``glitch`` (m, ENU),
    ``numsats``, ``hdop``, ``baro_enabled``, ``baro_drift`` (m/s), ``mag_enabled``."""

    def __init__(self, sn: np.ndarray, dt: float, gyro_bias_z: float, rng: np.random.Generator, params,
                 nav_dt: float = 0.02):
        self.idle = False
        self.sn, self.dt, self.gyro_bias_z, self.rng, self.params = sn, float(dt), float(gyro_bias_z), rng, params
        self.nav_dt = float(nav_dt)
        sn[SN.EST_DT] = self.dt
        self.gps_enabled = True
        self.glitch = (0.0, 0.0, 0.0)
        self.numsats = 10
        self.hdop = NOMINAL_HDOP
        self.baro_enabled = True
        self.baro_drift = 0.0
        self.mag_enabled = True
        self.aligned = False                # the GPS has been fused (EKF3 out of its constant-position start)
        self.aiding = False                 # AID_ABSOLUTE (else AID_NONE)
        self.last_pos_pass = self.last_vel_pass = self.last_hgt = 0.0   # s
        self.pos_timeout = False
        self.dr = False                     # dead reckoning horizontally
        self.vdr = False                    # ... and vertically (no height source)
        self.P, self.Pv = P_FLOOR, 0.0      # m^2, (m/s)^2: horizontal position and velocity variance per axis
        self.dr_since = 0.0
        self._P0 = self._Pv0 = 0.0
        self.pos_ratio = 0.0
        self.glitching = False
        self._fail_since: float | None = None
        self._pass_since: float | None = None
        self._last_t: float | None = None
        self._was_nominal = False           # nominal after the last step: nothing to remember since
        # nominal after the last step and no fault input set since: a step would change nothing but its
        # clocks, so the vehicle skips it and the report is the one kept (no fault: no CPU)
        self.idle = False
        self._idle_report: NavStatus | None = None

    # -- what the vehicle asks -------------------------------------------------------------------
    @property
    def healthy(self) -> bool:
        """Every sensor as it should be (no fault set)."""
        return (self.gps_enabled and self.numsats >= MIN_SATS_ALIGN and self.hdop <= MAX_HDOP_ALIGN
                and self.glitch == (0.0, 0.0, 0.0) and self.baro_enabled and self.baro_drift == 0.0
                and self.mag_enabled)

    @property
    def nominal(self) -> bool:
        """Every sensor healthy and no error left: the estimate is the sensors' alone (the kernel adds
        nothing) and no rule of this filter changes anything before the next navigation tick."""
        return self.healthy and self.sn[SN.EST] == 0.0 and not self.glitching

    def __setattr__(self, name, value) -> None:
        if name in FAULT_INPUTS:           # a fault set or cleared: the next navigation tick steps the filter
            object.__setattr__(self, "idle", False)
        object.__setattr__(self, name, value)

    def report(self, t: float) -> NavStatus:
        """What the filter reports at ``t`` (s): flags, test ratios, the GPS's fix."""
        if self.idle:
            return self._idle_report
        sn = self.sn
        gps = self._gps_fix()
        sats = self.numsats if self.gps_enabled else 3      # (ArduPilot SITL's GPS without a lock reports 3)
        hdop = self.hdop if gps else math.nan
        fix = 3 if gps else 1
        if t < BOOT_READY_S:
            return NavStatus(FLAGS_INIT, VARIANCES_INIT, 1, 0, math.nan, (0.0, 0.0, 0.0), self.baro_enabled,
                             self.mag_enabled)
        g, ep = self.glitch, (float(sn[SN.EP]), float(sn[SN.EP + 1]), float(sn[SN.EP + 2]))
        gps_pos = (g[0] - ep[0], g[1] - ep[1], g[2] - ep[2])   # the GPS's reading less the estimate (m)
        if sn[SN.EST] == 0.0 and not self.glitching and (self.aligned or (gps and not self._align_problem())):
            return NavStatus(FLAGS_OK, VARIANCES_OK, fix, sats, hdop, gps_pos, self.baro_enabled, self.mag_enabled)
        if not self.aligned:
            return NavStatus(FLAGS_NO_GPS, VARIANCES_INIT, fix, sats, hdop, gps_pos, self.baro_enabled,
                             self.mag_enabled)
        flags = {"attitude", "vert_vel", "terrain_alt"}
        if not self.vdr:
            flags.add("vert_pos")
        if self.aiding:
            flags.add("horiz_vel")
            if not self.pos_timeout:
                flags |= {"horiz_pos_rel", "horiz_pos_abs", "pred_horiz_pos_rel", "pred_horiz_pos_abs"}
            if self.glitching:
                flags.add("gps_glitching")
        else:
            flags.add("const_pos")
        vel = VARIANCES_OK[0] if self.aiding else 0.0
        pos = max(VARIANCES_OK[1], math.sqrt(self.pos_ratio) if gps else 0.0) if self.aiding else 0.0
        hgt = VARIANCES_OK[2] if not self.vdr else 1.0
        mag = VARIANCES_OK[3] if self.mag_enabled else min(1.0, max(VARIANCES_OK[3], abs(float(sn[SN.EPSI])) / math.radians(15.0)))
        return NavStatus(tuple(sorted(flags)), (vel, pos, hgt, mag, 0.0), fix, sats, hdop, gps_pos,
                         self.baro_enabled, self.mag_enabled)

    def position_ok(self, t: float) -> bool:
        """An absolute horizontal position at ``t`` (ArduCopter's position_ok; EKF3 POS_HORIZ_ABS)."""
        if self.idle:
            return True
        if t < BOOT_READY_S:
            return False
        if self.sn[SN.EST] == 0.0 and not self.glitching and (self.aligned or (self._gps_fix() and not self._align_problem())):
            return True
        return self.report(t).position_ok

    def prearm_reason(self, t: float, needs_position: bool, checks: bool) -> str:
        """Why the pre-arm checks refuse at ``t``, "" if they do not: ArduCopter's (AP_Arming_Copter's GPS
        checks with the EKF3's own reason) for a mode that needs a position, and with ``checks``
        (ARMING_CHECK not 0) the GPS glitching, its HDOP against GPS_HDOP_GOOD, the compass and the
        barometer."""
        if needs_position and not self.position_ok(t):
            return f"PreArm: {self._align_problem() or 'Need 3D Fix'}"
        if not checks:
            return ""
        if needs_position and self._align_problem():           # (EKF3 keeps checking its GPS on the ground)
            return f"PreArm: {self._align_problem()}"
        if needs_position and self.glitching:
            return "PreArm: GPS glitching"
        if needs_position and self._gps_fix() and self.hdop * 100.0 > float(self.params["GPS_HDOP_GOOD"]):
            return "PreArm: High GPS HDOP"
        if not self.mag_enabled:
            return "PreArm: Compass not healthy"
        if not self.baro_enabled:
            return "PreArm: Barometer not healthy"
        return ""

    def _align_problem(self) -> str:
        """EKF3's reason for not using the GPS (its prearm_failure_reason), "" if none."""
        if not self._gps_fix():
            return ""
        if self.numsats < MIN_SATS_ALIGN:
            return f"GPS numsats {self.numsats} (needs {MIN_SATS_ALIGN})"
        if self.hdop > MAX_HDOP_ALIGN:
            return f"GPS HDOP {self.hdop:.1f} (needs {MAX_HDOP_ALIGN:g})"
        return ""

    def _gps_fix(self) -> bool:
        return self.gps_enabled and self.numsats >= MIN_SATS_FIX

    # -- the navigation tick -----------------------------------------------------------------------
    def step(self, t: float, est) -> list[tuple[str, int]]:
        """One navigation tick at ``t`` (s), ``est`` the estimate: fuse or reject the GPS, grow, hold or
        fuse away the errors. Returns what ArduPilot says meanwhile ((text, severity) pairs)."""
        if self._was_nominal:      # (the ticks since were nominal, stepped or not: the GPS passed at each)
            self._last_t = t - self.nav_dt
            if self.aligned:
                self.last_pos_pass = self.last_vel_pass = self.last_hgt = self._last_t
        dt = 0.0 if self._last_t is None else max(0.0, t - self._last_t)
        self._last_t = t
        said: list[tuple[str, int]] = []
        if t < BOOT_READY_S:
            return said
        sn = self.sn
        gps = self._gps_fix()
        if not self.aligned:
            if gps and not self._align_problem():
                self.aligned = self.aiding = True
                self.last_pos_pass = self.last_vel_pass = t
                if sn[SN.EFRZ] != 0.0:
                    sn[SN.EFRZ] = 0.0
                    said.append(("EKF3 IMU0 is using GPS", Severity.INFO))
            elif sn[SN.EFRZ] == 0.0:
                sn[SN.EFRZ] = 1.0            # no GPS position yet: the horizontal position is held
                sn[SN.EFZ], sn[SN.EFZ + 1] = est.pos[0], est.pos[1]
        elif gps:
            self.last_vel_pass = t                               # the GPS velocity (true) passes
            g = self.glitch
            nu = (g[0] - sn[SN.EP], g[1] - sn[SN.EP + 1])
            gate = float(self.params["EK3_POS_I_GATE"]) / 100.0
            r = (nu[0] ** 2 + nu[1] ** 2) / (gate * gate * (self.P + GATE_R_M ** 2))
            self.pos_ratio = r
            if r <= 1.0 or not self.aiding:
                if not self.aiding:
                    said.append(("EKF3 IMU0 is using GPS", Severity.INFO))
                self._fuse(t, dt, nu)
            else:
                self._dead_reckon(t)
                if t - self.last_pos_pass > POS_RETRY_VEL_S:     # rejected too long: reset onto the GPS
                    sn[SN.EP], sn[SN.EP + 1] = g[0], g[1]
                    self._fuse(t, 0.0, (0.0, 0.0))
            self._glitch_flag(t, r <= 1.0, said)
        else:
            self._dead_reckon(t)
        if self.aligned:
            vel_used = t - self.last_vel_pass <= POS_RETRY_NO_VEL_S
            self.pos_timeout = t - self.last_pos_pass > (POS_RETRY_VEL_S if vel_used else POS_RETRY_NO_VEL_S)
            if self.aiding and t - max(self.last_pos_pass, self.last_vel_pass) > TILT_DRIFT_S:
                self.aiding = False                                # EKF3 AID_NONE: constant position
                sn[SN.EFRZ] = 1.0
                sn[SN.EFZ], sn[SN.EFZ + 1] = est.pos[0], est.pos[1]
                self.pos_ratio = 0.0
                said.append(("EKF3 IMU0 stopped aiding", Severity.WARNING))
        self._vertical(t, dt, gps)
        self._yaw(dt)
        self._settle()
        self._was_nominal = self.aligned and self.aiding and self.nominal
        if self._was_nominal:
            self._idle_report = self.report(t)
            self.idle = True
        return said

    def _fuse(self, t: float, dt: float, nu) -> None:
        """The GPS position accepted: the error moves by the Kalman gain of the GPS samples in ``dt``."""
        sn = self.sn
        R = GATE_R_M ** 2
        K = min(1.0, self.P / (self.P + R) * GPS_HZ * dt)
        kv = min(1.0, GPS_HZ * dt)
        sn[SN.EP] += K * nu[0]
        sn[SN.EP + 1] += K * nu[1]
        sn[SN.EV] -= kv * sn[SN.EV]
        sn[SN.EV + 1] -= kv * sn[SN.EV + 1]
        self.P = max(P_FLOOR, self.P * (1.0 - K))
        self.Pv = 0.0
        sn[SN.EB], sn[SN.EB + 1] = 0.0, 0.0
        self.dr = False
        self.aiding = True
        sn[SN.EFRZ] = 0.0
        self.last_pos_pass = self.last_vel_pass = t

    def _dead_reckon(self, t: float) -> None:
        """No GPS position fused: the errors grow (the kernel integrates them), the variance with them."""
        sn = self.sn
        if not self.dr:
            self.dr = True
            self.dr_since = t
            self._P0, self._Pv0 = self.P, self.Pv
            b = self.rng.normal(0.0, RESIDUAL_BIAS, 2)
            sn[SN.EB], sn[SN.EB + 1] = float(b[0]), float(b[1])
        tau = t - self.dr_since
        q = ACC_NOISE * ACC_NOISE
        self.Pv = self._Pv0 + q * tau
        self.P = self._P0 + self._Pv0 * tau * tau + q * tau ** 3 / 3.0

    def _vertical(self, t: float, dt: float, gps: bool) -> None:
        """The height: from the barometer (drifting with it), else from the GPS, else dead-reckoned."""
        sn = self.sn
        sn[SN.EPR + 2] = self.baro_drift if self.baro_enabled else 0.0
        if self.baro_enabled or gps:
            if self.vdr:
                self.vdr = False
                sn[SN.EB + 2] = sn[SN.EV + 2] = 0.0
            want = 0.0 if self.baro_enabled else self.glitch[2]    # (a drifting baro drifts in the kernel)
            if not (self.baro_enabled and self.baro_drift != 0.0):
                sn[SN.EP + 2] += (want - sn[SN.EP + 2]) * min(1.0, dt / BARO_TAU_S)
            self.last_hgt = t
        elif not self.vdr and t - self.last_hgt > 0.0:
            self.vdr = True
            sn[SN.EB + 2] = float(self.rng.normal(0.0, RESIDUAL_BIAS))
        sn[SN.EST_DR] = 1.0 if (self.dr or self.vdr) else 0.0

    def _yaw(self, dt: float) -> None:
        """Without the compass the yaw error grows at the gyro's z bias; with it, it is fused away."""
        sn = self.sn
        if self.mag_enabled:
            sn[SN.EPSIR] = 0.0
            sn[SN.EPSI] -= sn[SN.EPSI] * min(1.0, dt / MAG_TAU_S)
        else:
            sn[SN.EPSIR] = self.gyro_bias_z

    def _glitch_flag(self, t: float, passed: bool, said: list) -> None:
        """EKF3's hysteresis on the innovations: failing > 1 s sets the glitching flag, passing > 10 s
        clears it; ArduCopter says so (gpsglitch_check)."""
        if passed:
            self._fail_since = None
            if self._pass_since is None:
                self._pass_since = t
            if self.glitching and t - self._pass_since > GLITCH_PASS_S:
                self.glitching = False
                said.append(("GPS Glitch cleared", Severity.CRITICAL))
        else:
            self._pass_since = None
            if self._fail_since is None:
                self._fail_since = t
            if not self.glitching and t - self._fail_since > GLITCH_FAIL_S:
                self.glitching = True
                said.append(("GPS Glitch", Severity.CRITICAL))

    def _settle(self) -> None:
        """Mark whether the kernel has errors to add; an error fused back below SNAP_M with every sensor
        healthy is zero again, and the estimate is the sensors' alone, bit for bit, as before the fault."""
        sn = self.sn
        errs = sn[SN.EP:SN.EFZ + 2]
        if (self.healthy and self.aligned and self.aiding and not self.dr and not self.vdr
                and all(abs(float(v)) < SNAP_M for v in sn[SN.EP:SN.EPSIR + 1])):
            errs[:] = 0.0
            sn[SN.EST_DR] = 0.0
            self.P, self.Pv = P_FLOOR, 0.0
        sn[SN.EST] = 1.0 if bool(np.any(errs != 0.0)) or sn[SN.EST_DR] != 0.0 else 0.0
