"""The geofence (autopilot.fence) on its own and on the vehicle: which fences are present, enabled and
breached (ArduCopter 4.5's AC_Fence rules and texts), the canister's reach, the floor, the auto-enables,
DO_FENCE_ENABLE, the pre-arm reasons; the vehicle's fence and rally uploads, arming outside a fence,
and where RTL goes (the nearest rally point, RALLY_LIMIT_KM, RALLY_INCL_HOME), flown and landed there."""
from __future__ import annotations

import math

import pytest

from autopilot import fence as F
from autopilot.fence import Fence, fence_names
from autopilot.interface import PositionTarget
from autopilot.modes import Mode
from autopilot.params import ParamStore
from autopilot.sitl import build_vehicle
from mission.geofence import GeoFence, RallyPoint, Zone, numbered
from mission.items import Cmd, Frame, MissionItem
from physics.site import DEFAULT_SITE

FRAME = DEFAULT_SITE.frame
HOME = (0.0, 0.0, 0.0)


def ll(e, n):
    return FRAME.to_geodetic(e, n, 0.0)[:2]


def to_en(la, lo):
    return FRAME.to_enu(la, lo, FRAME.alt0)[:2]


def square(e0, n0, size, inclusion=True):
    return Zone(inclusion, tuple(ll(e, n) for e, n in ((e0, n0), (e0 + size, n0), (e0 + size, n0 + size),
                                                         (e0, n0 + size))))


def fence(reach=0.35, zones=(), **params):
    said = []
    f = Fence(ParamStore(overrides=params), reach=reach, say=lambda text, sev=0: said.append(text))
    if zones:
        f.load(GeoFence(numbered(zones)), to_en)
    return f, said


def test_fence_names_are_arducopters():
    assert fence_names(F.POLYGON) == "Polygon fence"
    assert fence_names(F.ALT_MAX | F.CIRCLE) == "Max Alt and Circle fences"
    assert fence_names(F.ALL) == "Max Alt, Circle, Polygon and Min Alt fences"


def test_present_enabled_and_do_fence_enable():
    f, _ = fence()
    assert (f.configured, f.present, f.active) == (7, 3, 0)          # FENCE_TYPE 7, no zones, FENCE_ENABLE 0
    f.params.set("FENCE_ENABLE", 1, persist=False)
    assert (f.enabled, f.active) == (7, 3)                            # the floor never by FENCE_ENABLE
    f.load(GeoFence(numbered((square(-50, -50, 100),))), to_en)
    assert f.active == 7
    assert f.command(0).ok and f.active == 0 and f.params["FENCE_ENABLE"] == 1   # (not persisted in the parameter)
    assert f.command(1, F.POLYGON).ok and f.active == F.POLYGON
    r = Fence(ParamStore(overrides={"FENCE_TYPE": 4}), 0.0).command(1)
    assert not r.ok and r.reason == "DO_FENCE_ENABLE: no fence to enable (FENCE_TYPE 4, no polygon uploaded)"
    assert not f.command(3).ok and not f.command(math.nan).ok
    f.params.set("FENCE_ENABLE", 0, persist=False)                    # a change of it resets the lot
    assert f.active == 0


def test_polygon_breach_with_the_canisters_reach_and_its_clearing():
    f, said = fence(zones=(square(10, -5, 10, inclusion=False),), FENCE_ENABLE=1, FENCE_TYPE=4)
    assert f.check(0.0, (5.0, 0.0, 5.0), HOME, False) is None and f.clearance == pytest.approx(5.0 - 0.35, abs=0.02)
    b = f.check(1.0, (9.7, 0.0, 5.0), HOME, False)                   # the quad 0.3 m off: the canister reaches in
    assert b.mask == F.POLYGON and b.text == "Polygon fence breached"
    assert b.what == "Polygon fence breached (inside the exclusion polygon (items 0-3) within the canister's 0.35 m reach)"
    assert f.check(1.1, (12.0, 0.0, 5.0), HOME, False) is None and f.breached == F.POLYGON   # still, not again
    assert f.check(2.0, (5.0, 0.0, 5.0), HOME, False) is None and f.breached == 0
    assert said == ["Fence breach cleared"]
    assert (f.breach_count, f.breach_time) == (1, 1.0)
    quad_only, _ = fence(0.0, zones=(square(10, -5, 10, inclusion=False),), FENCE_ENABLE=1, FENCE_TYPE=4)
    assert quad_only.check(0.0, (9.7, 0.0, 5.0), HOME, False) is None


