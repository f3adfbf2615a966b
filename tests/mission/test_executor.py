"""Executor phase logic on synthetic NavState sequences (a kinematic stand-in, no plant)."""
from __future__ import annotations

import math

import pytest

from autopilot.params import ParamStore
from mission.executor import MissionExecutor, NavState
from mission.items import Cmd, Frame, MissionItem
from mission_helpers import FRAME, mk, sampling_mission
from mission_toy import Toy, phases, texts


def run(items, toy=None, overrides=None, t_max=900.0, **kw):
    ex = MissionExecutor(items, ParamStore(overrides=overrides or {}), FRAME)
    assert ex.start().ok
    toy = toy or Toy()
    ev = toy.run(ex, t_max=t_max, **kw)
    return ex, toy, ev


def test_full_sampling_mission_in_order():
    ex, toy, ev = run(sampling_mission())
    assert ex.state == "complete" and not toy.armed and toy.landed
    assert math.hypot(toy.pos[0], toy.pos[1]) < 0.5          # landed at home
    assert phases(ev) == ["approach", "settle", "dip", "fill", "ascend", "done"]
    reached = [e.seq for e in ev if e.kind == "item_reached"]
    assert reached == [1, 2, 3, 4, 5]
    assert ex.samples[0].outcome == "filled" and ex.samples[0].volume_ml >= 250
    kinds = [k for _t, k, _p, _s in toy.log]
    # the RETURN_TO_LAUNCH item asks the vehicle for its RTL, and is complete once landed
    assert kinds[0] == "takeoff" and "disarm" in kinds and "return" in kinds and kinds[-1] == "idle"
    assert kinds.index("disarm") > max(i for i, k in enumerate(kinds) if k == "return")
    # the dip happened over the sample point, never lower than SAMPLE_MIN_RNG above the water
    dip = [row for row in toy.log if row[2] in ("dip", "fill")]
    assert dip and all(row[3] == 4 for row in dip)


def test_dip_uses_rangefinder_and_keeps_min_height():
    lowest = []

    def stop(toy, ex, cmd):
        if ex.sample_phase in ("dip", "fill"):
            lowest.append(toy.state().range_down)
        return False
    ex, toy, ev = run(sampling_mission(depth=0.05), stop=stop)
    assert min(lowest) >= 0.25 - 1e-6                          # SAMPLE_MIN_RNG
    assert any("immersed" in t for t in texts(ev))


def test_phases_visible_while_running():
    seen = set()
    ex, toy, ev = run(sampling_mission(), stop=lambda toy, ex, cmd: seen.add(ex.sample_phase) and False)
    # the waypoint before the SAMPLE brought the vehicle over the point: the approach ends in its first tick
    assert {"settle", "dip", "fill", "ascend"} <= seen and phases(ev)[0] == "approach"


def test_fill_timeout_reported():
    toy = Toy(fill_rate=1.0)                                    # 1 mL/s: 250 mL would take 250 s
    ex, toy, ev = run(sampling_mission(tmax=30.0), toy=toy)
    assert ex.samples[0].outcome == "timeout"
    assert any("fill time limit 30 s" in t for t in texts(ev))
    assert ex.state == "complete"


def test_fill_reached_reported():
    ex, toy, ev = run(sampling_mission(volume=100.0))
    assert ex.samples[0].outcome == "filled"
    assert any(t.startswith("SAMPLE 4: ascend: filled") for t in texts(ev))


def test_lift_limited_fill_cut_short_with_message():
    toy = Toy(liftable=lambda v: 200.0)                          # 200 mL liftable, 10 % reserve -> 180
    # the target (150) is below the limit at the dip, but the battery sags during the fill
    toy.voltage = lambda t: 12.4 if t < 60 else 11.0
    toy.liftable = lambda v: 400.0 if v > 12 else 150.0
    ex, toy, ev = run(sampling_mission(volume=300.0, tmax=300.0), toy=toy)
    r = ex.samples[0]
    assert r.outcome == "lift_limit"
    assert 135 <= r.volume_ml < 300
    msg = [t for t in texts(ev) if "fill stopped at" in t]
    assert msg and "can lift 150 mL at 11.0 V" in msg[0]


def test_target_reduced_before_dip_when_unliftable():
    toy = Toy(liftable=lambda v: 200.0)
    ex, toy, ev = run(sampling_mission(volume=300.0), toy=toy)
    assert any("target 300 mL reduced to 180 mL" in t for t in texts(ev))
    assert ex.samples[0].target_ml == 180 and ex.samples[0].volume_ml >= 180


