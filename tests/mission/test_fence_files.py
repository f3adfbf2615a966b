"""MAVProxy's fence and rally files in `slung-sitl plan` (``--fence FILE``, ``--rally FILE``): read as
pymavlink's loaders read them, checked as the vehicle checks an upload, merged into the plan; a fence or
rally file given as the mission is named for what it is. (The files MAVProxy itself saves at ``fence
list`` / ``rally list`` are read in tests/system/test_fence_clients.py.)"""
from __future__ import annotations

import json

import pytest

from mission.builtin import builtin_mission_yaml
from mission.fence_files import read_fence_file, read_rally_file
from mission.formats import MissionFormatError, read_mission_file, write_items_file
from mission.geofence import GeoFence, RallyPoint, Zone, numbered
from physics.geo import LocalFrame
from slung_sitl.cli import main as cli_main

HOME = (51.50555, -0.1818817, 25.0)        # the built-in mission's home (the Round Pond)
F = LocalFrame(*HOME)


def ll(e, n):
    return F.to_geodetic(e, n, 0.0)[:2]


def square(e0, n0, size, inclusion=True):
    return Zone(inclusion, tuple(ll(e, n) for e, n in ((e0, n0), (e0 + size, n0), (e0 + size, n0 + size),
                                                        (e0, n0 + size))))


