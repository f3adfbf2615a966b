"""The vehicle's onboard log (ArduPilot's DataFlash log, the LOG_* parameters): when a log is open and
what the flight controller puts into it. Simulation time only, no I/O: the log's format and files are
the sink's (``gcs_bridge.dataflash.writer.DataflashLog``, composed by ``slung-sitl run``).

What goes in:

* **rows** (:mod:`autopilot.logrow`): the state at every navigation boundary while a log records, as
  the navigation tick leaves it (:meth:`OnboardLog.navigated`) or inside a watched run, where the tick
  has nothing to do (:meth:`OnboardLog.watched`); the sink picks each message's rate from them;
* **events**, read from what the vehicle already does: its and the mission executor's event lists
  (status texts, mode changes, arming, the current item), at each navigation tick and before the bridge
  drains them (``Vehicle.drain_events``); at each navigation tick, the landed flag, the failsafe set,
  the crash monitor, home and the stored mission; parameter changes (a listener).

When (ArduPilot's semantics, ``libraries/AP_Logger``): LOG_BITMASK 0 or LOG_BACKEND_TYPE without its
file bit: no log. LOG_DISARMED 0: a log opens at arming; rows are recorded while armed. LOG_DISARMED 1-3:
a log opens at boot and records disarmed too (3: a log in which the vehicle never armed is discarded).
LOG_FILE_DSRMROT 1 (this vehicle's default: one log per flight): the log closes at disarm (and, logging
disarmed, a fresh one opens); 0 (ArduPilot's default): it stays open until the vehicle stops, and after
a disarm only the events go on being written (ArduPilot's "critical" messages).

Rows and events are handed to the sink a block (:data:`BLOCK_S` of simulation time) at a time, so the
flight loop pays one hand-over per block; the sink writes off the loop and reports a failure in
:attr:`LogSink.failure`, which the vehicle turns into its storage fault (SYS_STATUS's logging bit) and
one STATUSTEXT; the flight goes on.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from autopilot.logrow import LR
from autopilot.modes import number_of
from mission.params import P
from mission.status import EventKind, Severity

BLOCK_S = 2.0          # s of simulation time handed to the sink at a time (ArduPilot writes at least every 2 s)
BLOCK_ROWS = 256       # rows a block holds at most (2 s at 50 Hz is 100; a fuller block is handed over early)
FAULT = "logging"      # the vehicle's storage_faults key
DROP_REPORT_S = 10.0   # s: blocks dropped are reported at most this often
RECENT_S = 10.0        # s: how long an event read is remembered (to read it once from two lists)

LOG_PARAMS = [
    P("LOG_BITMASK", "int", 176126, 0, 4194303, "",
      "Which messages the onboard log records (ArduCopter's bits: 1 ATTITUDE_FAST, 2 ATTITUDE_MED, 4 GPS, 16 CTUN, "
      "32 NTUN, 64 RCIN, 128 IMU, 256 CMD, 512 CURRENT, 1024 RCOUT, 131072 MOTBATT, 262144 IMU_FAST; the default is "
      "ArduCopter's 176126); 0 = no log. docs/logs.md lists each message's bit"),
    P("LOG_DISARMED", "int", 0, 0, 3,
      "", "Log while disarmed: 0 no (a log opens at arming), 1 yes (a log opens at boot), 2 as 1 (no USB here), "
      "3 as 1 but a log in which the vehicle never armed is discarded"),
    P("LOG_FILE_DSRMROT", "int", 1, 0, 1, "",
      "Close the log at disarm (1, this vehicle's default: one log per flight; ArduCopter's default 0 keeps one log "
      "from the first arming until the vehicle stops)"),
    P("LOG_MAX_FILES", "int", 500, 2, 500, "",
      "Log numbers run 1..LOG_MAX_FILES, then start again at 1, overwriting (at most this many logs)", reboot=True),
    P("LOG_BACKEND_TYPE", "int", 1, 0, 7, "",
      "Log backends (bitmask): 1 file (STATE_DIR/logs); the MAVLink (2) and block (4) backends are not offered"),
    P("LOG_FILE_MB_FREE", "int", 500, 2, 1000, "MB",
      "When a log opens, the oldest logs are deleted while the disk has less free space than this"),
]


@dataclass(frozen=True)
class LogStart:
    """What a log begins with (the sink writes its header from it)."""

    t: float                              # s, simulation time
    params: list                          # (name, value, default) of every parameter, in table order
    mode: int                             # the flight mode's number
    home: tuple                           # m, ENU
    origin: object                        # physics.geo.LocalFrame (the EKF origin)
    mission: list                         # mission.items.MissionItem, home first
    plant: object                         # physics.Plant (the sink reads its outputs' rules, never steps it)
    discard_unless_armed: bool = False    # LOG_DISARMED 3
    meta: dict = field(default_factory=dict)


class LogSink(Protocol):
    """Where the vehicle's log goes (``gcs_bridge.dataflash.writer.DataflashLog``)."""

    failure: str | None                   # why logging stopped (None: writing), set by the sink
    failures: int                         # how many times it stopped so far
    dropped: int                          # blocks it could not take (its queue was full)

    def open(self, start: LogStart) -> None: ...

    def write(self, items: list) -> None:
        """A block: ``("rows", ndarray)`` (rows of :data:`autopilot.logrow.LR`) and
        ``("event", t, kind, data)`` items, in time order."""

    def close(self, t: float) -> None: ...

    def armed(self) -> None:
        """The vehicle armed in this log (LOG_DISARMED 3 keeps it)."""


