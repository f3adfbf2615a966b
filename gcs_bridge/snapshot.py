"""One telemetry snapshot of the vehicle per poll, shared by the services that read it.

``vehicle.telemetry()`` is taken at most once between two :meth:`TelemetrySnapshot.invalidate`
calls (the router invalidates at the start of every poll), so the streams of one poll describe one
instant and a GCS input handled between polls sees the state its GCS was last shown. A vehicle that
raises gives ``None`` (counted as ``handler_errors``); callers then skip what needs telemetry.
"""
from __future__ import annotations

import logging

log = logging.getLogger(__name__)


class TelemetrySnapshot:
    def __init__(self, vehicle, stats: dict):
        self.vehicle = vehicle
        self.stats = stats
        self._tel = None

    def get(self):
        """The current :class:`autopilot.interface.Telemetry`, or None if the vehicle failed."""
        if self._tel is None:
            try:
                self._tel = self.vehicle.telemetry()
            except Exception as e:
                self.stats["handler_errors"] += 1
                log.warning("vehicle.telemetry() failed: %s", e)
                return None
        return self._tel

    def invalidate(self) -> None:
        """Take a fresh snapshot at the next :meth:`get`."""
        self._tel = None
