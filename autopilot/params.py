"""The one parameter table.

Every tunable of the flight controller, the vehicle and the sampling job is a :class:`ParamDef`
(name <= 16 characters, type, default, min, max, units, description). The code reads values from a
:class:`ParamStore`, the MAVLink PARAM protocol (``gcs_bridge``) serves the same store, and
``docs/parameters.md`` is generated from the same definitions (``slung-sitl params --markdown``).

Sections are contributed by the modules that own them (``autopilot.control.params``,
``mission.params``, which also defines the row type :class:`mission.params.ParamDef`); :func:`all_params`
assembles them in a fixed order so that indices are stable.

Values are SI (the ``units`` column says which); ArduPilot names are used where ArduPilot has the
concept, with ArduPilot's units where a GCS depends on them (e.g. ``RTL_ALT`` in cm).
"""
from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Iterable

from autopilot.control.params import CONTROL_PARAMS
from autopilot.ekf import NAV_PARAMS
from autopilot.faults import SIM_PARAMS
from autopilot.onboard_log import LOG_PARAMS
from autopilot.pilot import PILOT_PARAMS
from autopilot.rc import RC_PARAMS
from autopilot.winch import WINCH_PARAMS
from mission.fileio import atomic_write_text
from mission.params import MISSION_PARAMS, P, ParamDef
from physics.schema import ConfigError


class ParamError(ConfigError):
    """A parameter name or value was refused; the message says which and why."""


