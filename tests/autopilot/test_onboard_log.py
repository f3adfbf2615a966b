"""The vehicle's onboard log (autopilot.onboard_log, autopilot.logrow): when a log opens and closes
(LOG_DISARMED, LOG_FILE_DSRMROT, LOG_BITMASK, LOG_BACKEND_TYPE as ArduPilot's), what goes in (the
events the vehicle produces, a row at every navigation boundary while it records), that a row does not
depend on how time was cut (watched periods or not), that logging does not change the flight, and that
a failed log is the vehicle's storage fault with one STATUSTEXT."""
from __future__ import annotations

import numpy as np
import pytest

from autopilot.interface import PositionTarget
from autopilot.logrow import LR
from autopilot.modes import Mode
from autopilot.onboard_log import FAULT, OnboardLog
from autopilot.sitl import build_vehicle
from mission.builtin import builtin_mission_items
from physics import layout as Lx


class Sink:
    """What the vehicle hands its log: every call, in order."""

    def __init__(self):
        self.calls = []
        self.failure = None
        self.failures = 0
        self.dropped = 0

    def open(self, start):
        self.calls.append(("open", start))

    def write(self, items):
        self.calls += [("item", it) for it in items]

    def close(self, t):
        self.calls.append(("close", t))

    def armed(self):
        self.calls.append(("armed",))

    def kinds(self):
        return [c[0] if c[0] != "item" else (c[1][2] if c[1][0] == "event" else "rows") for c in self.calls]

    def logs(self):
        """The items of each log (open .. close), as lists."""
        out, cur = [], None
        for c in self.calls:
            if c[0] == "open":
                cur = [c]
                out.append(cur)
            elif cur is not None:
                cur.append(c)
        return out

    def events(self, kind=None):
        return [c[1][2:] for c in self.calls if c[0] == "item" and c[1][0] == "event" and kind in (None, c[1][2])]

    def rows(self):
        rs = [c[1][1] for c in self.calls if c[0] == "item" and c[1][0] == "rows"]
        return np.concatenate(rs) if rs else np.zeros((0, LR.SIZE))


def _vehicle(**params):
    v = build_vehicle(controller="adrc", seed=1)
    for k, x in params.items():
        v.params.set(k, x, persist=False)
    sink = Sink()
    v.onboard_log = OnboardLog(v, sink)
    return v, sink


