"""The one parameter table: definitions, range checks, atomic persistence, generated docs."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from autopilot.params import ParamError, ParamStore, all_params
from slung_sitl.params_cmd import markdown

ROOT = Path(__file__).resolve().parents[2]


def test_every_definition_is_well_formed():
    defs = all_params()
    names = [d.name for d in defs]
    assert len(names) == len(set(names)) > 100
    for d in defs:
        assert 1 <= len(d.name) <= 16 and d.name == d.name.upper()
        assert d.min <= d.default <= d.max and d.description
    # the ArduPilot names a GCS looks for are there
    for name in ("SYSID_THISMAV", "WPNAV_SPEED", "RTL_ALT", "PILOT_TKOFF_ALT", "FS_GCS_ENABLE", "BATT_CAPACITY",
                 "COMPASS_OFS_X", "INS_ACCOFFS_X", "CTRL_TYPE", "SAMPLE_VOLUME"):
        assert name in names


def test_set_checks_range_type_and_finiteness(tmp_path):
    s = ParamStore(path=tmp_path / "p.json")
    with pytest.raises(ParamError, match="outside"):
        s.set("RTL_ALT", 1e9)
    with pytest.raises(ParamError, match="not finite"):
        s.set("RTL_ALT", math.nan)
    with pytest.raises(ParamError, match="unknown"):
        s.set("NO_SUCH_PARAM", 1)
    assert s["RTL_ALT"] == 1000                      # unchanged after the refusals
    # issue 10, hole 7: an integer parameter refuses a non-integer (FS_GCS_ENABLE 3.7 was taken as 4)
    with pytest.raises(ParamError, match="whole number"):
        s.set("FS_GCS_ENABLE", 3.7)
    assert s["FS_GCS_ENABLE"] == 1 and s.set("FS_GCS_ENABLE", 4.0) == 4


def test_deferred_sets_are_one_write_at_flush_and_a_failed_write_says_why(tmp_path):
    path = tmp_path / "state" / "params.json"
    s = ParamStore(path=path)
    for v in range(100, 200):
        s.set("WPNAV_SPEED", v, defer=True)
    assert not path.exists() and s.dirty                 # nothing written yet
    assert s.flush() is None and json.loads(path.read_text())["WPNAV_SPEED"] == 199 and not s.dirty
    path.unlink()
    path.mkdir()                                         # the file cannot be replaced (even by root)
    s.set("WPNAV_SPEED", 250, defer=True)
    err = s.flush()
    assert err and "params.json" in err and s.dirty and s.save_error == err
    assert s["WPNAV_SPEED"] == 250                       # in force; retried at the next flush
    assert not [p for p in path.parent.iterdir() if p.name != "params.json"]   # no temporary left
    path.rmdir()
    assert s.flush() is None and json.loads(path.read_text())["WPNAV_SPEED"] == 250 and s.save_error is None


def test_persisted_atomically_and_reloaded(tmp_path):
    path = tmp_path / "state" / "params.json"
    s = ParamStore(path=path)
    s.set("WPNAV_SPEED", 450)
    assert json.loads(path.read_text())["WPNAV_SPEED"] == 450
    assert not [p for p in path.parent.iterdir() if p.name != "params.json"]  # no temp files left
    assert ParamStore(path=path)["WPNAV_SPEED"] == 450


def test_broken_or_hostile_file_is_reported_not_fatal(tmp_path):
    path = tmp_path / "params.json"
    path.write_text("{not json")
    s = ParamStore(path=path)
    assert s["WPNAV_SPEED"] == 300 and s.load_warnings and "unreadable" in s.load_warnings[0]
    path.write_text(json.dumps({"WPNAV_SPEED": 1e12, "BOGUS": 1, "RTL_ALT": 1500}))
    s = ParamStore(path=path)
    assert s["WPNAV_SPEED"] == 300 and s["RTL_ALT"] == 1500
    assert len(s.load_warnings) == 2


def test_docs_parameters_md_is_generated_from_the_table():
    doc = (ROOT / "docs" / "parameters.md").read_text(encoding="utf-8")
    assert doc == markdown(), "regenerate: slung-sitl params --markdown docs/parameters.md"
