"""The geofence, one home for the concept: ArduCopter 4.5's AC_Fence over this vehicle's estimate.

Four fences, FENCE_TYPE's bits (AC_FENCE_TYPE_*): 1 **Max Alt** (FENCE_ALT_MAX above home), 2
**Circle** (FENCE_RADIUS around home), 4 **Polygon** (the uploaded zones, :mod:`mission.geofence`:
inclusion and exclusion polygons and circles; the vehicle must be inside every inclusion zone and
outside every exclusion zone) and 8 **Min Alt** (FENCE_ALT_MIN above home). A fence is *present* when
FENCE_TYPE configures it (Polygon: and zones are stored) and *active* when also enabled:

* FENCE_ENABLE (a change of it enables every configured fence but the floor, or none), DO_FENCE_ENABLE
  (:meth:`Fence.command`: 0 disable, 1 enable, 2 disable the floor; param2 the fences, 0 = all; not
  persisted), FENCE_AUTOENABLE (1: every fence after an autopilot take-off, all off while landing; 2:
  the same, only the floor off while landing; 3: on arming, off on disarming);
* the floor (Min Alt) enables itself once the vehicle is FENCE_MARGIN above FENCE_ALT_MIN and is off
  while landing and on the ground ("Min Alt fence enabled (auto enable)").

:meth:`Fence.check` runs at every navigation tick (50 Hz; ArduCopter 4.5 checks at 25 Hz) on the
estimated position and returns the fences newly breached. A breach lasts until the vehicle is back
inside ("Fence breach cleared"); while it lasts, the altitude and circle fences breach afresh 20 m
further out (ArduCopter's backup fences), and beyond 100 m the action is LAND (AC_FENCE_GIVE_UP_DISTANCE).

**What the fence bounds.** The altitude fences bound the quad (the canister hangs below it, and a
sampling dip puts it under any floor by design); the horizontal fences (Circle, Polygon) bound the
canister: a body of the pendulum's ``reach`` (cable, attachment and canister radius: 0.35 m here) around
the quad's position must stay inside, so a breach comes when the swinging canister could touch the
boundary, not only when the quad crosses it.

Pure: simulation time is passed in, ENU metres, parameters in SI (``ParamStore.si``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.interface import FenceStatus
from mission.geofence import ALT_MAX, ALT_MIN, CIRCLE, POLYGON, GeoFence, LocalZones, local_zones
from mission.status import Result, Severity

ALL = ALT_MAX | CIRCLE | POLYGON | ALT_MIN
NAMES = ((ALT_MAX, "Max Alt"), (CIRCLE, "Circle"), (POLYGON, "Polygon"), (ALT_MIN, "Min Alt"))
BACKUP_M = 20.0       # a breached altitude or circle fence breaches afresh this much further out
GIVE_UP_M = 100.0     # farther out than this, the action is LAND (AC_FENCE_GIVE_UP_DISTANCE)
AUTO_OFF, AUTO_TAKEOFF, AUTO_FLOOR_ONLY, AUTO_ARMED = 0, 1, 2, 3   # FENCE_AUTOENABLE


def fence_names(mask: int) -> str:
    """ArduCopter's words for a set of fences: "Polygon fence", "Max Alt and Circle fences"."""
    names = [n for bit, n in NAMES if mask & bit]
    if not names:
        return ""
    head = ", ".join(names[:-1])
    return (f"{head} and {names[-1]}" if head else names[0]) + (" fences" if len(names) > 1 else " fence")


@dataclass(frozen=True)
class Breach:
    """Fences newly breached at a check: ``mask`` (FENCE_TYPE bits), ArduCopter's ``text`` ("Polygon
    fence breached"), what happened (``what``, for the failsafe's message) and ``distance`` (m outside
    the altitude and circle fences: beyond GIVE_UP_M the action is LAND)."""

    mask: int
    text: str
    what: str
    distance: float


