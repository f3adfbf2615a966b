"""ALT_HOLD: the pilot's lean and climb rate with the altitude held; no pilot: level."""
from autopilot.flight import Phase
from autopilot.modes.alt_hold import AltHold
from mode_fake import FakeVehicle, sticks


def test_alt_hold_flies_level_needs_no_position_and_is_armable():
    m = AltHold()
    assert m.level_attitude and m.allows_arming and not m.requires_position and m.stick_flown
    assert m.enter(FakeVehicle(position_ok=False)).ok


def test_leaving_it_the_target_moves_to_where_the_vehicle_drifted():
    v = FakeVehicle()
    z = v.shaper.pos[2]
    AltHold().exit(v, None)
    assert v.shaper.calls == [("reset", (3.0, 4.0, z))]      # the estimate's x/y, the held altitude
    v = FakeVehicle(landed=True, phase=Phase.IDLE)
    AltHold().exit(v, None)
    assert v.shaper.calls == []


def test_entered_in_flight_it_holds():
    v = FakeVehicle()
    AltHold().start(v, None)
    assert v.calls == [("hold_here",)]


def test_the_sticks_are_a_lean_a_climb_rate_and_a_yaw_rate():
    v = FakeVehicle(pilot=sticks(roll=0.2, pitch=0.1, climb=0.8, yaw_rate=-0.5, right=0.4, forward=-0.2))
    m = AltHold()
    m.step(v)
    assert v.calls == [("fly_pilot", {"lean": (0.2, 0.1), "climb": 0.8, "yaw_rate": -0.5})]
    assert not m.watchable(v)
    v.pilot = sticks()                                # centred: the hold (level, altitude) once
    m.step(v)
    m.step(v)
    assert v.calls[1:] == [("hold_here",)] and m.watchable(v)


def test_the_throttle_up_on_the_ground_takes_off_to_pilot_tkoff_alt_and_down_stops_it():
    v = FakeVehicle(landed=True, phase=Phase.IDLE, pilot=sticks(climb=0.5))
    AltHold().step(v)
    assert v.calls == [("begin_takeoff", 4.8 + 2.5)]   # PILOT_TKOFF_ALT 250 cm above where it is
    v.landed = False
    v.pilot = sticks(climb=-0.3)
    AltHold().step(v)
    assert v.calls[-1] == ("hold_here",)
    v = FakeVehicle(landed=True, phase=Phase.IDLE, pilot=sticks(climb=0.5))
    v.params.set("PILOT_TKOFF_ALT", 0, persist=False)
    AltHold().step(v)
    assert v.calls[0][0] == "fly_pilot" and v.calls[0][1]["climb"] == 0.5
    v = FakeVehicle(landed=True, phase=Phase.IDLE, pilot=sticks())    # mid-stick: stays on the ground
    AltHold().step(v)
    assert v.calls == []


def test_touching_down_under_the_pilot_idles_and_the_pilot_leaving_holds():
    v = FakeVehicle(landed=True, phase=Phase.FLY, pilot=sticks(climb=-0.5))
    v.flight.target = "pilot"
    AltHold().step(v)
    assert v.calls == [("idle_on_ground",)]
    v = FakeVehicle(pilot=sticks(roll=0.1, right=0.2))
    m = AltHold()
    m.step(v)
    v.pilot = None
    m.step(v)
    assert v.calls[-1] == ("hold_here",)
