"""What a GCS does with the vehicle on the ground before a flight: the pre-arm checks on request, the
calibrations (:mod:`autopilot.calibration`), the motor test (:mod:`autopilot.motor_test`), the reset of
the stored parameters and the restart (ArduCopter's MAV_CMD_RUN_PREARM_CHECKS, PREFLIGHT_CALIBRATION,
DO_START/ACCEPT/CANCEL_MAG_CAL, DO_MOTOR_TEST, PREFLIGHT_STORAGE, PREFLIGHT_REBOOT_SHUTDOWN).

A mixin of :class:`autopilot.vehicle.Vehicle` (part of its VehicleAPI facade, split by job). The restart
itself is the composition root's (``slung_sitl.run``: the vehicle and its bridge rebuilt from the state
dir): the vehicle only says it wants one (:attr:`reboot_requested`) and refuses it while armed.
"""
from __future__ import annotations

import math

from autopilot import motor_test as MT
from autopilot.calibration import MagCal, level_trim
from mission.status import Result, Severity


class Preflight:
    def _init_preflight(self) -> None:
        #: the vehicle asked to be restarted (PREFLIGHT_REBOOT_SHUTDOWN): the runner rebuilds it
        self.reboot_requested = False
        #: a restart is possible here (the runner that can rebuild the vehicle sets it)
        self.can_reboot = False
        self.mag_cal = MagCal(self.params, self._autoreboot)
        self.motor_test_run: MT.MotorTest | None = None

    @property
    def motor_testing(self) -> bool:
        return self.motor_test_run is not None

    def _preflight_step(self, t: float) -> None:
        """The navigation tick's share: the compass calibration, the motor test's end."""
        if self.mag_cal.running:
            self.mag_cal.step(t)
        if self.motor_test_run is not None and self._motor_test_volts() is None:
            self.motor_test_run = None
            self.say("finished motor test", Severity.INFO)

    def _motor_test_volts(self):
        """The motor test's voltages now (V, 4), or None (no test, or it is over)."""
        mt = self.motor_test_run
        if mt is None:
            return None
        return mt.volts(self.time_s, float(self._truth.battery_voltage))

    @property
    def _preflight_busy(self) -> bool:
        return self.mag_cal.running or self.motor_test_run is not None

    def _on_the_ground(self, what: str) -> str:
        if self.armed:
            return f"{what}: disarm first"
        if not self.landed:
            return f"{what}: not landed"
        return ""

    # ---------------------------------------------------------------------------- VehicleAPI
    def run_prearm_checks(self) -> Result:
        """ArduCopter: refused while armed, otherwise the pre-arm checks run and say what fails
        ("PreArm: ..."), the answer ACCEPTED either way (SYS_STATUS's PREARM_CHECK bit tells the rest)."""
        if self.armed:
            return Result.denied("Pre-arm checks: the vehicle is armed")
        why = self._prearm(mode_check=False)
        if why:
            self.say(why, Severity.CRITICAL)
        return Result.accepted()

    def calibrate(self, what: str) -> Result:
        """PREFLIGHT_CALIBRATION: "gyro", "baro", "level" or "accel_simple" (ArduPilot's, done at once;
        what each stores: :mod:`autopilot.calibration`). Refused while armed (ArduPilot: *preflight*)."""
        why = self._on_the_ground("Calibration")
        if why:
            return Result.temporarily_rejected(why)
        if what == "gyro":
            return Result.accepted()
        if what == "baro":
            self.say("Updating barometer calibration", Severity.INFO)
            self.say("Barometer calibration complete", Severity.INFO)
            return Result.accepted()
        f = self._truth.specific_force             # the accelerometer (FLU) at rest
        if what == "level":
            trim = level_trim(f)
            if isinstance(trim, Result):
                self.say(trim.reason, Severity.INFO)
                return trim
            roll, pitch = trim
            self.params.set("AHRS_TRIM_X", roll)
            self.params.set("AHRS_TRIM_Y", pitch)
            self.say(f"Trim OK: roll={math.degrees(roll):.2f} pitch={math.degrees(pitch):.2f} yaw=0.00", Severity.INFO)
            return Result.accepted()
        if what == "accel_simple":
            # ArduPilot's simple_accel_cal: the measured offset from gravity (FRD: x, -y, -z of FLU),
            # unit scales, the trim zeroed
            g = self.loop.plant.params.vehicle_gravity
            for axis, v in zip("XYZ", (float(f[0]), -float(f[1]), -(float(f[2]) - g))):
                self.params.set(f"INS_ACCOFFS_{axis}", v)
                self.params.set(f"INS_ACCSCAL_{axis}", 1.0)
            for axis in "XYZ":
                self.params.set(f"AHRS_TRIM_{axis}", 0.0)
            return Result.accepted()
        return Result.unsupported(f"Calibration {what!r} is not offered")

    def start_mag_cal(self, mask: int, retry: bool, autosave: bool, delay_s: float, autoreboot: bool) -> Result:
        return self.mag_cal.start(mask, retry, autosave, delay_s, autoreboot, self.time_s, self.armed)

    def accept_mag_cal(self, mask: int) -> Result:
        return self.mag_cal.accept(mask)

    def cancel_mag_cal(self, mask: int) -> Result:
        return self.mag_cal.cancel(mask)

    def motor_test(self, motor: int, throttle: float, timeout_s: float, count: int) -> Result:
        """DO_MOTOR_TEST (:mod:`autopilot.motor_test`); a second one while one runs replaces it, as
        ArduCopter's."""
        t = MT.start(motor, throttle, timeout_s, count, self.time_s, armed=self.armed, landed=self.landed)
        if isinstance(t, Result):
            return t
        if self.motor_test_run is None:
            self.say("starting motor test", Severity.INFO)
        self.motor_test_run = t
        return Result.accepted()

    def reset_parameters(self) -> Result:
        """PREFLIGHT_STORAGE param1 = 2 (ArduPilot's AP_Param::erase_all): the stored values are erased,
        the values in force stay until the restart, which starts on the defaults."""
        why = self.params.erase()
        if why:
            return Result.failed(f"Parameters not reset: {why}")
        self.say("All parameters reset, reboot board", Severity.WARNING)
        return Result.accepted()

    def reboot(self) -> Result:
        """A restart (the link drops, the vehicle comes back built from its state dir: the "at restart"
        parameters take effect). Refused while armed (ArduPilot) or where nothing can rebuild it."""
        if self.armed or self.motor_testing:
            return Result.failed("Reboot refused: the vehicle is armed")
        if not self.can_reboot:
            return Result.unsupported("Reboot: not available here (the vehicle runs without its runner)")
        self.reboot_requested = True
        return Result.accepted()

    def _autoreboot(self) -> None:
        if self.can_reboot and not self.armed:
            self.say("Compass calibration done: rebooting", Severity.INFO)
            self.reboot_requested = True
