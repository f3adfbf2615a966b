"""``slung-sitl run``'s own argument helpers (the command itself runs in test_cli.py and
tests/gcs_bridge/test_bridge_real_vehicle.py)."""
from __future__ import annotations

import pytest

from slung_sitl.run import parse_home


def test_parse_home():
    assert parse_home("47.1,8.2,400,90") == (47.1, 8.2, 400.0, 90.0)
    with pytest.raises(ValueError):
        parse_home("99,8,0,0")


def _run_args(*argv):
    from slung_sitl.cli import build_parser

    return build_parser("run").parse_args(["run", *argv])


def test_config_parameters_are_not_overridden_by_command_line_defaults(tmp_path):
    """--controller / --seed / --speedup override the --config file only when they are given."""
    from slung_sitl.run import build_vehicle, speedup_of

    cfg = tmp_path / "c.yaml"
    cfg.write_text("sim: {seed: 7}\nparams: {CTRL_TYPE: 0, SIM_SPEEDUP: 4}\n")
    v = build_vehicle(_run_args("--config", str(cfg)))
    assert int(v.params["CTRL_TYPE"]) == 0 and v.loop.controller.name == "PID" and v.seed == 7
    assert speedup_of(_run_args("--config", str(cfg)), v) == 4.0
    v = build_vehicle(_run_args("--config", str(cfg), "--controller", "adrc", "--seed", "3"))
    assert int(v.params["CTRL_TYPE"]) == 1 and v.seed == 3
    assert speedup_of(_run_args("--config", str(cfg), "--speedup", "max"), v) == float("inf")


def test_sysid_thismav_set_over_mavlink_is_used_at_the_next_start(tmp_path):
    from slung_sitl.run import build_vehicle

    state = str(tmp_path / "state")
    v = build_vehicle(_run_args("--state-dir", state))
    assert int(v.params["SYSID_THISMAV"]) == 1
    assert int(build_vehicle(_run_args("--state-dir", state, "--instance", "2")).params["SYSID_THISMAV"]) == 3
    v.params.set("SYSID_THISMAV", 42)                        # a GCS's PARAM_SET: stored
    again = build_vehicle(_run_args("--state-dir", state, "--instance", "2"))
    assert int(again.params["SYSID_THISMAV"]) == 42           # the stored value wins over --instance


def test_flight_report_written_off_the_flight_loop(tmp_path):
    """At disarm the report goes to a worker process (the hook returns a pending job, the loop goes on);
    closing waits for it: PNG, Markdown, and the JSON last."""
    from concurrent.futures import Future

    from autopilot.modes import Mode
    from autopilot.sitl import build_vehicle as build
    from slung_sitl.run import flight_report_writer

    v = build(controller="adrc")
    writer = flight_report_writer(tmp_path / "reports")
    v.flight_end_hooks.append(writer)
    v.advance(1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(2.0).ok
    v.advance(4.0)
    assert v.land().ok
    for _ in range(200):
        v.advance(0.1)
        if not v.armed:
            break
    assert not v.armed and writer.count == 1
    assert isinstance(writer.pending[0], Future)
    writer.close()
    names = sorted(p.name for p in (tmp_path / "reports").iterdir())
    assert names == ["flight-1.json", "flight-1.md", "flight-1.png"]
    import json
    assert json.loads((tmp_path / "reports" / "flight-1.json").read_text())["disarmed"]
    assert (tmp_path / "reports" / "flight-1.png").stat().st_size > 1000


def test_named_locations_read_as_sim_vehicle_reads_them(tmp_path, monkeypatch):
    """ArduPilot's table (comments, a space after '='), the user's ~/.config/ardupilot/locations.txt first."""
    from slung_sitl import locations as L

    assert parse_home("CMAC") == (-35.363261, 149.16523, 584.0, 353.0)
    assert parse_home("CRAMS") == (-27.675284, 152.519307, 58.0, 285.0)          # "... # comment"
    assert parse_home("SpringValley") == (-35.280252, 149.005821, 597.3, 5.0)    # "= -35.28..."
    assert parse_home("-35.1,149.2,10") == (-35.1, 149.2, 10.0, 0.0)
    (tmp_path / "ardupilot").mkdir()
    (tmp_path / "ardupilot" / "locations.txt").write_text("# mine\nMyField=10,20,30,40\nCMAC=1,2,3,4\n")
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    assert parse_home("MyField") == (10.0, 20.0, 30.0, 40.0) and parse_home("CMAC") == (1.0, 2.0, 3.0, 4.0)
    assert L.TABLE.name == "locations.txt" and L.TABLE.exists()
    with pytest.raises(ValueError, match="unknown location 'Nowhere'"):
        parse_home("Nowhere")
