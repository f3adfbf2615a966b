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
    assert s.set("SYSID_THISMAV", 3.6) == 4          # ints are rounded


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