def test_no_lift_at_all_skips_sample():
    toy = Toy(liftable=lambda v: 0.0)
    ex, toy, ev = run(sampling_mission(), toy=toy)
    assert ex.samples[0].outcome == "lift_limit"
    assert "dip" not in phases(ev) and ex.state == "complete"


def test_snag_aborts_dip_climbs_then_rtl():
    snag_t = []

    def tension(t):
        return 20.0 if snag_t and t >= snag_t[0] else 0.0

    def stop(toy, ex, cmd):
        if ex.sample_phase == "fill" and not snag_t:
            snag_t.append(toy.t + 1.0)
        return False
    toy = Toy(extra_tension=tension)
    ex, toy, ev = run(sampling_mission(), toy=toy, stop=stop)
    assert ex.samples[0].outcome == "snag"
    assert "abort" in phases(ev)
    crit = [e for e in ev if e.kind == "statustext" and e.severity <= 2]
    assert any("snag" in e.text for e in crit)
    assert toy.rtl is not None and toy.rtl.failsafe == "snag"
    assert toy.pos[2] >= 8.0 - 0.3                          # climbed to transit before handing over
    assert ex.state == "paused" and ex.current_seq == 5     # the sample item is done


def test_snag_continue_when_configured():
    snag = {"on": False}

    def stop(toy, ex, cmd):
        if ex.sample_phase == "dip" and toy.state().load_immersion_depth > 0.02:
            snag["on"] = True
        return False
    toy = Toy(extra_tension=lambda t: 20.0 if snag["on"] else 0.0)
    ex, toy, ev = run(sampling_mission(), toy=toy, stop=stop, overrides={"SAMPLE_SNAG_ACT": 0})
    assert ex.samples[0].outcome == "snag" and toy.rtl is None and ex.state == "complete"


def test_tension_spike_shorter_than_debounce_ignored():
    spike = {"t": None}

    def stop(toy, ex, cmd):
        if ex.sample_phase == "fill" and spike["t"] is None:
            spike["t"] = toy.t
        return False
    toy = Toy(extra_tension=lambda t: 20.0 if spike["t"] is not None and spike["t"] <= t < spike["t"] + 0.2 else 0.0)
    ex, toy, ev = run(sampling_mission(), toy=toy, stop=stop)
    assert ex.samples[0].outcome == "filled"


def test_executor_has_no_failsafes_of_its_own():
    """Battery, GCS and fence failsafes are the vehicle's (autopilot.failsafe): a battery far below
    every limit does not stop the mission here; the vehicle would pause it by a mode change."""
    toy = Toy(voltage=lambda t: 9.0)
    ex, toy, ev = run(sampling_mission(), toy=toy)
    assert toy.rtl is None and ex.state == "complete" and ex.samples[0].outcome == "filled"
    assert not any("Failsafe" in t for t in texts(ev))


def test_sampling_and_has_samples_tell_the_vehicle_about_the_water():
    seen = set()
    ex, toy, ev = run(sampling_mission(), stop=lambda toy, ex, cmd: seen.add((ex.current_seq, ex.sampling)) and False)
    assert ex.has_samples
    assert (4, True) in seen and (3, False) in seen and (5, False) in seen
    assert not MissionExecutor(mk((Cmd.NAV_TAKEOFF, dict(z=5.0))), ParamStore(), FRAME).has_samples


def test_return_to_launch_item_waits_for_the_vehicle_to_land():
    items = mk((Cmd.NAV_TAKEOFF, dict(z=5.0)), (Cmd.NAV_WAYPOINT, dict(east=10.0, z=5.0)),
               (Cmd.NAV_RETURN_TO_LAUNCH, dict()))
    ex = MissionExecutor(items, ParamStore(), FRAME)
    ex.start()
    toy = Toy()
    toy.run(ex, stop=lambda toy, ex, cmd: cmd.kind == "return")
    assert ex.current_seq == 3 and ex.state == "active"
    # flying: the item stays current whatever the position
    cmd = ex.tick(NavState(toy.t + 1.0, (0.0, 0.0, 0.5)))
    assert cmd.kind == "return" and ex.current_seq == 3
    cmd = ex.tick(NavState(toy.t + 2.0, (0.0, 0.0, 0.0), landed=True))
    assert cmd.kind == "disarm" and ex.state == "complete"


