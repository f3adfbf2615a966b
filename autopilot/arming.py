"""Arming: the pre-arm checks and the constants of arming (ArduCopter's rules, no RC).

:func:`prearm_failure` is the reason arming is refused now ("" = armable): the estimator must have
converged (``BOOT_READY_S`` of simulation time after boot), the vehicle be landed in a mode that
allows arming (``FlightMode.allows_arming``), not in breach of its geofence and, unless ``ARMING_CHECK``
is 0, the battery above ``BATT_ARM_VOLT`` with no battery failsafe.
"""
from __future__ import annotations

import math

from autopilot.flight import Phase
from autopilot.modes import FlightMode

BOOT_READY_S = 0.5        # s of simulation time until the estimator is "converged" and the vehicle armable
LANDED_DISARM_S = 1.0     # s after touch-down in a landing before the motors are disarmed


def prearm_failure(t: float, landed: bool, mode: FlightMode, params, battery_voltage: float,
                   battery_failsafe: bool, crashed: str = "", mode_check: bool = True, fence: str = "") -> str:
    """Why the vehicle may not arm at time ``t`` (s), or "" if it may (``crashed``: why it crashed);
    ``mode_check`` False: the pre-arm checks alone (MAV_CMD_RUN_PREARM_CHECKS: ArduCopter checks the
    mode when arming, not before); ``fence``: the geofence's objection (:meth:`autopilot.fence.Fence.prearm`,
    checked whatever ARMING_CHECK says, as ArduCopter's fence checks)."""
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
    return ""


def auto_disarm(t: float, phase: Phase, landed_since: float | None, armed_at: float, delay: float) -> str:
    """Why the vehicle disarms itself now ("" = it does not), as ArduCopter's auto-disarm:
    ``LANDED_DISARM_S`` after a landing's touch-down, or ``delay`` s (DISARM_DELAY, 0 = never) landed
    without a take-off. ``landed_since``: when it touched down (None: not landed)."""
    if landed_since is None:
        return ""
    lt = t - landed_since
    if phase == Phase.LAND and lt > LANDED_DISARM_S:
        return "landed"
    if phase == Phase.IDLE and lt > delay > 0 and t - armed_at > delay:
        return "auto-disarm: no take-off"
    return ""


def auto_disarm_due(phase: Phase, landed_since: float | None, armed_at: float, delay: float) -> float:
    """s, when :func:`auto_disarm` falls due on the ground without a take-off (inf: not counting)."""
    if phase != Phase.IDLE or landed_since is None or delay <= 0:
        return math.inf
    return max(landed_since, armed_at) + delay
