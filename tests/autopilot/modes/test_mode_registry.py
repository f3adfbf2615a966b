"""The mode registry: ArduCopter's numbers and names, one row per mode, one test file per mode module."""
from __future__ import annotations

from pathlib import Path

import pytest

import autopilot.modes as M
from autopilot.modes import Mode, mode_by_number, mode_class, mode_name, number_of
from autopilot.modes.base import FlightMode, Unavailable

# ArduCopter 4.5's Mode::Number (ArduCopter/mode.h)
ARDUCOPTER = {0: "STABILIZE", 1: "ACRO", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL",
              7: "CIRCLE", 9: "LAND", 11: "DRIFT", 13: "SPORT", 14: "FLIP", 15: "AUTOTUNE", 16: "POSHOLD",
              17: "BRAKE", 18: "THROW", 19: "AVOID_ADSB", 20: "GUIDED_NOGPS", 21: "SMART_RTL",
              22: "FLOWHOLD", 23: "FOLLOW", 24: "ZIGZAG", 25: "SYSTEMID", 26: "AUTOROTATE",
              27: "AUTO_RTL", 28: "TURTLE"}


def test_every_arducopter_mode_is_a_row_with_its_number_and_name():
    assert {c.number: c.name for c in M.REGISTRY} == ARDUCOPTER
    for number, name in ARDUCOPTER.items():
        assert mode_by_number(number) == Mode[name] == name
        assert number_of(Mode[name]) == number and mode_name(number) == name
        assert issubclass(mode_class(name), FlightMode)
    assert mode_by_number(8) is None and mode_name(8) == "mode 8"


def test_modes_arducopter_lets_arm_in():
    armable = {c.name for c in M.REGISTRY if c.allows_arming}
    assert {"STABILIZE", "ALT_HOLD", "GUIDED", "LOITER"} <= armable
    assert not armable & {"AUTO", "RTL", "LAND", "BRAKE", "CIRCLE", "SMART_RTL", "AVOID_ADSB", "FOLLOW"}


def test_each_vehicle_has_its_own_mode_objects():
    a, b = M.make_modes(), M.make_modes()
    assert set(a) == set(Mode) and all(a[m] is not b[m] for m in Mode)


def test_every_mode_module_has_its_test_file():
    """Adding a mode is one module and one test file: this fails until the test file exists."""
    here = Path(__file__).parent
    pkg = Path(M.__file__).parent
    for f in sorted(pkg.glob("*.py")):
        if f.stem in ("__init__", "base"):
            continue
        assert (here / f"test_mode_{f.stem}.py").exists(), f"no tests/autopilot/modes/test_mode_{f.stem}.py"


@pytest.mark.parametrize("cls", [c for c in M.REGISTRY if issubclass(c, Unavailable)], ids=lambda c: c.name)
def test_a_mode_this_vehicle_does_not_fly_is_refused_with_its_name_number_and_reason(cls):
    r = cls().enter(None)
    assert not r.ok and r.code == "denied"
    assert r.reason.startswith(f"Mode change to {cls.name} ({cls.number}) failed: ") and cls.why in r.reason


def test_docs_vehicle_md_lists_every_mode_with_its_number_and_arming():
    doc = (Path(__file__).resolve().parents[3] / "docs" / "vehicle.md").read_text(encoding="utf-8")
    for c in M.REGISTRY:
        row = f"| {c.name} | {c.number} | {'yes' if c.allows_arming else 'no'} |"
        assert row in doc, f"docs/vehicle.md has no row {row}"
