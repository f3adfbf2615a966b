"""The SAMPLE item (MAV_CMD 31010): one run of it as a small state machine with one function per phase.

    approach  fly to the sample point at the transit altitude
    settle    over the point, wait for the cable's swing to stay below SAMPLE_SWING_MAX; check the
              volume against what can be lifted at the present voltage
    dip       descend on the downward rangefinder until the canister is immersed (or the lowest safe
              height is reached with the canister wet)
    fill      hold station and depth until the fill sensor reads the volume, the liftable fill is
              reached (the lift-margin cut) or the fill time runs out
    ascend    climb back to the transit altitude (slowly while wet)
    abort     the same climb after a snag or an abandoned sample

The sequencer (:mod:`mission.executor`) creates a :class:`SampleRun` when the item starts and calls
:meth:`SampleRun.step` every tick until it returns None (the item is finished: :attr:`SampleRun.result`,
and :attr:`SampleRun.then_rtl` when a snag asks for RTL). Pure: time is ``NavState.time_s``; parameters
are read in SI (``params.si``: ``SAMPLE_SWING_MAX`` in rad, ``SAMPLE_LIFT_MARG`` as a fraction).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from mission.nav import NavCommand, NavKind, NavState, Vec3, hdist
from mission.status import Label, Severity

ALT_TOL_M = 0.3          # a climb counts as done within this of the target altitude
DEPTH_TOL_M = 0.01       # immersion reached within this of the requested depth
FLOOR_TOL_M = 0.05       # "at the lowest safe height" within this of SAMPLE_MIN_RNG
DEPTH_GAIN = 2.0         # 1/s, depth keeping during the fill: climb/descent rate per metre of depth error
SURFACE_TAU_S = 1.0      # s, filter of the water-surface estimate from the rangefinder
RANGE_LOST_S = 5.0       # s without a rangefinder reading before a dip is abandoned
MIN_LIFT_ML = 10.0       # mL, below this liftable volume the sample is skipped
WET_MARGIN_M = 1.0       # m above the water surface the climb stays at dip speed

class SamplePhase(Label):
    """The SAMPLE item's phases (``MissionExecutor.sample_phase``, the report's phase labels)."""

    APPROACH = "approach"
    SETTLE = "settle"
    DIP = "dip"
    FILL = "fill"
    ASCEND = "ascend"
    ABORT = "abort"
    DONE = "done"          # (named in the last message only)


SAMPLE_PHASES = tuple(p for p in SamplePhase if p != SamplePhase.DONE)


@dataclass(frozen=True)
class SampleResult:
    seq: int
    volume_ml: float          # fill when the canister left the water (fill sensor)
    target_ml: float
    outcome: str              # "filled" | "timeout" | "lift_limit" | "snag" | "not_settled" | "no_water" | "no_range"
    #                           | "load_lost" (the canister came off the cable: during the item, or afterwards)
    text: str


@dataclass(frozen=True)
class SampleContext:
    """What a SAMPLE run needs from the sequencer."""

    params: object                                   # ParamStore: [name] raw, .si(name) SI
    say: Callable[..., None]                         # say(text, severity, **event data)
    command: Callable[..., NavCommand]               # command(kind, pos, **speed overrides), the mission's speeds
    climb_speed: Callable[[], float]                 # m/s, the mission's climb speed


class SampleRun:
    """One run of the SAMPLE item ``seq`` with volume (mL), immersion depth (m), fill time limit (s)
    and hold radius (m) resolved from the item and the parameters, over ``target`` (ENU, transit z)."""

    def __init__(self, seq: int, ctx: SampleContext, volume: float, depth: float, time_max: float,
                 radius: float, target: Vec3):
        self.seq = seq
        self.ctx = ctx
        self.volume, self.depth, self.time_max, self.radius = volume, depth, time_max, radius
        self.target = target
        self.transit_z = target[2]
        self.phase = ""
        self.t_phase = 0.0
        self.settle_since: float | None = None
        self.snag_since: float | None = None
        self.surface_z: float | None = None          # ENU z of the water surface (rangefinder, filtered)
        self.h_cmd = 0.0                             # m, commanded height above the surface
        self.h_start = 0.0
        self.range_seen = 0.0
        self._rng_ok = False
        self.outcome = ""
        self.outcome_text = ""
        self.then_rtl = False                        # RTL after the abort climb (SAMPLE_SNAG_ACT 1)
        self.drift_warned = False
        self.lift_checked = False
        self.result: SampleResult | None = None

    # -- helpers -----------------------------------------------------------------------------------
    def _si(self, name: str) -> float:
        return self.ctx.params.si(name)

    def _raw(self, name: str) -> float:
        """A parameter as the user typed it (for messages)."""
        return float(self.ctx.params[name])

    def _say(self, text: str, severity: int = Severity.INFO, **data) -> None:
        self.ctx.say(f"SAMPLE {self.seq}: {text}", severity, **data)

    def set_phase(self, s: NavState, phase: SamplePhase, text: str = "", severity: int = Severity.INFO) -> None:
        self.phase, self.t_phase = phase, s.time_s
        self.ctx.say(f"SAMPLE {self.seq}: {phase}" + (f": {text}" if text else ""), severity, sample_phase=phase)

    def _abort(self, s: NavState, outcome: str, text: str, severity: int = Severity.WARNING,
               then_rtl: bool = False) -> None:
        self.outcome, self.outcome_text, self.then_rtl = outcome, text, then_rtl
        self.set_phase(s, SamplePhase.ABORT, text, severity)

    def _lift_limit(self, s: NavState) -> float:
        """mL that may be filled: the liftable fill less the SAMPLE_LIFT_MARG reserve."""
        liftable = s.max_liftable_fill_ml
        if liftable is None or math.isnan(liftable):
            return math.inf
        return liftable * (1.0 - self._si("SAMPLE_LIFT_MARG"))

    def _water_target(self) -> Vec3:
        return (self.target[0], self.target[1], self.surface_z + self.h_cmd)

    def _again(self, s: NavState) -> NavCommand | None:
        """The phase changed within this tick: run the new one at once (no time passes)."""
        return self.step(s, 0.0)

    # -- the tick ----------------------------------------------------------------------------------
    def begin(self, s: NavState) -> None:
        self.set_phase(s, SamplePhase.APPROACH, f"{self.volume:g} mL at {self.depth:g} m, up to {self.time_max:g} s")

    def step(self, s: NavState, dt: float) -> NavCommand | None:
        """What to fly now; None when the item is finished (see :attr:`result`)."""
        self._sense(s, dt)
        if not s.load_attached and self.outcome != "load_lost":
            # the canister reports itself off the cable (it parted, or the gripper let go): no sample
            self._abort(s, "load_lost", "the canister is off the cable (lost): sample failed, climbing, then RTL",
                        Severity.CRITICAL, then_rtl=True)
            return self._again(s)
        self._watch_snag(s)
        if self.phase == SamplePhase.APPROACH:
            return self._approach(s)
        if self.phase == SamplePhase.SETTLE:
            return self._settle(s)
        if self.phase in (SamplePhase.DIP, SamplePhase.FILL):
            return self._in_water(s, dt)
        return self._climb(s)                                    # ascend | abort

    def _sense(self, s: NavState, dt: float) -> None:
        """The water surface under the quad from the rangefinder (filtered)."""
        self._rng_ok = s.range_down is not None and math.isfinite(s.range_down)
        if self._rng_ok:
            self.range_seen = s.time_s
            meas = s.pos_enu[2] - s.range_down
            if self.surface_z is None:
                self.surface_z = meas
            else:
                self.surface_z += (meas - self.surface_z) * min(1.0, dt / SURFACE_TAU_S)

    def _watch_snag(self, s: NavState) -> None:
        """In the water or climbing out of it: a cable tension above SAMPLE_TENS_MAX for SAMPLE_SNAG_S
        is a snag: abort and climb (then RTL with SAMPLE_SNAG_ACT 1)."""
        if self.phase not in (SamplePhase.DIP, SamplePhase.FILL, SamplePhase.ASCEND):
            self.snag_since = None
            return
        if not s.cable_tension > self._si("SAMPLE_TENS_MAX"):
            self.snag_since = None
            return
        if self.snag_since is None:
            self.snag_since = s.time_s
        if s.time_s - self.snag_since >= self._si("SAMPLE_SNAG_S"):
            rtl = int(self._raw("SAMPLE_SNAG_ACT")) == 1
            self._abort(s, "snag", f"cable tension {s.cable_tension:.1f} N > SAMPLE_TENS_MAX "
                                   f"{self._raw('SAMPLE_TENS_MAX'):g} N (snag): dip aborted, climbing"
                                   + (", then RTL" if rtl else ""), Severity.CRITICAL, then_rtl=rtl)

    # -- phases ------------------------------------------------------------------------------------
    def _approach(self, s: NavState) -> NavCommand:
        if hdist(s.pos_enu, self.target) <= self.radius and abs(s.pos_enu[2] - self.transit_z) <= ALT_TOL_M:
            self.set_phase(s, SamplePhase.SETTLE, f"over the sample point, waiting for the swing < "
                                        f"{self._raw('SAMPLE_SWING_MAX'):g} deg")
        return self.ctx.command(NavKind.POSITION, self.target)

    def _settle(self, s: NavState) -> NavCommand | None:
        if s.swing_angle < self._si("SAMPLE_SWING_MAX") and hdist(s.pos_enu, self.target) <= self.radius:
            if self.settle_since is None:
                self.settle_since = s.time_s
            if s.time_s - self.settle_since >= self._si("SAMPLE_SETTLE_S"):
                return self._start_dip(s)
        else:
            self.settle_since = None
        to = self._si("SAMPLE_SETTLE_TO")
        if to > 0 and s.time_s - self.t_phase > to:
            self._abort(s, "not_settled", f"swing {math.degrees(s.swing_angle):.1f} deg did not settle "
                                          f"below {self._raw('SAMPLE_SWING_MAX'):g} deg in {to:g} s: sample skipped")
            return self._again(s)
        return self.ctx.command(NavKind.HOLD, self.target)

    def _start_dip(self, s: NavState) -> NavCommand | None:
        """Settled: check the volume against the lift limit, then start the descent."""
        limit = self._lift_limit(s)
        marg = self._raw("SAMPLE_LIFT_MARG")
        if limit < MIN_LIFT_ML:
            self._abort(s, "lift_limit", f"the vehicle cannot lift a sample at {s.battery_voltage:.1f} V "
                                         f"({s.max_liftable_fill_ml:.0f} mL less {marg:g}% reserve): sample skipped")
            return self._again(s)
        if self.volume > limit:
            self._say(f"target {self.volume:g} mL reduced to {limit:.0f} mL (the vehicle can lift "
                      f"{s.max_liftable_fill_ml:.0f} mL at {s.battery_voltage:.1f} V, {marg:g}% reserve)",
                      Severity.WARNING, sample_phase=SamplePhase.SETTLE)
            self.volume = float(math.floor(limit))
        if self.surface_z is None:
            if s.time_s - self.t_phase > RANGE_LOST_S:
                self._abort(s, "no_range", "no rangefinder reading over the sample point: sample skipped")
                return self._again(s)
            return self.ctx.command(NavKind.HOLD, self.target)
        self.h_start = self.h_cmd = max(float(s.pos_enu[2]) - self.surface_z, self._si("SAMPLE_MIN_RNG"))
        dip_v = self._si("SAMPLE_DIP_SPEED")
        self.set_phase(s, SamplePhase.DIP, f"descending at {self._raw('SAMPLE_DIP_SPEED'):g} m/s to immerse "
                                 f"{self.depth:g} m (rangefinder {s.range_down:.1f} m)")
        return self.ctx.command(NavKind.POSITION, self._water_target(), speed_down=dip_v)

    def _in_water(self, s: NavState, dt: float) -> NavCommand | None:
        """dip and fill: the quad's height above the surface is the commanded ``h_cmd``."""
        inside = hdist(s.pos_enu, self.target) <= self.radius
        if not self._rng_ok and s.time_s - self.range_seen > RANGE_LOST_S:
            self._abort(s, "no_range", f"no rangefinder reading for {RANGE_LOST_S:g} s: sample abandoned")
            return self._again(s)
        if self.phase == SamplePhase.DIP and self._dip(s, dt, inside):
            return self._again(s)
        if self.phase == SamplePhase.FILL and self._fill(s, dt, inside):
            return self._again(s)
        dip_v = self._si("SAMPLE_DIP_SPEED")
        return self.ctx.command(NavKind.POSITION, self._water_target(), speed_down=dip_v, speed_up=dip_v)

    def _dip(self, s: NavState, dt: float, inside: bool) -> bool:
        """Lower the quad; True when the dip was abandoned (the phase is now abort)."""
        floor = self._si("SAMPLE_MIN_RNG")
        if s.load_immersion_depth >= self.depth - DEPTH_TOL_M:
            self.set_phase(s, SamplePhase.FILL, f"canister immersed {s.load_immersion_depth:.2f} m, filling")
        elif self.h_cmd <= floor + 1e-9 and self._rng_ok and s.range_down <= floor + FLOOR_TOL_M:
            if s.load_submerged_fraction > 0.0:
                self.set_phase(s, SamplePhase.FILL, f"lowest safe height {self._raw('SAMPLE_MIN_RNG'):g} m reached with "
                                          f"the canister {100 * s.load_submerged_fraction:.0f}% submerged "
                                          f"({s.load_immersion_depth:.2f} m), filling")
            else:
                self._abort(s, "no_water", f"canister still dry at the lowest safe height "
                                           f"{self._raw('SAMPLE_MIN_RNG'):g} m: sample abandoned")
                return True
        elif s.time_s - self.t_phase > self._si("SAMPLE_DIP_TO"):
            self._abort(s, "no_water", f"immersion {s.load_immersion_depth:.2f} m of {self.depth:g} m not "
                                       f"reached in {self._raw('SAMPLE_DIP_TO'):g} s: sample abandoned")
            return True
        elif inside and self._rng_ok:
            self.h_cmd = max(floor, self.h_cmd - self._si("SAMPLE_DIP_SPEED") * dt)
        return False

    def _fill(self, s: NavState, dt: float, inside: bool) -> bool:
        """Hold the depth while the canister fills; True when the fill is over (the phase is now ascend)."""
        if self._fill_done(s):
            return True
        if inside and self._rng_ok:
            dip_v = self._si("SAMPLE_DIP_SPEED")
            rate = max(-dip_v, min(dip_v, DEPTH_GAIN * (s.load_immersion_depth - self.depth)))
            self.h_cmd = min(self.h_start, max(self._si("SAMPLE_MIN_RNG"), self.h_cmd + rate * dt))
        if not inside and not self.drift_warned:
            self.drift_warned = True
            self._say(f"drifted {hdist(s.pos_enu, self.target):.1f} m from the sample "
                      f"point (hold radius {self.radius:g} m)", Severity.WARNING, sample_phase=SamplePhase.FILL)
        return False

    def _fill_done(self, s: NavState) -> bool:
        limit = self._lift_limit(s)
        t = s.time_s - self.t_phase
        if s.fill_ml >= self.volume:
            self.outcome, self.outcome_text = "filled", f"filled {s.fill_ml:.0f} mL of {self.volume:g} mL in {t:.0f} s"
        elif s.fill_ml >= limit:
            self.outcome = "lift_limit"
            self.outcome_text = (f"fill stopped at {s.fill_ml:.0f} mL of {self.volume:g} mL: the vehicle can lift "
                                 f"{s.max_liftable_fill_ml:.0f} mL at {s.battery_voltage:.1f} V "
                                 f"less {self._raw('SAMPLE_LIFT_MARG'):g}% reserve")
        elif t >= self.time_max:
            self.outcome = "timeout"
            self.outcome_text = (f"fill time limit {self.time_max:g} s reached with {s.fill_ml:.0f} mL "
                                 f"of {self.volume:g} mL")
        else:
            return False
        self.set_phase(s, SamplePhase.ASCEND, self.outcome_text + ", climbing to transit altitude",
                       Severity.INFO if self.outcome == "filled" else Severity.WARNING)
        return True

    def _climb(self, s: NavState) -> NavCommand | None:
        """ascend / abort: back to the transit altitude, at dip speed while the canister is wet."""
        if not self.lift_checked:
            self.lift_checked = True
            liftable = s.max_liftable_fill_ml
            if liftable is not None and math.isfinite(liftable) and s.fill_ml > liftable:
                self._say(f"fill {s.fill_ml:.0f} mL exceeds the {liftable:.0f} mL liftable "
                          f"at {s.battery_voltage:.1f} V: climbing anyway", Severity.CRITICAL,
                          sample_phase=self.phase)
        if s.pos_enu[2] >= self.transit_z - ALT_TOL_M:
            self._finish(s)
            return None
        wet = s.load_submerged_fraction > 0.0 or (self.surface_z is not None
                                                  and s.pos_enu[2] < self.surface_z + WET_MARGIN_M)
        up = self._si("SAMPLE_DIP_SPEED") if wet else self.ctx.climb_speed()
        return self.ctx.command(NavKind.POSITION, self.target, speed_up=up)

    def _finish(self, s: NavState) -> None:
        res = SampleResult(self.seq, float(s.fill_ml), float(self.volume), self.outcome or "filled", self.outcome_text)
        self.result = res
        self._say(f"done, {s.fill_ml:.0f} mL ({res.outcome})",
                  Severity.INFO if res.outcome in ("filled",) else Severity.NOTICE, sample_phase=SamplePhase.DONE,
                  outcome=res.outcome, fill_ml=float(s.fill_ml))