class Fence:
    """The geofence of one vehicle. ``reach`` (m): how far the canister can swing from the quad's
    position (the horizontal fences bound it); ``say(text, severity)`` posts ArduCopter's notices.

    State: :attr:`enabled` (FENCE_TYPE bits enabled), ``breached`` (bits breached now), ``breach_count``
    and ``breach_time`` (s, the present breach's start), the zones (:meth:`load`) and, for the
    navigation watch, ``clearance``: how far the estimate may move before a zone's verdict changes."""

    def __init__(self, params, reach: float = 0.0, say=None):
        self.params = params
        self.reach = float(reach)
        self.say = say or (lambda text, severity=Severity.NOTICE: None)
        self.fence = GeoFence()
        self.zones: LocalZones | None = None
        self._enabled = 0
        self.auto_mask = ALL                 # fences not switched by hand since FENCE_ENABLE last changed
        self.breached = 0
        self.breach_count = 0
        self.breach_time = 0.0
        self.backup = {ALT_MAX: 0.0, ALT_MIN: 0.0, CIRCLE: 0.0}
        self.distance = {ALT_MAX: 0.0, ALT_MIN: 0.0, CIRCLE: 0.0}
        self.zone_breached = None            # the zone the Polygon breach is about
        self.clearance = math.inf
        self._t = 0.0                        # s, the time of the check running
        self._last = (None, None)            # FENCE_ENABLE, FENCE_AUTOENABLE as last seen
        self._sync()

    # -- configuration ---------------------------------------------------------------------------
    def load(self, fence: GeoFence, to_en) -> None:
        """The uploaded zones in force (``to_en(lat, lon) -> (e, n)`` m of the vehicle's frame)."""
        self.fence = fence
        self.zones = local_zones(fence, to_en) if fence.zones else None
        if self.zones is None:
            self.breached &= ~POLYGON

    @property
    def enabled(self) -> int:
        """The FENCE_TYPE bits enabled now (present or not)."""
        self._sync()
        return self._enabled

    @property
    def configured(self) -> int:
        return int(self.params["FENCE_TYPE"]) & ALL

    @property
    def present(self) -> int:
        """The configured fences that exist (Polygon: with zones stored)."""
        have = ALT_MAX | CIRCLE | ALT_MIN | (POLYGON if self.zones is not None else 0)
        return self.configured & have

    @property
    def active(self) -> int:
        """The fences checked now (AC_Fence::get_enabled_fences)."""
        self._sync()
        return self._enabled & self.present

    def _sync(self) -> None:
        """A change of FENCE_ENABLE or FENCE_AUTOENABLE resets the enabled fences (AC_Fence::update)."""
        p = self.params
        now = (int(p["FENCE_ENABLE"]), int(p["FENCE_AUTOENABLE"]))
        if now == self._last:
            return
        self._last = now
        self.auto_mask = ALL
        self._enabled = (self.configured & ~ALT_MIN) if now[0] else 0
        if not now[0]:
            self.breached = 0

    def _enable(self, value: bool, fences: int, by_hand: bool = True) -> int:
        """Enable or disable ``fences`` (the configured ones among them); the fences changed."""
        self._sync()
        fences &= self.configured
        new = (self._enabled | fences) if value else (self._enabled & ~fences)
        if by_hand:
            self.auto_mask &= ~fences
        changed = self._enabled ^ new
        self._enabled = new
        if not value:
            self.breached &= ~changed
        return changed

    def command(self, action: float, fences: float = 0.0) -> Result:
        """DO_FENCE_ENABLE: ``action`` 0 disable, 1 enable, 2 disable the floor only; ``fences`` a
        FENCE_TYPE mask (0: all)."""
        if not (math.isfinite(action) and math.isfinite(fences)) or fences < 0 or fences != int(fences):
            return Result.failed(f"DO_FENCE_ENABLE: param1 {action:g} / param2 {fences:g} are not numbers it takes")
        mask = int(fences) & ALL or ALL
        if action == 0:
            self._enable(False, mask)
            return Result.accepted()
        if action == 1:
            if not self.present & mask:
                return Result.failed(f"DO_FENCE_ENABLE: no fence to enable (FENCE_TYPE {self.configured}"
                                     f"{'' if self.zones is not None else ', no polygon uploaded'})")
            self._enable(True, mask)
            return Result.accepted()
        if action == 2:
            self._enable(False, ALT_MIN)
            return Result.accepted()
        return Result.failed(f"DO_FENCE_ENABLE: param1 {action:g}: 0 disable, 1 enable, 2 disable the floor")

    def _auto(self, value: bool, fences: int, what: str) -> None:
        changed = self._enable(value, fences & self.auto_mask, by_hand=False)
        if changed:
            self.say(f"{fence_names(changed)} {what}", Severity.NOTICE)

    def armed(self) -> None:
        """At arming: FENCE_AUTOENABLE 3 enables the fences (all but the floor)."""
        if int(self.params["FENCE_AUTOENABLE"]) == AUTO_ARMED:
            self._auto(True, ALL & ~ALT_MIN, "auto-enabled")

    def disarmed(self) -> None:
        """At disarming: FENCE_AUTOENABLE 3 disables them."""
        if int(self.params["FENCE_AUTOENABLE"]) == AUTO_ARMED:
            self._auto(False, ALL, "auto-disabled")

    def takeoff_complete(self) -> None:
        """An autopilot take-off reached its altitude: FENCE_AUTOENABLE 1 and 2 enable the fences."""
        if int(self.params["FENCE_AUTOENABLE"]) in (AUTO_TAKEOFF, AUTO_FLOOR_ONLY):
            self._auto(True, ALL, "auto-enabled")

    def _landing_off(self) -> int:
        """The fences off while landing or on the ground (AC_Fence::get_auto_disable_fences)."""
        return self.auto_mask if int(self.params["FENCE_AUTOENABLE"]) == AUTO_TAKEOFF else self.auto_mask & ALT_MIN

    # -- the check -------------------------------------------------------------------------------
    def check(self, t: float, pos, home, landing: bool) -> Breach | None:
        """The fences at the estimate ``pos`` (ENU m) around ``home``; ``landing``: landing, landed or
        disarmed (the fences of :meth:`_landing_off` are off). Returns the fences newly breached."""
        self._sync()
        self._t = float(t)
        p = self.params
        off = self._landing_off() if landing else 0
        if off & self._enabled:
            self._auto(False, off, "auto-disabled")
        auto = int(p["FENCE_AUTOENABLE"])
        cfg = self.configured
        if (not self._enabled and not auto and not cfg & ALT_MIN) or not cfg:
            self.clearance = math.inf
            return None
        was = self.breached
        new = 0
        dz = float(pos[2]) - float(home[2])
        active = self._enabled & self.present
        self.breached &= active
        if active & ALT_MAX and self._side(ALT_MAX, dz - p.si("FENCE_ALT_MAX"), dz):
            new |= ALT_MAX
        if active & ALT_MIN and self._side(ALT_MIN, p.si("FENCE_ALT_MIN") - dz, -dz):
            new |= ALT_MIN
        if not off & ALT_MIN:
            self._floor(dz)
        dh = 0.0
        if active & CIRCLE:
            dh = math.hypot(float(pos[0]) - home[0], float(pos[1]) - home[1])
            if self._side(CIRCLE, dh + self.reach - p.si("FENCE_RADIUS"), dh):
                new |= CIRCLE
        self.clearance = math.inf
        if active & POLYGON:
            zone, self.clearance = self.zones.check(pos[0], pos[1], self.reach, home)
            if zone is not None:
                self.zone_breached = zone
                if not self.breached & POLYGON:
                    self._record(POLYGON)
                    new |= POLYGON
            else:
                self.breached &= ~POLYGON
        else:
            self.breached &= ~POLYGON
        if was and not self.breached and not landing:
            self.say("Fence breach cleared", Severity.NOTICE)
        if not new:
            return None
        return Breach(new, f"{fence_names(new)} breached", self._what(new, dz, dh),
                      max(self.distance[k] for k in (ALT_MAX, ALT_MIN, CIRCLE) if new & k) if new & ~POLYGON else 0.0)

    def _side(self, kind: int, out: float, value: float) -> bool:
        """One altitude or circle fence: ``out`` m beyond its limit (>= 0: breached), ``value`` what is
        compared with the backup fence. True for a new breach (or a breach of the backup fence)."""
        if out >= 0.0:
            self.distance[kind] = out
            if not self.breached & kind or (self.backup[kind] and value >= self.backup[kind]):
                self._record(kind)
                self.backup[kind] = value + BACKUP_M
                return True
            return False
        if self.breached & kind:
            self.breached &= ~kind
            self.backup[kind] = 0.0
            self.distance[kind] = 0.0
        return False

    def _record(self, kind: int) -> None:
        if not self.breached:
            self.breach_time = self._t
        self.breach_count = min(self.breach_count + 1, 65500)
        self.breached |= kind

    def _floor(self, dz: float) -> None:
        """The floor enables itself FENCE_MARGIN above FENCE_ALT_MIN (AC_Fence::auto_enable_fence_floor)."""
        p = self.params
        if (not self.configured & ALT_MIN or self._enabled & ALT_MIN or not self.auto_mask & ALT_MIN
                or (not int(p["FENCE_ENABLE"]) and int(p["FENCE_AUTOENABLE"]) in (AUTO_OFF, AUTO_TAKEOFF))):
            return
        if dz >= p.si("FENCE_ALT_MIN") + p.si("FENCE_MARGIN"):
            self._enable(True, ALT_MIN, by_hand=False)
            self.say("Min Alt fence enabled (auto enable)", Severity.NOTICE)

    def _what(self, new: int, dz: float, dh: float) -> str:
        p = self.params
        parts = []
        if new & ALT_MAX:
            parts.append(f"{dz:.1f} m above home, FENCE_ALT_MAX {float(p['FENCE_ALT_MAX']):g} m")
        if new & ALT_MIN:
            parts.append(f"{dz:.1f} m above home, FENCE_ALT_MIN {float(p['FENCE_ALT_MIN']):g} m")
        if new & CIRCLE:
            parts.append(f"{dh:.1f} m from home, FENCE_RADIUS {float(p['FENCE_RADIUS']):g} m"
                         + (f" less the canister's {self.reach:g} m reach" if self.reach else ""))
        if new & POLYGON and self.zone_breached is not None:
            z = self.zone_breached
            side = "outside" if z.inclusion else "inside"
            parts.append(f"{side} the {z.describe()}" + (f" within the canister's {self.reach:g} m reach"
                                                          if self.reach else ""))
        return f"{fence_names(new)} breached ({'; '.join(parts)})"

    # -- on the ground ---------------------------------------------------------------------------
    def prearm(self, pos, home) -> str:
        """Why the fence forbids arming at ``pos`` ("" = it does not), ArduCopter's texts
        (AC_Fence::pre_arm_check): enabled with nothing present, margins that do not fit, the vehicle in
        breach of a horizontal fence that is (or will be, FENCE_AUTOENABLE) on."""
        self._sync()
        p = self.params
        if int(p["FENCE_ENABLE"]) and not self.present:
            return "Fences enabled, but none selected"
        if (not self._enabled and not int(p["FENCE_AUTOENABLE"])) or not self.configured:
            return ""
        margin = p.si("FENCE_MARGIN")
        if self.configured & CIRCLE and p.si("FENCE_RADIUS") < margin:
            return "Circle FENCE_MARGIN is greater than FENCE_RADIUS"
        if self.zones is not None and self.configured & POLYGON:
            small = next((z for z in self.fence.circles if z.inclusion and z.radius_m < margin), None)
            if small is not None:
                return f"Polygon fence margin is greater than inclusion circle radius ({small.describe()})"
        alt_max, alt_min = p.si("FENCE_ALT_MAX"), p.si("FENCE_ALT_MIN")
        if alt_max < alt_min:
            return "FENCE_ALT_MAX < FENCE_ALT_MIN"
        if alt_max - alt_min <= 2.0 * margin:
            return "FENCE_MARGIN too big"
        fences = self.present & (CIRCLE | POLYGON)
        if not self._enabled:
            fences &= self.auto_mask
        else:
            fences &= self._enabled
        if fences & CIRCLE:
            dh = math.hypot(float(pos[0]) - home[0], float(pos[1]) - home[1])
            if dh + self.reach >= p.si("FENCE_RADIUS"):
                return (f"Vehicle breaching Circle fence ({dh:.0f} m from home, FENCE_RADIUS "
                        f"{float(p['FENCE_RADIUS']):g} m)")
        if fences & POLYGON:
            zone, _ = self.zones.check(pos[0], pos[1], self.reach, home)
            if zone is not None:
                side = "outside" if zone.inclusion else "inside"
                return f"Vehicle breaching Polygon fence ({side} the {zone.describe()})"
        return ""

    def status(self) -> FenceStatus:
        """What the GCS is told (SYS_STATUS's geofence bits, FENCE_STATUS)."""
        self._sync()
        return FenceStatus(present=self.present, enabled=self._enabled & self.present, breached=self.breached,
                           breach_count=self.breach_count, breach_time_s=self.breach_time,
                           action=int(self.params["FENCE_ACTION"]))

    def destination_ok(self, xy, alt: float, home) -> bool:
        """A destination (``xy`` ENU m, ``alt`` above home) inside the active fences
        (AC_Fence::check_destination_within_fence: where a rally point is valid)."""
        p = self.params
        act = self.active
        if act & ALT_MAX and alt > p.si("FENCE_ALT_MAX"):
            return False
        if act & ALT_MIN and alt < p.si("FENCE_ALT_MIN"):
            return False
        if act & CIRCLE and math.hypot(xy[0] - home[0], xy[1] - home[1]) > p.si("FENCE_RADIUS"):
            return False
        if act & POLYGON and self.zones.check(xy[0], xy[1], 0.0, home)[0] is not None:
            return False
        return True