class _NoLog:
    """The vehicle's log when none is composed: every hook does nothing."""

    recording = False

    def tick(self, v) -> None:
        pass

    def navigated(self, v) -> None:
        pass

    def events(self, v) -> None:
        pass

    def watched(self, rows) -> None:
        pass

    def close(self) -> None:
        pass


NO_LOG = _NoLog()


class OnboardLog:
    """The vehicle ``v``'s onboard log into ``sink``. The vehicle calls :meth:`tick` at the start of
    each navigation tick, :meth:`navigated` at its end, :meth:`watched` after a watched run and
    :meth:`events` before its events are drained; the application calls :meth:`close` when the vehicle
    stops."""

    def __init__(self, vehicle, sink: LogSink):
        self.v = vehicle
        self.sink = sink
        self.open = False          # a log file is open
        self.recording = False     # rows are recorded (armed, or logging disarmed)
        self._items: list = []
        self._first_t: float | None = None
        # the block's rows, written in place (no array per navigation tick); the items name their span
        # (("rows", start, end)) until the block is handed over as one copy
        self._block = np.empty((BLOCK_ROWS, LR.SIZE))
        self._n = 0
        self._seg = 0              # the first row not yet named by an item
        self._lists = {"vehicle": (None, 0), "executor": (None, 0)}   # event lists being read, how far
        # the texts and items read lately (id -> (event, t)): the vehicle's drain hands the executor's
        # events on in its own list, so that they can be read twice
        self._recent: dict[int, tuple] = {}
        self._reported = 0             # sink.failures reported so far
        self._dropped = 0              # sink.dropped reported so far, and when
        self._dropped_t = -DROP_REPORT_S
        self._landed = vehicle.landed
        self._failsafes: frozenset = frozenset(vehicle.failsafes)
        self._crashed = vehicle.crash.crashed
        self._home = vehicle.home
        self._executor = vehicle.executor
        self._ever_armed = False
        vehicle.params.on_change(self._param_changed)
        if self._wants_log() and self._disarmed_logging():
            self._open()

    # ---- the parameters ----------------------------------------------------------------------
    def _p(self, name: str) -> int:
        return int(self.v.params[name])

    def _wants_log(self) -> bool:
        return self._p("LOG_BITMASK") != 0 and (self._p("LOG_BACKEND_TYPE") & 1) != 0

    def _disarmed_logging(self) -> bool:
        return self._p("LOG_DISARMED") != 0

    # ---- the vehicle's hooks -----------------------------------------------------------------
    def tick(self, v) -> None:
        """At the start of a navigation tick: the events since the last look (a command's, between
        ticks: arming opens the log), the sink's health."""
        self.events(v)
        self._health(v)

    def navigated(self, v) -> None:
        """At the end of a navigation tick: the row of this boundary as the tick leaves it (what the
        telemetry then shows; ``v.truth`` refreshed at its start), then the tick's events."""
        if self.recording:
            j = self._room(1)
            v.loop.log_row(self._block, j, v.truth)
            self._rows_added(j + 1, v.time_s, v.time_s)
        self.events(v)

    def watched(self, rows: np.ndarray) -> None:
        """After a watched run: the rows it wrote at the boundaries it passed (oldest first; copied)."""
        if self.recording and len(rows):
            j = self._room(len(rows))
            self._block[j:j + len(rows)] = rows
            self._rows_added(j + len(rows), float(rows[-1, LR.T]), float(rows[0, LR.T]))

    def events(self, v) -> None:
        """What happened since the last look: the mission executor's and the vehicle's events (in
        order), then the changes of the landed flag, the failsafes, the crash monitor, home and the
        stored mission."""
        ex = v.executor
        self._follow(v, "vehicle", v._events)                                  # (the lists the bridge
        self._follow(v, "executor", ex._events if ex is not None else None)   #  drains: read, never changed)
        if self._recent:
            t_old = v.time_s - RECENT_S
            for k in [k for k, (_, t) in self._recent.items() if t < t_old]:
                del self._recent[k]
        if not self.open:
            return
        t = v.time_s
        if v.landed != self._landed:
            self._landed = v.landed
            self._event(t, "EV", "land_complete" if self._landed else "not_landed")
        fs = v.failsafes
        if fs != self._failsafes:
            now = frozenset(fs)
            for name in sorted(now - self._failsafes):
                self._event(t, "ERR", ("failsafe", str(name), 1))
            for name in sorted(self._failsafes - now):
                self._event(t, "ERR", ("failsafe", str(name), 0))
            self._failsafes = now
        if v.crash.crashed != self._crashed:
            self._crashed = v.crash.crashed
            self._event(t, "ERR", ("crash", self._crashed, 1 if self._crashed else 0))
        if v.home != self._home:
            self._home = v.home
            self._event(t, "HOME", tuple(v.home))
        if v.executor is not self._executor:
            self._executor = v.executor
            self._event(t, "MISSION", v.get_mission())

    def close(self) -> None:
        """The vehicle stops: the open log is closed (its last events and block written)."""
        if self.open:
            self.events(self.v)
        if self.open:
            self._close(self.v.time_s)

    # ---- the vehicle's events ----------------------------------------------------------------
    def _follow(self, v, which: str, evs) -> None:
        """Read the events added to ``evs`` (the list the vehicle or the executor appends to now) since
        the last look; a list drained (replaced) since is read to its end first."""
        old, seen = self._lists[which]
        if evs is not old:
            if old is not None:
                self._read(v, which, old, seen)
            old, seen = evs, 0
        if evs is not None and seen < len(evs):
            self._read(v, which, evs, seen)
            seen = len(evs)
        self._lists[which] = (old, seen)

    def _read(self, v, which: str, evs, start: int) -> None:
        t = v.time_s
        for e in evs[start:]:
            k = e.kind
            if k in (EventKind.STATUSTEXT, EventKind.MISSION_CURRENT):
                seen = self._recent.pop(id(e), None)
                if seen is not None and seen[0] is e:
                    continue                 # (the executor's, read in its list and the vehicle's)
                self._recent[id(e)] = (e, t)
            if k == EventKind.ARMED:
                self._on_armed(v)
            elif k == EventKind.DISARMED:
                self._on_disarmed(v)
            elif not self.open:
                continue
            elif k == EventKind.STATUSTEXT:
                self._event(t, "MSG", (int(e.severity), e.text))
            elif k == EventKind.MODE:
                self._event(t, "MODE", number_of(e.data["mode"]))
            elif k == EventKind.MISSION_CURRENT:
                self._event(t, "CMD", (int(e.seq), v.get_mission()))

    def _on_armed(self, v) -> None:
        self._ever_armed = True
        if not self.open and self._wants_log():
            self._open()
        if self.open:
            self.recording = self._p("LOG_BITMASK") != 0
            self.sink.armed()
            self._event(v.time_s, "EV", "armed")

    def _on_disarmed(self, v) -> None:
        if not self.open:
            return
        self._event(v.time_s, "EV", "disarmed")
        if self._p("LOG_FILE_DSRMROT"):
            self._close(v.time_s)
            if self._disarmed_logging() and self._wants_log():
                self._open()
        elif not self._disarmed_logging():
            self.recording = False

    def _param_changed(self, name: str, value: float) -> None:
        v = self.v
        if self.open:
            self._event(v.time_s, "PARM", (name, float(value), float(v.params.definition(name).default)))
            if name in ("LOG_DISARMED", "LOG_BITMASK"):    # (LOG_BITMASK 0: no rows; events go on)
                self.recording = self._p("LOG_BITMASK") != 0 and (v.armed or self._disarmed_logging())
        elif name in ("LOG_DISARMED", "LOG_BITMASK", "LOG_BACKEND_TYPE") and self._disarmed_logging() \
                and self._wants_log() and not v.armed:
            self._open()

    # ---- the log ----------------------------------------------------------------------------
    def _open(self) -> None:
        v = self.v
        ps = v.params
        self._flush()
        self.sink.open(LogStart(
            t=v.time_s, params=[(d.name, float(ps[d.name]), float(d.default)) for d in ps.defs],
            mode=number_of(v.mode), home=tuple(v.home), origin=v.origin, mission=v.get_mission(),
            plant=v.loop.plant, discard_unless_armed=self._p("LOG_DISARMED") == 3,
            meta={"controller": getattr(v.loop.controller, "name", "")}))
        self.open = True
        self.recording = (v.armed or self._disarmed_logging()) and self._p("LOG_BITMASK") != 0
        self._landed, self._failsafes = v.landed, frozenset(v.failsafes)
        self._crashed, self._home, self._executor = v.crash.crashed, v.home, v.executor

    def _close(self, t: float) -> None:
        self._flush()
        self.sink.close(t)
        self.open = self.recording = False

    def _event(self, t: float, kind: str, data) -> None:
        self._name_rows()
        self._items.append(("event", t, kind, data))
        self._counted(t, t)

    def _room(self, k: int) -> int:
        """The block's first free row, with room for ``k`` more (the block handed over early if full)."""
        if self._n + k > BLOCK_ROWS:
            self._flush()
        return self._n

    def _rows_added(self, n: int, t: float, t0: float) -> None:
        """Rows up to ``n`` written, covering simulation time ``t0`` .. ``t``."""
        self._n = n
        self._counted(t, t0)

    def _name_rows(self) -> None:
        if self._n > self._seg:
            self._items.append(("rows", self._seg, self._n))
            self._seg = self._n

    def _counted(self, t: float, t0: float) -> None:
        """What was added covers ``t0`` .. ``t``: a block holds BLOCK_S of simulation time."""
        if self._first_t is None:
            self._first_t = t0
        if t - self._first_t >= BLOCK_S:
            self._flush()

    def _flush(self) -> None:
        self._name_rows()
        if self._items:
            rows = self._block[:self._n].copy()
            items = [("rows", rows[it[1]:it[2]]) if it[0] == "rows" else it for it in self._items]
            self._items, self._first_t, self._n, self._seg = [], None, 0, 0
            self.sink.write(items)

    def _health(self, v) -> None:
        """The sink's failure as the vehicle's storage fault (SYS_STATUS) and one STATUSTEXT each; the
        blocks it dropped in a WARNING at most every DROP_REPORT_S (the log's DSF messages count them too)."""
        dropped = self.sink.dropped
        if dropped != self._dropped and v.time_s - self._dropped_t >= DROP_REPORT_S:
            self._dropped, self._dropped_t = dropped, v.time_s
            v.say(f"Logging: {dropped} block(s) of log data dropped so far: the log writer fell behind",
                  Severity.WARNING)
        why, n = self.sink.failure, self.sink.failures
        if why is None:
            if FAULT in v.storage_faults:
                v.storage_faults.pop(FAULT, None)
            return
        if n == self._reported:
            return
        self._reported = n
        v.storage_faults[FAULT] = why
        self.recording = False             # (the sink drops what it is given until a log opens again)
        v.say(f"Logging stopped: {why}; the flight goes on", Severity.ERROR)
