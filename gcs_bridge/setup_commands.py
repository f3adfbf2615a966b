"""Commands that set up the vehicle or work its hardware rather than fly it (sans-IO handlers the router
registers with the command receiver, :class:`gcs_bridge.commands.CommandService`):

* PREFLIGHT_CALIBRATION (gyro, barometer, level, simple accelerometer), DO_START_MAG_CAL,
  DO_ACCEPT_MAG_CAL, DO_CANCEL_MAG_CAL (MAG_CAL_PROGRESS / MAG_CAL_REPORT are streams:
  :mod:`gcs_bridge.telemetry`);
* DO_MOTOR_TEST (throttle as a percentage or a PWM, converted to the motor's throttle here);
* PREFLIGHT_STORAGE (param1 = 2: the parameters reset to their defaults at the next start);
* PREFLIGHT_REBOOT_SHUTDOWN (param1 = 1 or 3: a restart; ACKed before the link drops);
* DO_SET_SERVO, DO_REPEAT_SERVO, DO_SET_RELAY, DO_REPEAT_RELAY, DO_GRIPPER.

Parameters are read as ArduCopter reads them (``GCS_Common.cpp``, ``motor_test.cpp``,
``AP_Compass_Calibration.cpp``, ``AP_ServoRelayEvents``); where ArduCopter would read a NaN as some
number, the command is refused naming the parameter (DENIED).
"""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs_bridge import convert as C
from mission.status import Result

MOTOR_TEST_PWM = (800, 2200)      # ArduCopter's MOTOR_TEST_PWM_MIN / _MAX


def _nan(cmd, name: str, *idx: int) -> Result | None:
    """DENIED naming the first of params ``idx`` (1-based) that is not a number, or None."""
    for i in idx:
        if not C.finite(cmd.p[i - 1]):
            return Result.denied(f"{name}: param{i} is not a number")
    return None