def _flight(v, hover_s: float = 6.0):
    v.advance(1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(4.0).ok
    v.advance(hover_s)
    assert v.land().ok
    for _ in range(60):
        v.advance(1.0)
        if not v.armed:
            break
    assert not v.armed
    v.advance(2.0)


def test_one_log_per_flight_from_arming_to_disarming_by_default():
    v, sink = _vehicle()
    v.advance(2.0)
    assert sink.calls == []                              # LOG_DISARMED 0: nothing before arming
    _flight(v)
    _flight(v)
    v.onboard_log.close()
    logs = sink.logs()
    assert len(logs) == 2 and all(lg[-1][0] == "close" for lg in logs)
    start = logs[0][0][1]
    assert start.mode == 4 and start.home == v.home and len(start.params) == len(v.params)
    assert dict((n, x) for n, x, _ in start.params)["LOG_DISARMED"] == 0
    kinds = [k for k in sink.kinds() if k != "rows"]
    # each log: open, armed, the arming event and message, the mode changes, the landing, disarming
    assert kinds[:4] == ["open", "armed", "EV", "MSG"]
    ev = [e[1] for e in sink.events("EV")]
    assert ev == ["armed", "not_landed", "land_complete", "disarmed"] * 2
    assert [e[1] for e in sink.events("MODE")] == [9, 9]             # LAND in each (GUIDED: the logs' start)
    assert logs[1][0][1].mode == 4
    assert any("Arming motors" in e[1][1] for e in sink.events("MSG"))
    # rows: every navigation boundary while armed (50 Hz), in time order, none after the disarm
    for lg in logs:
        rows = np.concatenate([c[1][1] for c in lg if c[0] == "item" and c[1][0] == "rows"])
        t = rows[:, LR.T]
        assert np.all(np.diff(t) > 0) and np.allclose(np.diff(t), 0.02, atol=1e-6)
        assert rows[1:, LR.MODE].min() > 0              # (the first row: the arming instant, motors still off)
    closes = [c[1] for c in sink.calls if c[0] == "close"]
    assert all(rows_t <= closes[-1] for rows_t in sink.rows()[:, LR.T])


def test_dsrmrot_0_keeps_one_log_across_flights_with_the_events_between_them():
    v, sink = _vehicle(LOG_FILE_DSRMROT=0)
    _flight(v)
    t_disarmed = v.time_s
    assert v.set_mode(Mode.LOITER).ok                     # disarmed: no rows, but the mode change is logged
    v.advance(3.0)
    _flight(v)
    v.onboard_log.close()
    assert [c[0] for c in sink.calls if c[0] in ("open", "close")] == ["open", "close"]
    rows = sink.rows()
    between = rows[(rows[:, LR.T] > t_disarmed + 0.1) & (rows[:, LR.T] < t_disarmed + 3.0)]
    assert len(between) == 0
    assert 5 in [e[1] for e in sink.events("MODE")]      # LOITER, while disarmed


def test_log_disarmed_1_records_from_boot_and_rotates_at_disarm():
    v, sink = _vehicle(LOG_DISARMED=1)                    # (a log opens when logging disarmed starts)
    assert [c[0] for c in sink.calls] == ["open"]
    v.advance(1.0)
    assert len(sink.rows()) == 0 or sink.rows()[:, LR.MODE].max() == 0      # disarmed rows
    _flight(v)
    v.onboard_log.close()
    opens = [c for c in sink.calls if c[0] == "open"]
    assert len(opens) == 2                                # the boot log closed at disarm, a fresh one opened
    assert sink.rows()[:, LR.MODE].min() <= 0 and sink.rows()[:, LR.MODE].max() == 2


@pytest.mark.parametrize("params", [dict(LOG_BITMASK=0), dict(LOG_BACKEND_TYPE=2)])
def test_no_log_without_a_bitmask_or_a_file_backend(params):
    v, sink = _vehicle(**params)
    _flight(v, hover_s=2.0)
    assert sink.calls == []


def test_parameters_home_and_mission_items_are_logged_as_they_change():
    v, sink = _vehicle()
    v.advance(1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(4.0).ok
    v.advance(5.0)
    v.params.set("WPNAV_SPEED", 450, persist=False)
    h = v.home
    assert v.set_home((h[0] + 1.0, h[1], h[2])).ok
    assert v.set_mission(builtin_mission_items()).ok
    v.advance(0.1)
    assert v.set_mode(Mode.AUTO).ok
    v.advance(3.0)
    v.onboard_log.close()
    assert ("PARM", ("WPNAV_SPEED", 450.0, 300.0)) in sink.events()
    assert [e[1] for e in sink.events("HOME")] == [(h[0] + 1.0, h[1], h[2])]
    assert len(sink.events("MISSION")[0][1]) == len(builtin_mission_items())
    assert sink.events("CMD") and sink.events("CMD")[0][1][0] == 1     # the first item started


def test_every_event_is_logged_once_when_the_bridge_drains_them_between_ticks():
    v, sink = _vehicle()
    v.advance(1.0)
    assert v.set_mission(builtin_mission_items()).ok
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok
    assert v.mission_start().ok
    drained = []
    for _ in range(300):                                 # 30 s of the mission, the bridge polling at 10 Hz
        v.advance(0.1)
        drained += v.drain_events()
        drained += v.drain_events()                      # (two drains between ticks lose nothing)
    v.onboard_log.close()
    texts = [e.text for e in drained if e.kind == "statustext"]
    seqs = [e.seq for e in drained if e.kind == "mission_current"]
    assert len(seqs) >= 2 and len(texts) >= 5 and "Arming motors" in texts
    assert [e[1][1] for e in sink.events("MSG")] == texts
    assert [e[1][0] for e in sink.events("CMD")] == seqs


def test_log_bitmask_0_stops_the_rows_of_an_open_log_and_its_events_go_on():
    v, sink = _vehicle()
    v.advance(1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(4.0).ok
    v.advance(3.0)
    v.params.set("LOG_BITMASK", 0, persist=False)
    t0 = v.time_s
    v.advance(3.0)
    assert v.set_mode(Mode.LOITER).ok
    v.params.set("LOG_BITMASK", 176126, persist=False)
    t1 = v.time_s
    v.advance(3.0)
    v.onboard_log.close()
    t = sink.rows()[:, LR.T]
    assert not np.any((t > t0 + 1e-6) & (t < t1 - 1e-6)) and np.any(t > t1 + 1.0)
    assert ("PARM", ("LOG_BITMASK", 0.0, 176126.0)) in sink.events() and ("MODE", 5) in sink.events()


def test_a_failsafe_is_an_error_when_it_trips_and_when_it_clears():
    v, sink = _vehicle(FENCE_ENABLE=1, FENCE_RADIUS=30, FENCE_ACTION=0)      # (0: report only)
    v.advance(1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(4.0).ok
    v.advance(6.0)
    h = v.home
    assert v.set_position_target(PositionTarget(pos_enu=(h[0] + 40.0, h[1], h[2] + 4.0))).ok
    v.advance(25.0)
    assert v.set_position_target(PositionTarget(pos_enu=h[:2] + (h[2] + 4.0,))).ok
    v.advance(25.0)
    v.onboard_log.close()
    assert [e[1] for e in sink.events("ERR")] == [("failsafe", "fence", 1), ("failsafe", "fence", 0)]


def _hover(v):
    v.advance(1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(4.0).ok
    v.advance(8.0)
    h = v.home
    assert v.set_position_target(PositionTarget(pos_enu=(h[0] + 3.0, h[1], h[2] + 4.0))).ok
    v.advance(6.0)


def _hover_rows(watched: bool):
    v, sink = _vehicle()
    v.watch_periods = watched
    _hover(v)
    at = (v.time_s, v.loop.state.as_array())    # a boundary: its row comes with the next tick
    v.advance(v.control_dt)
    v.onboard_log.close()
    return sink.rows(), v, at


def test_a_row_is_the_same_whichever_way_time_was_cut():
    a, _, (t, x) = _hover_rows(True)
    b, _, _ = _hover_rows(False)
    assert len(a) == len(b) > 600
    assert np.array_equal(a, b, equal_nan=True)          # bit for bit: kernel rows = the navigation tick's
    # and a row is the flight's state at its instant (the last boundary: the last row)
    assert a[-1, LR.T] == pytest.approx(t)
    assert np.array_equal(a[-1, LR.X:LR.X + Lx.X.SIZE], x)


def test_logging_does_not_change_the_flight():
    _, logged, _ = _hover_rows(True)
    v = build_vehicle(controller="adrc", seed=1)
    _hover(v)
    v.advance(v.control_dt)
    assert np.array_equal(logged.loop.state.as_array(), v.loop.state.as_array())


def test_a_failed_log_is_the_vehicles_storage_fault_with_one_statustext_and_the_flight_goes_on():
    v, sink = _vehicle()
    v.advance(1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(4.0).ok
    v.advance(2.0)
    v.drain_events()
    sink.failure, sink.failures = "00000001.BIN: No space left on device", 1
    v.advance(2.0)
    texts = [e.text for e in v.drain_events() if e.text]
    assert [t for t in texts if "Logging stopped" in t] == \
        ["Logging stopped: 00000001.BIN: No space left on device; the flight goes on"]
    assert v.storage_faults[FAULT] == "00000001.BIN: No space left on device"
    n = len(sink.rows())
    v.advance(2.0)
    assert len(sink.rows()) == n                           # nothing more recorded for the dead log
    assert v.armed and v.flight.phase in ("takeoff", "hold") and not v.landed
    sink.failure = None                                    # a log that opens again clears the fault
    v.advance(0.1)
    assert FAULT not in v.storage_faults
