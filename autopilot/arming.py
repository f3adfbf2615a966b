"""Arming: the pre-arm checks and the constants of arming (ArduCopter's rules).

:func:`prearm_failure` is the reason arming is refused now ("" = armable): the estimator must have
converged (``BOOT_READY_S`` of simulation time after boot), the vehicle be landed in a mode that
allows arming (``FlightMode.allows_arming``), not in breach of its geofence and, unless ``ARMING_CHECK``
is 0, the battery above ``BATT_ARM_VOLT`` with no battery failsafe; with ARMING_CHECK's RC bit (or 1,
all) the RC checks (:func:`rc_failure`: the radio failsafe, the sticks' calibration, the throttle above
FS_THR_VALUE) and, arming only, the throttle not up (:func:`throttle_failure`).
"""
from __future__ import annotations

import math

from autopilot.flight import Phase
from autopilot.modes import FlightMode
from autopilot.rc import STICKS
from physics.schema import to_si

BOOT_READY_S = 0.5        # s of simulation time until the estimator is "converged" and the vehicle armable
LANDED_DISARM_S = 1.0     # s after touch-down in a landing before the motors are disarmed
ARMING_CHECK_ALL, ARMING_CHECK_RC = 1, 1 << 6    # ARMING_CHECK bits (AP_Arming::ArmingChecks)
RC_CALIB_MIN_LIMIT_US, RC_CALIB_MAX_LIMIT_US = 1300, 1700   # a stick's MIN above / MAX below: not calibrated
_STICK_NAMES = dict(zip(STICKS, ("Roll", "Pitch", "Throttle", "Yaw")))


def check_enabled(params, bit: int) -> bool:
    """ARMING_CHECK asks for the checks of ``bit`` (or all of them, bit 0)."""
    v = int(params["ARMING_CHECK"])
    return bool(v & ARMING_CHECK_ALL or v & bit)


def rc_failure(radio, params) -> str:
    """ArduCopter's RC pre-arm checks (ARMING_CHECK's RC bit): no radio failsafe
    (``manual_transmitter_checks``), each stick's calibration (``rc_checks_copter_sub``: MIN at most
    1300 µs, MAX at least 1700, TRIM between them), the throttle not below FS_THR_VALUE with the throttle
    failsafe on (``pilot_throttle_checks``). "" when they pass."""
    if not check_enabled(params, ARMING_CHECK_RC):
        return ""
    if radio.failsafe:
        return "PreArm: Radio failsafe on"
    for stick, ch in radio.channels.items():
        name = _STICK_NAMES[stick]
        lo, trim, hi = (int(params[f"RC{ch}_{k}"]) for k in ("MIN", "TRIM", "MAX"))
        if lo > RC_CALIB_MIN_LIMIT_US:
            return f"PreArm: {name} radio min too high (RC{ch}_MIN {lo} us)"
        if hi < RC_CALIB_MAX_LIMIT_US:
            return f"PreArm: {name} radio max too low (RC{ch}_MAX {hi} us)"
        if stick != "THROTTLE" and trim < lo:
            return f"PreArm: {name} radio trim below min (RC{ch}_TRIM {trim} us)"
        if stick != "THROTTLE" and trim > hi:
            return f"PreArm: {name} radio trim above max (RC{ch}_TRIM {trim} us)"
    thr = radio.pulses[radio.channels["THROTTLE"] - 1]
    if int(params["FS_THR_ENABLE"]) != 0 and thr < to_si(params["FS_THR_VALUE"], "us"):
        return (f"PreArm: Throttle below Failsafe ({thr * 1e6:.0f} us, FS_THR_VALUE "
                f"{float(params['FS_THR_VALUE']):g} us)")
    return ""


def throttle_failure(demand, mode: FlightMode, params) -> str:
    """ArduCopter's throttle check when arming (ARMING_CHECK's RC bit; ``AP_Arming_Copter::arm_checks``):
    the pilot's throttle (``demand``, an :class:`autopilot.pilot.Demand`; None: no pilot) must not ask
    to climb, nor, in a manual-throttle mode (STABILIZE), be off its bottom; a GCS arming in GUIDED
    skips it (``allows_GCS_or_SCR_arming_with_throttle_high``)."""
    if demand is None or mode.arms_throttle_up or not check_enabled(params, ARMING_CHECK_RC):
        return ""
    if demand.climb > 0.0 or (mode.manual_throttle and not demand.throttle_zero):
        return "Arm: Throttle too high"
    return ""


def prearm_failure(t: float, landed: bool, mode: FlightMode, params, battery_voltage: float,
                   battery_failsafe: bool, crashed: str = "", mode_check: bool = True, radio=None,
                   fence: str = "") -> str:
    """Why the vehicle may not arm at time ``t`` (s), or "" if it may (``crashed``: why it crashed);
    ``mode_check`` False: the pre-arm checks alone (MAV_CMD_RUN_PREARM_CHECKS: ArduCopter checks the
    mode when arming, not before); ``radio``: the :class:`autopilot.rc.Radio` (its checks: :func:`rc_failure`);
    ``fence``: the geofence's objection (:meth:`autopilot.fence.Fence.prearm`, checked whatever
    ARMING_CHECK says, as ArduCopter's fence checks)."""
    if crashed:
        return f"PreArm: the vehicle has crashed ({crashed})"
    if t < BOOT_READY_S:
        return "PreArm: waiting for the estimator to converge"
    if not landed:
        return "PreArm: not landed"
    if mode_check and not mode.allows_arming:
        return f"Arm: mode {mode.name} not armable"
    if fence:
        return f"PreArm: {fence}"
    if int(params["ARMING_CHECK"]) != 0:
        v = float(battery_voltage)
        if v < params.si("BATT_ARM_VOLT"):
            return f"PreArm: battery {v:.2f} V below BATT_ARM_VOLT {float(params['BATT_ARM_VOLT']):.2f} V"
        if battery_failsafe:
            return "PreArm: battery failsafe active"
    if radio is not None:
        return rc_failure(radio, params)
    return ""


def auto_disarm(t: float, phase: Phase, landed_since: float | None, armed_at: float, delay: float,
                throttle_low: bool = True) -> str:
    """Why the vehicle disarms itself now ("" = it does not), as ArduCopter's auto-disarm:
    ``LANDED_DISARM_S`` after a landing's touch-down, or ``delay`` s (DISARM_DELAY, 0 = never) landed
    at ground idle with the pilot's throttle low (``throttle_low``: no pilot, or the stick at its
    bottom: the land detector never disarms while the pilot holds the throttle up). ``landed_since``:
    when it touched down (None: not landed)."""
    if landed_since is None or not throttle_low and phase == Phase.IDLE:
        return ""
    lt = t - landed_since
    if phase == Phase.LAND and lt > LANDED_DISARM_S:
        return "landed"
    if phase == Phase.IDLE and lt > delay > 0 and t - armed_at > delay:
        return "auto-disarm: no take-off"
    return ""


def auto_disarm_due(phase: Phase, landed_since: float | None, armed_at: float, delay: float,
                    throttle_low: bool = True) -> float:
    """s, when :func:`auto_disarm` falls due (inf: not counting): after a landing's touch-down, or on the
    ground at ground idle (from then on it disarms at the first navigation tick past that time)."""
    if landed_since is None:
        return math.inf
    if phase == Phase.LAND:
        return landed_since + LANDED_DISARM_S
    if phase != Phase.IDLE or delay <= 0 or not throttle_low:
        return math.inf
    return max(landed_since, armed_at) + delay
