"""The VehicleAPI's fence and rally calls: check, store and read the uploaded fence (its rules:
:mod:`autopilot.fence`) and rally points, DO_FENCE_ENABLE, and where an RTL goes (ArduCopter's
``AP_Rally::calc_best_rally_or_home_location``).

A mixin of :class:`autopilot.vehicle.Vehicle` (part of its VehicleAPI facade, split by job): it uses the
vehicle's ``params``, ``origin``, ``home``, ``say``, the loop's estimate and its controller's frame.
"""
from __future__ import annotations

import math
from typing import Sequence

from autopilot.fence import Fence
from mission.geofence import (RallyPoint, breach_at, geometry_problems, local_zones, read_fence, read_rally,
                              rally_limit_problems)
from mission.items import MissionItem
from mission.status import Result


def _refusal(problems) -> Result:
    code, why = problems[0]
    more = f" (and {len(problems) - 1} more problem{'s' if len(problems) > 2 else ''})" if len(problems) > 1 else ""
    return Result(False, why + more, code)


class Fencing:
    def _init_fencing(self) -> None:
        frame = self.loop.controller.frame
        # how far the canister can be from the quad's position: the cable, its attachment below the
        # centre of mass and the canister's own radius (the horizontal fences bound all of it)
        reach = frame.cable_length + frame.r_pen + float(self.loop.plant.params.canister_radius)
        self.fence = Fence(self.params, reach=reach, say=self.say)
        self.nav.on_takeoff = self.fence.takeoff_complete        # (FENCE_AUTOENABLE 1, 2)
        self._fence_items: list[MissionItem] = []
        self._rally: list[RallyPoint] = []
        self._rally_items: list[MissionItem] = []

    def _to_en(self, lat: float, lon: float) -> tuple[float, float]:
        o = self.origin
        return o.to_enu(lat, lon, o.alt0)[:2]

    # ---------------------------------------------------------------------------- VehicleAPI: the fence
    def check_fence(self, items: Sequence[MissionItem]) -> Result:
        """A whole uploaded fence before it replaces the stored one: every item's sanity, the polygons'
        vertex counts and shapes (simple polygons), one return point at most, and home not in breach
        of it (the vehicle could not arm there)."""
        fence, problems = read_fence(list(items))
        if not problems:
            problems = geometry_problems(fence, self._to_en)
        if problems:
            return _refusal(problems)
        if fence.zones:
            zone = breach_at(local_zones(fence, self._to_en), self.home[:2], self.home[:2], self.fence.reach)
            if zone is not None:
                lat, lon, _ = self.origin.to_geodetic(*self.home)
                side = "outside" if zone.inclusion else "inside"
                return Result(False, f"home ({lat:.6f}, {lon:.6f}) is {side} the {zone.describe()}: the vehicle "
                                     f"would be in breach at home", "failed")
        return Result.accepted()

    def set_fence(self, items: Sequence[MissionItem]) -> Result:
        r = self.check_fence(items)
        if not r.ok:
            return r
        self._fence_items = [it.with_seq(i) for i, it in enumerate(items)]
        self.fence.load(read_fence(self._fence_items)[0], self._to_en)
        return Result.accepted()

    def get_fence(self) -> list:
        return list(self._fence_items)

    def fence_enable(self, action: float, fences: float = 0.0) -> Result:
        """DO_FENCE_ENABLE (as a command and as a mission item)."""
        return self.fence.command(action, fences)

    # ---------------------------------------------------------------------------- VehicleAPI: rally
    def check_rally(self, items: Sequence[MissionItem]) -> Result:
        """Uploaded rally points before they replace the stored ones: each item's sanity and, with
        RALLY_LIMIT_KM > 0, no point farther than that from home (RTL would never fly to it)."""
        points, problems = read_rally(list(items))
        if not problems:
            lat, lon, _ = self.origin.to_geodetic(*self.home)
            problems = rally_limit_problems(points, (lat, lon), self.params.si("RALLY_LIMIT_KM"), self._to_en)
        return _refusal(problems) if problems else Result.accepted()

    def set_rally(self, items: Sequence[MissionItem]) -> Result:
        r = self.check_rally(items)
        if not r.ok:
            return r
        self._rally_items = [it.with_seq(i) for i, it in enumerate(items)]
        self._rally = read_rally(self._rally_items)[0]
        return Result.accepted()

    def get_rally(self) -> list:
        return list(self._rally_items)

    # ---------------------------------------------------------------------------- where RTL goes
    def rtl_destination(self):
        """Where an RTL returns (ArduCopter's calc_best_rally_or_home_location): the nearest rally point
        inside the active fences, unless it is farther than RALLY_LIMIT_KM or (RALLY_INCL_HOME) home is
        nearer: ``(east, north, altitude above home m, "rally point N")``, or None for home."""
        if not self._rally:
            return None
        pos, home = self.loop.estimate.pos, self.home
        best = None
        for p in self._rally:
            x, y = self._to_en(p.lat, p.lon)
            if not self.fence.destination_ok((x, y), p.alt_m, home):
                continue
            d = math.hypot(x - pos[0], y - pos[1])
            if best is None or d < best[0]:
                best = (d, x, y, p.alt_m, p.seq)
        if best is None:
            return None
        limit = self.params.si("RALLY_LIMIT_KM")
        if limit > 0 and best[0] > limit:
            return None
        if int(self.params["RALLY_INCL_HOME"]) and not best[0] < math.hypot(home[0] - pos[0], home[1] - pos[1]):
            return None
        return best[1], best[2], best[3], f"rally point {best[4]}"
