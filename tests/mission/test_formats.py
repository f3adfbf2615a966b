"""QGC WPL 110 and .plan files: exact format, lossless round trips, clear errors."""
from __future__ import annotations

import json
import math

import pytest

from mission.builtin import builtin_mission_items
from mission.geofence import GeoFence, RallyPoint, Zone, numbered
from mission.formats import (MissionFormatError, read_mission_file, read_plan, read_wpl, write_mission_file,
                             write_plan, write_wpl)
from mission.items import Cmd, Frame, MissionItem
from mission_helpers import mk


def odd_items():
    items = mk((Cmd.NAV_TAKEOFF, dict(z=7.25)),
               (Cmd.NAV_WAYPOINT, dict(x=51.50551234, y=-0.18212345, z=8.123456789, param1=2.5, param2=0.7)),
               (Cmd.DO_JUMP, dict(param1=2, param2=3)),
               (Cmd.NAV_WAYPOINT, dict(x=51.5055, y=-0.1825, z=8)),
               (Cmd.SAMPLE, dict(frame=Frame.MISSION, param1=250, param2=0.1, param3=120, param4=1)),
               (Cmd.NAV_RETURN_TO_LAUNCH, dict()))
    items[1] = MissionItem(1, Cmd.NAV_TAKEOFF, Frame.GLOBAL_RELATIVE_ALT, z=7.25, param3=1e-9, autocontinue=False)
    return items


def test_wpl_layout_as_mavproxy_writes_it():
    text = write_wpl(builtin_mission_items())
    lines = text.splitlines()
    assert lines[0] == "QGC WPL 110"
    for n, line in enumerate(lines[1:]):
        cols = line.split("\t")
        assert len(cols) == 12 and cols[0] == str(n)
        int(cols[1]), int(cols[2]), int(cols[3]), int(cols[11])
        [float(c) for c in cols[4:11]]
    assert lines[1].split("\t")[2:4] == ["0", "16"]          # home: GLOBAL frame, NAV_WAYPOINT
    assert lines[1].split("\t")[4] == "0.000000"              # MAVProxy's %f
    # the sample point is a waypoint (x/y in degrees, as every GCS reads them); the SAMPLE has none
    assert lines[4].split("\t")[2:4] == ["3", "16"] and float(lines[4].split("\t")[8]) == pytest.approx(51.5, abs=0.1)
    assert lines[5].split("\t")[2:4] == ["2", "31010"] and lines[5].split("\t")[8:11] == ["0.000000"] * 3
    assert text.endswith("\n")


def test_wpl_readable_by_pymavlink(tmp_path):
    mavwp = pytest.importorskip("pymavlink.mavwp")
    p = tmp_path / "m.waypoints"
    write_mission_file(p, builtin_mission_items())
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(p)) == 6
    w, s = loader.wp(3), loader.wp(4)
    ref = builtin_mission_items()[3]
    assert w.command == 16 and w.z == 8 and (w.x, w.y) == pytest.approx((ref.x, ref.y), abs=1e-7)
    assert s.command == 31010 and s.param1 == 250 and (s.x, s.y, s.z) == (0, 0, 0)


def test_wpl_round_trip_lossless():
    items = odd_items()
    assert read_wpl(write_wpl(items)) == items


def test_mavproxy_saved_file_reads(tmp_path):
    mavwp = pytest.importorskip("pymavlink.mavwp")
    p = tmp_path / "a.waypoints"
    write_mission_file(p, builtin_mission_items())
    loader = mavwp.MAVWPLoader()
    loader.load(str(p))
    q = tmp_path / "b.waypoints"
    loader.save(str(q))                                    # MAVProxy's own writer (%f: 1e-6 deg)
    back = read_mission_file(q).items
    assert [(i.command, i.frame, i.param1) for i in back] == [(i.command, i.frame, i.param1)
                                                              for i in builtin_mission_items()]


