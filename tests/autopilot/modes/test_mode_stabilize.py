"""STABILIZE: the pilot's lean, yaw rate and throttle (the motors' throttle, no altitude hold)."""
from autopilot.flight import Phase
from autopilot.modes.stabilize import Stabilize
from mode_fake import FakeVehicle, sticks


def test_stabilize_is_armable_stick_flown_with_a_manual_throttle_and_needs_no_position():
    m = Stabilize()
    assert m.allows_arming and not m.requires_position and m.stick_flown and m.manual_throttle
    assert m.enter(FakeVehicle(position_ok=False)).ok


def test_the_throttle_stick_is_the_thrust_with_mid_stick_at_the_hover_throttle():
    d = sticks(roll=0.1, pitch=-0.2, yaw_rate=0.3, throttle=0.35)
    v = FakeVehicle(pilot=d)
    Stabilize().step(v)
    (_, kw), = v.calls
    assert kw["lean"] == (0.1, -0.2) and kw["yaw_rate"] == 0.3
    assert abs(kw["thrust"] - 0.35 / 0.35 * v.hover_thrust) < 1e-9      # MOT_THST_HOVER 0.35: the hover weight
    assert "climb" not in kw and v.flight.thrust == kw["thrust"]
    v.params.set("MOT_THST_HOVER", 0.5, persist=False)
    v.calls.clear()
    Stabilize().step(v)
    assert abs(v.calls[0][1]["thrust"] - 0.7 * v.hover_thrust) < 1e-9


def test_on_the_ground_the_motors_idle_until_the_throttle_leaves_its_bottom():
    v = FakeVehicle(landed=True, phase=Phase.IDLE, pilot=sticks(throttle=0.0, throttle_zero=True))
    Stabilize().step(v)
    assert v.calls == []
    v.pilot = sticks(throttle=0.05)
    Stabilize().step(v)
    assert v.calls[0][0] == "fly_pilot"


def test_touching_down_with_the_throttle_at_its_bottom_idles_the_motors():
    v = FakeVehicle(landed=True, phase=Phase.FLY, pilot=sticks(throttle=0.0, throttle_zero=True))
    v.flight.target = "pilot"
    Stabilize().step(v)
    assert v.calls == [("idle_on_ground",)]


def test_without_a_pilot_it_holds_level_with_the_altitude_and_says_so():
    v = FakeVehicle(pilot=sticks())
    m = Stabilize()
    m.step(v)
    assert not m.watchable(v)            # a pilot's throttle is flown at every tick
    v.pilot = None
    m.step(v)
    assert v.calls[-1] == ("hold_here",) and "no pilot throttle" in v.texts[-1]
    assert m.level_attitude and m.watchable(v)
