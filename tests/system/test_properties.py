"""Property-based tests (hypothesis) of the hardening of issue 10: generated configurations, mission
files and MAVLink commands.

* A configuration is loaded or refused with a ConfigError, never anything else; what loads is finite.
* A .plan / .waypoints text is read or refused with a MissionFormatError; what the validator accepts
  is finite and inside the envelope (mission.bounds).
* Whatever COMMAND_LONG / COMMAND_INT / position target a GCS sends to a hovering vehicle, every
  command gets exactly one ACK, nothing raises, and home and the navigation goal stay inside the
  envelope (no sequence of accepted commands flies it away)."""
from __future__ import annotations

import json
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot import config as cfgmod
from autopilot.sitl import build_vehicle
from gcs_bridge.core import MavlinkCore
from mission import bounds
from mission.formats import MissionFormatError, read_plan, read_wpl
from mission.validate import mission_errors
from physics.schema import ConfigError

SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**12, 10**12),
                    st.sampled_from([0, 1, -1, 0.5, 1e30, -1e30, 2**31, 500, 1000]))
scalars = st.one_of(numbers, st.booleans(), st.none(), st.text(max_size=8))
values = st.recursive(scalars, lambda c: st.one_of(st.lists(c, max_size=4),
                                                   st.dictionaries(st.text(max_size=8), c, max_size=4)),
                      max_leaves=12)
SECTION_KEYS = {
    "site": ["name", "home", "water", "polygon", "surface_alt"],
    "environment": ["preset", "wind", "current", "noise", "speed", "azimuth_deg"],
    "plant": ["cable", "vehicle", "canister", "length", "mass"],
    "sim": ["physics_hz", "control_hz", "nav_hz", "seed"],
    "params": ["RTL_ALT", "FS_GCS_ENABLE", "WPNAV_SPEED", "FENCE_ALT_MAX", "NO_SUCH"],
}
sections = st.fixed_dictionaries({}, optional={
    k: st.one_of(values, st.dictionaries(st.sampled_from(keys), values, max_size=4))
    for k, keys in SECTION_KEYS.items()})


