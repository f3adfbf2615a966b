"""Crash and landing checks: what the plant's event registers and outputs say happened since the last
navigation tick, as the vehicle must react to it (ArduCopter's crash check, with the water's own case).

* **Ditched** — the frame touched the water (``PlantEvents.ditched``): a crash. The motors stop (the
  vehicle disarms as ArduCopter's crash check does; with ``FS_CRASH_CHECK`` 0 they do not, as
  ArduCopter's check switched off), HEARTBEAT reports MAV_STATE_EMERGENCY, a STATUSTEXT at CRITICAL
  says so, the flight report marks the crash, and arming is refused from then on.
  A LAND over water has no ground to detect (the water is not ground for the realistic plant), so it
  descends until the frame is wet and ends here, as ArduCopter's would.
* **Tipped over** — on the ground and tilted beyond the plant's tip angle: a crash, the same reaction.
* **Hard landing** — a touchdown above ``contact.hard_landing_speed`` / ``contact.hard_landing_load``:
  a STATUSTEXT at WARNING and a line in the report (every touchdown is recorded with its speed and load).
* **Snatch** — the cable went taut with a jerk whose peak tension exceeds five times the load's weight:
  a STATUSTEXT at WARNING; the largest peak goes in the report.  (A lift-off jerks the load to about three
  times its weight; the elastic cable records many small slack -> taut events in a mission.)
* **Crash check** — ArduCopter's crash_check.cpp (:meth:`CrashMonitor.attitude`): in flight, the attitude
  error over 30 deg while the filtered acceleration stays under 3 m/s^2 for 2 s (a vehicle tumbling on a
  dead motor): a crash, disarm, "Crash: Disarming: AngErr=..>30, Accel=..<3.0" at EMERGENCY.

Pure: it compares :class:`physics.plant.PlantEvents` between ticks; simulation time is passed in.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from mission.status import Severity

SNATCH_WARN_FACTOR = 5.0   # a snatch above this many times the load's weight is announced (a lift-off jerks ~3x)
# ArduCopter's crash_check.cpp: an attitude error over 30 deg with the 1 Hz filtered acceleration (1 g taken
# off) under 3 m/s^2 for 2 s disarms
CRASH_ANGLE_DEG, CRASH_ACCEL_MAX, CRASH_TRIGGER_S, CRASH_ACCEL_HZ = 30.0, 3.0, 2.0, 1.0


@dataclass(frozen=True)
class Finding:
    kind: str            # "ditched" | "tipped_over" | "hard_landing" | "touchdown" | "snatch"
    text: str
    severity: int
    crash: bool = False


@dataclass
class CrashMonitor:
    """Watches the plant; :meth:`check` returns what is new since the last call."""

    crashed: str = ""                                   # "" or why ("ditched", "tipped over")
    touchdowns: list = field(default_factory=list)      # (t, speed m/s, peak load N, hard)
    snatch_peak_n: float = 0.0
    pending_touchdown: float | None = None             # s, a touchdown reported at the next check
    _seen_touchdowns: int = 0
    _seen_snatches: int = 0
    _att_since: float | None = None                     # s, the attitude error has been over 30 deg since
    _att_accel: tuple | None = None                     # the 1 Hz filtered acceleration meanwhile (m/s^2)
    _att_t: float = 0.0
    idle: bool = True                                   # the attitude check counts nothing (no error over 30 deg)

    def check(self, t: float, events, outputs, gravity: float, stop_motors: bool = True) -> list[Finding]:
        """What is new in the plant's ``events`` and ``outputs`` at ``t`` (``gravity``, m/s^2, weighs the
        load for the snatch warning); ``stop_motors``: the crash check stops the motors (FS_CRASH_CHECK)."""
        out: list[Finding] = []
        stopped = "motors stopped" if stop_motors else "motors not stopped (FS_CRASH_CHECK 0)"
        if events.ditched and self.crashed == "":
            self.crashed = "ditched"
            out.append(Finding("ditched", f"Crash: ditched: the frame is in the water (t = {events.ditched_at:.1f} s); "
                                          f"{stopped}", Severity.CRITICAL, crash=True))
        if getattr(outputs, "tipped_over", False) and self.crashed == "":
            self.crashed = "tipped over"
            out.append(Finding("tipped_over", f"Crash: tipped over ({outputs.tilt * 57.29578:.0f} deg); {stopped}",
                               Severity.CRITICAL, crash=True))
        # a touchdown's peak load grows after the first contact: report it one tick later
        if self.pending_touchdown is not None:
            self._touchdown(self.pending_touchdown, events, out)
            self.pending_touchdown = None
        if events.touchdowns > self._seen_touchdowns:
            self._seen_touchdowns = events.touchdowns
            self.pending_touchdown = t
        if events.snatches > self._seen_snatches:
            self._seen_snatches = events.snatches
            peak = float(events.snatch_peak_tension)
            self.snatch_peak_n = max(self.snatch_peak_n, peak)
            load_weight_n = float(outputs.load_mass) * gravity - float(outputs.buoyancy)   # apparent weight
            if load_weight_n > 0 and peak > SNATCH_WARN_FACTOR * load_weight_n:
                out.append(Finding("snatch", f"Cable snatch: {peak:.1f} N peak ({peak / load_weight_n:.1f} x the "
                                             f"load's weight)", Severity.WARNING))
        return out

    def _touchdown(self, t: float, events, out: list[Finding]) -> None:
        speed, load, hard = float(events.touchdown_speed), float(events.peak_leg_load), bool(events.hard_landing)
        self.touchdowns.append((round(t, 2), round(speed, 3), round(load, 1), hard))
        if hard:
            out.append(Finding("hard_landing", f"Hard landing: {speed:.2f} m/s, {load:.0f} N peak leg load",
                               Severity.WARNING))

    def attitude(self, t: float, flying: bool, angle_error_deg: float, accel) -> Finding | None:
        """ArduCopter's crash check (crash_check.cpp) at ``t``: while ``flying`` (armed, not landed), an
        attitude error (the angle between the desired and the actual thrust axis, deg) over 30 deg with
        the acceleration ``accel`` (earth frame, 1 g taken off, m/s^2; None below 30 deg; filtered at
        1 Hz, the filter started when the error first passes 30 deg) under 3 m/s^2 for 2 s is a crash:
        "Crash: Disarming: AngErr=..>30, Accel=..<3.0"."""
        if not flying or angle_error_deg <= CRASH_ANGLE_DEG or self.crashed or accel is None:
            self._att_since = self._att_accel = None
            self.idle = True
            return None
        if self._att_accel is None:
            self._att_since, self._att_accel, self._att_t = t, tuple(accel), t
            self.idle = False
        else:
            k = 1.0 - math.exp(-2.0 * math.pi * CRASH_ACCEL_HZ * (t - self._att_t))
            self._att_accel = tuple(f + (a - f) * k for f, a in zip(self._att_accel, accel))
            self._att_t = t
        acc = math.sqrt(sum(a * a for a in self._att_accel))
        if acc >= CRASH_ACCEL_MAX:
            self._att_since = t                  # (ArduCopter's counter restarts while accelerating)
            return None
        if t - self._att_since + 1e-9 < CRASH_TRIGGER_S:
            return None
        self.crashed = "crash check"
        return Finding("crash_check", f"Crash: Disarming: AngErr={angle_error_deg:.0f}>{CRASH_ANGLE_DEG:.0f}, "
                                      f"Accel={acc:.1f}<{CRASH_ACCEL_MAX:.1f}", Severity.EMERGENCY, crash=True)

    def start_flight(self) -> None:
        """A new flight (arming): the report counts its own touchdowns and snatches."""
        self.touchdowns = []
        self.snatch_peak_n = 0.0

    def summary(self) -> dict:
        """What goes into the flight report."""
        return {"crash": self.crashed or None,
                "touchdowns": [{"t": t, "speed_mps": v, "peak_load_n": f, "hard": h}
                               for t, v, f, h in self.touchdowns],
                "hard_landings": sum(1 for *_, h in self.touchdowns if h),
                "max_snatch_tension_n": round(self.snatch_peak_n, 2)}
