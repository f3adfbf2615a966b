"""The winch on the wire (gcs_bridge/winch.py) in front of the real vehicle with a drum: DO_WINCH to the
autopilot (ArduCopter's three actions, COMMAND_LONG and COMMAND_INT) and to the winch component
(MAV_COMP_ID_WINCH: its HEARTBEAT, its own ACK, the actions MAVSDK's plugin sends), WINCH_STATUS's
fields and flags, the refusals (ACK + STATUSTEXT); without a winch none of it."""
from __future__ import annotations

import math

import pytest
from conftest import MemGcs
from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from gcs_bridge import convert as C
from gcs_bridge.core import MavlinkCore
from gcs_bridge.outbox import REPEAT_S

NAN = math.nan
WINCH = mav.MAV_COMP_ID_WINCH
DO_WINCH = mav.MAV_CMD_DO_WINCH


def _gcs(tmp_path, winch=True, params=""):
    tmp_path.mkdir(parents=True, exist_ok=True)
    cfg = tmp_path / "w.yaml"
    cfg.write_text(("plant:\n  winch: {enabled: 1, max_length: 12.0}\n" if winch else "") + params)
    v = build_vehicle(str(cfg) if winch or params else None, seed=1, state_dir=tmp_path / "state")
    return MemGcs(MavlinkCore(v, sysid=1, origin=v.origin), v), v


def _status(gcs, timeout=3.0):
    """The next WINCH_STATUS from now on."""
    gcs.pending.clear()
    return gcs.wait(lambda m: m.get_type() == "WINCH_STATUS", timeout)


def _hover(gcs, v):
    gcs.step(0.1, 15)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(8.0).ok
    gcs.step(0.1, 120)


def test_the_winch_component_heartbeats_and_winch_status_streams(tmp_path):
    gcs, v = _gcs(tmp_path)
    gcs.step(0.1, 25)
    hb = [m for m in gcs.received if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == WINCH]
    assert len(hb) >= 2 and hb[0].type == mav.MAV_TYPE_WINCH and hb[0].autopilot == mav.MAV_AUTOPILOT_INVALID
    ws = [m for m in gcs.received if m.get_type() == "WINCH_STATUS"]
    assert 4 <= len(ws) <= 6 and all(m.get_srcComponent() == 1 for m in ws)     # 2 Hz, from the autopilot
    w = ws[-1]
    assert w.line_length == pytest.approx(0.25) and w.speed == 0.0 and math.isnan(w.voltage) and \
        math.isnan(w.current) and w.temperature == 32767
    assert w.status == mav.MAV_WINCH_STATUS_HEALTHY | mav.MAV_WINCH_STATUS_FULLY_RETRACTED   # relaxed, braked
    assert w.time_usec == pytest.approx(v.time_s * 1e6, abs=2e5)


def test_do_winch_to_the_autopilot_and_to_the_winch_component(tmp_path):
    gcs, v = _gcs(tmp_path)
    _hover(gcs, v)
    tension = v.telemetry().winch.tension
    # ArduCopter's way: COMMAND_LONG to the autopilot, RATE_CONTROL 0.5 m/s out
    ack = gcs.command(DO_WINCH, 1, 2, NAN, 0.5)
    assert ack.result == mav.MAV_RESULT_ACCEPTED and ack.get_srcComponent() == 1
    gcs.step(0.1, 20)
    w = _status(gcs)
    assert w.speed == pytest.approx(0.5, abs=1e-4) and w.line_length > 0.8
    assert w.status & mav.MAV_WINCH_STATUS_MOVING and w.status & mav.MAV_WINCH_STATUS_CLUTCH_ENGAGED
    assert not w.status & mav.MAV_WINCH_STATUS_FULLY_RETRACTED
    assert w.tension == pytest.approx(C.newton_to_kgf(tension), rel=0.1)             # kg of force (~0.1 kg)
    # COMMAND_INT to the autopilot: RELAXED
    gcs.send(gcs.mav.command_int_encode(1, 1, mav.MAV_FRAME_MISSION, DO_WINCH, 0, 0, 1, 0, NAN, NAN, 0, 0, 0))
    ack = gcs.wait_type("COMMAND_ACK", command=DO_WINCH)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    gcs.step(0.1, 10)
    w = _status(gcs)
    assert w.speed == 0.0 and not w.status & (mav.MAV_WINCH_STATUS_MOVING | mav.MAV_WINCH_STATUS_CLUTCH_ENGAGED)
    # MAVSDK's way: to the winch component, which answers itself; RETRACT reels the line fully in
    ack = gcs.command(DO_WINCH, 1, 6, NAN, NAN, target_component=WINCH)
    assert ack.result == mav.MAV_RESULT_ACCEPTED and ack.get_srcComponent() == WINCH
    gcs.step(0.1, 60)
    w = _status(gcs)
    assert w.status & mav.MAV_WINCH_STATUS_FULLY_RETRACTED and w.line_length == pytest.approx(0.25, abs=0.006)
    assert not v.winch.busy and v.telemetry().winch.rate_desired == 0.0     # stopped at the drum's end
    # ... and the component refuses what it does not do, the autopilot what ArduCopter's does not
    ack = gcs.command(DO_WINCH, 1, 4, NAN, NAN, target_component=WINCH)
    assert ack.result == mav.MAV_RESULT_DENIED and ack.get_srcComponent() == WINCH
    ack = gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, target_component=WINCH)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED and ack.get_srcComponent() == WINCH and v.armed
    n = len(gcs.received)
    ack = gcs.command(DO_WINCH, 1, 6, NAN, NAN)
    assert ack.result == mav.MAV_RESULT_DENIED and ack.get_srcComponent() == 1
    gcs.step(0.1, 3)
    assert any("action (param2) RETRACT is not supported here" in t for t in gcs.texts(n)), gcs.texts(n)