def test_the_floor_enables_itself_and_is_off_while_landing():
    f, said = fence(FENCE_ENABLE=1, FENCE_TYPE=F.ALT_MIN | F.ALT_MAX, FENCE_ALT_MIN=2, FENCE_MARGIN=2)
    assert f.check(0.0, (0.0, 0.0, 1.0), HOME, False) is None and not f.enabled & F.ALT_MIN
    assert f.check(1.0, (0.0, 0.0, 4.1), HOME, False) is None and said == ["Min Alt fence enabled (auto enable)"]
    b = f.check(2.0, (0.0, 0.0, 1.9), HOME, False)
    assert b.text == "Min Alt fence breached" and "FENCE_ALT_MIN 2 m" in b.what
    assert f.check(3.0, (0.0, 0.0, 1.0), HOME, True) is None                           # landing
    assert said[-1] == "Min Alt fence auto-disabled" and f.breached == 0


def test_auto_enable_on_arming_and_after_a_take_off():
    f, said = fence(FENCE_AUTOENABLE=3)
    f.armed()
    assert f.active == 3 and said == ["Max Alt, Circle and Polygon fences auto-enabled"]
    f.disarmed()
    assert f.active == 0 and said[-1] == "Max Alt, Circle and Polygon fences auto-disabled"
    g, said = fence(FENCE_AUTOENABLE=1)
    g.armed()
    assert g.active == 0
    g.takeoff_complete()
    assert g.active == 3 and said == ["Max Alt, Circle and Polygon fences auto-enabled"]
    g.check(0.0, (0.0, 0.0, 3.0), HOME, True)                        # FENCE_AUTOENABLE 1: all off while landing
    assert g.active == 0 and said[-1] == "Max Alt, Circle and Polygon fences auto-disabled"


@pytest.mark.parametrize("params,zones,pos,text", [
    (dict(FENCE_ENABLE=1, FENCE_TYPE=4), (), (0, 0), "Fences enabled, but none selected"),
    (dict(FENCE_ENABLE=1), (square(100, -50, 100),), (0, 0),
     "Vehicle breaching Polygon fence (outside the inclusion polygon (items 0-3))"),
    (dict(FENCE_AUTOENABLE=3), (square(-5, -5, 10, inclusion=False),), (0, 0),
     "Vehicle breaching Polygon fence (inside the exclusion polygon (items 0-3))"),
    (dict(FENCE_ENABLE=1, FENCE_RADIUS=30), (), (29.8, 0), "Vehicle breaching Circle fence (30 m from home, FENCE_RADIUS 30 m)"),
    (dict(FENCE_ENABLE=1, FENCE_ALT_MAX=10, FENCE_ALT_MIN=5, FENCE_MARGIN=3), (), (0, 0), "FENCE_MARGIN too big"),
    (dict(FENCE_ENABLE=1, FENCE_ALT_MAX=10, FENCE_ALT_MIN=20), (), (0, 0), "FENCE_ALT_MAX < FENCE_ALT_MIN"),
    (dict(FENCE_ENABLE=0), (square(100, -50, 100),), (0, 0), ""),          # a fence that is off and stays off
    (dict(FENCE_ENABLE=1), (square(-50, -50, 100),), (0, 0), ""),
])
def test_prearm_reasons(params, zones, pos, text):
    f, _ = fence(zones=zones, **params)
    assert f.prearm((*pos, 0.0), HOME) == text


def test_status_and_destinations():
    f, _ = fence(zones=(square(-50, -50, 100),), FENCE_ENABLE=1, FENCE_ACTION=0)
    f.check(4.0, (60.0, 0.0, 5.0), HOME, False)
    s = f.status()
    assert (s.present, s.enabled, s.breached, s.breach_count, s.breach_time_s, s.action) == (7, 7, 4, 1, 4.0, 0)
    assert f.destination_ok((10.0, 10.0), 20.0, HOME)
    assert not f.destination_ok((60.0, 0.0), 20.0, HOME) and not f.destination_ok((0.0, 0.0), 70.0, HOME)


