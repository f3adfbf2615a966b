"""The motor test (ArduCopter's ``motor_test.cpp``, MAV_CMD_DO_MOTOR_TEST): on the ground and disarmed,
one motor spins at a throttle for a time while the others stand; with a count, the next motors in test
order follow, each after a pause of half the time. The plant really spins it (the control loop's
voltages: ``ControlLoop.fly(test_volts=...)``); SERVO_OUTPUT_RAW shows it, the HEARTBEAT says armed (as
ArduCopter's, whose motors are armed for the test) and the GCS failsafe is off meanwhile.

Motor numbers are the test order, which on this plus frame is the motors' own numbering (1 front,
2 right, 3 rear, 4 left: ArduCopter's test order of a plus quad). The throttle is a fraction 0..1 of the
battery voltage (what SERVO_OUTPUT_RAW maps onto MOT_PWM_MIN..MOT_PWM_MAX). Simulation seconds.
"""
from __future__ import annotations

from dataclasses import dataclass

from mission.status import Result

MOTORS = 4
TIMEOUT_MAX_S = 600.0      # ArduCopter's MOTOR_TEST_TIMEOUT_SEC


@dataclass
class MotorTest:
    """A test in progress: motor ``seq`` (1-based) at ``throttle`` (0..1) for ``timeout`` s from ``t0``,
    ``count`` motors in all from ``seq``."""

    seq: int
    throttle: float
    timeout: float
    count: int
    t0: float

    def volts(self, t: float, v_bat: float):
        """The four motors' voltages at time ``t`` (V; None once the test is over)."""
        dt = t - self.t0
        while dt >= self.timeout and self.count > 1:
            if dt < 1.5 * self.timeout:
                return (0.0,) * MOTORS              # the pause between two motors
            self.seq, self.count, self.t0 = self.seq + 1, self.count - 1, self.t0 + 1.5 * self.timeout
            dt = t - self.t0
        if dt >= self.timeout or not (1 <= self.seq <= MOTORS):
            return None
        v = [0.0] * MOTORS
        v[self.seq - 1] = self.throttle * v_bat
        return tuple(v)


def start(seq: float, throttle: float, timeout: float, count: float, t: float, *, armed: bool,
          landed: bool) -> MotorTest | Result:
    """A new test (ArduCopter's mavlink_motor_test_start and its checks), or the refusal with its reason:
    disarmed and landed, motor 1..4, throttle 0..1, timeout capped at :data:`TIMEOUT_MAX_S`, count
    0 or 1 for one motor."""
    if armed:
        return Result.failed("Must be disarmed for motor test")
    if not landed:
        return Result.failed("Motor Test: vehicle not landed")
    vals = (seq, throttle, timeout, count)
    if not all(v == v and abs(v) != float("inf") for v in vals):
        return Result.failed("Motor Test: a parameter is not a number")
    if not (1 <= int(seq) <= MOTORS) or int(seq) != seq:
        return Result.failed(f"Motor Test: motor {seq:g} is not 1..{MOTORS}")
    if not (0.0 <= throttle <= 1.0):
        return Result.failed(f"Motor Test: throttle {throttle * 100:g} % outside 0..100 %")
    if timeout < 0:
        return Result.failed(f"Motor Test: timeout {timeout:g} s is negative")
    n = max(1, int(count))
    if int(seq) + n - 1 > MOTORS:
        return Result.failed(f"Motor Test: {n} motors from motor {int(seq)}: there are {MOTORS}")
    return MotorTest(int(seq), float(throttle), min(float(timeout), TIMEOUT_MAX_S), n, float(t))
