"""MAV_CMD_INJECT_FAILURE (PX4's failure injection, MAVSDK's ``failure`` plugin) mapped onto this vehicle's
faults (the SIM_* parameters of :mod:`autopilot.faults`), a sans-IO handler the router registers with the
command receiver.

param1 the FAILURE_UNIT, param2 the FAILURE_TYPE, param3 the instance (0: all, as PX4; else 1..). As PX4,
nothing is injected unless ``SYS_FAILURE_EN`` is 1 (DENIED, with the reason; MAVSDK's example sets it).
What maps (the rest is UNSUPPORTED, naming the unit and type and why):

| unit | OK | OFF | WRONG |
|---|---|---|---|
| SENSOR_GPS | GPS back, glitch cleared | SIM_GPS_DISABLE 1 | a 0.001 deg (111 m) northward glitch |
| SENSOR_BARO | back | SIM_BARO_DISABLE 1 | — |
| SENSOR_MAG | back | SIM_MAG1_FAIL 1 | — |
| SYSTEM_MOTOR | every motor healthy | the motor (instance 1..4, ArduPilot's output numbering; 0 all) dead | — |
| SYSTEM_RC_SIGNAL | back | SIM_RC_FAIL 1 (no pulses) | — |

ArduCopter itself does not implement the command (it answers UNSUPPORTED): a vehicle emulating it could
refuse it too, but MAVSDK's plugin is a GCS test tool worth serving.
"""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs_bridge import convert as C
from mission.status import Result

#: (unit, type) -> (fault name of autopilot.faults.FAULTS, its value); ``None`` value: the instance decides
MAP = {
    (mav.FAILURE_UNIT_SENSOR_GPS, mav.FAILURE_TYPE_OK): (("gps", "on"), ("gps_glitch", {"lat": 0.0, "lon": 0.0, "alt": 0.0})),
    (mav.FAILURE_UNIT_SENSOR_GPS, mav.FAILURE_TYPE_OFF): (("gps", "off"),),
    (mav.FAILURE_UNIT_SENSOR_GPS, mav.FAILURE_TYPE_WRONG): (("gps_glitch", {"lat": 0.001, "lon": 0.0, "alt": 0.0}),),
    (mav.FAILURE_UNIT_SENSOR_BARO, mav.FAILURE_TYPE_OK): (("baro", "on"),),
    (mav.FAILURE_UNIT_SENSOR_BARO, mav.FAILURE_TYPE_OFF): (("baro", "off"),),
    (mav.FAILURE_UNIT_SENSOR_MAG, mav.FAILURE_TYPE_OK): (("compass", "on"),),
    (mav.FAILURE_UNIT_SENSOR_MAG, mav.FAILURE_TYPE_OFF): (("compass", "off"),),
    (mav.FAILURE_UNIT_SYSTEM_MOTOR, mav.FAILURE_TYPE_OK): (("motors_ok", None),),
    (mav.FAILURE_UNIT_SYSTEM_MOTOR, mav.FAILURE_TYPE_OFF): (("motor", None),),
    (mav.FAILURE_UNIT_SYSTEM_RC_SIGNAL, mav.FAILURE_TYPE_OK): (("rc", "on"),),
    (mav.FAILURE_UNIT_SYSTEM_RC_SIGNAL, mav.FAILURE_TYPE_OFF): (("rc", "off"),),
}
WHY_NOT = {
    mav.FAILURE_UNIT_SENSOR_GYRO: "one IMU and no IMU failover is simulated",
    mav.FAILURE_UNIT_SENSOR_ACCEL: "one IMU and no IMU failover is simulated",
    mav.FAILURE_UNIT_SENSOR_OPTICAL_FLOW: "no optical-flow sensor",
    mav.FAILURE_UNIT_SENSOR_VIO: "no visual odometry",
    mav.FAILURE_UNIT_SENSOR_DISTANCE_SENSOR: "the rangefinder cannot fail here",
    mav.FAILURE_UNIT_SENSOR_AIRSPEED: "no airspeed sensor",
    mav.FAILURE_UNIT_SYSTEM_BATTERY: "use SIM_BATT_VOLTAGE / SIM_BATT_CAP_AH",
    mav.FAILURE_UNIT_SYSTEM_SERVO: "no servo is simulated",
    mav.FAILURE_UNIT_SYSTEM_AVOIDANCE: "no avoidance system",
    mav.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL: "the link is the GCS's (stop sending heartbeats for the GCS failsafe)",
}
INSTANCES = {mav.FAILURE_UNIT_SYSTEM_MOTOR: 4}     # units with more than one instance here (else one)


def _name(enum: str, value: int) -> str:
    e = mav.enums.get(enum, {}).get(value)
    return e.name.replace(f"{enum}_", "") if e is not None else str(value)


class FailureInjection:
    """MAV_CMD_INJECT_FAILURE on ``vehicle`` (its ``params`` and ``inject_fault(name, value, source)``)."""

    def __init__(self, vehicle):
        self.vehicle = vehicle

    def handlers(self) -> dict:
        return {mav.MAV_CMD_INJECT_FAILURE: self._inject}

    def _inject(self, cmd) -> Result:
        p = cmd.p
        if not all(C.finite(v) for v in p[:3]):
            return Result.denied("INJECT_FAILURE: param1..3 must be numbers")
        unit, ftype, inst = int(p[0]), int(p[1]), int(p[2])
        what = f"INJECT_FAILURE {_name('FAILURE_UNIT', unit)} {_name('FAILURE_TYPE', ftype)}"
        if int(self.vehicle.params["SYS_FAILURE_EN"]) != 1:
            return Result.denied(f"{what}: failure injection disabled (set SYS_FAILURE_EN 1)")
        faults = MAP.get((unit, ftype))
        if faults is None:
            why = WHY_NOT.get(unit) or ("not mapped onto this vehicle's faults (OK and OFF are; WRONG for the GPS)"
                                         if unit in {u for u, _ in MAP} else "unknown failure unit")
            return Result.unsupported(f"{what}: {why}")
        n = INSTANCES.get(unit, 1)
        if not 0 <= inst <= n:
            return Result.denied(f"{what}: instance {inst} (0 all, or 1..{n})")
        for name, value in faults:
            if value is None:
                value = {"motor": inst, "thrust": 0.0} if name == "motor" else True
            r = self.vehicle.inject_fault(name, value, "MAV_CMD_INJECT_FAILURE")
            if not r.ok:
                return r
        return Result.accepted()
