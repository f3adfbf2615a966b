"""The quad's own footprint against the site's shores (issue 31): a GUIDED target where the frame would
touch the bank is flown but said (a propeller resting on the Round Pond's kerb for 20 s, then snagging on
the climb, tipped the quad into the pond with no word before); in AUTO a SAMPLE whose dip point is that
near the shore is refused at upload, with the reason. The default site: a vertical stone kerb, the
water 0.4 m below it; dipping, the quad's CM is SAMPLE_MIN_RNG (0.25 m) above the water, 0.15 m below
the kerb's top, so its propellers (arm 0.24 m + radius 0.15 m) need 0.39 m from the waterline."""
from __future__ import annotations

from autopilot.interface import PositionTarget
from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from mission.builtin import builtin_mission_items
from mission.items import Cmd
from mission.status import Severity

SHORE_E = -15.0      # m east of home: the pond's east waterline on the home's parallel


def _texts(v, since=0):
    return [(e.severity, e.text) for e in v._events[since:] if getattr(e, "text", None)]


def test_the_footprint_clears_the_kerb_only_0_39_m_out_at_the_dip_height():
    v = build_vehicle()
    for d, touches in ((0.10, True), (0.25, True), (0.35, True), (0.45, False), (3.0, False)):
        assert (v.shore_clearance((SHORE_E - d, 0.0, -0.15)) < 0.0) == touches, d
    assert v.shore_clearance((SHORE_E - 0.25, 0.0, 3.0)) > 2.0          # above the kerb: nothing to touch


def test_a_guided_target_where_the_frame_would_touch_the_bank_is_flown_but_said():
    v = build_vehicle(controller="pid")
    v.advance(1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(3.0).ok
    v.advance(6.0)
    n = len(v._events)
    assert v.set_position_target(PositionTarget(pos_enu=(SHORE_E - 3.0, 0.0, 3.0))).ok
    assert not any(sev == Severity.WARNING for sev, _ in _texts(v, n))
    n = len(v._events)
    assert v.set_position_target(PositionTarget(pos_enu=(SHORE_E - 0.25, 0.0, -0.15))).ok
    warn = [t for sev, t in _texts(v, n) if sev == Severity.WARNING]
    assert len(warn) == 1 and "frame would touch the bank" in warn[0] and "0.14 m into it" in warn[0]


def _mission(v, east_m: float):
    """The built-in mission with its sample point moved to ``east_m`` east of home, as a GCS would upload
    it item by item (``slung-sitl plan`` keeps sample points 2 m off a shore by itself)."""
    from dataclasses import replace
    from mission.items import sample_anchor
    items = builtin_mission_items()
    smp = next(it for it in items if int(it.command) == Cmd.SAMPLE)
    at = sample_anchor(items, smp.seq)
    lat, lon, _ = v.origin.to_geodetic(east_m, 0.0, 0.0)
    return [replace(it, x=lat, y=lon) if it.seq == at.seq else it for it in items]


def test_a_sample_point_whose_dip_would_touch_the_kerb_is_refused_at_upload():
    v = build_vehicle()
    r = v.set_mission(_mission(v, SHORE_E - 0.25))
    assert not r.ok and "would touch the bank" in r.reason and "SAMPLE_MIN_RNG" in r.reason
    assert "0.14 m into it" in r.reason and r.code == "invalid_param5_x"
    assert v.set_mission(_mission(v, SHORE_E - 2.0)).ok
