"""The VehicleAPI's mission calls: check, store, read, start and move through the mission (AUTO flies
it: :mod:`autopilot.modes.auto`, the adapter of the executor :mod:`mission.executor`).

A mixin of :class:`autopilot.vehicle.Vehicle` (part of its VehicleAPI facade, split by job): it uses the
vehicle's ``_mission_items``, ``executor``, ``armed``, ``mode``, ``flight_mode``, ``origin``, ``home``,
``params``, the plant's outputs and its lift limit.
"""
from __future__ import annotations

from typing import Sequence

from autopilot.modes import Mode, auto
from autopilot.modes.auto import AUTO_NO_TAKEOFF, can_start
from mission import validate
from mission.items import MissionItem
from mission.status import Event, EventKind, Result


class Missions:
    @property
    def mission_count(self) -> int:
        """Items of the stored mission, home (seq 0) included."""
        return len(self._mission_items)

    def check_mission(self, items: Sequence[MissionItem]) -> Result:
        """Whole-mission validation before it replaces the stored one (:func:`mission.validate.check_mission`):
        supported commands and frames, sane parameters, lift margin at the present battery voltage, and
        this site's rules (every position within range of the origin, every SAMPLE over water)."""
        v = float(self._truth.battery_voltage)
        o = self.origin
        r = validate.check_mission(list(items), self.params, self._max_fill(v), v,
                                   to_en=lambda lat, lon: o.to_enu(lat, lon, o.alt0)[:2],
                                   over_water=self._over_water, home=o.to_geodetic(*self.home),
                                   dip_clearance=self._dip_clearance)
        return auto.replace_problem(self, items) if r.ok else r

    def set_mission(self, items: Sequence[MissionItem]) -> Result:
        r = self.check_mission(items)
        if not r.ok:
            return r
        self._mission_items = list(items)
        self.executor = auto.executor_for(self, self._mission_items)
        return Result.accepted()

    def get_mission(self) -> list:
        return list(self._mission_items)

    def mission_start(self, first: int = 0, last: int = 0) -> Result:
        if self.executor is None:
            return Result.failed("MISSION_START: no mission loaded")
        if not self.armed:
            return Result.denied("MISSION_START: not armed")
        if not can_start(self, first or None):
            return Result.failed(AUTO_NO_TAKEOFF)
        if self.mode != Mode.AUTO:
            self.flight_mode.exit(self, self._modes[Mode.AUTO])
            self.mode = Mode.AUTO
        self._events.append(Event(EventKind.MODE, data={"mode": Mode.AUTO.value}))
        return self.executor.start(first or None)

    def set_mission_current(self, seq: int) -> Result:
        if self.executor is None:
            return Result.failed("no mission loaded")
        return self.executor.set_current(int(seq))
