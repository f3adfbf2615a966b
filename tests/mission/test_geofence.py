"""Fences and rally points as items (mission.geofence): the grammar ArduPilot's fence loader checks, every
refusal naming its item and why, the zones test with the canister's reach, a pond grown by its shore;
the sampling YAML's fence and rally points and what `slung-sitl plan` writes of them (QGC's .plan keys,
MAVProxy's fence/rally files read back by pymavlink's own loaders)."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import pytest
import yaml
from mission_helpers import FRAME, HOME_LAT, HOME_LON, ll

from mission.builtin import builtin_mission_yaml
from mission.geofence import (FenceCmd, GeoFence, RallyPoint, Zone, fence_problems, geometry_problems, grown,
                              local_zones, numbered, polygon_problem, rally_limit_problems, read_fence, read_rally)
from mission.items import Frame, MissionItem
from mission.plan import parse_plan
from slung_sitl.cli import main as cli_main

LIFT = lambda v: 430.0  # noqa: E731 - an injected lift function
TO_EN = (lambda la, lo: FRAME.to_enu(la, lo, FRAME.alt0)[:2])


def square(e0, n0, size, inclusion=True):
    return Zone(inclusion, tuple(ll(e, n) for e, n in ((e0, n0), (e0 + size, n0), (e0 + size, n0 + size),
                                                         (e0, n0 + size))))


def fence_items(*zones, ret=None):
    return GeoFence(numbered(zones), ret).items()


def item(seq, cmd, p1=0.0, x=HOME_LAT, y=HOME_LON, frame=Frame.GLOBAL, z=0.0):
    return MissionItem(seq, int(cmd), int(frame), param1=p1, x=x, y=y, z=z, mission_type=1)


def test_items_read_back_as_the_zones_qgc_sends():
    f = GeoFence(numbered((square(-50, -50, 100), square(10, -5, 10, inclusion=False),
                           Zone(False, centre=ll(-20, 0), radius_m=5.0, circle=True))), (*ll(1, 1), 12.0))
    items = f.items()
    assert [(i.command, i.param1, i.frame, i.autocontinue) for i in items[:1]] == [(5001, 4.0, 0, False)]
    assert [i.command for i in items] == [5001] * 4 + [5002] * 4 + [5003 + 1, 5000]
    back, problems = read_fence(items)
    assert problems == [] and back == f
    assert [z.describe() for z in back.zones] == ["inclusion polygon (items 0-3)", "exclusion polygon (items 4-7)",
                                                   "exclusion circle (item 8)"]


@pytest.mark.parametrize("mutate,code,text", [
    (lambda its: its[:2] + [MissionItem(2, 5001, 0, param1=2.0, x=its[2].x, y=its[2].y)] + its[3:], "invalid_param1", "item 2 (NAV_FENCE_POLYGON_VERTEX_INCLUSION) param1: vertex count 2: a polygon has 3 to 255"),
    (lambda its: its[:3], "failed", "items 0-2 (NAV_FENCE_POLYGON_VERTEX_INCLUSION): 3 vertices where param1 says 4 "
                                    "(the list ends)"),
    (lambda its: [MissionItem(i.seq, i.command, i.frame, param1=5.0, x=i.x, y=i.y) if i.seq == 3 else i for i in its],
     "failed", "items 0-2 (NAV_FENCE_POLYGON_VERTEX_INCLUSION): 3 vertices where param1 says 4 (the next item 3 is "
               "NAV_FENCE_POLYGON_VERTEX_INCLUSION)"),
    (lambda its: its + [item(4, FenceCmd.CIRCLE_INCLUSION, 0.0)], "invalid_param1",
     "item 4 (NAV_FENCE_CIRCLE_INCLUSION) param1: radius 0 m: a circle's radius must be > 0"),
    (lambda its: its + [item(4, FenceCmd.CIRCLE_EXCLUSION, -3.0)], "invalid_param1", "radius -3 m"),
    (lambda its: its + [item(4, 16)], "unsupported", "item 4 (NAV_WAYPOINT): not a fence item"),
    (lambda its: its + [item(4, FenceCmd.CIRCLE_INCLUSION, 5.0, frame=Frame.MISSION)], "unsupported_frame",
     "item 4 (NAV_FENCE_CIRCLE_INCLUSION) frame: 2 is not a global frame"),
    (lambda its: its + [item(4, FenceCmd.CIRCLE_INCLUSION, 5.0, x=91.0)], "invalid_param5_x", "latitude 91"),
    (lambda its: its + [item(4, FenceCmd.CIRCLE_INCLUSION, float("nan"))], "invalid_param1", "param1: nan is not a number"),
    (lambda its: its + [item(4, FenceCmd.RETURN_POINT), item(5, FenceCmd.RETURN_POINT)], "failed",
     "item 5 (NAV_FENCE_RETURN_POINT): a second return point"),
])
def test_every_bad_fence_is_named_by_its_item(mutate, code, text):
    items = mutate(fence_items(square(-50, -50, 100)))
    _, problems = read_fence(items)
    assert problems, "accepted"
    assert problems[0][0] == code and text in problems[0][1], problems


def test_self_intersecting_and_flat_polygons_are_refused():
    bow = Zone(True, tuple(ll(e, n) for e, n in ((0, 0), (10, 10), (10, 0), (0, 10))), first=0, last=3)
    assert geometry_problems(GeoFence((bow,)), TO_EN) == [
        ("failed", "inclusion polygon (items 0-3): edge 0-1 crosses edge 2-3 (the polygon intersects itself)")]
    assert "no area" in polygon_problem([(0, 0), (5, 0), (10, 0)])
    assert "same point" in polygon_problem([(0, 0), (0, 0), (10, 0), (0, 10)])
    assert polygon_problem([(0, 0), (10, 0), (10, 10), (0, 10)]) == ""
    assert polygon_problem([(0, 0), (10, 0), (5, 2), (10, 10), (0, 10)]) == ""      # concave is fine


def test_zones_inclusion_exclusion_and_the_canisters_reach():
    f = GeoFence(numbered((square(-50, -50, 100), square(10, -5, 10, inclusion=False),
                           Zone(False, centre=ll(-20, 0), radius_m=5.0, circle=True))))
    z = local_zones(f, TO_EN)
    home = (0.0, 0.0)
    assert z.check(0.0, 0.0, 0.35, home)[0] is None
    zone, clear = z.check(0.0, 0.0, 0.35, home)
    assert clear == pytest.approx(10.0 - 0.35, abs=0.02)           # the exclusion square's west edge, 10 m off
    assert z.check(9.7, 0.0, 0.35, home)[0].describe() == "exclusion polygon (items 4-7)"   # within reach
    assert z.check(9.7, 0.0, 0.0, home)[0] is None                                          # the quad alone: not
    assert z.check(15.0, 0.0, 0.35, home)[0].inclusion is False                              # inside it
    assert z.check(49.8, 30.0, 0.35, home)[0].describe() == "inclusion polygon (items 0-3)"
    assert z.check(-20.0, 4.0, 0.35, home)[0].describe() == "exclusion circle (item 8)"
    zone, clear = z.check(60.0, 0.0, 0.35, home)                       # outside the inclusion square
    assert zone.inclusion and clear == pytest.approx(10.0 + 0.35, abs=0.02)
    # a circle around home follows home
    hz = local_zones(GeoFence((Zone(True, radius_m=30.0, circle=True),)), TO_EN)
    assert hz.check(25.0, 0.0, 0.35, (0.0, 0.0))[0] is None and hz.check(25.0, 0.0, 0.35, (-10.0, 0.0))[0] is not None


def test_grown_outline_keeps_its_margin():
    circle = [(100 * math.cos(t), 70 * math.sin(t)) for t in (2 * math.pi * k / 48 for k in range(48))]
    g = grown(circle, 20.0)
    for (x0, y0), (x1, y1) in zip(circle, g):
        d = math.hypot(x1 - x0, y1 - y0)
        assert 19.9 < d < 21.0
    assert polygon_problem(g) == ""
    sq = grown([(0, 0), (0, 10), (10, 10), (10, 0)], 1.0)                                       # clockwise in
    assert sorted(map(tuple, sq)) == sorted([(-1.0, -1.0), (-1.0, 11.0), (11.0, 11.0), (11.0, -1.0)])


def test_rally_items_and_the_limit():
    pts, problems = read_rally([RallyPoint(*ll(30, 0), 12.0).item(0), RallyPoint(*ll(-600, 0), 0.0).item(1)])
    assert problems == [] and [p.alt_m for p in pts] == [12.0, 0.0]
    assert rally_limit_problems(pts, (HOME_LAT, HOME_LON), 300.0, TO_EN) == [
        ("failed", "item 1 (NAV_RALLY_POINT): 600 m from home, beyond RALLY_LIMIT_KM 0.3 km (RTL would never go "
                   "there)")]
    assert rally_limit_problems(pts, (HOME_LAT, HOME_LON), 0.0, TO_EN) == []
    bad = MissionItem(0, 5100, int(Frame.GLOBAL), x=HOME_LAT, y=HOME_LON, mission_type=2)
    assert read_rally([bad])[1][0][0] == "unsupported_frame"
    assert read_rally([MissionItem(0, 16, 3, x=HOME_LAT, y=HOME_LON)])[1][0][0] == "unsupported"
    high = MissionItem(0, 5100, 3, x=HOME_LAT, y=HOME_LON, z=40000.0)
    assert read_rally([high])[1][0][0] == "invalid_param7"


# ---- the sampling YAML and `slung-sitl plan` -----------------------------------------------------

def _doc(**kw):
    d = yaml.safe_load(builtin_mission_yaml())
    d.update(kw)
    return d


def test_yaml_pond_fence_exclusions_and_rally_points():
    d = _doc(fence={"pond": True, "exclude": [{"east_m": -80, "north_m": 0, "radius_m": 5},
                                               {"polygon": [list(ll(-60, 40)), list(ll(-50, 40)), list(ll(-50, 50))]}]},
             rally=[{"east_m": 10, "north_m": 10, "alt_m": 12}, {"lat": ll(-100, 70)[0], "lon": ll(-100, 70)[1]}])
    plan = parse_plan(d, max_fill_ml=LIFT)
    assert plan.ok, plan.errors
    pond, tri, circle = plan.fence.zones
    assert pond.inclusion and len(pond.vertices) == 48 and not tri.inclusion and circle.circle
    assert [z.describe() for z in plan.fence.zones] == ["inclusion polygon (items 0-47)",
                                                         "exclusion polygon (items 48-50)", "exclusion circle (item 51)"]
    z = local_zones(plan.fence, TO_EN)
    assert z.check(0.0, 0.0, 0.35, (0, 0))[0] is None          # home: 15 m off the shore, inside the 20 m margin
    assert z.check(22.0, 0.0, 0.35, (0, 0))[0] is pond         # 22 m off the shore
    assert [(p.seq, p.alt_m) for p in plan.rally] == [(0, 12.0), (1, 8.0)]    # (default: the transit altitude)


@pytest.mark.parametrize("fence,text", [
    ({"pond": 10}, "fence: home is outside the inclusion polygon (items 0-47)"),      # 15 m off a 10 m shore
    ({"exclude": [{"east_m": 0, "north_m": 0, "radius_m": 3}]}, "fence: home is inside the exclusion circle (item 0)"),
    ({"exclude": [{"east_m": -45, "north_m": 0, "radius_m": 3}]}, "samples[0]: sample point (-45.0 m east, 0.0 m "
                                                                  "north of home) is inside the fence's exclusion circle"),
    ({"exclude": [{"polygon": [list(ll(-60, 40)), list(ll(-50, 40))]}]}, "fence.exclude[0].polygon: expected a list of at least 3"),
    ({"exclude": [{"polygon": [list(ll(-60, 40)), list(ll(-50, 50)), list(ll(-50, 40)), list(ll(-60, 50))]}]},
     "fence: exclusion polygon (items 0-3): edge 0-1 crosses edge 2-3"),
    ({"exclude": [{"east_m": 5, "north_m": 5, "radius_m": 0}]}, "fence.exclude[0].radius_m: 0 m must be > 0 m"),
])
def test_yaml_fence_refusals_name_what(fence, text):
    errors = parse_plan(_doc(fence=fence), max_fill_ml=LIFT).errors
    assert any(text in e for e in errors), errors


def test_plan_command_writes_the_fence_and_rally_for_qgc_and_mavproxy(tmp_path, capsys):
    pytest.importorskip("pymavlink.mavwp")
    (tmp_path / "m.yaml").write_text(yaml.safe_dump(_doc(rally=[{"east_m": 10, "north_m": 10, "alt_m": 12}])))
    out = [str(tmp_path / n) for n in ("m.plan", "fence.txt", "rally.txt")]
    assert cli_main(["plan", str(tmp_path / "m.yaml"), "--fence-pond", "25", "-o", out[0], "--fence-out", out[1],
                     "--rally-out", out[2]]) == 0
    printed = capsys.readouterr().out
    assert "fence: inclusion polygon (items 0-47), 48 vertices" in printed and "rally point 0:" in printed
    doc = json.loads((tmp_path / "m.plan").read_text())
    assert len(doc["geoFence"]["polygons"][0]["polygon"]) == 48 and doc["geoFence"]["polygons"][0]["inclusion"]
    assert len(doc["rallyPoints"]["points"]) == 1
    # MAVProxy's loaders (pymavlink's mavwp, as `fence load` / `rally load` use them: MAVLink 2) read the files
    code = ("import sys; from pymavlink import mavwp\n"
            "f = mavwp.MissionItemProtocol_Fence(1, 1); f.load(sys.argv[1])\n"
            "r = mavwp.MissionItemProtocol_Rally(1, 1); r.load(sys.argv[2])\n"
            "print([(w.command, w.param1, w.mission_type) for w in f.wpoints][:2], f.count())\n"
            "print([(w.command, w.frame, w.z, w.mission_type) for w in r.wpoints])\n")
    got = subprocess.run([sys.executable, "-c", code, out[1], out[2]], capture_output=True, text=True,
                         env=dict(os.environ, MAVLINK20="1"), timeout=60)
    assert got.stdout.splitlines() == ["[(5001, 48.0, 1), (5001, 48.0, 1)] 48", "[(5100, 3, 12.0, 2)]"], got.stderr
    # the .plan reads back with its fence and rally points, and `plan` checks them
    assert cli_main(["plan", out[0], "-q"]) == 0
    bad = dict(doc)
    bad["geoFence"] = dict(doc["geoFence"], circles=[{"circle": {"center": [HOME_LAT, HOME_LON], "radius": 0},
                                                      "inclusion": True, "version": 1}])
    (tmp_path / "bad.plan").write_text(json.dumps(bad))
    assert cli_main(["plan", str(tmp_path / "bad.plan"), "-q"]) == 1
    assert "item 48 (NAV_FENCE_CIRCLE_INCLUSION) param1: radius 0 m" in capsys.readouterr().err


def test_fence_problems_of_a_file_with_an_empty_polygon():
    f = GeoFence(numbered((Zone(True, ()),)))
    assert fence_problems(f, TO_EN)[0][1] == "inclusion polygon (item 0): no vertices"


@pytest.mark.parametrize("fence_type,far_refused,high_refused", [(7, True, True), (4, False, False),
                                                                 (1, False, True), (2, True, False)])
def test_the_mission_check_and_the_ceiling_follow_fence_type(fence_type, far_refused, high_refused):
    """With FENCE_ENABLE 1 a mission point beyond FENCE_RADIUS is refused only when FENCE_TYPE configures
    the circle, one above FENCE_ALT_MAX only with the Max Alt fence (before: FENCE_ENABLE alone decided,
    so a polygons-only fence, FENCE_TYPE 4, refused a mission 400 m out for a circle nobody asked for)."""
    from mission import bounds
    from mission.validate import validate_items
    params = {"FENCE_ENABLE": 1, "FENCE_TYPE": fence_type, "FENCE_RADIUS": 300.0, "FENCE_ALT_MAX": 60.0}

    def mission(e, alt):
        return [MissionItem(0, 16, Frame.GLOBAL, x=HOME_LAT, y=HOME_LON, z=25.0),
                MissionItem(1, 22, Frame.GLOBAL_RELATIVE_ALT, x=HOME_LAT, y=HOME_LON, z=10.0),
                MissionItem(2, 16, Frame.GLOBAL_RELATIVE_ALT, x=ll(e, 0.0)[0], y=ll(e, 0.0)[1], z=alt)]
    far = validate_items(mission(400.0, 10.0), params)
    assert any("outside FENCE_RADIUS 300 m" in p for p in far) == far_refused, far
    high = validate_items(mission(20.0, 80.0), params)
    assert any("exceeds FENCE_ALT_MAX 60 m" in p for p in high) == high_refused, high
    assert bounds.ceiling(params) == (60.0 if fence_type & 1 else bounds.ALT_LIMIT_M)
    assert validate_items(mission(400.0, 80.0), dict(params, FENCE_ENABLE=0)) == []
