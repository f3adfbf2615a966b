"""The vehicle's storage health as a GCS sees it (sans-IO): every store that cannot be written (the
parameter file, the telemetry log, a flight report) is one entry of the vehicle's storage faults
(what -> why; SYS_STATUS reports ``MAV_SYS_STATUS_LOGGING`` present but unhealthy while there is one)
and one STATUSTEXT at ERROR when it starts or changes; a store that works again says so at INFO.

:meth:`StorageHealth.report` may be called from any thread (a report written by a worker): what it is
told is applied by the next :meth:`StorageHealth.poll` of the router, in the loop's thread."""
from __future__ import annotations

from collections import deque

from pymavlink.dialects.v20 import ardupilotmega as mav


class StorageHealth:
    def __init__(self, faults: dict, outbox):
        """``faults``: the vehicle's storage faults (shared with SYS_STATUS); ``outbox``: the shared
        :class:`gcs_bridge.outbox.Outbox`."""
        self.faults = faults
        self.out = outbox
        self._told: deque = deque()

    def fault(self, what: str, text: str) -> None:
        """``what`` cannot be written: ``text`` (the STATUSTEXT, naming the file and why)."""
        if self.faults.get(what) != text:
            self.faults[what] = text
            self.out.statustext(text, mav.MAV_SEVERITY_ERROR)

    def cleared(self, what: str, text: str) -> None:
        """``what`` is written again: ``text`` at INFO, once (nothing when it never failed)."""
        if self.faults.pop(what, None) is not None:
            self.out.statustext(text, mav.MAV_SEVERITY_INFO)

    def report(self, what: str, text: str | None, cleared: str = "") -> None:
        """Thread-safe :meth:`fault` (``text``) or :meth:`cleared` (``text`` None, ``cleared`` said)."""
        self._told.append((what, text, cleared))

    def poll(self, wall_time: float = 0.0, sim_time: float = 0.0) -> None:
        while self._told:
            what, text, cleared = self._told.popleft()
            if text is None:
                self.cleared(what, cleared)
            else:
                self.fault(what, text)
