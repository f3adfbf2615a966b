"""The crash checks as a unit (autopilot.crash.CrashMonitor) against the plant's event registers: what
a GCS is told (the finding's text and severity) and when the motors stop. The flights that make these
events are tests/system/test_crash.py."""
from __future__ import annotations

import math
from types import SimpleNamespace

from autopilot.crash import SNATCH_LOAD_FACTOR, SNATCH_TEXT_PERIOD, CrashMonitor
from mission.status import Severity
from physics.plant import PlantEvents

G = 9.8


def events(**kw) -> PlantEvents:
    base = dict(touchdowns=0, touchdown_speed=0.0, peak_leg_load=0.0, hard_landing=False, snatches=0,
                snatch_peak_tension=0.0, snatch_impulse=0.0, ditched=False, ditched_at=math.nan)
    base.update(kw)
    return PlantEvents(**base)


def outputs(tipped=False, tilt=0.0, load_mass=0.1, buoyancy=0.0):
    return SimpleNamespace(tipped_over=tipped, tilt=tilt, load_mass=load_mass, buoyancy=buoyancy)


def test_a_ditching_is_one_critical_crash_that_stops_the_motors():
    c = CrashMonitor()
    f = c.check(10.0, events(ditched=True, ditched_at=9.5), outputs(), G)
    assert [x.kind for x in f] == ["ditched"] and f[0].crash and f[0].severity == Severity.CRITICAL
    assert "t = 9.5 s" in f[0].text and c.crashed == "ditched"
    assert c.check(10.1, events(ditched=True, ditched_at=9.5), outputs(), G) == []     # said once


def test_tipped_over_on_the_ground_is_a_crash_with_its_angle():
    c = CrashMonitor()
    f = c.check(3.0, events(), outputs(tipped=True, tilt=math.radians(70)), G)
    assert f[0].kind == "tipped_over" and f[0].crash and "70 deg" in f[0].text
    assert c.crashed == "tipped over"
    # a second crash reason after the first is not announced again
    assert c.check(3.1, events(ditched=True, ditched_at=3.05), outputs(tipped=True), G) == []


def test_a_touchdown_is_reported_one_tick_later_with_its_peak_load():
    c = CrashMonitor()
    assert c.check(5.0, events(touchdowns=1, touchdown_speed=2.5, peak_leg_load=10.0), outputs(), G) == []
    assert c.pending_touchdown == 5.0
    f = c.check(5.02, events(touchdowns=1, touchdown_speed=2.5, peak_leg_load=80.0, hard_landing=True),
                outputs(), G)
    assert [x.kind for x in f] == ["hard_landing"] and not f[0].crash and f[0].severity == Severity.WARNING
    assert "2.50 m/s" in f[0].text and "80 N" in f[0].text
    assert c.touchdowns == [(5.0, 2.5, 80.0, True)] and c.pending_touchdown is None
    assert c.summary()["hard_landings"] == 1


def test_a_soft_touchdown_is_recorded_not_announced():
    c = CrashMonitor()
    c.check(5.0, events(touchdowns=1, touchdown_speed=0.4, peak_leg_load=12.0), outputs(), G)
    assert c.check(5.02, events(touchdowns=1, touchdown_speed=0.4, peak_leg_load=12.0), outputs(), G) == []
    assert c.touchdowns == [(5.0, 0.4, 12.0, False)]


def test_a_snatch_is_judged_against_the_all_up_weight_and_named_by_the_dry_weight():
    """The limit is SNATCH_LOAD_FACTOR x (quad + load) g, whatever the buoyancy: a lift-off jerk of 12 N
    (12x the empty canister's dry weight; 48x its apparent weight half-submerged) says nothing, 25 N
    warns and names 25.5x the dry weight."""
    c = CrashMonitor(quad_mass=1.0)
    limit = SNATCH_LOAD_FACTOR * (1.0 + 0.1) * G
    assert c.snatch_limit(0.1 * G, G) == limit and 21.0 < limit < 22.0
    assert c.check(1.0, events(snatches=1, snatch_peak_tension=12.0), outputs(buoyancy=0.75), G) == []
    f = c.check(1.1, events(snatches=2, snatch_peak_tension=25.0), outputs(buoyancy=0.75), G)
    assert [x.kind for x in f] == ["snatch"] and f[0].severity == Severity.WARNING
    assert "25.0 N peak (25.5 x the load's dry weight, limit 22 N)" in f[0].text
    assert c.summary()["max_snatch_tension_n"] == 25.0
    assert [s["above_limit"] for s in c.summary()["snatches"]] == [False, True]
    assert c.summary()["snatches"][0] == {"t": 1.0, "peak_n": 12.0, "x_dry_weight": 12.2, "above_limit": False}


def test_snatch_warnings_are_rate_limited_and_the_held_ones_told():
    """Ten snatches above the limit in 10 s: one text at once, the rest held back and told (how many, the
    largest) once SNATCH_TEXT_PERIOD has passed; every one is in the report."""
    c = CrashMonitor(quad_mass=1.0)
    texts = []
    for k in range(10):
        texts += c.check(1.0 + k, events(snatches=k + 1, snatch_peak_tension=30.0 + k), outputs(), G)
    assert len(texts) == 1 and "30.0 N peak" in texts[0].text
    assert c.check(1.0 + SNATCH_TEXT_PERIOD - 0.1, events(snatches=10, snatch_peak_tension=39.0), outputs(), G) == []
    later = c.check(1.0 + SNATCH_TEXT_PERIOD, events(snatches=10, snatch_peak_tension=39.0), outputs(), G)
    assert len(later) == 1 and "9 more, up to 39.0 N peak, since t = 1 s" in later[0].text
    assert len(c.summary()["snatches"]) == 10 and c.summary()["max_snatch_tension_n"] == 39.0
    # the next one after another period is announced with nothing held
    f = c.check(2.0 + 2 * SNATCH_TEXT_PERIOD, events(snatches=11, snatch_peak_tension=50.0), outputs(), G)
    assert len(f) == 1 and "more" not in f[0].text


def test_a_new_flight_counts_its_own_touchdowns():
    c = CrashMonitor()
    c.check(5.0, events(touchdowns=1, touchdown_speed=0.4, peak_leg_load=12.0), outputs(), G)
    c.check(5.02, events(touchdowns=1, touchdown_speed=0.4, peak_leg_load=12.0), outputs(), G)
    c.start_flight()
    assert c.summary()["touchdowns"] == [] and c.summary()["max_snatch_tension_n"] == 0.0
    assert c.summary()["snatches"] == []
