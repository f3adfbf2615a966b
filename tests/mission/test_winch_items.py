"""DO_WINCH as ArduCopter reads it (mission.winch, the one reading for the command and the mission
item): the refusals name the field, the value and why; a mission item is refused at upload without a
winch (WINCH_TYPE 0) and queued in mission order as the vehicle's action."""
from __future__ import annotations

import math

import pytest
from hypothesis import given, settings, strategies as st

from autopilot.params import ParamStore
from mission import winch as W
from mission.executor import MissionExecutor
from mission.items import Cmd, Frame
from mission.validate import mission_errors
from mission_helpers import FRAME, mk
from mission_toy import Toy

M = dict(frame=Frame.MISSION)
NAN = math.nan


@pytest.mark.parametrize("p, want", [
    ((1, 0, NAN, NAN), W.WinchRequest(W.RELAXED)),                     # MAVSDK sends the unused as NaN
    ((0, 1, 4.5, 0), W.WinchRequest(W.RELATIVE_LENGTH_CONTROL, 4.5, 0.0)),
    ((1, 1, -2.0, 0.3), W.WinchRequest(W.RELATIVE_LENGTH_CONTROL, -2.0, 0.3)),
    ((1, 2, NAN, -0.5), W.WinchRequest(W.RATE_CONTROL, 0.0, -0.5)),   # negative winds in (ArduPilot's sign)
])
def test_arducopters_reading(p, want):
    assert W.parse(*p) == want


@pytest.mark.parametrize("p, words", [
    ((2, 0, 0, 0), "instance (param1) 2 must be 0 or 1"),
    ((NAN, 0, 0, 0), "instance (param1) nan"),
    ((1, 5, 0, 0), "action (param2) HOLD is not supported here"),
    ((1, 12, 0, 0), "action (param2) 12 is not a WINCH_ACTIONS value"),
    ((1, NAN, 0, 0), "action (param2) nan is not a WINCH_ACTIONS value"),
    ((1, 1.5, 0, 0), "action (param2) 1.5 is not a WINCH_ACTIONS value"),
    ((1, 1, NAN, 0), "length (param3) nan m is not a finite number"),
    ((1, 1, math.inf, 0), "length (param3) inf m"),
    ((1, 1, 2.0, -0.5), "rate (param4) -0.5 m/s must be 0 (WINCH_RATE_MAX) or a positive speed limit"),
    ((1, 1, 2.0, NAN), "rate (param4) nan m/s must be 0"),
    ((1, 2, 0, NAN), "rate (param4) nan m/s is not a finite number"),
])
def test_refusals_name_the_field_and_the_value(p, words):
    r = W.parse(*p)
    assert isinstance(r, str) and r.startswith("DO_WINCH: ") and words in r, r


def test_the_winch_component_takes_more_actions():
    assert W.parse(1, W.LOAD_PAYLOAD, NAN, NAN, W.COMPONENT_ACTIONS) == W.WinchRequest(W.LOAD_PAYLOAD)
    assert "not supported here" in W.parse(1, W.LOAD_PAYLOAD, NAN, NAN)          # the autopilot's: no
    assert "DELIVER is not supported" in W.parse(1, W.DELIVER, 0, 0, W.COMPONENT_ACTIONS)


def _mission(*winch):
    return mk((Cmd.NAV_TAKEOFF, dict(z=8)),
              *[(Cmd.DO_WINCH, dict(param1=1, param2=a, param3=length, param4=rate, **M)) for a, length, rate in winch],
              (Cmd.NAV_WAYPOINT, dict(east=10.0, z=8)))


def test_a_mission_item_needs_a_winch():
    m = _mission((1, 3.0, 0.0))
    errs = mission_errors(m)                 # WINCH_TYPE 0 (the table's default)
    assert [(e.seq, e.field) for e in errs] == [(2, "command")] and "no winch (WINCH_TYPE 0)" in errs[0].reason
    assert mission_errors(m, {"WINCH_TYPE": 1}) == []


@pytest.mark.parametrize("a, length, rate, field", [(7, 0, 0, "param2"), (1, NAN, 0, "param3"),
                                                    (1, 2.0, -1.0, "param4"), (2, 0, NAN, "param4")])
def test_bad_mission_items_are_refused_at_upload_with_the_field(a, length, rate, field):
    errs = mission_errors(_mission((a, length, rate)), {"WINCH_TYPE": 1})
    assert [(e.seq, e.field) for e in errs] == [(2, field)], errs
    assert errs[0].mav_result == f"MAV_MISSION_INVALID_{field.upper()}"


def test_the_items_are_queued_as_the_vehicles_actions_in_order():
    params = ParamStore()
    ex = MissionExecutor(_mission((1, 3.0, 0.0), (2, 0.0, -0.4), (0, 0.0, 0.0)), params, FRAME)
    ex.start()
    got = []
    Toy().run(ex, t_max=300.0, stop=lambda toy, ex, cmd: got.extend(ex.drain_actions()))
    assert [(a.kind, a.value, a.seq) for a in got] == [
        ("winch", W.WinchRequest(W.RELATIVE_LENGTH_CONTROL, 3.0, 0.0), 2),
        ("winch", W.WinchRequest(W.RATE_CONTROL, 0.0, -0.4), 3), ("winch", W.WinchRequest(W.RELAXED), 4)]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=4, max_size=4),
       st.booleans())
def test_any_four_floats_are_a_request_or_a_reason_never_a_crash(p, component):
    r = W.parse(*p, W.COMPONENT_ACTIONS if component else W.ARDUPILOT_ACTIONS)
    if isinstance(r, str):
        assert r.startswith("DO_WINCH: ") and "(param" in r
    else:
        assert r.action in (W.COMPONENT_ACTIONS if component else W.ARDUPILOT_ACTIONS)
        assert math.isfinite(r.length) and math.isfinite(r.rate)