@settings(max_examples=150, **SETTINGS)
@given(doc=sections)
def test_a_generated_config_loads_or_is_refused_with_a_config_error(doc, tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "c.yaml"
    path.write_text(json.dumps(doc, allow_nan=True).replace("NaN", ".nan").replace("-Infinity", "-.inf")
                    .replace("Infinity", ".inf"))
    try:
        cfg = cfgmod.load(path)
    except ConfigError:
        return
    assert all(math.isfinite(v) for v in cfg.site.home)
    assert all(math.isfinite(float(v)) for v in cfg.params.values())


items = st.lists(st.fixed_dictionaries({
    "command": st.sampled_from([16, 19, 20, 21, 22, 31000, 178, 177, 112, 0, 9999]),
    "frame": st.sampled_from([0, 3, 2, 6, 10]),
    "params": st.lists(st.one_of(numbers, st.none()), min_size=7, max_size=7),
}), max_size=8)


def _plan(home, its):
    return json.dumps({"fileType": "Plan", "version": 1, "mission": {
        "version": 2, "plannedHomePosition": home,
        "items": [{"type": "SimpleItem", "autoContinue": True, **it} for it in its]}}, allow_nan=True)


@settings(max_examples=200, **SETTINGS)
@given(home=st.lists(numbers, min_size=3, max_size=3), its=items)
def test_a_generated_plan_is_read_or_refused_and_what_validates_is_in_the_envelope(home, its):
    try:
        mf = read_plan(_plan(home, its))
    except MissionFormatError:
        return
    if mission_errors(mf.items):
        return
    h = mf.items[0]
    assert math.isfinite(h.x) and math.isfinite(h.y) and math.isfinite(h.z)
    for it in mf.items[1:]:
        if it.command in (16, 22) and it.frame == 3:
            assert math.isfinite(it.z) and not bounds.altitude_problem(it.z, None)


@settings(max_examples=200, **SETTINGS)
@given(rows=st.lists(st.lists(st.one_of(numbers.map(str), st.text(max_size=5)), min_size=11, max_size=13),
                     max_size=5), header=st.sampled_from(["QGC WPL 110", "QGC WPL 120", "QGC WPL", "", "x"]))
def test_generated_waypoints_text_is_read_or_refused_with_a_format_error(rows, header):
    text = header + "\n" + "".join("\t".join(r) + "\n" for r in rows)
    try:
        its = read_wpl(text)
    except MissionFormatError:
        return
    assert its and all(math.isfinite(v) for it in its for v in (it.x, it.y, it.z, it.param1, it.param2))


# ---------------------------------------------------------------------------------------- commands
COMMANDS = [mav.MAV_CMD_DO_SET_HOME, mav.MAV_CMD_DO_REPOSITION, mav.MAV_CMD_DO_CHANGE_SPEED,
            mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, mav.MAV_CMD_DO_SET_MODE,
            mav.MAV_CMD_NAV_LAND, mav.MAV_CMD_MISSION_START, mav.MAV_CMD_DO_SET_MISSION_CURRENT,
            mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAV_CMD_REQUEST_MESSAGE, 31337]
f32 = st.one_of(st.floats(width=32, allow_nan=True, allow_infinity=True),
                st.sampled_from([0.0, 1.0, -1.0, -2.0, 4.0, 1e30, -1e30, 1e9, -1e9]))


@pytest.fixture(scope="module")
def hovering():
    v = build_vehicle(seed=0, sensors="ideal")
    core = MavlinkCore(v, sysid=1, origin=v.origin)
    enc = mav.MAVLink(None, 255, 190)
    wall = [1000.0]

    def send(msg):
        wall[0] += 0.01   # within the per-peer budget
        core.receive(msg.pack(enc), "gcs", wall[0], v.time_s)
        parser = mav.MAVLink(None)
        return [m for _, f in core.poll(wall[0], v.time_s) for m in parser.parse_buffer(f) or []]
    while not v.prearm_ok():
        v.advance(0.1)
    lat, lon, _ = v.origin.to_geodetic(0.0, 0.0, 0.0)
    send(enc.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0))
    send(enc.command_long_encode(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    send(enc.command_long_encode(1, 1, mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 5))
    v.advance(10.0)
    return v, core, enc, send, (lat, lon)


@settings(max_examples=150, **SETTINGS)
@given(cmd=st.sampled_from(COMMANDS), p=st.lists(f32, min_size=7, max_size=7), as_int=st.booleans(),
       frame=st.sampled_from([0, 3, 5, 6, 1, 8]), near=st.booleans())
def test_any_command_gets_one_ack_and_leaves_home_and_goal_inside_the_envelope(hovering, cmd, p, as_int, frame, near):
    v, core, enc, send, (lat, lon) = hovering
    if near:   # a position near the origin, so that the altitude is what is tested
        p[4], p[5] = lat, lon
    errors = core.stats["handler_errors"]
    if as_int:
        x = int(p[4] * 1e7) if math.isfinite(p[4]) and abs(p[4]) <= 214 else 0
        y = int(p[5] * 1e7) if math.isfinite(p[5]) and abs(p[5]) <= 214 else 0
        msg = enc.command_int_encode(1, 1, frame, cmd, 0, 0, p[0], p[1], p[2], p[3], x, y, p[6])
    else:
        msg = enc.command_long_encode(1, 1, cmd, 0, *p)
    got = send(msg)
    acks = [m for m in got if m.get_type() == "COMMAND_ACK" and m.command == cmd]
    assert len(acks) == 1
    assert core.stats["handler_errors"] == errors
    assert not bounds.home_problem(v.home)
    if v.shaper.vel_goal is None:
        assert not bounds.target_problem(tuple(float(g) for g in v.shaper.goal), v.home, v.params)
    v.advance(0.2)
