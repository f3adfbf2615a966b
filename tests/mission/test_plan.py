"""Sampling-mission YAML: validation with field-named errors, conversion, the plan command."""
from __future__ import annotations


import pytest
import yaml

from mission.builtin import builtin_mission_items, builtin_mission_yaml, builtin_plan
from mission.formats import read_mission_file, read_wpl, write_wpl
from mission.items import Cmd, Frame
from mission.plan import parse_plan
from physics.schema import ConfigError, parse_yaml
from slung_sitl.cli import main as cli_main

LIFT = lambda v: 430.0 if v <= 11.1 else 480.0  # noqa: E731 - an injected lift function


def base():
    return yaml.safe_load(builtin_mission_yaml())


def errs(doc, lift=LIFT, **kw):
    return parse_plan(doc, max_fill_ml=lift, **kw).errors


def test_builtin_plan_valid_and_shape():
    plan = builtin_plan(max_fill_ml=LIFT)
    assert plan.ok, plan.errors
    cmds = [i.command for i in plan.items]
    assert cmds == [Cmd.NAV_WAYPOINT, Cmd.NAV_TAKEOFF, Cmd.DO_CHANGE_SPEED, Cmd.NAV_WAYPOINT, Cmd.SAMPLE,
                    Cmd.NAV_RETURN_TO_LAUNCH]
    w, s = plan.items[3], plan.items[4]
    # the sample point is a waypoint at the transit altitude; the SAMPLE there has no position
    assert (w.frame, w.z) == (Frame.GLOBAL_RELATIVE_ALT, 8)
    assert (s.frame, s.param1, s.param2, s.param3, s.param4, s.x, s.y, s.z) == (Frame.MISSION, 250, 0.05, 120, 1.0,
                                                                               0, 0, 0)
    from mission_helpers import FRAME
    e, n, _ = FRAME.to_enu(w.x, w.y, FRAME.alt0)
    assert e == pytest.approx(-45.0, abs=0.05) and abs(n) < 0.05
    assert builtin_mission_items() == plan.items


def test_builtin_passes_real_lift_function_if_present():
    lift = pytest.importorskip("physics.lift")
    assert builtin_plan(max_fill_ml=lift.max_fill_ml).ok


def test_dry_land_sample_refused():
    d = base()
    d["samples"][0]["east_m"] = 10.0        # east of home: grass
    e = errs(d)
    assert len(e) == 1 and e[0].startswith("samples[0]: sample point (10.0 m east") and "not over water" in e[0]
    assert "Round Pond" in e[0]


def test_too_close_to_shore_refused():
    d = base()
    d["samples"][0]["east_m"] = -15.5       # 0.5 m inside the east shore
    assert any("from the shore" in x for x in errs(d))


def test_volume_over_lift_names_field_and_numbers():
    d = base()
    d["battery_v"] = 11.1
    d["samples"].append(dict(d["samples"][0], volume_ml=600))
    d["samples"][1]["volume_ml"] = 450
    assert errs(d) == ["samples[1].volume_ml: 450 mL exceeds the 387 mL the vehicle can lift at 11.1 V "
                       "(430 mL less the 10% SAMPLE_LIFT_MARG reserve)"]


def test_field_errors_named():
    d = base()
    d["transit_alt_m"] = 0.5
    d["speed_mps"] = "fast"
    d["samples"][0]["depth_m"] = 0.5
    d["samples"][0]["max_time_s"] = 1
    d["samples"][0]["colour"] = "red"
    d["fence"] = {"alt_max_m": 5}
    d["bogus"] = 1
    e = "\n".join(errs(d))
    for field in ("transit_alt_m: 0.5 m must be >= 1.35 m", "speed_mps: 'fast' is not a number",
                  "samples[0].depth_m: 0.5 m must be <= 0.25 m", "samples[0].max_time_s: 1 s must be >= 5 s",
                  "samples[0].colour: unknown key", "bogus: unknown key"):
        assert field in e


def test_transit_above_fence_and_depth_unreachable():
    d = base()
    d["fence"] = {"alt_max_m": 6.0}
    d["samples"][0]["depth_m"] = 0.2
    e = "\n".join(errs(d))
    assert "transit_alt_m: 8 m is above the fence altitude 6 m" in e
    assert "samples[0].depth_m: 0.2 m cannot be reached" in e


def test_outside_fence_radius():
    d = base()
    d["fence"] = {"radius_m": 30}
    assert any("outside fence.radius_m 30 m" in x for x in errs(d))


def test_lat_lon_and_explicit_home():
    d = base()
    s = builtin_mission_items()[3]
    d["samples"][0] = {"lat": s.x, "lon": s.y, "volume_ml": 250}
    d["home"] = {"lat": 51.50555, "lon": -0.1818817, "alt": 25.0}
    plan = parse_plan(d, max_fill_ml=LIFT)
    assert plan.ok, plan.errors
    assert plan.items[3].x == s.x and plan.items[3].y == s.y
    d["samples"][0]["east_m"] = 3
    assert any("either lat/lon or east_m/north_m" in x for x in errs(d))