def test_plan_round_trip_lossless_and_shape():
    """Mission, fence (an inclusion and an exclusion polygon, an exclusion circle, the breach return point,
    the ceiling) and rally points go out in QGC's keys and come back as they were."""
    items = odd_items()
    fence = GeoFence(numbered((Zone(True, ((51.5, -0.18), (51.51, -0.18), (51.51, -0.19))),
                               Zone(False, ((51.502, -0.181), (51.503, -0.181), (51.503, -0.182))),
                               Zone(False, centre=(51.5, -0.185), radius_m=12.5, circle=True))),
                     return_point=(51.501, -0.182, 15.0), alt_max_m=30.0)
    rally = [RallyPoint(51.5011, -0.1812, 12.0, 0), RallyPoint(51.5021, -0.1822, 0.0, 1)]
    text = write_plan(items, fence, cruise_speed=3.0, rally=rally)
    doc = json.loads(text)
    assert doc["fileType"] == "Plan" and doc["mission"]["version"] == 2 and doc["version"] == 1
    assert doc["mission"]["plannedHomePosition"] == [items[0].x, items[0].y, items[0].z]
    assert all(len(i["params"]) == 7 and i["type"] == "SimpleItem" for i in doc["mission"]["items"])
    gf = doc["geoFence"]
    assert [p["inclusion"] for p in gf["polygons"]] == [True, False] and gf["version"] == 2
    assert gf["circles"] == [{"circle": {"center": [51.5, -0.185], "radius": 12.5}, "inclusion": False, "version": 1}]
    assert gf["breachReturn"] == [51.501, -0.182, 15.0]
    assert doc["rallyPoints"] == {"points": [[51.5011, -0.1812, 12.0], [51.5021, -0.1822, 0.0]], "version": 2}
    mf = read_plan(text)
    assert mf.items == items and mf.fence == fence and mf.rally == rally and mf.cruise_speed == 3.0
    assert [z.describe() for z in mf.fence.zones] == ["inclusion polygon (items 0-2)", "exclusion polygon (items 3-5)",
                                                       "exclusion circle (item 6)"]


def test_plan_nan_is_null():
    items = mk((Cmd.NAV_WAYPOINT, dict(x=51.5, y=-0.18, z=5, param4=float("nan"))))
    doc = json.loads(write_plan(items))
    assert doc["mission"]["items"][0]["params"][3] is None
    back = read_plan(json.dumps(doc)).items[1]
    assert back.param4 != back.param4


def test_broken_files_clear_errors(tmp_path):
    with pytest.raises(MissionFormatError, match="line 1: WPL version '100' is not supported"):
        read_wpl("QGC WPL 100\n")
    with pytest.raises(MissionFormatError, match="line 1: expected 'QGC WPL 110'"):
        read_wpl("WPL 110\n")
    with pytest.raises(MissionFormatError, match="line 3: 11 columns"):
        read_wpl("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n1\t0\t3\t16\t0\t0\t0\t0\t1\t2\t3\n")
    with pytest.raises(MissionFormatError, match="invalid JSON"):
        read_plan("{nope")
    with pytest.raises(MissionFormatError, match="ComplexItem|survey"):
        read_plan(json.dumps({"fileType": "Plan", "mission": {"plannedHomePosition": [1, 2, 3],
                                                              "items": [{"type": "ComplexItem"}]}}))
    with pytest.raises(MissionFormatError, match="cannot read"):
        read_mission_file(tmp_path / "missing.plan")


def test_write_is_atomic_and_by_extension(tmp_path):
    assert write_mission_file(tmp_path / "x.plan", builtin_mission_items()) == "plan"
    assert write_mission_file(tmp_path / "x.waypoints", builtin_mission_items()) == "wpl"
    assert read_mission_file(tmp_path / "x.plan").items == read_mission_file(tmp_path / "x.waypoints").items
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.plan", "x.waypoints"]   # no temp files left


OLD_WPL = """QGC WPL 110
0\t0\t0\t16\t0\t0\t0\t0\t51.505550\t-0.1818817\t25.000000\t1
1\t0\t3\t22\t0\t0\t0\t0\t51.505550\t-0.1818817\t8.000000\t1
2\t0\t2\t178\t1\t3\t-1\t0\t0\t0\t0\t1
3\t0\t3\t31010\t250\t0.05\t120\t1\t515055500\t-1825298\t8.000000\t1
4\t0\t2\t177\t3\t1\t0\t0\t0\t0\t0\t1
5\t0\t2\t20\t0\t0\t0\t0\t0\t0\t0\t1
"""