@pytest.fixture
def mission_yaml(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text(builtin_mission_yaml())            # sample point 45 m west of home, no fence, no rally
    return p


def old_fence_list(path, corners, ret=(0.0, 0.0)):
    """MAVProxy's old fence list: the return point, the vertices, the closing point (= the first)."""
    pts = [ret] + list(corners) + [corners[0]]
    path.write_text("".join("%.7f %.7f\n" % ll(e, n) for e, n in pts))
    return path


def test_the_old_fence_list_reads_as_pymavlink_reads_it(tmp_path, monkeypatch):
    from pymavlink import mavutil, mavwp
    from pymavlink.dialects.v20 import ardupilotmega
    monkeypatch.setenv("MAVLINK20", "1")                         # (pymavlink's loader wants MAVLink 2 items)
    monkeypatch.setattr(mavutil, "mavlink", ardupilotmega)
    path = old_fence_list(tmp_path / "old.txt", [(-60, -60), (60, -60), (60, 60), (-60, 60)], ret=(5, 5))
    theirs = mavwp.MissionItemProtocol_Fence()
    theirs.load(str(path))
    fence = read_fence_file(path)
    ours = fence.items()
    # pymavlink: the return point, then the inclusion polygon; ours in QGC's order (polygons, return point)
    assert sorted((w.command, w.param1, w.x, w.y) for w in theirs.wpoints) == \
        sorted((i.command, i.param1, round(i.x * 1e7), round(i.y * 1e7)) for i in ours)
    assert [z.describe() for z in fence.zones] == ["inclusion polygon (items 1-4)"]     # as MAVProxy sends it
    assert fence.return_point[:2] == pytest.approx(ll(5, 5), abs=1e-7)


def test_a_wpl_fence_and_rally_file_go_into_the_plan(tmp_path, mission_yaml):
    fence = GeoFence(numbered((square(-80, -40, 140), square(-20, 10, 8, inclusion=False))))
    write_items_file(tmp_path / "fence.txt", fence.items())
    rally = [RallyPoint(*ll(10, 12), 12.0), RallyPoint(*ll(-5, -20), 9.0)]
    write_items_file(tmp_path / "rally.txt", [p.item(i) for i, p in enumerate(rally)])
    assert read_fence_file(tmp_path / "fence.txt").zones == fence.zones
    assert [(p.alt_m, p.seq) for p in read_rally_file(tmp_path / "rally.txt")] == [(12.0, 0), (9.0, 1)]
    out = tmp_path / "out.plan"
    assert cli_main(["plan", str(mission_yaml), "-q", "--fence", str(tmp_path / "fence.txt"),
                     "--rally", str(tmp_path / "rally.txt"), "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert [(pg["inclusion"], len(pg["polygon"])) for pg in doc["geoFence"]["polygons"]] == [(True, 4), (False, 4)]
    assert [p[2] for p in doc["rallyPoints"]["points"]] == [12.0, 9.0]
    again = read_mission_file(out)
    assert again.fence.zones == fence.zones and [p.alt_m for p in again.rally] == [12.0, 9.0]


def test_old_rally_lines_are_metres_above_home(tmp_path):
    p = tmp_path / "rally.txt"
    p.write_text("RALLY %.7f %.7f 15 20 0 0\nRALLY %.7f %.7f 8 20 0 0\n" % (*ll(5, 5), *ll(-10, 3)))
    got = read_rally_file(p)
    assert [(round(r.alt_m, 3), r.seq) for r in got] == [(15.0, 0), (8.0, 1)]


def test_a_mission_point_outside_the_files_fence_is_refused_naming_the_item(tmp_path, mission_yaml, capsys):
    path = old_fence_list(tmp_path / "small.txt", [(-30, -30), (30, -30), (30, 30), (-30, 30)])
    assert cli_main(["plan", str(mission_yaml), "-q", "--fence", str(path), "-o", str(tmp_path / "x.plan")]) == 1
    err = capsys.readouterr().err
    assert "item 3 (NAV_WAYPOINT): its point is outside the fence's inclusion polygon (items 0-3)" in err, err
    assert not (tmp_path / "x.plan").exists()
    away = old_fence_list(tmp_path / "away.txt", [(150, 150), (250, 150), (250, 250), (150, 250)])
    assert cli_main(["plan", str(mission_yaml), "-q", "--fence", str(away)]) == 1
    assert "fence: home is outside the inclusion polygon (items 0-3)" in capsys.readouterr().err


@pytest.mark.parametrize("text,why", [
    ("QGC WPL 110\n0\t0\t0\t5001\t2\t0\t0\t0\t51.5\t-0.18\t0\t0\n1\t0\t0\t5001\t2\t0\t0\t0\t51.51\t-0.18\t0\t0\n",
     "fence refused: item 0 (NAV_FENCE_POLYGON_VERTEX_INCLUSION) param1: vertex count 2: a polygon has 3 to 255"),
    ("QGC WPL 110\n0\t0\t3\t5100\t0\t0\t0\t0\t51.5\t-0.18\t10\t0\n",
     "not a fence file: it holds rally items"),
    ("51.5 -0.18\n51.5 -0.17\n51.6 -0.17\n", "3 points: MAVProxy's old fence list is a return point, at least 3"),
    ("51.5 -0.18\n51.5 x\n51.6 -0.17\n51.6 -0.18\n51.5 -0.17\n", "line 2: 'x' is not a number"),
    ("51.5 -0.18\n51.5 -0.18 3\n", "line 2: 3 columns"),
])
def test_bad_fence_files_are_refused_naming_the_file_and_why(tmp_path, mission_yaml, capsys, text, why):
    p = tmp_path / "f.txt"
    p.write_text(text)
    with pytest.raises(MissionFormatError, match="f.txt") as e:
        read_fence_file(p)
    assert why in str(e.value)
    assert cli_main(["plan", str(mission_yaml), "-q", "--fence", str(p)]) == 2
    assert why in capsys.readouterr().err


def test_two_return_points_are_refused(tmp_path, mission_yaml, capsys):
    a = old_fence_list(tmp_path / "a.txt", [(-60, -60), (60, -60), (60, 60), (-60, 60)])
    plan = tmp_path / "a.plan"
    assert cli_main(["plan", str(mission_yaml), "-q", "--fence", str(a), "-o", str(plan)]) == 0
    assert cli_main(["plan", str(plan), "-q", "--fence", str(a)]) == 2
    assert "a second return point" in capsys.readouterr().err


def test_a_fence_or_rally_file_given_as_the_mission_says_what_it_is(tmp_path, capsys):
    write_items_file(tmp_path / "fence.txt", GeoFence(numbered((square(-60, -60, 120),))).items())
    write_items_file(tmp_path / "rally.txt", [RallyPoint(*ll(10, 12), 12.0).item(0)])
    for name, what in (("fence.txt", "fence"), ("rally.txt", "rally")):
        assert cli_main(["plan", str(tmp_path / name)]) == 2         # before: a rally file read as "OK, 0 items"
        err = capsys.readouterr().err
        assert f"a {what} file" in err and f"--{what} " in err, err
