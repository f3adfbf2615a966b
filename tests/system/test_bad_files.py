"""Bad files, everywhere, one line (issue 10, hole 6). Every case the issue lists: `run --config` and
`plan` answer with one line naming the file, the key or value and the reason, exit 2 (or 1 for a
mission the vehicle would refuse), no traceback; size and nesting limits; NaN/inf refused; a deeply
nested JSON file in the state dir does not stop start-up. On the old main these were tracebacks
(exit 1), passed silently, or (4.5 MB of YAML) still loading after 60 s."""
from __future__ import annotations

import json
import socket

import pytest

from slung_sitl.cli import main

POND = "[[51.5045, -0.1862], [51.5055, -0.1862], [51.5055, -0.1842]]"


def _run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


CONFIGS = {
    "binary": (b"\x00\x01\x02\xff\xfe binary", "not a text file"),
    "utf16": ("sim:\n  seed: 1\n".encode("utf-16"), "UTF-16"),
    "environment_list": (b"environment: [1,2]\n", "environment must be a mapping"),
    "infinite_heading": (b"site:\n  home: [51.505, -0.184, 30, .inf]\n", "site.home[3]"),
    "polygon_of_singletons": (b"site:\n  water:\n    - name: p\n      polygon: [[1],[2],[3]]\n",
                              "site.water[0].polygon[0] must be [lat, lon], got [1]"),
    "surface_alt_wet": (f"site:\n  water:\n    - name: p\n      polygon: {POND}\n      surface_alt: wet\n".encode(),
                        "surface_alt must be a number, got 'wet'"),
    "empty": (b"", "the file is empty"),
    "nan_home_altitude": (b"site:\n  home: [51.505, -0.184, .nan]\n", "site.home[2]"),
    "nan_polygon_vertex": (b"site:\n  water:\n    - name: p\n      polygon: [[51.5045, -0.1862], [51.5055, .nan], "
                           b"[51.5055, -0.1842]]\n", "polygon[1][1]"),
    "4.5_MB": (b"params:\n" + b"  # " + b"x" * 60 + b"\n" * 1 + (b"  # " + b"x" * 60 + b"\n") * 70000, "too large"),
    "deeply_nested": (b"a: " + b"[" * 5000 + b"]" * 5000 + b"\n", "nested 5000 levels deep"),
}


@pytest.mark.parametrize("case", sorted(CONFIGS))
def test_run_config_bad_file_is_one_line_exit_2(case, tmp_path, capsys):
    data, expect = CONFIGS[case]
    cfg = tmp_path / f"{case}.yaml"
    cfg.write_bytes(data)
    code, out, err = _run(["run", "--config", str(cfg), "--duration", "0.1"], capsys)
    assert code == 2, out + err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and str(cfg) in lines[0] and expect in lines[0], err
    assert "Traceback" not in out + err


def test_run_busy_tcp_port_is_one_line_exit_2(tmp_path, capsys):
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.bind(("127.0.0.1", 0))
    s.listen(1)
    port = s.getsockname()[1]
    try:
        code, out, err = _run(["run", "--tcp", str(port), "--duration", "0.1", "--out", "udp:127.0.0.1:9"], capsys)
    finally:
        s.close()
    assert code == 2 and f"--tcp {port}: cannot listen" in err and "Traceback" not in out + err


def _plan(home=(51.505, -0.184, 30.0), **over):
    doc = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
           "mission": {"version": 2, "firmwareType": 3, "vehicleType": 2, "cruiseSpeed": 3, "hoverSpeed": 3,
                       "plannedHomePosition": list(home), "items": []},
           "geoFence": {"circles": [], "polygons": [], "version": 2}, "rallyPoints": {"points": [], "version": 2}}
    doc.update(over)
    return json.dumps(doc, allow_nan=True)


def _wpl(n):
    return "QGC WPL 110\n" + "".join(f"{i}\t0\t3\t16\t0\t0\t0\t0\t51.505\t-0.184\t10\t1\n" for i in range(n))


PLANS = {
    "deep.yaml": ("samples: " + "[" * 3000 + "]" * 3000 + "\n", 2, "nested 3000 levels deep"),
    "deep.plan": ('{"fileType": "Plan", "x": ' + "[" * 100000 + "]" * 100000 + "}", 2, "nested 100001 levels deep"),
    "circle.plan": (_plan(geoFence={"circles": [{"circle": {"center": [1], "radius": 5}, "inclusion": True}],
                                    "version": 2}), 2, "geoFence.circles[0].circle.center: expected [lat, lon]"),
    "nan_home.plan": (_plan(home=(float("nan"), -0.184, 30.0)), 2, "NaN is not a JSON value"),
    "version99.plan": (_plan(version=99), 2, "version 99 is not supported"),
    "header_only.waypoints": ("QGC WPL 110\n", 2, "no items, not even home"),
    "wpl120.waypoints": ("QGC WPL 120\n0\t1\t0\t16\t0\t0\t0\t0\t51.5\t-0.18\t30\t1\n", 2,
                         "WPL version '120' is not supported"),
    "nan.waypoints": ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\tnan\t-0.18\t30\t1\n", 2, "column 9 = 'nan'"),
    "100000.waypoints": (_wpl(100000), 1, "100000 items (home included) exceed the vehicle's capacity of 724"),
}


@pytest.mark.parametrize("name", sorted(PLANS))
def test_plan_bad_file_is_one_clear_line(name, tmp_path, capsys):
    text, want_code, expect = PLANS[name]
    f = tmp_path / name
    f.write_text(text)
    code, out, err = _run(["plan", str(f)], capsys)
    assert code == want_code, out + err
    assert "Traceback" not in out + err and "OK" not in out
    first = err.strip().splitlines()[0]
    assert str(f) in first and expect in first, err


def test_deeply_nested_state_files_do_not_stop_start_up(tmp_path):
    from autopilot.sitl import build_vehicle
    for name in ("params.json", "mission.json"):
        (tmp_path / name).write_text("[" * 100000 + "]" * 100000)
    v = build_vehicle(seed=0, state_dir=tmp_path)
    texts = [e.text for e in v.drain_events()]
    assert any("params.json" in t and "unreadable" in t for t in texts), texts
    assert any("Stored mission unreadable" in t for t in texts), texts