class SetupCommands:
    def __init__(self, vehicle):
        self.vehicle = vehicle

    def handlers(self) -> dict:
        """MAV_CMD id -> handler(cmd) -> Result, for the command receiver."""
        return {
            mav.MAV_CMD_PREFLIGHT_CALIBRATION: self._calibration,
            mav.MAV_CMD_DO_START_MAG_CAL: self._start_mag_cal,
            mav.MAV_CMD_DO_ACCEPT_MAG_CAL: self._accept_mag_cal,
            mav.MAV_CMD_DO_CANCEL_MAG_CAL: self._cancel_mag_cal,
            mav.MAV_CMD_DO_MOTOR_TEST: self._motor_test,
            mav.MAV_CMD_PREFLIGHT_STORAGE: self._storage,
            mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: self._reboot,
            mav.MAV_CMD_DO_SET_SERVO: self._set_servo,
            mav.MAV_CMD_DO_REPEAT_SERVO: self._repeat_servo,
            mav.MAV_CMD_DO_SET_RELAY: self._set_relay,
            mav.MAV_CMD_DO_REPEAT_RELAY: self._repeat_relay,
            mav.MAV_CMD_DO_GRIPPER: self._gripper,
        }

    # ------------------------------------------------------------------------ calibrations
    def _calibration(self, cmd) -> Result:
        """ArduPilot's dispatch: param1 = 1 gyro, param3 = 1 barometer, param5 = 2 level (trim),
        param5 = 4 simple accelerometer; param5 = 1 (the six-position accelerometer calibration),
        param2 = 1 (compass: DO_START_MAG_CAL is the way) and param6 (compass-motor) are not offered."""
        bad = _nan(cmd, "PREFLIGHT_CALIBRATION", 1, 2, 3, 4, 5, 6, 7)
        if bad:
            return bad
        p = cmd.p
        if p[0] == 1:
            return self.vehicle.calibrate("gyro")
        if p[2] == 1:
            return self.vehicle.calibrate("baro")
        if p[4] == 2:
            return self.vehicle.calibrate("level")
        if p[4] == 4:
            return self.vehicle.calibrate("accel_simple")
        if p[4] == 1:
            return Result.unsupported("PREFLIGHT_CALIBRATION: the six-position accelerometer calibration is not "
                                      "offered (the simulated IMU needs none): use the simple one (param5 = 4)")
        if p[1] == 1:
            return Result.unsupported("PREFLIGHT_CALIBRATION: compass: use DO_START_MAG_CAL (onboard calibration)")
        return Result.unsupported(f"PREFLIGHT_CALIBRATION: nothing offered for params "
                                  f"{', '.join(f'{v:g}' for v in p)}")

    def _start_mag_cal(self, cmd) -> Result:
        bad = _nan(cmd, "DO_START_MAG_CAL", 1, 2, 3, 4, 5)
        if bad:
            return bad
        p = cmd.p
        return self.vehicle.start_mag_cal(p[0], p[1] != 0, p[2] != 0, p[3], p[4] != 0)

    def _accept_mag_cal(self, cmd) -> Result:
        return _nan(cmd, "DO_ACCEPT_MAG_CAL", 1) or self.vehicle.accept_mag_cal(cmd.p[0])

    def _cancel_mag_cal(self, cmd) -> Result:
        return _nan(cmd, "DO_CANCEL_MAG_CAL", 1) or self.vehicle.cancel_mag_cal(cmd.p[0])

    # ------------------------------------------------------------------------ motors
    def _motor_test(self, cmd) -> Result:
        """param1 motor (test order), param2 throttle type (0 %, 1 PWM; 2 the pilot's throttle: not offered
        here), param3 throttle, param4 timeout s, param5 motors in sequence."""
        bad = _nan(cmd, "DO_MOTOR_TEST", 1, 2, 3, 4, 5)
        if bad:
            return bad
        seq, kind, value, timeout, count = cmd.p[:5]
        if kind == mav.MOTOR_TEST_THROTTLE_PERCENT:
            if not (0 <= value <= 100):
                return Result.failed(f"Motor Test: throttle {value:g} % outside 0..100")
            throttle = value / 100.0
        elif kind == mav.MOTOR_TEST_THROTTLE_PWM:
            lo, hi = MOTOR_TEST_PWM
            if not (lo <= value <= hi):
                return Result.failed(f"Motor Test: PWM {value:g} outside {lo}..{hi}")
            params = self.vehicle.params
            throttle = C.pwm_to_throttle(value, int(params["MOT_PWM_MIN"]), int(params["MOT_PWM_MAX"]))
        elif kind == mav.MOTOR_TEST_THROTTLE_PILOT:
            return Result.failed("Motor Test: the pilot's throttle pass-through (type 2) is not offered (use a percentage or a PWM)")
        else:
            return Result.unsupported(f"Motor Test: throttle type {kind:g} is not offered")
        return self.vehicle.motor_test(seq, throttle, timeout, count)

    # ------------------------------------------------------------------------ storage, restart
    def _storage(self, cmd) -> Result:
        bad = _nan(cmd, "PREFLIGHT_STORAGE", 1)
        if bad:
            return bad
        if cmd.p[0] == 2:
            return self.vehicle.reset_parameters()
        return Result.unsupported(f"PREFLIGHT_STORAGE: param1 {cmd.p[0]:g}: only 2 (reset the parameters) is "
                                  f"offered, as ArduCopter")

    def _reboot(self, cmd) -> Result:
        bad = _nan(cmd, "PREFLIGHT_REBOOT_SHUTDOWN", 1)
        if bad:
            return bad
        if cmd.p[0] not in (1, 3):
            return Result.unsupported(f"PREFLIGHT_REBOOT_SHUTDOWN: param1 {cmd.p[0]:g} must be 1 (reboot) or 3 "
                                      f"(reboot, here the same)")
        return self.vehicle.reboot()

    # ------------------------------------------------------------------------ outputs, payload
    def _set_servo(self, cmd) -> Result:
        return _nan(cmd, "DO_SET_SERVO", 1, 2) or self.vehicle.set_servo(int(cmd.p[0]), int(cmd.p[1]))

    def _repeat_servo(self, cmd) -> Result:
        p = cmd.p
        return (_nan(cmd, "DO_REPEAT_SERVO", 1, 2, 3, 4)
                or self.vehicle.repeat_servo(int(p[0]), int(p[1]), int(p[2]), float(p[3])))

    def _set_relay(self, cmd) -> Result:
        return _nan(cmd, "DO_SET_RELAY", 1, 2) or self.vehicle.set_relay(int(cmd.p[0]), float(cmd.p[1]))

    def _repeat_relay(self, cmd) -> Result:
        p = cmd.p
        return _nan(cmd, "DO_REPEAT_RELAY", 1, 2, 3) or self.vehicle.repeat_relay(int(p[0]), int(p[1]), float(p[2]))

    def _gripper(self, cmd) -> Result:
        return _nan(cmd, "DO_GRIPPER", 2) or self.vehicle.gripper(float(cmd.p[1]))