# ArduPilot-named vehicle parameters (those a GCS looks for, and those whose concept we have).
CORE_PARAMS: list[ParamDef] = [
    P("SYSID_THISMAV", "int", 1, 1, 255, "", "MAVLink system id of this vehicle (at its default, `run --instance N` uses N+1)", reboot=True),
    P("SYSID_MYGCS", "int", 255, 1, 255, "", "Ground station system id: RC_CHANNELS_OVERRIDE and MANUAL_CONTROL are taken from this system only, as ArduPilot (QGC, MAVProxy, dronekit: 255; MAVSDK: 245); a heartbeat from any GCS keeps the link, so that MAVSDK and QGC/MAVProxy both do"),
    P("FRAME_CLASS", "int", 1, 0, 15, "", "ArduCopter frame class (1 = quad; informational: the frame is the plant's)", reboot=True),
    P("FRAME_TYPE", "int", 0, 0, 18, "", "ArduCopter frame type (0 = plus; informational)", reboot=True),
    P("WPNAV_SPEED", "float", 300, 20, 2000, "cm/s", "Horizontal speed in AUTO/GUIDED legs"),
    P("WPNAV_SPEED_UP", "float", 150, 10, 1000, "cm/s", "Climb speed in AUTO/GUIDED"),
    P("WPNAV_SPEED_DN", "float", 80, 10, 500, "cm/s", "Descent speed in AUTO/GUIDED"),
    P("WPNAV_RADIUS", "float", 100, 5, 1000, "cm", "Default waypoint acceptance radius"),
    P("WPNAV_ACCEL", "float", 150, 50, 500, "cm/s/s", "Horizontal acceleration limit of the navigator"),
    P("LAND_SPEED", "float", 50, 20, 200, "cm/s", "Final descent speed when landing"),
    P("LAND_SPEED_HIGH", "float", 0, 0, 500, "cm/s", "Descent speed above LAND_ALT_LOW (0 = WPNAV_SPEED_DN)"),
    P("LAND_ALT_LOW", "float", 300, 100, 10000, "cm", "Altitude below which LAND_SPEED is used"),
    P("RTL_ALT", "float", 1000, 0, 8000, "cm", "Minimum altitude above home RTL climbs to before returning (0 = return at the current altitude, at least 30 cm)"),
    P("RTL_LOIT_TIME", "float", 2000, 0, 60000, "ms", "Time to loiter over home before landing in RTL"),
    P("RTL_SPEED", "float", 0, 0, 2000, "cm/s", "RTL horizontal speed (0 = WPNAV_SPEED), in RTL mode and for a mission's RETURN_TO_LAUNCH"),
    P("CIRCLE_RADIUS", "float", 1000, 0, 200000, "cm", "CIRCLE: radius of the circle (its centre this far ahead of the nose when CIRCLE starts)"),
    P("CIRCLE_RATE", "float", 20, -90, 90, "deg/s", "CIRCLE: turn rate (positive clockwise seen from above), limited by WPNAV_SPEED and WPNAV_ACCEL"),
    P("CIRCLE_OPTIONS", "int", 1, 0, 15, "", "CIRCLE options (ArduCopter's bitmask): bit 0 (1) the sticks steer the circle (pitch: radius, roll: rate); the other bits (face the direction of travel, start at the centre, mount ROI) are not offered"),
    P("SRTL_ACCURACY", "float", 2, 0, 10, "m", "SMART_RTL: a new point of the path is recorded once the vehicle is this far from the last"),
    P("SRTL_POINTS", "int", 300, 0, 500, "", "SMART_RTL: points the path can hold (0: SMART_RTL off; read at arming); when full it is simplified, and when that frees nothing SMART_RTL is deactivated"),
    P("RTL_ALT_FINAL", "float", 0, 0, 1000, "cm", "RTL's final altitude above home: after RTL_LOIT_TIME the vehicle descends to it and hovers there in RTL (a mission's RETURN_TO_LAUNCH then never completes, as ArduCopter's); 0 = land"),
    P("PILOT_TKOFF_ALT", "float", 250, 0, 1000, "cm", "Pilot take-off altitude: raising the throttle above mid-stick on the ground in ALT_HOLD, LOITER or POSHOLD climbs this far above the take-off point, then the sticks fly (0: the throttle's climb rate at once); a GCS's NAV_TAKEOFF flies its param7, as in ArduCopter; QGC offers this as its take-off default"),
    P("PILOT_SPEED_UP", "float", 250, 50, 500, "cm/s", "Pilot climb rate at full throttle in ALT_HOLD, LOITER, POSHOLD (and the pilot take-off's climb)"),
    P("ANGLE_MAX", "float", 3000, 1000, 8000, "cdeg", "Maximum lean angle"),
    P("FS_GCS_ENABLE", "int", 1, 0, 7, "", "GCS failsafe (ArduCopter 4.5 numbering): 0 off, 1 RTL, 2 RTL (its old \"continue in AUTO\" is FS_OPTIONS bit 1), 3 SmartRTL or RTL, 4 SmartRTL or LAND, 5 LAND, 6 AUTO DO_LAND_START or RTL, 7 BRAKE or LAND (SMART_RTL without a recorded path and AUTO_RTL without a DO_LAND_START are refused: their fallback flies); an AUTO sampling mission follows SAMPLE_FS_GCS instead"),
    P("FS_GCS_TIMEOUT", "float", 5, 2, 120, "s", "GCS heartbeat timeout (wall-clock seconds of the GCS)"),
    P("FS_THR_ENABLE", "int", 1, 0, 7, "", "Throttle (radio) failsafe (ArduCopter 4.5 numbering): 0 off, 1 RTL, 2 RTL (its old \"continue in AUTO\" is FS_OPTIONS bit 0), 3 SmartRTL or RTL, 4 SmartRTL or LAND, 5 LAND, 6 AUTO DO_LAND_START or RTL, 7 BRAKE or LAND; it trips on the throttle below FS_THR_VALUE, on no RC input, and when a pilot's stick overrides lapse (RC_OVERRIDE_TIME); on the ground it disarms"),
    P("FS_THR_VALUE", "int", 975, 910, 1100, "PWM", "Throttle pulse width below which the throttle failsafe trips (three reads in a row)"),
    P("FS_OPTIONS", "int", 16, 0, 63, "", "Failsafe options bitmask (ArduCopter's): 1 continue in AUTO on RC failsafe, 2 continue in AUTO on GCS failsafe, 4 continue in GUIDED on RC failsafe, 8 continue landing on any failsafe, 16 continue in pilot-controlled modes (STABILIZE, ALT_HOLD, LOITER, POSHOLD) on GCS failsafe, 32 release the gripper (comes with its feature)"),
    P("FS_EKF_ACTION", "int", 1, 1, 3, "", "EKF failsafe action (ArduCopter's): 1 LAND, 2 ALT_HOLD (else LAND), in modes that need a position; 3 LAND in every mode"),
    P("FS_EKF_THRESH", "float", 0.8, 0, 1, "", "EKF failsafe variance threshold (ArduCopter's: 0 off, 0.6 strict, 0.8 default, 1.0 relaxed): two of the compass, velocity and position test ratios over it, the velocity's over twice it, or no position, for 1 s trips it"),
    P("FS_CRASH_CHECK", "int", 1, 0, 1, "", "Crash check: 1 the motors stop when the vehicle crashes (ditched, tipped over), 0 they do not (the crash is still announced and reported)"),
    P("FS_VIBE_ENABLE", "int", 1, 0, 1, "", "Vibration failsafe (informational: no vibration failsafe yet)"),
    P("BATT_MONITOR", "int", 4, 0, 30, "", "Battery monitor type (4 = analog voltage and current)", reboot=True),
    P("BATT_CAPACITY", "float", 2200, 0, 100000, "mAh", "Battery capacity"),
    P("BATT_LOW_VOLT", "float", 10.5, 0, 100, "V", "Low-battery voltage (0 = off)"),
    P("BATT_CRT_VOLT", "float", 10.0, 0, 100, "V", "Critical battery voltage (0 = off)"),
    P("BATT_LOW_MAH", "float", 300, 0, 50000, "mAh", "Low-battery remaining capacity (0 = off)"),
    P("BATT_CRT_MAH", "float", 100, 0, 50000, "mAh", "Critical remaining capacity (0 = off)"),
    P("BATT_LOW_TIMER", "int", 5, 0, 120, "s", "The voltage must stay below BATT_LOW_VOLT / BATT_CRT_VOLT this long before the battery failsafe (0 = no voltage failsafe, as ArduPilot); the mAh limits act at once"),
    P("BATT_FS_LOW_ACT", "int", 2, 0, 7, "", "Low-battery action (ArduCopter 4.5 numbering): 0 none, 1 LAND, 2 RTL, 3 SmartRTL or RTL, 4 SmartRTL or LAND, 5 terminate (motors stop), 6 AUTO DO_LAND_START or RTL, 7 BRAKE or LAND (SMART_RTL without a recorded path and AUTO_RTL without a DO_LAND_START are refused: their fallback flies); a LAND over water flies RTL"),
    P("BATT_FS_CRT_ACT", "int", 1, 0, 7, "", "Critical-battery action, numbered as BATT_FS_LOW_ACT"),
    P("BATT_ARM_VOLT", "float", 10.8, 0, 100, "V", "Minimum battery voltage to arm"),
    P("ARMING_CHECK", "int", 1, 0, 1048575, "", "Pre-arm checks bitmask (1 = all)"),
    P("DISARM_DELAY", "float", 10, 0, 127, "s", "Auto-disarm after this long landed with no take-off"),
    P("FENCE_ENABLE", "int", 0, 0, 1, "", "Geofence enable: 1 every fence FENCE_TYPE configures (the floor enables itself above FENCE_ALT_MIN + FENCE_MARGIN); DO_FENCE_ENABLE and FENCE_AUTOENABLE switch them without changing this"),
    P("FENCE_TYPE", "int", 7, 0, 15, "", "Fences configured (bitmask, ArduCopter's): 1 maximum altitude (FENCE_ALT_MAX), 2 circle around home (FENCE_RADIUS), 4 the uploaded inclusion/exclusion polygons and circles, 8 minimum altitude (FENCE_ALT_MIN)"),
    P("FENCE_MARGIN", "float", 2, 1, 10, "m", "Distance to keep from a fence: the floor enables itself this far above FENCE_ALT_MIN; pre-arm checks the altitude band and the circles against it (ArduCopter's avoidance, which also uses it, is not flown)"),
    P("FENCE_AUTOENABLE", "int", 0, 0, 3, "", "Fence auto-enable: 0 off, 1 every fence after an autopilot take-off, all off while landing, 2 the same with only the floor off while landing, 3 on arming, off on disarming"),
    P("FENCE_ALT_MIN", "float", -10, -100, 100, "m", "Fence minimum altitude above home (the floor, FENCE_TYPE 8: it bounds the quad; a sampling dip takes the canister below it)"),
    P("FENCE_ALT_MAX", "float", 60, 10, 1000, "m", "Fence maximum altitude above home"),
    P("FENCE_RADIUS", "float", 300, 30, 10000, "m", "Fence circle radius around home (the canister's reach inside it)"),
    P("FENCE_ACTION", "int", 1, 0, 5, "", "Fence breach action (ArduCopter 4.5 numbering): 0 report only, 1 RTL or LAND, 2 LAND, 3 SmartRTL or RTL or LAND, 4 BRAKE or LAND, 5 SmartRTL or LAND (SMART_RTL refused here: its fallback flies); more than 100 m out LAND; on the ground the motors stop; a LAND over water flies RTL"),
    P("RALLY_LIMIT_KM", "float", 0.3, 0, 100, "km", "Maximum distance to a rally point: when the nearest is farther than this from the vehicle, RTL goes home (0: the nearest rally point always); uploads of rally points farther than this from home are refused"),
    P("RALLY_INCL_HOME", "int", 1, 0, 1, "", "1: home counts as a rally point (RTL goes home when it is the nearest); 0: the nearest rally point within RALLY_LIMIT_KM even if home is nearer"),
    P("SWING_SHAPE", "int", 2, 0, 2, "", "Input shaping of the navigation target against the canister's swing: 0 off, 1 ZV, 2 ZVD (Singer & Seering impulses at the pendulum frequency, from the cable length and the estimated load mass: a leg takes half / one pendulum period, about 0.5 / 1 s, longer; docs/control.md). A change takes effect when the target is at rest"),
    P("SWING_DAMP", "float", 0.0, 0, 5, "", "Anti-swing gain: the position target moves with the canister's velocity relative to the quad times this (0 = off, the default: with the margin-tuned controllers it destabilises the pendulum, docs/control.md)"),
    P("SIM_SPEEDUP", "float", 1, 0, 1000, "", "Simulation speed-up (0 = as fast as possible); starts at --speedup, a PARAM_SET changes it live"),
    # Calibration values QGroundControl checks before calling the vehicle set up (SITL values).
    P("COMPASS_OFS_X", "float", 5, -400, 400, "mGauss", "Compass offset X (SITL calibration value)"),
    P("COMPASS_OFS_Y", "float", 13, -400, 400, "mGauss", "Compass offset Y (SITL calibration value)"),
    P("COMPASS_OFS_Z", "float", -18, -400, 400, "mGauss", "Compass offset Z (SITL calibration value)"),
    P("COMPASS_OFS2_X", "float", 5, -400, 400, "mGauss", "Compass 2 offset X (SITL calibration value)"),
    P("COMPASS_OFS2_Y", "float", 13, -400, 400, "mGauss", "Compass 2 offset Y (SITL calibration value)"),
    P("COMPASS_OFS2_Z", "float", -18, -400, 400, "mGauss", "Compass 2 offset Z (SITL calibration value)"),
    P("COMPASS_OFS3_X", "float", 5, -400, 400, "mGauss", "Compass 3 offset X (SITL calibration value)"),
    P("COMPASS_OFS3_Y", "float", 13, -400, 400, "mGauss", "Compass 3 offset Y (SITL calibration value)"),
    P("COMPASS_OFS3_Z", "float", -18, -400, 400, "mGauss", "Compass 3 offset Z (SITL calibration value)"),
    P("COMPASS_DEV_ID", "int", 97539, 0, 16777215, "", "Compass device id (SITL)"),
    P("COMPASS_DEV_ID2", "int", 131874, 0, 16777215, "", "Compass 2 device id (SITL)"),
    P("COMPASS_DEV_ID3", "int", 263178, 0, 16777215, "", "Compass 3 device id (SITL)"),
    P("COMPASS_USE", "int", 1, 0, 1, "", "Use the compass for yaw"),
    P("COMPASS_USE2", "int", 1, 0, 1, "", "Use compass 2"),
    P("COMPASS_USE3", "int", 1, 0, 1, "", "Use compass 3"),
    P("COMPASS_DEC", "float", 0, -3.142, 3.142, "rad", "Magnetic declination (the simulated earth field points to true north: 0 is its value)"),
    P("COMPASS_AUTODEC", "int", 1, 0, 1, "", "Set the declination from the position (ArduPilot's world magnetic model; the simulated field has none, so COMPASS_DEC stays as set)"),
    P("AHRS_ORIENTATION", "int", 0, 0, 102, "", "Autopilot board rotation (ArduPilot ROTATION_* numbering; the simulated IMU is aligned: 0)", reboot=True),
    P("AHRS_EKF_TYPE", "int", 3, 0, 11, "", "Estimator type (ArduPilot: 3 = EKF3, what SITL runs; informational: the estimate is the sensor model's)", reboot=True),
    P("INS_ACCOFFS_X", "float", 0.001, -3.5, 3.5, "m/s/s", "Accelerometer offset X (SITL calibration value)"),
    P("INS_ACCOFFS_Y", "float", 0.001, -3.5, 3.5, "m/s/s", "Accelerometer offset Y (SITL calibration value)"),
    P("INS_ACCOFFS_Z", "float", 0.001, -3.5, 3.5, "m/s/s", "Accelerometer offset Z (SITL calibration value)"),
    P("INS_ACCSCAL_X", "float", 1.001, 0.8, 1.2, "", "Accelerometer scale X (SITL calibration value)"),
    P("INS_ACCSCAL_Y", "float", 1.001, 0.8, 1.2, "", "Accelerometer scale Y (SITL calibration value)"),
    P("INS_ACCSCAL_Z", "float", 1.001, 0.8, 1.2, "", "Accelerometer scale Z (SITL calibration value)"),
    P("INS_ACC_ID", "int", 2753028, 0, 16777215, "", "Accelerometer device id (SITL)"),
    P("INS_GYR_ID", "int", 2752772, 0, 16777215, "", "Gyro device id (SITL)"),
    P("RC_SPEED", "int", 490, 50, 490, "Hz", "ESC update rate"),
    P("MOT_PWM_MIN", "int", 1000, 0, 2000, "PWM", "PWM sent for 0 V to the motors (SERVO_OUTPUT_RAW)"),
    P("MOT_PWM_MAX", "int", 2000, 0, 2000, "PWM", "PWM sent for full battery voltage"),
    # GUIDED's attitude targets, the canister's gripper, what the calibrations store (ArduCopter's names).
    P("GUID_TIMEOUT", "float", 3, 0.1, 5, "s", "GUIDED: an attitude target older than this gives way to level flight holding the altitude"),
    P("GRIP_ENABLE", "int", 1, 0, 1, "", "The canister's gripper: DO_GRIPPER releases (and grabs); 0: DO_GRIPPER refused"),
    P("AHRS_TRIM_X", "float", 0, -0.1745, 0.1745, "rad", "Roll trim, stored by the level calibration (informational: the simulated IMU is mounted level)"),
    P("AHRS_TRIM_Y", "float", 0, -0.1745, 0.1745, "rad", "Pitch trim, stored by the level calibration (informational)"),
    P("AHRS_TRIM_Z", "float", 0, -0.1745, 0.1745, "rad", "Yaw trim (not used, as in ArduCopter)"),
    P("COMPASS_CAL_FIT", "float", 16, 4, 100, "mGauss", "Compass calibration fitness threshold (ArduCopter documents 4..32 but stores any value; QGroundControl sets 100 during its calibration)"),
]