def test_do_jump_repeats():
    items = mk((Cmd.NAV_TAKEOFF, dict(z=5.0)),
               (Cmd.NAV_WAYPOINT, dict(east=5.0, z=5.0)),
               (Cmd.NAV_WAYPOINT, dict(east=0.0, north=5.0, z=5.0)),
               (Cmd.DO_JUMP, dict(param1=2, param2=2)),
               (Cmd.NAV_LAND, dict(east=0.0, north=0.0, z=0.0)))
    ex, toy, ev = run(items)
    reached = [e.seq for e in ev if e.kind == "item_reached"]
    assert reached == [1, 2, 3, 2, 3, 2, 3, 5]
    assert ex.state == "complete" and not toy.armed


def test_do_jump_counts_reset_on_restart():
    items = mk((Cmd.NAV_TAKEOFF, dict(z=5.0)),
               (Cmd.NAV_WAYPOINT, dict(east=3.0, z=5.0)),
               (Cmd.DO_JUMP, dict(param1=2, param2=1)),
               (Cmd.NAV_LAND, dict()))
    ex, toy, ev = run(items)
    assert [e.seq for e in ev if e.kind == "item_reached"] == [1, 2, 2, 4]
    toy2 = Toy()
    ex.start()
    ev2 = toy2.run(ex)
    assert [e.seq for e in ev2 if e.kind == "item_reached"] == [1, 2, 2, 4]


def test_waypoint_hold_time_and_speed_change():
    items = mk((Cmd.NAV_TAKEOFF, dict(z=5.0)),
               (Cmd.DO_CHANGE_SPEED, dict(param1=1, param2=1.5)),
               (Cmd.NAV_WAYPOINT, dict(east=15.0, z=5.0, param1=4.0)),
               (Cmd.NAV_LAND, dict()))
    ex, toy, ev = run(items)
    pos_rows = [row for row in toy.log if row[1] in ("position",) and row[3] == 3]
    hold_rows = [row for row in toy.log if row[1] == "hold" and row[3] == 3]
    assert pos_rows and len(hold_rows) == pytest.approx(40, abs=2)     # 4 s at 10 Hz
    assert ex.state == "complete"


def test_speed_change_applies_to_commands():
    items = mk((Cmd.NAV_TAKEOFF, dict(z=5.0)),
               (Cmd.DO_CHANGE_SPEED, dict(param1=1, param2=1.5)),
               (Cmd.NAV_WAYPOINT, dict(east=15.0, z=5.0)))
    ex = MissionExecutor(items, ParamStore(), FRAME)
    ex.start()
    s = NavState(0.0, (0.0, 0.0, 5.0))
    cmd = ex.tick(s)
    assert cmd.kind == "position" and cmd.speed_xy == 1.5


def test_delays_hold_position():
    items = mk((Cmd.NAV_TAKEOFF, dict(z=5.0)),
               (Cmd.CONDITION_DELAY, dict(param1=3.0)),
               (Cmd.NAV_DELAY, dict(param1=2.0)),
               (Cmd.NAV_LOITER_TIME, dict(east=4.0, z=5.0, param1=2.0)),
               (Cmd.NAV_LAND, dict()))
    ex, toy, ev = run(items)
    holds2 = [r for r in toy.log if r[3] == 2 and r[1] == "hold"]
    holds3 = [r for r in toy.log if r[3] == 3 and r[1] == "hold"]
    assert len(holds2) == pytest.approx(30, abs=2) and len(holds3) == pytest.approx(20, abs=2)
    assert ex.state == "complete"


def test_loiter_unlimited_until_set_current():
    items = mk((Cmd.NAV_TAKEOFF, dict(z=5.0)),
               (Cmd.NAV_LOITER_UNLIM, dict(east=4.0, z=5.0)),
               (Cmd.NAV_LAND, dict()))
    ex = MissionExecutor(items, ParamStore(), FRAME)
    ex.start()
    toy = Toy()
    toy.run(ex, t_max=60.0)
    assert ex.current_seq == 2 and ex.state == "active"
    assert ex.set_current(3).ok
    toy.run(ex, t_max=120.0)
    assert ex.state == "complete" and not toy.armed


def test_pause_and_resume():
    items = mk((Cmd.NAV_TAKEOFF, dict(z=5.0)), (Cmd.NAV_WAYPOINT, dict(east=30.0, z=5.0)), (Cmd.NAV_LAND, dict()))
    ex = MissionExecutor(items, ParamStore(), FRAME)
    ex.start()
    toy = Toy()
    toy.run(ex, stop=lambda toy, ex, cmd: toy.pos[0] > 10.0)
    assert ex.pause().ok and ex.state == "paused"
    x_paused = toy.pos[0]
    toy.run(ex, t_max=toy.t + 10.0)
    assert abs(toy.pos[0] - x_paused) < 0.5                  # held
    assert ex.resume().ok
    toy.run(ex, t_max=toy.t + 200)
    assert ex.state == "complete"


