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
* **Snatch** — the cable went taut with a jerk whose peak tension exceeds twice the weight of the quad
  and its load together (a pull the rotors cannot answer: twice the empty pair's weight, 21.6 N, is more
  than the four rotors' thrust at full throttle on a full battery, 19.9 N):
  a STATUSTEXT at WARNING that gives the peak as a multiple of the load's **dry** weight (its mass times
  g: what the cable holds in air; buoyancy does not make a cord weaker). The warnings are rate-limited
  like ArduPilot's repeated texts (a pre-arm failure every 30 s): the first at once, later ones at most
  every 30 s, each saying how many were held back since and the largest of them. Every slack -> taut
  event (time, peak, multiple of the dry weight, announced or not) is kept for the flight report. (A
  lift-off jerks the empty canister to 10-12x its dry weight, about 12 N, and the elastic cord records
  ~25 slack -> taut episodes in the sampling mission: none is announced.)

Pure: it compares :class:`physics.plant.PlantEvents` between ticks; simulation time is passed in.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from mission.status import Severity

SNATCH_LOAD_FACTOR = 2.0   # a snatch above this many times the weight of quad + load is announced
SNATCH_TEXT_PERIOD = 30.0  # s: at most one snatch STATUSTEXT this often (ArduPilot's PREARM_DISPLAY_PERIOD)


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
    quad_mass: float = 1.0                              # kg, the frame's (what the vehicle knows of it)
    snatches: list = field(default_factory=list)        # (t, peak N, x the load's dry weight, above the limit)
    _snatch_text_t: float = -1e9                        # s, the last snatch STATUSTEXT
    _held: int = 0                                      # snatches above the limit not announced since
    _held_peak: float = 0.0
    pending_touchdown: float | None = None             # s, a touchdown reported at the next check
    _seen_touchdowns: int = 0
    _seen_snatches: int = 0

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
            self._snatch(t, float(events.snatch_peak_tension), float(outputs.load_mass) * gravity, gravity, out)
        elif self._held and t - self._snatch_text_t >= SNATCH_TEXT_PERIOD:
            out.append(Finding("snatch", f"Cable snatch: {self._held} more, up to {self._held_peak:.1f} N peak, "
                                         f"since t = {self._snatch_text_t:.0f} s", Severity.WARNING))
            self._snatch_text_t, self._held, self._held_peak = t, 0, 0.0
        return out

    def snatch_limit(self, dry_weight_n: float, gravity: float) -> float:
        """N: the peak above which a snatch is announced (SNATCH_LOAD_FACTOR x the all-up weight)."""
        return SNATCH_LOAD_FACTOR * (self.quad_mass * gravity + dry_weight_n)

    def _snatch(self, t: float, peak: float, dry: float, gravity: float, out: list[Finding]) -> None:
        self.snatch_peak_n = max(self.snatch_peak_n, peak)
        limit = self.snatch_limit(dry, gravity)
        above = peak > limit
        self.snatches.append((round(t, 2), round(peak, 2), round(peak / dry, 1) if dry > 0 else 0.0, above))
        if not above:
            return
        if t - self._snatch_text_t < SNATCH_TEXT_PERIOD:
            self._held += 1
            self._held_peak = max(self._held_peak, peak)
            return
        more = (f"; {self._held} more since t = {self._snatch_text_t:.0f} s, up to {self._held_peak:.1f} N"
                if self._held else "")
        out.append(Finding("snatch", f"Cable snatch: {peak:.1f} N peak ({peak / dry:.1f} x the load's dry weight, "
                                     f"limit {limit:.0f} N){more}", Severity.WARNING))
        self._snatch_text_t, self._held, self._held_peak = t, 0, 0.0

    def _touchdown(self, t: float, events, out: list[Finding]) -> None:
        speed, load, hard = float(events.touchdown_speed), float(events.peak_leg_load), bool(events.hard_landing)
        self.touchdowns.append((round(t, 2), round(speed, 3), round(load, 1), hard))
        if hard:
            out.append(Finding("hard_landing", f"Hard landing: {speed:.2f} m/s, {load:.0f} N peak leg load",
                               Severity.WARNING))

    def start_flight(self) -> None:
        """A new flight (arming): the report counts its own touchdowns and snatches."""
        self.touchdowns = []
        self.snatch_peak_n = 0.0
        self.snatches = []

    def summary(self) -> dict:
        """What goes into the flight report."""
        return {"crash": self.crashed or None,
                "touchdowns": [{"t": t, "speed_mps": v, "peak_load_n": f, "hard": h}
                               for t, v, f, h in self.touchdowns],
                "hard_landings": sum(1 for *_, h in self.touchdowns if h),
                "max_snatch_tension_n": round(self.snatch_peak_n, 2),
                "snatches": [{"t": t, "peak_n": f, "x_dry_weight": k, "above_limit": a}
                             for t, f, k, a in self.snatches]}