def test_old_sample_encoding_is_converted_on_reading(tmp_path):
    """A file written before 0.2 (the sample point as lat/lon x 1e7 in the SAMPLE row) reads as a
    waypoint at the point followed by a SAMPLE without a position; a jump to the old SAMPLE now flies
    to its point first; the notes say what was converted."""
    p = tmp_path / "old.waypoints"
    p.write_text(OLD_WPL)
    mf = read_mission_file(p)
    cmds = [(i.seq, i.command, i.frame) for i in mf.items]
    assert cmds == [(0, 16, 0), (1, 22, 3), (2, 178, 2), (3, 16, 3), (4, 31010, 2), (5, 177, 2), (6, 20, 2)]
    w, s, j = mf.items[3], mf.items[4], mf.items[5]
    assert (w.x, w.y, w.z) == (51.50555, -0.1825298, 8.0) and (s.x, s.y, s.z) == (0.0, 0.0, 0.0)
    assert (s.param1, s.param2, s.param3, s.param4) == (250, 0.05, 120, 1)
    assert j.param1 == 3                                     # DO_JUMP to the old item 3: its waypoint
    assert len(mf.notes) == 1 and "item 3 (SAMPLE)" in mf.notes[0] and "NAV_WAYPOINT" in mf.notes[0]
    # written back, it is in the present encoding and reads without notes
    write_mission_file(tmp_path / "new.plan", mf.items)
    again = read_mission_file(tmp_path / "new.plan")
    assert again.items == mf.items and again.notes == []


def test_plan_with_null_home_altitude_reads():
    """A PX4 plan (QGC writes the home altitude as null when it does not know it)."""
    doc = json.loads(write_plan(builtin_mission_items()))
    doc["mission"]["plannedHomePosition"][2] = None
    doc["mission"]["firmwareType"] = 12
    home = read_plan(json.dumps(doc)).items[0]
    assert home.z != home.z and json.loads(write_plan(read_plan(json.dumps(doc)).items))[
        "mission"]["plannedHomePosition"][2] is None


def test_a_plan_with_a_null_home_altitude_and_rally_points_is_read(tmp_path):
    """MAVSDK-Python's examples/example-mission.plan, in shape: home altitude null, two rally points.
    The mission is read (home altitude unknown), and the rally points."""
    from mission.validate import mission_errors
    from mission_helpers import HOME_LAT, HOME_LON, ll
    lat, lon = ll(10.0, 20.0)
    doc = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
           "geoFence": {"circles": [], "polygons": [], "version": 2},
           "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "cruiseSpeed": 15, "hoverSpeed": 5,
                       "plannedHomePosition": [HOME_LAT, HOME_LON, None],
                       "items": [{"type": "SimpleItem", "command": 22, "frame": 3, "autoContinue": True,
                                  "params": [0, 0, 0, None, HOME_LAT, HOME_LON, 50]},
                                 {"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": True,
                                  "params": [0, 0, 0, None, lat, lon, 50]}]},
           "rallyPoints": {"points": [[lat, lon, 0], [HOME_LAT, HOME_LON, 0]], "version": 2}}
    p = tmp_path / "example-mission.plan"
    p.write_text(json.dumps(doc))
    mf = read_mission_file(p)
    assert [i.command for i in mf.items] == [16, 22, 16] and math.isnan(mf.items[0].z)
    assert mission_errors(mf.items) == []                     # before: "home z = nan is not a finite value"
    assert mf.ignored == [] and mf.rally == [RallyPoint(lat, lon, 0.0, 0), RallyPoint(HOME_LAT, HOME_LON, 0.0, 1)]
    doc["rallyPoints"]["points"] = [[lat, lon]]
    p.write_text(json.dumps(doc))
    with pytest.raises(MissionFormatError, match=r"rallyPoints.points\[0\]: expected \[lat, lon, alt\]"):
        read_mission_file(p)
