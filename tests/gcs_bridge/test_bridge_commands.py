"""The command receiver: every command ACKed once, the vehicle calls it makes, retries; first through
the router (a GCS in memory), then the service alone with its clock fired by hand."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.modes import Mode
from conftest import as_received, drained
from gcs_bridge import identity
from gcs_bridge.commands import RETRY_WINDOW_S, CommandService, result_code
from mission.status import Result


def test_every_command_is_acked_unknown_unsupported(gcs):
    ack = gcs.command(31337)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED
    gcs.send(gcs.mav.command_int_encode(1, 1, 0, 31337, 0, 0, 0, 0, 0, 0, 0, 0, 0))
    assert gcs.wait_type("COMMAND_ACK", command=31337).result == mav.MAV_RESULT_UNSUPPORTED
    # commands for another system are not ours to answer
    gcs.send(gcs.mav.command_long_encode(7, 1, 31337, 0, 0, 0, 0, 0, 0, 0, 0))
    assert gcs.wait_type("COMMAND_ACK", timeout=0.3) is None
    # the canister answers for itself
    ack = gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, target_component=identity.LOAD_COMPID,
                      target_system=1 + identity.LOAD_SYSID_OFFSET)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED and ack.get_srcComponent() == identity.LOAD_COMPID


def test_guided_arm_takeoff_land(gcs, vehicle):
    ack = gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack.result == mav.MAV_RESULT_ACCEPTED  # STABILIZE is armable in the fake
    gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    ack = gcs.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5)
    assert ack.result == mav.MAV_RESULT_DENIED
    assert any(m.get_type() == "STATUSTEXT" and "GUIDED" in m.text for m in gcs.received)
    ack = gcs.command(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    hb = gcs.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and m.custom_mode == 4)
    assert hb is not None
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mav.MAV_RESULT_ACCEPTED
    hb = gcs.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1
                  and m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
    assert hb is not None
    assert gcs.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5).result == mav.MAV_RESULT_ACCEPTED
    assert vehicle.calls[-1] == ("takeoff", 5.0)
    m = gcs.wait(lambda m: m.get_type() == "GLOBAL_POSITION_INT" and m.get_srcComponent() == 1
                 and m.relative_alt > 4900, timeout=10)
    assert m is not None
    ess = gcs.wait_type("EXTENDED_SYS_STATE")
    assert ess.landed_state == mav.MAV_LANDED_STATE_IN_AIR
    assert gcs.command(mav.MAV_CMD_NAV_LAND).result == mav.MAV_RESULT_ACCEPTED
    hb = gcs.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and m.custom_mode == 9)
    assert hb is not None
    hb = gcs.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1
                  and not m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED, timeout=15)
    assert hb is not None


def test_force_arm_and_set_mode_message(gcs, vehicle):
    vehicle.armable = False
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mav.MAV_RESULT_DENIED
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196).result == mav.MAV_RESULT_ACCEPTED
    assert vehicle.calls[-1] == ("arm", True)
    gcs.send(gcs.mav.set_mode_encode(1, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6))
    ack = gcs.wait_type("COMMAND_ACK", command=mav.MAVLINK_MSG_ID_SET_MODE)
    assert ack.result == mav.MAV_RESULT_ACCEPTED and vehicle.mode == Mode.RTL
    n = len(gcs.received)
    ack = gcs.command(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 14)  # FLIP
    assert ack.result == mav.MAV_RESULT_DENIED
    texts = [m.text for m in gcs.received[n:] if m.get_type() == "STATUSTEXT"]
    assert texts and texts[0].startswith("Mode change to FLIP (14) failed")     # the mode named
    ack = gcs.command(mav.MAV_CMD_DO_SET_MODE, 0, 4)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED


def test_retry_with_confirmation_is_not_executed_twice(gcs, vehicle):
    gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 4)
    n = len(vehicle.calls)
    gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 4, confirmation=1)
    assert len(vehicle.calls) == n


def test_other_commands(gcs, vehicle):
    assert gcs.command(mav.MAV_CMD_DO_CHANGE_SPEED, 0, 5.0, -1).result == mav.MAV_RESULT_ACCEPTED
    assert vehicle.speed == 5.0
    assert gcs.command(mav.MAV_CMD_DO_CHANGE_SPEED, 0, 500.0).result == mav.MAV_RESULT_DENIED
    assert gcs.command(mav.MAV_CMD_DO_CHANGE_SPEED, 0, float("nan")).result == mav.MAV_RESULT_DENIED
    vehicle.pos = [3.0, 4.0, 0.0]
    assert gcs.command(mav.MAV_CMD_DO_SET_HOME, 1).result == mav.MAV_RESULT_ACCEPTED
    assert vehicle.home == (3.0, 4.0, 0.0)
    lat, lon, _ = vehicle.origin.to_geodetic(50.0, -20.0, 0.0)
    assert gcs.command(mav.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, lat, lon, vehicle.origin.alt0 + 2).result == 0
    assert vehicle.home == pytest.approx((50.0, -20.0, 2.0), abs=0.5)  # float32 degrees
    assert gcs.command(mav.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 95.0, lon, 0).result == mav.MAV_RESULT_DENIED
    assert gcs.command(mav.MAV_CMD_MISSION_START).result == mav.MAV_RESULT_DENIED
    assert gcs.command(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 3).result == mav.MAV_RESULT_DENIED
    assert gcs.command(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH).result == mav.MAV_RESULT_ACCEPTED
    assert vehicle.mode == Mode.RTL


def test_reposition_command_int(gcs, vehicle):
    gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 4)
    gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    lat, lon, _ = vehicle.origin.to_geodetic(30.0, 40.0, 0.0)
    gcs.send(gcs.mav.command_int_encode(1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_CMD_DO_REPOSITION,
                                        0, 0, -1, 0, 0, 90.0, round(lat * 1e7), round(lon * 1e7), 12.0))
    ack = gcs.wait_type("COMMAND_ACK", command=mav.MAV_CMD_DO_REPOSITION)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    call = vehicle.calls[-1]
    assert call[0] == "reposition"
    assert call[1] == pytest.approx((30.0, 40.0, 12.0), abs=0.02)
    assert call[2] == pytest.approx(0.0, abs=1e-9)  # yaw 90 deg (east) = psi 0


# ------------------------------------------------------------------------------ the service alone
@pytest.fixture
def commands(vehicle, outbox, snapshot):
    return CommandService(vehicle, outbox, snapshot, vehicle.origin, 1, 1, identity.load_sysid_for(1),
                          identity.LOAD_COMPID)


def _long(gcs_enc, cmd, *params, confirmation=0, target=(1, 1), src=(255, 190)):
    p = list(params) + [0.0] * (7 - len(params))
    return as_received(gcs_enc.command_long_encode(*target, cmd, confirmation, *p), *src)


def _acks(outbox):
    return [(peer, m) for peer, m in drained(outbox) if m.get_type() == "COMMAND_ACK"]


def test_retry_answered_from_memory_only_within_the_window(commands, vehicle, outbox, gcs_enc):
    mode = mav.MAV_CMD_DO_SET_MODE
    commands.on_command(_long(gcs_enc, mode, 1, 4), "gcs", 100.0, 0.0)
    vehicle.mode = Mode.STABILIZE                 # so that a second execution would show
    commands.on_command(_long(gcs_enc, mode, 1, 4, confirmation=1), "gcs", 100.0 + RETRY_WINDOW_S - 0.1, 0.0)
    assert vehicle.mode == Mode.STABILIZE         # the retry was answered, not executed
    commands.on_command(_long(gcs_enc, mode, 1, 4, confirmation=1), "other", 101.0, 0.0)
    assert vehicle.mode == Mode.GUIDED            # another peer's command is its own
    vehicle.mode = Mode.STABILIZE
    commands.on_command(_long(gcs_enc, mode, 1, 4, confirmation=2), "gcs", 100.0 + RETRY_WINDOW_S + 0.1, 0.0)
    assert vehicle.mode == Mode.GUIDED            # too late to be a retry: executed
    acks = _acks(outbox)
    assert [(p, a.result) for p, a in acks] == [("gcs", 0), ("gcs", 0), ("other", 0), ("gcs", 0)]
    assert all((a.target_system, a.target_component) == (255, 190) for _, a in acks)


def test_registered_handler_gets_one_shape_and_follow_ups_go_after_the_ack(commands, outbox, gcs_enc):
    got = []

    def handler(cmd):
        got.append(cmd)
        cmd.after.append(lambda: outbox.statustext("after"))
        return Result(True, code="in_progress")
    commands.register(31010, handler)
    commands.on_command(_long(gcs_enc, 31010, 1, 2, 3, 4, 47.5, 8.5, 12.0, confirmation=0), "gcs", 5.0, 7.0)
    commands.on_command(as_received(gcs_enc.command_int_encode(
        1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 31010, 0, 0, 1, 2, 3, 4, 475000000, 85000000, 12.0)), "gcs", 6.0, 8.0)
    lng, cint = got
    assert lng.p == pytest.approx([1, 2, 3, 4, 47.5, 8.5, 12.0]) and lng.frame is None and not lng.is_int
    assert cint.p[4:] == [475000000.0, 85000000.0, 12.0] and cint.frame == mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert cint.lat_lon_alt() == pytest.approx((47.5, 8.5, 12.0))
    assert (lng.peer, lng.src_system, lng.wall_time, lng.sim_time) == ("gcs", 255, 5.0, 7.0)
    out = [m.get_type() for _, m in drained(outbox)]
    assert out == ["COMMAND_ACK", "STATUSTEXT"] * 2


def test_a_failing_handler_is_acked_failed_with_a_reason(commands, vehicle, outbox, gcs_enc):
    def boom(**kw):
        raise RuntimeError("boom")
    vehicle.arm = boom
    commands.on_command(_long(gcs_enc, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1), "gcs", 1.0, 0.0)
    msgs = drained(outbox)
    assert [m.get_type() for _, m in msgs] == ["STATUSTEXT", "COMMAND_ACK"]
    assert "internal error" in msgs[0][1].text and msgs[1][1].result == mav.MAV_RESULT_FAILED
    assert outbox.stats["handler_errors"] == 1


def test_addressing(commands, vehicle, outbox, gcs_enc):
    commands.on_command(_long(gcs_enc, 31337, target=(1, 2)), "gcs", 1.0, 0.0)      # another component
    commands.on_command(_long(gcs_enc, 31337, target=(2, 0)), "gcs", 1.0, 0.0)      # another system
    assert _acks(outbox) == []
    commands.on_command(_long(gcs_enc, 31337, target=(0, 0)), "gcs", 1.0, 0.0)      # broadcast
    (_, ack), = _acks(outbox)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED and ack.get_srcSystem() == 1
    load = identity.load_sysid_for(1)
    commands.on_command(_long(gcs_enc, mav.MAV_CMD_NAV_LAND, target=(load, 0)), "gcs", 1.0, 0.0)
    (_, ack), = _acks(outbox)
    assert (ack.get_srcSystem(), ack.get_srcComponent()) == (load, identity.LOAD_COMPID)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED and ("land",) not in vehicle.calls
    commands.on_set_mode(as_received(gcs_enc.set_mode_encode(0, 1, 4)), "gcs", 1.0, 0.0)   # SET_MODE needs us
    assert _acks(outbox) == [] and vehicle.mode == Mode.STABILIZE


@pytest.mark.parametrize("res, code", [
    (Result.accepted(), mav.MAV_RESULT_ACCEPTED),
    (Result(True, code="in_progress"), mav.MAV_RESULT_IN_PROGRESS),
    (Result(True, code="denied"), mav.MAV_RESULT_ACCEPTED),          # ok wins over a stray code
    (Result.denied("no"), mav.MAV_RESULT_DENIED),
    (Result.temporarily_rejected("busy"), mav.MAV_RESULT_TEMPORARILY_REJECTED),
    (Result.unsupported(), mav.MAV_RESULT_UNSUPPORTED),
    (Result(False, "x", "accepted"), mav.MAV_RESULT_FAILED),         # a refusal is never ACCEPTED
    (Result(False, "x", "invalid_param7"), mav.MAV_RESULT_FAILED),
])
def test_result_codes(res, code):
    assert result_code(res) == code


def test_a_retry_is_the_same_command_with_the_same_parameters(commands, vehicle, outbox, gcs_enc):
    """Answered from memory only when the command id, every parameter and the sender are those of the
    last command of that id (before: keyed on the id alone, a disarm after an arm and a second
    DO_REPOSITION target within 5 s were ACKed ACCEPTED and not executed)."""
    arm = mav.MAV_CMD_COMPONENT_ARM_DISARM
    commands.on_command(_long(gcs_enc, arm, 1), "gcs", 10.0, 0.0)
    assert vehicle.armed
    commands.on_command(_long(gcs_enc, arm, 0, confirmation=1), "gcs", 10.5, 0.0)
    assert not vehicle.armed                                   # a disarm after an arm: executed
    commands.on_command(_long(gcs_enc, arm, 1, confirmation=1), "gcs", 11.0, 0.0)
    assert vehicle.armed                                       # the arm again: not the disarm's retry
    n = len(vehicle.calls)
    commands.on_command(_long(gcs_enc, arm, 1, confirmation=2), "gcs", 11.5, 0.0)
    assert len(vehicle.calls) == n                             # its retry: answered from memory
    # the same command from another component of the same GCS system is its own command
    commands.on_command(_long(gcs_enc, arm, 1, confirmation=1, src=(255, 191)), "gcs", 11.7, 0.0)
    assert len(vehicle.calls) == n + 1
    # NaN parameters: a retry is recognised by its bits
    vehicle.mode = Mode.GUIDED
    vehicle.pos = [0.0, 0.0, 5.0]
    rep = mav.MAV_CMD_DO_REPOSITION
    lat, lon, _ = vehicle.origin.to_geodetic(10.0, 0.0, 0.0)
    commands.on_command(_long(gcs_enc, rep, -1, 1, 0, float("nan"), lat, lon, 5), "gcs", 20.0, 0.0)
    first = vehicle.target
    lat2, lon2, _ = vehicle.origin.to_geodetic(0.0, 30.0, 0.0)
    commands.on_command(_long(gcs_enc, rep, -1, 1, 0, float("nan"), lat2, lon2, 5, confirmation=1), "gcs", 21.0, 0.0)
    assert vehicle.target != first and vehicle.target[1] == pytest.approx(30.0, abs=0.5)   # another target: flown
    n = len(vehicle.calls)
    commands.on_command(_long(gcs_enc, rep, -1, 1, 0, float("nan"), lat2, lon2, 5, confirmation=2), "gcs", 21.5, 0.0)
    assert len(vehicle.calls) == n                             # the same one again: a retry
    assert all(a.result == mav.MAV_RESULT_ACCEPTED for _, a in _acks(outbox))