#: Rows of the controllers' section (``autopilot.control.params``) that are read when the vehicle is
#: built (the loop rate and the sensor model): flagged ``reboot`` here, where the table is assembled.
READ_AT_START = frozenset({"SCHED_LOOP_RATE", "SENS_GYRO_NOISE", "SENS_GYRO_BIAS", "SENS_ATT_NOISE",
                           "SENS_POS_NOISE", "SENS_VEL_NOISE", "SENS_BATT_NOISE", "SENS_LATENCY"})


def all_params() -> list[ParamDef]:
    """The whole table in its fixed order (core, controllers, sampling, RC input, onboard log, navigation
    filter, faults, the pilot's modes, the winch)."""
    defs = list(CORE_PARAMS) + [replace(d, reboot=True) if d.name in READ_AT_START else d
                                for d in CONTROL_PARAMS] + MISSION_PARAMS + RC_PARAMS + LOG_PARAMS + NAV_PARAMS \
        + SIM_PARAMS + PILOT_PARAMS + WINCH_PARAMS
    seen: set[str] = set()
    for d in defs:
        if d.name in seen:
            raise ValueError(f"parameter {d.name} defined twice")
        seen.add(d.name)
    return defs




class ParamStore:
    """Current values of the table, with range-checked sets and atomic persistence.

    ``path`` (optional) is a JSON file ``{name: value}``; it is loaded at construction (unknown or
    out-of-range entries are reported in ``load_warnings`` and ignored, never fatal) and rewritten
    atomically after a successful :meth:`set` (at once, or with ``defer=True`` at the next
    :meth:`flush`: the MAVLink server coalesces a burst of sets into one write). A write that fails
    leaves the reason in :attr:`save_error` (None once a write succeeds).
    """

    def __init__(self, defs: Iterable[ParamDef] | None = None, path: str | Path | None = None,
                 overrides: dict[str, float] | None = None):
        self.defs: list[ParamDef] = list(defs) if defs is not None else all_params()
        self._by_name = {d.name: d for d in self.defs}
        self._index = {d.name: i for i, d in enumerate(self.defs)}
        self._values: dict[str, float] = {d.name: self._coerce(d, d.default) for d in self.defs}
        self._si: dict[str, float] = {}       # si() of the values read so far (dropped on a change)
        self.path = Path(path) if path else None
        self.load_warnings: list[str] = []
        self._listeners: list = []
        self._checks: dict = {}              # name -> fn(value) -> why it is refused here ('' if not)
        self.dirty = False                    # a deferred change not yet written
        self.save_error: str | None = None    # why the last write failed
        self._stored: set[str] | None = None  # after erase(): the names set since (None: every value)
        if self.path and self.path.exists():
            self._load()
        for k, v in (overrides or {}).items():
            self.set(k, v, persist=False)

    # -- lookup -----------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.defs)

    def __contains__(self, name: str) -> bool:
        return name in self._by_name

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def get(self, name: str, default=None):
        return self._values.get(name, default)

    def si(self, name: str) -> float:
        """The value of ``name`` in SI units (m, m/s, rad, s, fraction, C): the table's ``units``
        column converted by :meth:`physics.schema.Field.si`. The one way code reads a parameter whose
        units are not SI (``RTL_ALT`` cm, ``RTL_LOIT_TIME`` ms, ``SAMPLE_SWING_MAX`` deg ...)."""
        v = self._si.get(name)
        if v is None:
            v = self._si[name] = self._by_name[name].si(self._values[name])
        return v

    def definition(self, name: str) -> ParamDef:
        return self._by_name[name]

    def index(self, name: str) -> int:
        return self._index[name]

    def by_index(self, i: int) -> ParamDef:
        return self.defs[i]

    def items(self):
        return [(d.name, self._values[d.name]) for d in self.defs]

    def add_check(self, name: str, fn) -> None:
        """Refuse a value of ``name`` for which ``fn(value)`` gives a reason (a rule of this vehicle
        beyond the row's range, e.g. WINCH_TYPE without a winch): :meth:`check` raises it."""
        self._checks[name] = fn

    def on_change(self, fn) -> None:
        """Register ``fn(name, value)`` called after every accepted change."""
        self._listeners.append(fn)

    # -- change -----------------------------------------------------------------------------
    @staticmethod
    def _coerce(d: ParamDef, value) -> float:
        v = float(value)
        if d.type == "int":
            return float(int(round(v)))
        return v

    @staticmethod
    def _is_whole(v: float) -> bool:
        return float(v) == float(int(v))

    def check(self, name: str, value) -> float:
        """Return the value that would be stored, or raise :class:`ParamError`."""
        d = self._by_name.get(name)
        if d is None:
            raise ParamError(f"unknown parameter {name!r}")
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ParamError(f"{name}: value {value!r} is not a number") from None
        if not math.isfinite(v):
            raise ParamError(f"{name}: value {value!r} is not finite")
        # an integer parameter takes whole numbers only (3.7 is not a FS_GCS_ENABLE action); the
        # float32 of the wire carries every integer up to 2^24 exactly
        if d.type == "int" and not self._is_whole(v):
            raise ParamError(f"{name}: {v:g} is not a whole number (integer parameter)")
        v = self._coerce(d, v)
        if not (d.min <= v <= d.max):
            raise ParamError(f"{name}: {v:g} outside [{d.min:g}, {d.max:g}] {d.units}".rstrip())
        why = self._checks[name](v) if name in self._checks else ""
        if why:
            raise ParamError(why)
        return v

    def set(self, name: str, value, persist: bool = True, defer: bool = False) -> float:
        """Check and store ``value``; ``persist``: write the file (``defer``: at the next :meth:`flush`).
        Raises :class:`ParamError` (nothing changed), or OSError from an immediate write (the value
        is then in force and :attr:`dirty`, so a later flush retries)."""
        v = self.check(name, value)
        self._values[name] = v
        self._si.pop(name, None)
        if persist and self._stored is not None:
            self._stored.add(name)
        if persist and self.path:
            self.dirty = True
            if not defer:
                self.save()
        for fn in self._listeners:
            fn(name, v)
        return v

    # -- persistence ------------------------------------------------------------------------
    def stored_values(self) -> dict[str, float]:
        """What the file holds (or would): every value, or after :meth:`erase` those set since."""
        return {d.name: self._values[d.name] for d in self.defs if self._stored is None or d.name in self._stored}

    def erase(self) -> str | None:
        """Erase the stored values (ArduPilot's AP_Param::erase_all): the values in force stay, the file
        keeps only what is set from now on, so the next start is on the defaults. The reason it failed,
        or None."""
        self._stored = set()
        if not self.path:
            return None
        self.dirty = True
        try:
            self.save()
        except OSError:
            return self.save_error
        return None

    def save(self) -> None:
        """Write the stored values now (atomically: :meth:`stored_values`); OSError if it cannot be
        (also kept in save_error)."""
        if not self.path:
            return
        changed = self.stored_values()
        try:
            atomic_write_text(self.path, json.dumps(changed, indent=1, sort_keys=True) + "\n")
        except OSError as e:
            self.save_error = f"{self.path.name}: {e.strerror or e}"   # short: it goes into a STATUSTEXT
            raise
        self.dirty = False
        self.save_error = None

    def flush(self) -> str | None:
        """Write deferred changes; the reason it failed, or None (nothing to write, or written)."""
        if not self.dirty:
            return None
        try:
            self.save()
        except OSError:
            return self.save_error
        return None

    def _load(self) -> None:
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
            if not isinstance(data, dict):
                raise ValueError("top level is not an object")
        except (OSError, ValueError, RecursionError) as e:   # RecursionError: absurdly nested JSON
            self.load_warnings.append(f"{self.path}: unreadable parameter file ignored ({e})")
            return
        for k, v in data.items():
            try:
                self._values[k] = self.check(k, v)
                self._si.pop(k, None)
            except ParamError as e:
                self.load_warnings.append(f"{self.path}: {e}; kept default")