def test_not_started_and_empty():
    ex = MissionExecutor(mk(), ParamStore(), FRAME)
    assert ex.state == "none" and not ex.start().ok
    ex = MissionExecutor(sampling_mission(), ParamStore(), FRAME)
    assert ex.tick(NavState(0.0, (0.0, 0.0, 0.0), landed=True)).kind == "idle"
    assert not ex.set_current(99).ok and not ex.start(first=99).ok


def test_on_ground_without_takeoff_refuses_to_fly():
    items = mk((Cmd.NAV_WAYPOINT, dict(east=5.0, z=5.0)))
    ex = MissionExecutor(items, ParamStore(), FRAME)
    ex.start()
    cmd = ex.tick(NavState(0.0, (0.0, 0.0, 0.0), landed=True))
    assert cmd.kind == "idle" and "TAKEOFF" in cmd.reason
    assert any("not a TAKEOFF" in t for t in texts(ex.drain_events()))


def test_swing_must_settle_before_dip():
    toy = Toy(swing_gain=0.1)
    settle = {}

    def swing_state(toy, ex, cmd):
        if ex.sample_phase == "settle":
            settle.setdefault("t0", toy.t)
        if ex.sample_phase == "dip":
            settle.setdefault("t_dip", toy.t)
        return False
    ex, toy, ev = run(sampling_mission(), toy=toy, stop=swing_state, overrides={"SAMPLE_SETTLE_S": 4.0})
    assert settle["t_dip"] - settle["t0"] >= 4.0 - 1e-6


def test_unsettled_swing_gives_up():
    class Swinging(Toy):
        def state(self):
            s = super().state()
            return s._replace(swing_angle=0.3)
    ex, toy, ev = run(sampling_mission(), toy=Swinging(), overrides={"SAMPLE_SETTLE_TO": 10.0})
    assert ex.samples[0].outcome == "not_settled"
    assert "dip" not in phases(ev) and ex.state == "complete"


def test_no_rangefinder_abandons_sample():
    toy = Toy(range_ok=False)
    ex, toy, ev = run(sampling_mission(), toy=toy)
    assert ex.samples[0].outcome == "no_range" and ex.state == "complete"


def test_floating_canister_fills_at_lowest_safe_height():
    # immersion asked deeper than the quad may go (0.30 - SAMPLE_MIN_RNG 0.25 = 0.05 m)
    ex, toy, ev = run(sampling_mission(depth=0.2), overrides={"SAMPLE_MIN_RNG": 0.25})
    assert any("lowest safe height" in t for t in texts(ev))
    assert ex.samples[0].outcome == "filled"


def test_events_carry_seq_and_phase_for_statustext():
    ex, toy, ev = run(sampling_mission())
    st = [e for e in ev if e.kind == "statustext"]
    assert all(len(e.text) <= 250 for e in st)
    assert all(e.data.get("sample_phase") is None or e.seq == 4 for e in st)
    assert [e.seq for e in ev if e.kind == "mission_current"] == [1, 2, 3, 4, 5]


def test_a_new_mission_does_not_cut_a_sample_short_and_a_paused_one_resumes_at_its_index():
    """While a SAMPLE runs (not on its way to a point: ArduCopter restarts only its WP sub-mode), a new
    mission leaves it to finish and goes on at the next index of the new list; paused (AUTO left), the
    mission resumes at the current index of the new mission, or at item 1 when it has none; 0 as the
    current item is item 1 (ArduPilot)."""
    items = sampling_mission()

    def stop_in_fill(toy, ex, cmd):
        return ex.sample_phase == "fill"
    ex, toy, ev = run(items, stop=stop_in_fill)
    assert ex.sample_phase == "fill" and ex.current_seq == 4
    ex.replace(list(items[:5]) + [MissionItem(5, int(Cmd.NAV_LAND), Frame.GLOBAL_RELATIVE_ALT)])  # RTL -> LAND
    assert ex.sample_phase == "fill" and not [e for e in ex.drain_events() if "mission changed" in (e.text or "")]
    ev = toy.run(ex, t_max=toy.t + 600)
    assert ex.samples and ex.samples[0].outcome == "filled"
    assert [e.seq for e in ev if e.kind == "item_reached"][-1] == 5 and ex.state == "complete"
    ex = MissionExecutor(items, ParamStore(), FRAME)
    assert ex.start().ok and ex.set_current(3).ok and ex.pause().ok
    ex.replace(items[:3])
    assert ex.current_seq == 1 and ex.resume().ok
    assert ex.set_current(0).ok and ex.current_seq == 1