# ---- on the vehicle --------------------------------------------------------------------------------

@pytest.fixture
def v():
    veh = build_vehicle(seed=0)
    veh.advance(1.0)
    return veh


def _rally(*points):
    return [RallyPoint(*ll(e, n), alt).item(i) for i, (e, n, alt) in enumerate(points)]


def test_fence_uploads_are_checked_against_home_and_leave_the_stored_fence_when_refused(v):
    good = GeoFence(numbered((square(-50, -50, 100), square(20, -5, 10, inclusion=False)))).items()
    assert v.set_fence(good).ok and v.get_fence() == good
    away = GeoFence(numbered((square(100, -50, 100),))).items()
    r = v.set_fence(away)
    assert not r.ok and r.code == "failed"
    assert r.reason.endswith("is outside the inclusion polygon (items 0-3): the vehicle would be in breach at home")
    over = GeoFence(numbered((square(-1, -1, 2, inclusion=False),))).items()
    assert "is inside the exclusion polygon (items 0-3)" in v.set_fence(over).reason
    short = good[:3] + good[4:]
    r = v.set_fence(short)
    assert r.code == "failed" and r.reason.startswith("items 0-2 (NAV_FENCE_POLYGON_VERTEX_INCLUSION): 3 vertices where")
    assert v.get_fence() == good                                              # unchanged by every refusal
    assert v.set_fence([]).ok and v.get_fence() == [] and v.fence.zones is None


def test_the_vehicle_cannot_arm_outside_an_inclusion_fence(v):
    assert v.set_home((150.0, 0.0, 0.0)).ok                        # home moved; the vehicle stays at the origin
    assert v.set_fence(GeoFence(numbered((square(100, -50, 100),))).items()).ok
    v.params.set("FENCE_ENABLE", 1, persist=False)
    v.set_mode(Mode.GUIDED)
    r = v.arm()
    assert not r.ok and r.reason == "PreArm: Vehicle breaching Polygon fence (outside the inclusion polygon (items 0-3))"
    v.params.set("FENCE_ENABLE", 0, persist=False)
    assert v.arm().ok


def test_rally_uploads_and_where_rtl_goes(v):
    assert v.set_rally(_rally((30.0, 0.0, 12.0), (-40.0, 0.0, 0.0))).ok and len(v.get_rally()) == 2
    assert v.rtl_destination() is None                         # at home: home is the nearest (RALLY_INCL_HOME 1)
    v.params.set("RALLY_INCL_HOME", 0, persist=False)
    d = v.rtl_destination()
    assert d[3] == "rally point 0" and d[0] == pytest.approx(30.0, abs=0.01) and d[2] == 12.0
    v.params.set("RALLY_LIMIT_KM", 0.02, persist=False)        # 20 m: both beyond it
    assert v.rtl_destination() is None
    v.params.set("RALLY_LIMIT_KM", 0.3, persist=False)
    # a rally point outside the fence in force is no destination (AP_Rally's is_valid)
    assert v.set_fence(GeoFence(numbered((square(-5, -5, 20, inclusion=False),))).items()).ok is False  # home in it
    assert v.set_fence(GeoFence(numbered((square(25, -5, 10, inclusion=False),))).items()).ok
    v.params.set("FENCE_ENABLE", 1, persist=False)
    assert v.rtl_destination()[3] == "rally point 1"
    r = v.set_rally(_rally((400.0, 0.0, 10.0)))
    assert not r.ok and "beyond RALLY_LIMIT_KM 0.3 km" in r.reason and len(v.get_rally()) == 2


def _fly(v, seconds, until=None):
    texts = []
    for _ in range(int(seconds / 0.1)):
        v.advance(0.1)
        texts += [e.text for e in v.drain_events() if e.text]
        if until is not None and until(v):
            break
    return texts