def test_custom_water_replaces_site():
    d = base()
    d["water"] = [{"name": "tank", "polygon": [[51.5055, -0.1819], [51.5056, -0.1819], [51.5056, -0.1817],
                                               [51.5055, -0.1817]], "surface_alt_m": 24.5, "depth_m": 1.0}]
    d["samples"][0] = {"east_m": 2.0, "north_m": 0.0, "radius_m": 0.5}
    # 2 m east of home is inside the small "tank" but close to its edge
    e = errs(d)
    assert not any("not over water" in x for x in e)



def test_yaml_round_trip_through_waypoints_lossless():
    plan = builtin_plan(max_fill_ml=LIFT)
    assert read_wpl(write_wpl(plan.items)) == plan.items


def test_land_return_variant():
    d = base()
    d["return"] = "land"
    plan = parse_plan(d, max_fill_ml=LIFT)
    assert [i.command for i in plan.items][-2:] == [Cmd.NAV_WAYPOINT, Cmd.NAV_LAND]
    d["return"] = "swim"
    assert any(x.startswith("return:") for x in errs(d))


def test_broken_yaml_clear_error():
    with pytest.raises(ConfigError, match=r"m.yaml: not valid YAML at line 3, column 1"):
        parse_yaml("samples:\n  - a: [1\n", "m.yaml")
    assert parse_plan([1, 2], max_fill_ml=LIFT).errors[0].startswith("top level:")
    assert errs({"transit_alt_m": 8}) == ["samples: expected a non-empty list of sample points"]


# -- the command ------------------------------------------------------------------------------
@pytest.fixture
def lift(monkeypatch):
    import mission.plan as mp
    monkeypatch.setattr(mp, "default_max_fill", LIFT)


def test_cli_example_and_outputs(tmp_path, capsys, lift):
    assert cli_main(["plan", "--example"]) == 0
    out = capsys.readouterr().out
    assert out == builtin_mission_yaml()
    y = tmp_path / "m.yaml"
    y.write_text(out)
    wp, pl = tmp_path / "m.waypoints", tmp_path / "m.plan"
    assert cli_main(["plan", str(y), "-o", str(wp), "-o", str(pl)]) == 0
    assert wp.read_text().startswith("QGC WPL 110\n")
    items = read_mission_file(wp).items
    assert items == read_mission_file(pl).items == builtin_mission_items()
    # and both are accepted as input
    assert cli_main(["plan", str(wp), "-q"]) == 0
    assert cli_main(["plan", str(pl), "-q", "-o", str(tmp_path / "again.waypoints")]) == 0
    assert (tmp_path / "again.waypoints").read_text() == wp.read_text()


def test_cli_errors_no_traceback(tmp_path, capsys, lift):
    bad = tmp_path / "bad.yaml"
    bad.write_text("samples: [\n  - {east_m: -45\n")
    assert cli_main(["plan", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "not valid YAML" in err and "Traceback" not in err and "line" in err
    dry = tmp_path / "dry.yaml"
    d = base()
    d["samples"][0]["east_m"] = 20
    dry.write_text(yaml.safe_dump(d))
    out = tmp_path / "dry.waypoints"
    assert cli_main(["plan", str(dry), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "samples[0]: sample point" in err and "not over water" in err and not out.exists()
    assert cli_main(["plan", str(tmp_path / "nope.yaml")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_cli_waypoints_sample_over_land_refused(tmp_path, capsys, lift):
    items = builtin_mission_items()
    from dataclasses import replace
    from mission_helpers import ll
    lat, lon = ll(20.0, 0.0)
    items[3] = replace(items[3], x=lat, y=lon)
    p = tmp_path / "land.waypoints"
    p.write_text(write_wpl(items))
    assert cli_main(["plan", str(p)]) == 1
    assert "not over water" in capsys.readouterr().err


def test_cli_site_file(tmp_path, capsys, lift):
    site = tmp_path / "site.yaml"
    site.write_text("name: dry park\nhome: [51.5, -0.18, 20.0]\nwater: []\n")
    y = tmp_path / "m.yaml"
    y.write_text(builtin_mission_yaml())
    assert cli_main(["plan", str(y), "--site", str(site)]) == 1
    assert "no water bodies" in capsys.readouterr().err


def test_cli_converts_a_file_in_the_old_sample_encoding(tmp_path, capsys, lift):
    """`slung-sitl plan OLD.waypoints -o NEW.plan`: the old SAMPLE (its point in x/y) is converted, said
    so on stderr, and the written file uploads as every client sends it."""
    import textwrap
    old = tmp_path / "old.waypoints"
    old.write_text(textwrap.dedent("""\
        QGC WPL 110
        0\t0\t0\t16\t0\t0\t0\t0\t51.505550\t-0.1818817\t25.000000\t1
        1\t0\t3\t22\t0\t0\t0\t0\t51.505550\t-0.1818817\t8.000000\t1
        2\t0\t3\t31010\t250\t0.05\t120\t1\t515055500\t-1825298\t8.000000\t1
        3\t0\t2\t20\t0\t0\t0\t0\t0\t0\t0\t1
        """))
    new = tmp_path / "new.plan"
    assert cli_main(["plan", str(old), "-o", str(new)]) == 0
    err = capsys.readouterr().err
    assert "item 2 (SAMPLE): the old encoding" in err and "write it out with -o" in err
    items = read_mission_file(new).items
    assert [i.command for i in items] == [16, 22, 16, 31010, 20] and read_mission_file(new).notes == []
