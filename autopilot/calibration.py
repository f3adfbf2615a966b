"""Sensor calibrations on the ground: MAV_CMD_PREFLIGHT_CALIBRATION (gyro, barometer, level, simple
accelerometer: ArduPilot's ``GCS_MAVLINK::_handle_command_preflight_calibration`` and
``AP_InertialSensor``) and the onboard compass calibration (DO_START_MAG_CAL / DO_ACCEPT_MAG_CAL /
DO_CANCEL_MAG_CAL: ``AP_Compass_Calibration.cpp``, ``CompassCalibrator``).

The simulated IMU, barometer and compass have no errors to find beyond what the SITL parameters say: the
level calibration measures the trim from the accelerometer (the plant's specific force) and stores
AHRS_TRIM_X/Y; the simple accelerometer calibration stores the measured offsets (INS_ACCOFFS_*, 0 for the
ideal IMU) and unit scales (INS_ACCSCAL_*), as ArduPilot's ``simple_accel_cal``; gyro and barometer
are accepted and the barometer says ArduPilot's two lines. The compass calibration runs as SITL's does
when it completes: WAITING_TO_START for the delay asked, RUNNING_STEP_ONE to 33.3 %, RUNNING_STEP_TWO to
100 %, then SUCCESS with the simulated compass's hard-iron offsets (:data:`SIM_MAG_OFFSETS`, SITL's
SIM_MAG1_OFS) and a fitness; accept (or autosave) stores COMPASS_OFS_*, autoreboot restarts the vehicle.
Offsets in mGauss (the COMPASS_OFS_* parameters' units); simulation seconds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from autopilot.interface import MagCalState
from mission.status import Label, Result

TRIM_LIMIT_DEG = 10.0                      # ArduPilot's HAL_INS_TRIM_LIMIT_DEG
SIM_MAG_OFFSETS = (5.0, 13.0, -18.0)       # mGauss: the simulated compass's hard iron (SITL's SIM_MAG1_OFS)
MAG_FITNESS = 2.0                          # mGauss RMS of the fit (the simulated compass is noise free)
STEP_ONE_S, STEP_TWO_S = 4.0, 8.0          # s of each step (SITL's rotating stand takes about as long)
COMPASSES = 1                              # compass 0 only (COMPASS_DEV_ID)


class MagStatus(Label):
    """ArduPilot's CompassCalibrator::Status (MAG_CAL_STATUS), by name."""

    NOT_STARTED = "not_started"
    WAITING_TO_START = "waiting_to_start"
    RUNNING_STEP_ONE = "running_step_one"
    RUNNING_STEP_TWO = "running_step_two"
    SUCCESS = "success"
    FAILED = "failed"


def level_trim(specific_force) -> tuple[float, float] | Result:
    """(roll, pitch) trim, rad, ArduPilot's sense (roll right, nose up positive), from the
    accelerometer's specific force (m/s^2, body FLU) at rest, or the refusal beyond the limit."""
    fx, fy, fz = (float(a) for a in specific_force)
    roll = math.atan2(fy, fz)
    pitch = math.atan2(fx, math.hypot(fy, fz))
    if max(abs(roll), abs(pitch)) > math.radians(TRIM_LIMIT_DEG):
        return Result.failed("trim over maximum of 10 degrees")
    return roll, pitch


@dataclass
class MagCal:
    """The onboard compass calibration. ``params``: the ParamStore (COMPASS_OFS_* stored on accept);
    ``reboot()`` asks for the restart after an autoreboot calibration."""

    params: object
    reboot: object
    status: MagStatus = MagStatus.NOT_STARTED
    autosave: bool = False
    autoreboot: bool = False
    saved: bool = False
    t_start: float = 0.0
    delay: float = 0.0
    attempt: int = 1
    offsets: tuple = field(default=(0.0, 0.0, 0.0))

    @property
    def running(self) -> bool:
        return self.status in (MagStatus.WAITING_TO_START, MagStatus.RUNNING_STEP_ONE, MagStatus.RUNNING_STEP_TWO)

    def start(self, mask: float, retry: bool, autosave: bool, delay: float, autoreboot: bool, t: float,
              armed: bool) -> Result:
        if armed:
            return Result.failed("Disarm to allow compass calibration")
        if not (0 <= mask <= 255) or mask != int(mask):
            return Result.failed(f"Compass calibration: mask {mask:g} is not 0..255")
        if int(mask) & ~((1 << COMPASSES) - 1):
            return Result.failed(f"Compass calibration: mask {int(mask)} names a compass this vehicle does not "
                                 f"have (compass 0 only)")
        if not (math.isfinite(delay) and delay >= 0):
            return Result.failed(f"Compass calibration: delay {delay:g} s is not >= 0")
        self.status, self.t_start, self.delay = MagStatus.WAITING_TO_START, t, float(delay)
        self.autosave, self.autoreboot, self.saved = bool(autosave), bool(autoreboot), False
        return Result.accepted()

    def progress(self, t: float) -> float:
        """Per cent complete (ArduPilot's CompassCalibrator: step one to 33.3, step two to 100)."""
        dt = t - self.t_start - self.delay
        if self.status == MagStatus.SUCCESS:
            return 100.0
        if dt <= 0 or not self.running:
            return 0.0
        if dt < STEP_ONE_S:
            return 33.3 * dt / STEP_ONE_S
        return min(99.9, 33.3 + 66.7 * (dt - STEP_ONE_S) / STEP_TWO_S)

    def step(self, t: float) -> None:
        """Advance the calibration to time ``t``: its steps, its success (and autosave, autoreboot)."""
        if not self.running:
            return
        dt = t - self.t_start - self.delay
        if dt < 0:
            self.status = MagStatus.WAITING_TO_START
        elif dt < STEP_ONE_S:
            self.status = MagStatus.RUNNING_STEP_ONE
        elif dt < STEP_ONE_S + STEP_TWO_S:
            self.status = MagStatus.RUNNING_STEP_TWO
        else:
            self.status = MagStatus.SUCCESS
            self.offsets = SIM_MAG_OFFSETS
            if self.autosave:
                self._save()
            if self.autoreboot:
                self.reboot()

    def accept(self, mask: float) -> Result:
        if not (0 <= mask <= 255):
            return Result.failed(f"Compass calibration: mask {mask:g} is not 0..255")
        if self.status == MagStatus.NOT_STARTED or self.saved:
            self.status = MagStatus.NOT_STARTED
            return Result.accepted()
        if self.status != MagStatus.SUCCESS:
            return Result.failed(f"Compass calibration: nothing to accept ({self.status.value.replace('_', ' ')})")
        self._save()
        self.status = MagStatus.NOT_STARTED
        return Result.accepted()

    def cancel(self, mask: float) -> Result:
        if not (0 <= mask <= 255):
            return Result.failed(f"Compass calibration: mask {mask:g} is not 0..255")
        self.status, self.saved = MagStatus.NOT_STARTED, False
        return Result.accepted()

    def _save(self) -> None:
        for axis, v in zip("XYZ", self.offsets):
            self.params.set(f"COMPASS_OFS_{axis}", v)
        self.saved = True

    def state(self, t: float) -> tuple[MagCalState, ...]:
        """What MAG_CAL_PROGRESS / MAG_CAL_REPORT report now (nothing when not started)."""
        if self.status == MagStatus.NOT_STARTED:
            return ()
        return (MagCalState(compass_id=0, cal_mask=1, status=self.status.value, attempt=self.attempt,
                            completion_pct=self.progress(t), autosaved=self.saved, fitness=MAG_FITNESS,
                            offsets=tuple(self.offsets)),)
