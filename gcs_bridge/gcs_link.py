"""The GCS link watchdog (sans-IO): GCS heartbeats in, link lost / regained out, counted in wall time.

A HEARTBEAT with ``type = MAV_TYPE_GCS`` from any system calls ``vehicle.gcs_heartbeat(sysid)`` and
re-arms the watchdog; the first one of each GCS system on a peer is greeted with the start-up
STATUSTEXT (:data:`gcs_bridge.identity.VERSION_TEXT`). Once a GCS has been seen, ``FS_GCS_TIMEOUT``
**wall** seconds (a real GCS beats at 1 Hz of its own clock, whatever the speed-up) without a GCS
heartbeat call ``vehicle.gcs_link_lost()`` once; the next GCS heartbeat regains the link. The vehicle
decides the action (FS_GCS_ENABLE). Heartbeats of other vehicles and components are not counted.
"""
from __future__ import annotations

import logging
import math

from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs_bridge.identity import VERSION_TEXT

log = logging.getLogger(__name__)


class GcsLinkWatchdog:
    def __init__(self, vehicle, outbox):
        self.vehicle = vehicle
        self.out = outbox
        self._last_wall: float | None = None   # wall time of the last GCS heartbeat
        self._lost = False
        self._greeted: dict[object, set[int]] = {}   # peer -> GCS system ids greeted there

    def on_heartbeat(self, msg, peer, wall_time: float, sim_time: float) -> None:
        if msg.type != mav.MAV_TYPE_GCS:
            return
        sysid = msg.get_srcSystem()
        greeted = self._greeted.setdefault(peer, set())
        if sysid not in greeted:
            greeted.add(sysid)
            self.out.statustext(VERSION_TEXT, mav.MAV_SEVERITY_INFO, peer)
        self._last_wall = float(wall_time)
        self._lost = False
        self.vehicle.gcs_heartbeat(sysid)

    def forget(self, peer) -> None:
        """``peer`` is gone (evicted by the router): a GCS there is greeted again when it comes back."""
        self._greeted.pop(peer, None)

    def poll(self, wall_time: float, sim_time: float) -> None:
        if self._last_wall is None or self._lost:
            return
        timeout = float(self.vehicle.params.get("FS_GCS_TIMEOUT", 5.0))
        if wall_time - self._last_wall > timeout:
            self._lost = True
            log.info("GCS heartbeat lost for %.1f s (wall)", wall_time - self._last_wall)
            self.vehicle.gcs_link_lost()

    def next_due(self) -> tuple[float, float]:
        """(sim s, wall s) of the next poll with work: the heartbeat timeout of a GCS seen."""
        if self._last_wall is None or self._lost:
            return math.inf, math.inf
        return math.inf, self._last_wall + float(self.vehicle.params.get("FS_GCS_TIMEOUT", 5.0))

    @property
    def lost(self) -> bool:
        """True between a GCS-heartbeat timeout and the next GCS heartbeat."""
        return self._lost
