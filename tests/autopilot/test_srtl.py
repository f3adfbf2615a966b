"""SMART_RTL's path (autopilot.srtl): a point beyond SRTL_ACCURACY, simplified when full,
deactivated with ArduPilot's text when nothing can be freed."""
from __future__ import annotations

import math

from autopilot.params import ParamStore
from autopilot.srtl import SmartRtlPath, prune_loops, simplify


def test_a_sample_becomes_a_point_once_the_vehicle_is_srtl_accuracy_away():
    p = SmartRtlPath(ParamStore())
    assert not p.active and "not armed" in p.why
    p.start((0.0, 0.0, 0.0))
    assert p.active and p.points == [(0.0, 0.0, 0.0)]
    for k in range(1, 101):                                 # 10 s flying east at 1 m/s, sampled at 10 Hz
        p.sample((k / 10.0, 0.0, 5.0))
    gaps = [math.dist(a, b) for a, b in zip(p.points, p.points[1:])]
    assert len(p.points) > 3 and min(gaps[1:]) >= 2.0 and max(gaps[1:]) < 2.0 + 0.1 + 1e-6


def test_simplify_and_prune_keep_the_shape_and_cut_the_loops():
    line = [(float(x), 0.0, 0.0) for x in range(20)]
    assert simplify(line, 0.5) == [line[0], line[-1]]
    loop = [(0, 0, 0), (10, 0, 0), (10, 10, 0), (0, 10, 0), (0.5, 0.5, 0), (-10, 0, 0)]
    assert prune_loops(loop, 2.0) == [(0, 0, 0), (-10, 0, 0)]     # back to the start: the loop is cut


def test_a_full_path_that_cannot_be_simplified_deactivates_smart_rtl():
    p = SmartRtlPath(ParamStore(overrides={"SRTL_POINTS": 5}))
    p.start((0.0, 0.0, 0.0))
    zigzag = [(3.0 * k, 3.0 * (k % 2), 0.0) for k in range(1, 10)]
    said = [p.sample(pos) for pos in zigzag]
    assert "SmartRTL deactivated: buffer full" in said and not p.active
    assert p.why == "SmartRTL deactivated: buffer full"
    assert SmartRtlPath(ParamStore(overrides={"SRTL_POINTS": 0})).why.startswith("SmartRTL: no path")
    q = SmartRtlPath(ParamStore(overrides={"SRTL_POINTS": 0}))
    q.start((0.0, 0.0, 0.0))
    assert q.why == "SmartRTL: SRTL_POINTS is 0"


def test_the_path_is_taken_newest_first_and_given_back():
    p = SmartRtlPath(ParamStore())
    p.start((0.0, 0.0, 0.0))
    p.sample((5.0, 0.0, 0.0))
    p.sample((10.0, 0.0, 0.0))
    route = p.take()
    assert route == [(10.0, 0.0, 0.0), (5.0, 0.0, 0.0), (0.0, 0.0, 0.0)] and p.points == []
    p.give_back(route[1:])
    assert p.points == [(0.0, 0.0, 0.0), (5.0, 0.0, 0.0)]