@pytest.mark.parametrize("p, result, words", [
    ((1, 1, 30.0, 0), mav.MAV_RESULT_DENIED, "beyond the drum (0.25..12 m)"),
    ((1, 2, NAN, NAN), mav.MAV_RESULT_DENIED, "rate (param4) nan m/s is not a finite number"),
    ((1, 1, 2.0, -0.5), mav.MAV_RESULT_DENIED, "rate (param4) -0.5 m/s must be 0"),
    ((1, 11, 0, 0), mav.MAV_RESULT_DENIED, "action (param2) 11 is not a WINCH_ACTIONS value"),
    ((3, 2, 0, 0.5), mav.MAV_RESULT_DENIED, "instance (param1) 3 must be 0 or 1"),
])
def test_bad_do_winch_is_refused_with_the_reason(tmp_path, p, result, words):
    gcs, v = _gcs(tmp_path)
    gcs.step(0.1, 5)
    for comp in (1, WINCH):
        n = len(gcs.received)
        ack = gcs.command(DO_WINCH, *p, target_component=comp)
        assert ack.result == result and ack.get_srcComponent() == comp
        gcs.step(0.1, 3)
        assert any(words in t for t in gcs.texts(n)), gcs.texts(n)
        gcs.step(REPEAT_S, 1)        # (the same reason is said once per REPEAT_S)
    assert v.telemetry().winch.line_length == pytest.approx(0.25) and v.telemetry().winch.mode == "relaxed"


def test_without_a_winch_there_is_none_on_the_wire(tmp_path):
    """The default vehicle (no drum): no WINCH_STATUS (not even after REQUEST_DATA_STREAM ALL), no winch
    component (its commands are not answered), DO_WINCH to the autopilot FAILED with the reason."""
    gcs, v = _gcs(tmp_path, winch=False)
    gcs.send(gcs.mav.request_data_stream_encode(1, 1, mav.MAV_DATA_STREAM_ALL, 4, 1))
    gcs.step(0.1, 25)
    assert "WINCH_STATUS" not in gcs.core.streams.intervals or gcs.core.streams.intervals["WINCH_STATUS"] == 0
    assert not [m for m in gcs.received if m.get_type() == "WINCH_STATUS" or m.get_srcComponent() == WINCH]
    n = len(gcs.received)
    ack = gcs.command(DO_WINCH, 1, 2, NAN, 0.5)
    assert ack.result == mav.MAV_RESULT_FAILED
    gcs.step(0.1, 3)
    assert any("no winch fitted" in t for t in gcs.texts(n)), gcs.texts(n)
    assert gcs.command(DO_WINCH, 1, 2, NAN, 0.5, target_component=WINCH) is None
    for c in (mav.MAV_CMD_REQUEST_MESSAGE, mav.MAV_CMD_SET_MESSAGE_INTERVAL):
        n = len(gcs.received)
        assert gcs.command(c, mav.MAVLINK_MSG_ID_WINCH_STATUS, 500000).result == mav.MAV_RESULT_FAILED
        gcs.step(0.1, 3)
        assert "WINCH_STATUS: not available on this vehicle (no winch fitted)" in gcs.texts(n)
        gcs.step(REPEAT_S, 1)
    assert not [m for m in gcs.received if m.get_type() == "WINCH_STATUS"]
    # the drum fitted, WINCH_TYPE 0: the same for the GCS
    gcs, v = _gcs(tmp_path / "off", params="params: {WINCH_TYPE: 0}\n")
    gcs.step(0.1, 25)
    assert not [m for m in gcs.received if m.get_type() == "WINCH_STATUS" or m.get_srcComponent() == WINCH]
    assert gcs.command(DO_WINCH, 1, 2, NAN, 0.5).result == mav.MAV_RESULT_FAILED
    assert gcs.command(DO_WINCH, 1, 2, NAN, 0.5, target_component=WINCH) is None


def test_tension_goes_out_in_kg_of_force():
    assert C.newton_to_kgf(9.80665) == pytest.approx(1.0, rel=1e-12)
    assert C.newton_to_kgf(0.0) == 0.0 and math.isnan(C.newton_to_kgf(NAN))


def test_a_retried_length_command_pays_out_once(tmp_path):
    """MAVSDK retries an unanswered command with confirmation 1, 2 ...: the same DO_WINCH (bit for bit)
    from the same GCS within 5 s is answered from memory, so a relative length is not paid out twice."""
    gcs, v = _gcs(tmp_path)
    _hover(gcs, v)
    assert gcs.command(DO_WINCH, 1, 1, 1.0, 0, target_component=WINCH).result == mav.MAV_RESULT_ACCEPTED
    ack = gcs.command(DO_WINCH, 1, 1, 1.0, 0, target_component=WINCH, confirmation=1)
    assert ack.result == mav.MAV_RESULT_ACCEPTED and ack.get_srcComponent() == WINCH
    gcs.step(0.1, 60)
    assert v.telemetry().winch.length_desired == pytest.approx(1.25) and \
        v.telemetry().winch.line_length == pytest.approx(1.25, abs=0.01)
