"""SMART_RTL: the recorded path in reverse, its last point 2 m higher, then the landing."""
from autopilot.flight import Phase
from autopilot.modes.smart_rtl import SmartRtl
from mode_fake import FakePath, FakeVehicle


def test_without_a_path_it_is_refused_with_the_paths_reason_and_changes_nothing():
    v = FakeVehicle(path=FakePath(why="SmartRTL deactivated: buffer full"))
    r = SmartRtl().enter(v)
    assert not r.ok and r.reason == "Mode change to SMART_RTL failed: SmartRTL deactivated: buffer full"
    assert v.calls == [] and v.shaper.calls == []
    assert SmartRtl().enter(FakeVehicle(path=FakePath([(0, 0, 0)]))).ok


def test_it_retraces_the_path_newest_first_then_lands_where_it_armed():
    path = FakePath([(0.0, 0.0, 0.1), (0.0, 10.0, 5.0), (10.0, 10.0, 5.0)])
    v = FakeVehicle(path=path)
    m = SmartRtl()
    m.start(v, None)
    assert v.flight.phase == Phase.FLY and v.shaper.goal == (10.0, 10.0, 5.0)
    goals = []
    for _ in range(3):
        v.shaper.pos = list(v.shaper.goal)          # the target arrives (and stops) ...
        v.shaper.vel = [0.0, 0.0, 0.0]
        v.estimate.pos = tuple(v.shaper.goal)       # ... with the vehicle
        goals.append(v.shaper.goal)
        m.step(v)
    assert goals == [(10.0, 10.0, 5.0), (0.0, 10.0, 5.0), (0.0, 0.0, 2.1)]     # the last 2 m higher
    assert v.calls[-1] == ("begin_land", None)


def test_leaving_it_gives_back_what_was_not_flown():
    path = FakePath([(0.0, 0.0, 0.1), (0.0, 10.0, 5.0), (10.0, 10.0, 5.0)])
    v = FakeVehicle(path=path)
    m = SmartRtl()
    m.start(v, None)
    m.exit(v, None)
    assert path.given_back == [(10.0, 10.0, 5.0), (0.0, 10.0, 5.0), (0.0, 0.0, 0.1)]
