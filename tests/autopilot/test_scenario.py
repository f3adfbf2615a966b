"""Fault scenarios (autopilot.scenario): the file's format and its refusals (one line naming the entry
and the key), the triggers (a time, a phase, a mode, a mission item, each with ``after``), and the same
seed with the same scenario flying the same flight."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from autopilot.modes import Mode
from autopilot.scenario import Scenario
from autopilot.sitl import build_vehicle
from physics.schema import ConfigError


def _sc(text: str) -> Scenario:
    return Scenario.from_data(yaml.safe_load(text), "f.yaml")


@pytest.mark.parametrize("text,why", [
    ("faults:\n  - at: 5\n    gpss: 'off'\n", r"f.yaml: faults\[0\]: unknown key 'gpss' \(triggers: at, phase, mode, item"),
    ("fault:\n  - at: 5\n    gps: 'off'\n", r"f.yaml: unknown key 'fault' \(known: faults\)"),
    ("faults:\n  - gps: 'off'\n", r"needs exactly one trigger of at, phase, mode, item \(has none\)"),
    ("faults:\n  - at: 5\n    item: 3\n    gps: 'off'\n", r"\(has at, item\)"),
    ("faults:\n  - at: 5\n", r"faults\[0\]: no fault"),
    ("faults:\n  - phase: fly_away\n    gps: 'off'\n", r"phase 'fly_away' is not one of approach, settle"),
    ("faults:\n  - mode: HOVER\n    gps: 'off'\n", r"mode 'HOVER' is not an ArduCopter mode name"),
    ("faults:\n  - at: -1\n    gps: 'off'\n", r"at must be a simulation time"),
    ("faults:\n  - at: 5\n    after: x\n    gps: 'off'\n", r"after must be a number of seconds"),
    ("faults:\n  - at: 5\n    wind: {speed: 80}\n", r"faults\[0\]: wind: SIM_WIND_SPD: 80 outside \[0, 50\] m/s"),
    ("faults: []\n", r"'faults' must be a list of entries"),
])
def test_a_bad_fault_file_is_refused_naming_the_entry_and_the_key(text, why):
    with pytest.raises(ConfigError, match=why) as e:
        _sc(text)
    assert "\n" not in str(e.value)


def test_triggers_fire_once_each_with_their_delay():
    sc = _sc("""faults:
  - at: 2.0
    gps: "off"
  - phase: fill
    after: 3
    clog: 0.5
  - mode: LOITER
    wind: {speed: 4}
  - item: 3
    after: 1
    cable: break
""")
    assert sc.next_due() == 2.0
    assert [e.values for e in sc.due(1.0, "hold", "", "GUIDED", 0)] == []
    assert [e.values for e in sc.due(2.0, "hold", "", "GUIDED", 0)] == [{"SIM_GPS_DISABLE": 1}]
    assert sc.due(2.5, "hold", "", "GUIDED", 0) == []                         # once
    assert [e.values for e in sc.due(3.0, "hold", "", "LOITER", 0)] == [{"SIM_WIND_SPD": 4.0}]
    assert sc.due(4.0, "fly", "fill", "AUTO", 2) == [] and sc.next_due() == pytest.approx(7.0)
    got = [e.values for e in sc.due(5.0, "fly", "fill", "AUTO", 3)]
    assert got == [] and sc.next_due() == pytest.approx(6.0)
    assert [e.values for e in sc.due(6.0, "fly", "ascend", "AUTO", 3)] == [{"SIM_SLNG_BREAK": 1}]
    assert [e.values for e in sc.due(7.0, "fly", "ascend", "AUTO", 4)] == [{"SIM_SLNG_CLOG": 0.5}]
    assert not sc.pending and sc.next_due() == float("inf")


def _flight(scenario_text: str, seconds: float):
    v = build_vehicle(seed=3, faults=_sc(scenario_text))
    v.advance(1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(5.0).ok
    texts = []
    for _ in range(int(seconds / 0.25)):
        v.advance(0.25)
        texts += [e.text for e in v.drain_events() if e.text]
    return v, texts


def test_the_same_seed_and_scenario_fly_the_same_flight():
    text = """faults:
  - phase: hold
    after: 2
    gps: "off"
  - at: 9
    wind: {speed: 6, direction: 0, turbulence: 1}
"""
    a, ta = _flight(text, 16.0)
    b, tb = _flight(text, 16.0)
    assert ta == tb and np.array_equal(a.loop.state.as_array(), b.loop.state.as_array())
    assert any(t.startswith("SIM: SIM_GPS_DISABLE 1 (fault file f.yaml #0)") for t in ta), ta
    c, _ = _flight(text.replace("after: 2", "after: 3"), 16.0)              # a second later: another flight
    assert not np.array_equal(a.loop.state.as_array(), c.loop.state.as_array())


def test_run_faults_is_read_by_the_vehicle(tmp_path):
    f = tmp_path / "faults.yaml"
    f.write_text("faults:\n  - at: 0.2\n    compass: 'off'\n")
    v = build_vehicle(seed=0, faults=f)
    v.advance(1.0)
    assert not v.telemetry().sensors_healthy["mag"]
    assert v.faults.log[-1]["by"] == f"fault file {f} #0"
