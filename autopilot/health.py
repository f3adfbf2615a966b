"""The vehicle's health under faults, a mixin of :class:`autopilot.vehicle.Vehicle`: the injected faults
(:mod:`autopilot.faults`) and the fault file's schedule (:mod:`autopilot.scenario`), the navigation
filter's position and report (:mod:`autopilot.ekf`), and the checks that read them at the navigation tick:
the EKF failsafe (:meth:`autopilot.failsafe.Failsafes.ekf`), ArduCopter's attitude crash check
(:meth:`autopilot.crash.CrashMonitor.attitude`), the canister lost off the hook, the snag's events.

With no fault the navigation filter is nominal, the EKF check never counts and the tick is as before;
while any of them has work (:meth:`_health_quiet` False) the navigation watch does not run
(:mod:`autopilot.watch`), so that each rule acts at the tick it would one period at a time.
"""
from __future__ import annotations

import math

from autopilot.crash import CRASH_ANGLE_DEG
from autopilot import rc
from autopilot.faults import Faults, fault_params, rc_signal
from autopilot.gripper import GripperState
from mission.executor import MissionState
from mission.status import Result, Severity
from physics.schema import ConfigError

_CRASH_ANGLE_RAD = math.radians(CRASH_ANGLE_DEG)


class Health:
    """Mixin: needs the vehicle's ``loop``, ``params``, ``origin``, ``say``, ``fs``, ``crash``, ``grip``,
    ``executor``, ``flight``, ``mode``, ``armed``, ``landed``, ``time_s``, ``nav_dt``, ``_truth``."""

    def _init_health(self, rng, configured=(), scenario=None) -> None:
        self.faults = Faults(self.loop, self.params, self.origin, rng, self.say, configured, self.nav_dt)
        self.scenario = scenario
        self.load_lost = False                 # the canister is off the cable while the gripper holds
        self._snags_seen = (0, 0)
        self.params.on_change(self._health_param)

    def _health_param(self, name: str, value: float) -> None:
        if name == "FS_EKF_THRESH":        # a new threshold: the EKF check runs again (it may fail now)
            self.fs.ekf_settled = False
        elif name == "SIM_RC_FAIL":
            self._rc_fail(int(value))

    def _rc_fail(self, kind: int) -> None:
        """SITL's SIM_RC_FAIL on the receiver (:func:`autopilot.faults.rc_signal`): 1 no pulses (the radio
        failsafe after its timeout, unless a GCS's overrides keep coming), 2 every channel at 1500 us but the
        throttle at 950 us (under FS_THR_VALUE: the throttle failsafe), 0 the receiver as it was."""
        radio = self.rc
        radio.signal = kind != 1
        radio.set_receiver(rc_signal(rc.idle_pulses(), kind, radio.channels["THROTTLE"]))

    # -- what the rest of the vehicle reads ----------------------------------------------------------
    @property
    def position_ok(self) -> bool:
        """The estimate has an absolute horizontal position (ArduCopter's position_ok)."""
        return self.faults.nav.position_ok(self.time_s)

    def nav_status(self):
        """The navigation filter's report now (:class:`autopilot.ekf.NavStatus`)."""
        return self.faults.nav.report(self.time_s)

    def _nav_prearm(self) -> str:
        """The navigation and sensor pre-arm checks' reason ("" none) for the present mode."""
        return self.faults.nav.prearm_reason(self.time_s, self.flight_mode.requires_position,
                                             int(self.params["ARMING_CHECK"]) != 0)

    def inject_fault(self, name: str, value, source: str) -> Result:
        """VehicleAPI: the named fault ``name`` = ``value`` (:data:`autopilot.faults.FAULTS`) applied now."""
        try:
            values = fault_params(name, value, self.params)
        except ConfigError as e:
            return Result.denied(str(e))
        self.faults.apply(values, source)
        return Result.accepted()

    def _health_quiet(self) -> bool:
        """No fault, filter or check has work between navigation ticks (the watch may run)."""
        sc = self.scenario
        return self.crash.idle and self.faults.quiet and self.fs.ekf_idle and \
            (sc is None or not sc.pending or not any(e.due is None and e.kind != "at" and not e.done for e in sc.entries))

    def _health_due(self) -> float:
        """s, when the fault file's next entry falls due (inf: none)."""
        return self.scenario.next_due() if self.scenario is not None else math.inf

    # -- the navigation tick -------------------------------------------------------------------------
    def _health_step(self, t: float) -> None:
        """Before the failsafes: the fault file's entries due, the navigation filter's tick (and what
        ArduPilot says of it), a canister lost off the hook, the snag's events."""
        sc = self.scenario
        if sc is not None and sc.pending:
            ex = self.executor
            active = ex is not None and ex.state == MissionState.ACTIVE
            for e in sc.due(t, str(self.flight.phase), ex.sample_phase if ex is not None else "", self.mode.value,
                            ex.current_seq if active else 0, self.armed):
                self.faults.apply(e.values, f"fault file {e.label}")
        faults = self.faults
        if not faults.nav.idle:                       # (idle: no fault, nothing a step would change)
            for text, severity in faults.nav.step(t, self.loop.estimate):
                self.say(text, severity)
        if faults.cable_parted and not self.load_lost:
            mass = self.loop.estimate.payload_mass
            if mass is not None and mass == 0.0 and self.grip.state in (GripperState.GRABBED, GripperState.GRABBING):
                self.load_lost = True
                self.say("Payload lost: the canister is off the cable", Severity.CRITICAL)
                faults.log.append({"t": round(t, 3), "event": "payload lost"})
        if faults.snag_watch:
            self._snag_events(t)

    def _snag_events(self, t: float) -> None:
        """What the plant's snag registers say happened since the last tick (said, logged)."""
        ev = self._truth.events
        seen = (ev.snags, ev.snag_breaks)
        if seen != self._snags_seen:
            if ev.snags > self._snags_seen[0]:
                self.say(f"SIM: the canister is snagged (it breaks free above {float(self.params['SIM_SLNG_SNAG']):g} N)",
                         Severity.INFO)
                self.faults.log.append({"t": round(t, 3), "event": "snagged"})
            if ev.snag_breaks > self._snags_seen[1]:
                self.say(f"SIM: the snag broke at {ev.snag_break_pull:.1f} N", Severity.INFO)
                self.faults.log.append({"t": round(t, 3), "event": "snag broke", "pull_n": round(ev.snag_break_pull, 2)})
            self._snags_seen = seen

    def _health_failsafes(self, t: float):
        """The EKF failsafe's trip (or None); says "EKF Failsafe Cleared" when it clears."""
        if self.fs.ekf_settled and self.faults.nav.idle:
            return None                               # (the check would pass: nothing counts, nothing clears)
        trip = self.fs.ekf(t, self.nav_status)
        if self.fs.ekf_cleared:
            self.fs.ekf_cleared = False
            self.say("EKF Failsafe Cleared", Severity.CRITICAL)
        return trip

    def _crash_attitude(self, t: float):
        """ArduCopter's attitude crash check's finding now (or None): the controller's desired attitude
        against the estimate's, the accelerometer (the plant's specific force) in the earth frame."""
        if self.crash.idle and self.loop.tilt_error_bound() <= _CRASH_ANGLE_RAD:
            return None                   # (no error near 30 deg and nothing counting: the check is a no-op)
        out = self.loop.last_output
        if not (self.armed and not self.landed and out is not None) or self.params.si("FS_CRASH_CHECK") < 1:
            return self.crash.attitude(t, False, 0.0, None)
        e = self.loop.estimate.euler
        phi, theta, psi = float(e[0]), float(e[1]), float(e[2])
        ang = thrust_angle_deg(float(out.attitude_d[0]), float(out.attitude_d[1]), phi, theta)
        if ang <= CRASH_ANGLE_DEG:
            return self.crash.attitude(t, True, ang, None)
        sf = [float(v) for v in self._truth.specific_force]
        z = thrust_axis(phi, theta, psi)
        cf, sfi, ct, st, cp, sp = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi)
        x_axis = (cp * ct, sp * ct, -st)                                   # R e1, R e2, R e3 (body to ENU)
        y_axis = (cp * st * sfi - sp * cf, sp * st * sfi + cp * cf, ct * sfi)
        acc = tuple(x_axis[i] * sf[0] + y_axis[i] * sf[1] + z[i] * sf[2] for i in range(3))
        return self.crash.attitude(t, True, ang, (acc[0], acc[1], acc[2] - self._gravity))


def thrust_axis(phi: float, theta: float, psi: float) -> tuple[float, float, float]:
    """The body z axis in the world (R e3, R = Rz(psi) Ry(theta) Rx(phi))."""
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf


def thrust_angle_deg(phi_d: float, theta_d: float, phi: float, theta: float) -> float:
    """deg between the desired thrust axis (roll ``phi_d``, pitch ``theta_d``) and the actual one (``phi``,
    ``theta``) at the same yaw: ArduPilot's attitude error angle (the yaw does not count)."""
    a, b = thrust_axis(phi_d, theta_d, 0.0), thrust_axis(phi, theta, 0.0)
    dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    return math.degrees(math.acos(max(-1.0, min(1.0, dot))))
