"""The vehicle's winch (autopilot.winch, ArduPilot's AP_Winch): DO_WINCH's length control (WINCH_POS_P
times the error within WINCH_RATE_MAX), rate control, RELAXED, the refusals, WINCH_TYPE and the
configuration's drum, a stall against the drum's torque limit, DO_WINCH as a mission item in AUTO."""
from __future__ import annotations

import math

import pytest
from pymavlink import DFReader

from autopilot import config as cfgmod
from autopilot.modes import Mode
from autopilot.params import ParamError
from autopilot.sitl import build_vehicle
from mission.items import Cmd, Frame, MissionItem
from physics.schema import ConfigError
from slung_sitl.run import attach_onboard_log, detach_onboard_log

NAN = math.nan
RELAXED, LENGTH, RATE = 0, 1, 2


def _vehicle(tmp_path, winch="{enabled: 1, max_length: 12.0}", params=""):
    tmp_path.mkdir(parents=True, exist_ok=True)
    cfg = tmp_path / "winch.yaml"
    cfg.write_text(f"plant:\n  winch: {winch}\n" + (f"params: {params}\n" if params else ""))
    return build_vehicle(str(cfg), seed=1, state_dir=tmp_path / "state")


def _hover(v, alt=8.0):
    v.advance(1.5)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(alt).ok
    v.advance(12.0)


def _fly(v, seconds, dt=0.02):
    """(t, line length, line speed, status) every ``dt`` s for ``seconds``."""
    out = []
    for _ in range(int(round(seconds / dt))):
        v.advance(dt)
        w = v.telemetry().winch
        out.append((v.time_s, w.line_length, w.line_speed, w))
    return out


def _texts(v):
    return [e.text for e in v.drain_events() if e.kind == "statustext"]


@pytest.mark.parametrize("pos_p", [1.0, 2.0])
def test_length_control_pays_out_at_winch_rate_max_then_closes_at_winch_pos_p(tmp_path, pos_p):
    """+3 m at WINCH_RATE_MAX 0.5 m/s: the line never runs faster than 0.5 m/s, the last of the error
    closes at the slow pole of WINCH_POS_P's loop around the drum's speed lag (tau s^2 + s + P = 0,
    tau = winch.time_constant 0.1 s: 0.16 m -> 0.02 m in ln(8)/pole s), and the drum stops and brakes
    within 1 cm of 3.25 m."""
    v = _vehicle(tmp_path)
    v.params.set("WINCH_RATE_MAX", 0.5)
    v.params.set("WINCH_POS_P", pos_p)
    _hover(v)
    assert v.telemetry().winch.line_length == pytest.approx(0.25)
    _texts(v)
    assert v.do_winch(1, LENGTH, 3.0, 0).ok
    assert "Winch: lowering  3.0m to  3.2m" in _texts(v)          # ArduPilot's words ("%4.1fm")
    run = _fly(v, 12.0)
    assert max(s for _, _, s, _ in run) == pytest.approx(0.5, abs=1e-6)
    t04 = next(t for t, L, _, _ in run if 3.25 - L < 0.16)
    t005 = next(t for t, L, _, _ in run if 3.25 - L < 0.02)
    tau = 0.1
    pole = (1.0 - math.sqrt(1.0 - 4.0 * tau * pos_p)) / (2.0 * tau)
    assert t005 - t04 == pytest.approx(math.log(8.0) / pole, abs=0.08), t005 - t04
    w = run[-1][3]
    assert abs(w.line_length - 3.25) < 0.01 and not w.moving and w.mode == "position"
    # a speed limit of its own (param4): 0.2 m/s back in
    assert v.do_winch(1, LENGTH, -1.0, 0.2).ok
    run = _fly(v, 3.0)
    assert min(s for _, _, s, _ in run) == pytest.approx(-0.2, abs=1e-6)


def test_rate_control_relaxed_and_the_rate_limit(tmp_path):
    v = _vehicle(tmp_path)
    v.params.set("WINCH_RATE_MAX", 0.6)
    _hover(v)
    _texts(v)
    assert v.do_winch(0, RATE, NAN, 2.0).ok                    # limited, as AP_Winch::set_desired_rate
    assert "Winch: rate 2 m/s limited to WINCH_RATE_MAX 0.6 m/s" in _texts(v)
    run = _fly(v, 3.0)
    assert run[-1][2] == pytest.approx(0.6, abs=1e-6) and run[-1][3].moving and run[-1][3].driven
    assert v.do_winch(1, RATE, NAN, -0.3).ok                   # negative reels in
    run = _fly(v, 2.0)
    assert run[-1][2] == pytest.approx(-0.3, abs=1e-6)
    assert v.do_winch(1, RELAXED, NAN, NAN).ok                 # the motor stops driving; the drum brakes
    run = _fly(v, 1.0)
    w = run[-1][3]
    assert w.line_speed == 0.0 and not w.moving and not w.driven and w.mode == "relaxed"
    assert run[-1][1] == run[-10][1]