def test_rtl_flies_to_the_nearest_rally_point_at_its_altitude_and_lands_there(v):
    assert v.set_rally(_rally((20.0, 25.0, 12.0), (-60.0, 0.0, 8.0))).ok
    v.set_mode(Mode.GUIDED)
    assert v.arm().ok and v.takeoff(6.0).ok
    _fly(v, 20.0, lambda v: v.flight.phase == "hold")
    assert v.set_position_target(PositionTarget(pos_enu=(30.0, 10.0, 6.0))).ok
    _fly(v, 30.0, lambda v: math.dist(v.estimate.pos[:2], (30.0, 10.0)) < 0.5)
    assert v.rtl().ok
    climb = []
    texts = _fly(v, 120.0, lambda v: climb.append(float(v.estimate.pos[2])) or not v.armed)
    assert not v.armed and "RTL: landing at rally point 0" in texts and "Disarming motors (landed)" in texts
    assert math.dist(v.loop.state.pos[:2], (20.0, 25.0)) < 1.0        # (the true position, on the ground)
    assert max(climb) > 11.5                       # the rally point's 12 m (above RTL_ALT's 10 m)


def test_fence_auto_enabled_after_the_take_off_and_a_mission_do_fence_enable(v):
    v.params.set("FENCE_AUTOENABLE", 2, persist=False)
    v.set_mode(Mode.GUIDED)
    assert v.arm().ok and v.fence.active == 0 and v.takeoff(4.0).ok
    texts = _fly(v, 20.0, lambda v: v.flight.phase == "hold")
    assert "Max Alt, Circle and Polygon fences auto-enabled" in texts and v.fence.active == 3
    # DO_FENCE_ENABLE 0 as a mission item
    o = v.origin
    items = [MissionItem(0, Cmd.NAV_WAYPOINT, Frame.GLOBAL, x=o.lat0, y=o.lon0, z=o.alt0),
             MissionItem(1, Cmd.DO_FENCE_ENABLE, Frame.MISSION, param1=0.0),
             MissionItem(2, Cmd.NAV_WAYPOINT, Frame.GLOBAL_RELATIVE_ALT, x=o.lat0, y=o.lon0, z=4.0)]
    assert v.set_mission(items).ok and v.set_mode(Mode.AUTO).ok
    _fly(v, 5.0, lambda v: v.fence.active == 0)
    assert v.fence.active == 0
    bad = items[:1] + [MissionItem(1, Cmd.DO_FENCE_ENABLE, Frame.MISSION, param1=3.0)]
    r = v.check_mission(bad)
    assert not r.ok and "param1" in r.reason and "0 (disable), 1 (enable) or 2" in r.reason


@pytest.mark.parametrize("action,mode,said", [
    (0, Mode.GUIDED, None),                                     # report only: the vehicle flies on
    (1, Mode.RTL, None),
    (2, Mode.LAND, None),
    (3, Mode.SMART_RTL, None),                                  # the path flown since arming goes back
    (4, Mode.BRAKE, None),
    (5, Mode.SMART_RTL, None),
])
def test_a_polygon_breach_takes_fence_action(v, action, mode, said):
    """A GUIDED flight into an exclusion polygon: ArduCopter's "Polygon fence breached" once, and
    FENCE_ACTION's mode (SMART_RTL with the path recorded since arming: its fallbacks are test_failsafe's)."""
    assert v.set_fence(GeoFence(numbered((square(10, -5, 10, inclusion=False),))).items()).ok
    v.params.set("FENCE_ENABLE", 1, persist=False)
    v.params.set("FENCE_ACTION", action, persist=False)
    v.set_mode(Mode.GUIDED)
    assert v.arm().ok and v.takeoff(5.0).ok
    _fly(v, 20.0, lambda v: v.flight.phase == "hold")
    assert v.set_position_target(PositionTarget(pos_enu=(30.0, 0.0, 5.0))).ok
    texts = _fly(v, 20.0, lambda v: v.fence.breached)
    texts += _fly(v, 1.0)
    assert texts.count("Polygon fence breached") == 1, texts
    assert v.fence.breach_count == 1 and v.mode == mode, (v.mode, texts)
    if said:
        assert said in texts, texts
    if action == 0:
        assert not any(t.startswith("Failsafe:") and t.endswith(("RTL", "LAND")) for t in texts), texts