def test_bad_input_is_refused_with_the_reason_and_changes_nothing(tmp_path):
    v = _vehicle(tmp_path)
    _hover(v, 6.0)
    for p, code, words in [((1, LENGTH, 20.0, 0), "denied", "length 20.25 m (0.25 m +20 m) beyond the drum (0.25..12 m)"),
                           ((1, LENGTH, -0.5, 0), "denied", "beyond the drum"),
                           ((1, RATE, 0, NAN), "denied", "rate (param4) nan m/s is not a finite number"),
                           ((1, LENGTH, 1.0, -1.0), "denied", "rate (param4) -1 m/s must be 0"),
                           ((1, 9, 0, 0), "denied", "action (param2) LOAD_PAYLOAD is not supported here"),
                           ((1, 42, 0, 0), "denied", "action (param2) 42 is not a WINCH_ACTIONS value"),
                           ((4, RATE, 0, 0.2), "denied", "instance (param1) 4 must be 0 or 1")]:
        r = v.do_winch(*p)
        assert not r.ok and r.code == code and words in r.reason, (p, r)
    run = _fly(v, 1.0)
    assert run[-1][1] == pytest.approx(0.25) and not run[-1][3].moving
    assert v.do_winch(1, RATE, 0, 0.3).ok
    _fly(v, 1.0)
    v.params.set("WINCH_TYPE", 0)           # the drum is there, the GCS's winch is not: it stops (braked)
    v.advance(1.0)
    assert v.loop.plant.outputs(v.loop.state).winch_braked and v.loop.plant.winch_rate == 0.0
    r = v.do_winch(1, RATE, 0, 0.2)
    assert not r.ok and r.code == "failed" and "WINCH_TYPE 0" in r.reason
    v.advance(0.02)                  # (the next navigation tick's snapshot)
    assert v.telemetry().winch is None


def test_winch_type_follows_the_configurations_drum(tmp_path):
    v = build_vehicle(state_dir=tmp_path / "a")                # the default: no drum
    assert v.winch is None and v.params["WINCH_TYPE"] == 0 and v.telemetry().winch is None
    with pytest.raises(ParamError, match="WINCH_TYPE 1: no winch fitted"):
        v.params.set("WINCH_TYPE", 1)
    r = v.do_winch(1, RATE, 0, 0.2)
    assert not r.ok and r.code == "failed" and "no winch fitted" in r.reason
    cfg = tmp_path / "c.yaml"
    cfg.write_text("params: {WINCH_TYPE: 2}\n")
    with pytest.raises(ConfigError, match="params.WINCH_TYPE 2: no winch fitted"):
        cfgmod.load(str(cfg))
    assert _vehicle(tmp_path / "b").params["WINCH_TYPE"] == 1   # a drum: the autopilot's winch
    off = _vehicle(tmp_path / "d", params="{WINCH_TYPE: 0}")
    assert off.params["WINCH_TYPE"] == 0 and off.telemetry().winch is None


def test_a_stall_reeling_in_stops_the_drum_and_says_so(tmp_path):
    """Reeling in against more than the drum's torque limit (winch.max_tension 0.5 N under a canister
    that pulls ~1 N): the drum stalls, the controller stops it (rate 0, braked) with a WARNING, and the
    next command moves it again."""
    v = _vehicle(tmp_path, winch="{enabled: 1, max_length: 12.0, max_tension: 0.5}")
    _hover(v)
    assert v.do_winch(1, LENGTH, 2.0, 0).ok
    _fly(v, 6.0)
    _texts(v)
    assert v.do_winch(1, LENGTH, -1.5, 0).ok
    run = _fly(v, 1.0)
    texts = _texts(v)
    assert any(t.startswith("Winch: stalled reeling in at") and "(limit 0.5 N)" in t for t in texts), texts
    w = run[-1][3]
    assert w.mode == "rate" and w.rate_desired == 0.0 and not w.moving and run[-1][1] > 2.2
    assert not w.healthy                                        # (until the next command)
    assert v.do_winch(1, LENGTH, 1.0, 0).ok                     # paying out is not torque-limited
    run = _fly(v, 2.0)
    assert run[-1][1] > w.line_length + 0.5 and run[-1][3].healthy


def test_do_winch_as_a_mission_item_in_auto(tmp_path):
    """Take-off to 8 m, DO_WINCH +3 m, a waypoint 10 m east: the drum pays out while the vehicle flies,
    as ArduCopter's do_winch starts the winch and goes on; the onboard log has the item as a CMD."""
    v = _vehicle(tmp_path)
    sink = attach_onboard_log(v, tmp_path / "logs")
    o = v.origin
    lat, lon, _ = o.to_geodetic(10.0, 0.0, 0.0)
    items = [MissionItem(0, Cmd.NAV_WAYPOINT, Frame.GLOBAL, x=o.lat0, y=o.lon0, z=o.alt0),
             MissionItem(1, Cmd.NAV_TAKEOFF, Frame.GLOBAL_RELATIVE_ALT, z=8.0),
             MissionItem(2, Cmd.DO_WINCH, Frame.MISSION, param1=1, param2=LENGTH, param3=3.0),
             MissionItem(3, Cmd.NAV_WAYPOINT, Frame.GLOBAL_RELATIVE_ALT, x=lat, y=lon, z=8.0),
             MissionItem(4, Cmd.NAV_LOITER_UNLIM, Frame.GLOBAL_RELATIVE_ALT, x=lat, y=lon, z=8.0)]
    assert v.set_mission(items).ok
    v.advance(1.5)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.set_mode(Mode.AUTO).ok
    for _ in range(400):
        v.advance(0.1)
        if v.telemetry().mission_current == 4:
            break
    w = v.telemetry().winch
    assert v.telemetry().mission_current == 4 and w.length_desired == pytest.approx(3.25)
    _fly(v, 6.0)
    assert abs(v.telemetry().winch.line_length - 3.25) < 0.01
    detach_onboard_log(v, sink)
    r = DFReader.DFReader_binary(str(tmp_path / "logs" / "00000001.BIN"))
    cmds = []
    while (m := r.recv_msg()) is not None:
        if m.get_type() == "CMD":
            cmds.append((m.CNum, m.CId, m.Prm1, m.Prm2, m.Prm3))
    assert (2, 42600, 1.0, 1.0, 3.0) in cmds, cmds
