"""The radio (autopilot.rc): ArduPilot's channel maths, the overrides over SITL's receiver, the throttle
failsafe's three rules, the switches' positions and debounce. Simulation time passed in."""
from __future__ import annotations

import math

import pytest

from autopilot import rc
from autopilot.params import ParamStore
from autopilot.rc import Calibration, Debounce, Radio, angle_input, mode_position, range_input, range_mid

US = 1e-6
SITL = Calibration(1000 * US, 1500 * US, 2000 * US, 20 * US, False)
THR = Calibration(1000 * US, 1500 * US, 2000 * US, 30 * US, False)


def test_a_stick_reads_as_arducopters_pwm_to_angle_with_its_dead_zone():
    assert angle_input(1500 * US, SITL) == 0.0 and angle_input(1515 * US, SITL) == 0.0        # in the dead zone
    assert math.isclose(angle_input(1760 * US, SITL), 240 / 480)                               # (1760-1520)/(2000-1520)
    assert math.isclose(angle_input(1240 * US, SITL), -240 / 480)
    assert angle_input(2500 * US, SITL) == 1.0 and angle_input(100 * US, SITL) == -1.0          # constrained
    rev = SITL._replace(reversed=True)
    assert math.isclose(angle_input(1760 * US, rev), -0.5)


def test_the_throttle_reads_above_its_minimum_and_dead_zone():
    assert range_input(1000 * US, THR) == 0.0 and range_input(1030 * US, THR) == 0.0
    assert math.isclose(range_input(1515 * US, THR), 485 / 970) and range_input(2000 * US, THR) == 1.0
    assert math.isclose(range_mid(THR), (1500 - 1030) / 970)      # get_control_mid: 484.5 of 1000


def test_the_flight_mode_switch_bands_and_its_limits():
    assert [mode_position(u * US) for u in (1165, 1295, 1425, 1555, 1685, 1815)] == [0, 1, 2, 3, 4, 5]   # MAVProxy's `switch`
    assert mode_position(1230 * US) == 0 and mode_position(1231 * US) == 1 and mode_position(1750 * US) == 5
    assert mode_position(800 * US) is None and mode_position(2200 * US) is None and mode_position(0.0) is None


def test_a_switch_changes_after_holding_two_hundred_ms():
    d = Debounce(0)
    assert not d.update(3, 1.00) and not d.settled
    assert not d.update(3, 1.10) and not d.update(3, 1.18)
    assert d.update(3, 1.20) and d.current == 3 and d.settled
    assert not d.update(2, 1.30) and not d.update(4, 1.45) and not d.update(4, 1.60)   # a new position restarts it
    assert d.update(4, 1.65)
    d.reset()
    assert not d.update(4, 2.0) and d.update(4, 2.2)              # after a reset the present position counts


def radio(**params):
    return Radio(ParamStore(overrides=params))


def test_the_idle_receiver_is_sitls_and_is_no_pilot():
    r = radio()
    assert r.read(0.0, False) is None
    assert [round(p / US) for p in r.pulses] == list(rc.SITL_IDLE_PULSES_US) and not r.pilot
    assert r.sticks() == (0.0, 0.0, 0.0, 0.0, pytest.approx(470 / 970))


def test_an_override_reads_until_released_and_a_stick_override_is_a_pilot():
    r = radio()
    r.override({5: 1425 * US})
    r.read(0.02, False)
    assert round(r.pulses[4] / US) == 1425 and r.overridden == (5,) and not r.pilot   # the mode switch: no pilot
    r.override({3: 1700 * US})
    r.read(0.04, False)
    assert r.pilot and r.sticks().throttle > r.sticks().throttle_mid
    r.override({3: 0.0, 5: 0.0})                            # 0 releases: the receiver again, no RC loss
    r.read(0.06, False)
    assert [round(p / US) for p in r.pulses] == list(rc.SITL_IDLE_PULSES_US) and not r.pilot
    assert r.pilot_lost == "" and not r.failsafe


def test_rc_override_time_zero_ignores_overrides():
    r = radio(RC_OVERRIDE_TIME=0)
    assert not r.override({3: 1700 * US})
    r.read(0.0, False)
    assert not r.overridden and not r.pilot


def test_a_lapsed_stick_override_is_rc_loss_until_the_pilot_is_back():
    r = radio()
    r.override({1: 1500 * US, 2: 1500 * US, 3: 1500 * US, 4: 1500 * US})
    r.read(0.0, True)
    r.expire([1, 2, 3, 4])
    assert r.read(0.02, True) == "on" and r.failsafe and not r.pilot
    assert r.failsafe_why == "RC override of channels 1, 2, 3, 4 stopped for RC_OVERRIDE_TIME 3 s"
    assert r.read(0.04, True) is None                       # the receiver reads, the failsafe stays
    r.override({3: 1500 * US})
    assert r.read(0.06, True) == "off" and not r.failsafe and r.pilot


def test_a_lapsed_switch_override_is_no_rc_loss():
    r = radio()
    r.override({5: 1425 * US})
    r.read(0.0, True)
    r.expire([5])
    assert r.read(0.02, True) is None and not r.failsafe


def test_three_reads_below_fs_thr_value_trip_it_and_three_good_ones_clear_it():
    r = radio()
    r.override({3: 950 * US})
    assert [r.read(0.02 * k, True) for k in range(3)] == [None, None, "on"]
    assert r.failsafe_why == "throttle 950 us below FS_THR_VALUE 975 us"
    r.override({3: 1500 * US})
    assert [r.read(0.1 + 0.02 * k, True) for k in range(3)] == [None, None, "off"]
    r.override({3: 950 * US})
    assert [r.read(0.2 + 0.02 * k, True) for k in range(2)] == [None, None]
    r.override({3: 1500 * US})                              # two low reads, then good ones: no trip
    assert r.read(0.3, True) is None and not r.failsafe


def test_no_input_trips_it_after_half_a_second_or_two_with_overrides_active():
    r = radio()
    r.read(0.0, True)
    r.signal = False                                        # SIM_RC_FAIL 1: the receiver has no pulses
    assert r.read(0.48, True) is None and r.next_due() == pytest.approx(0.5)
    assert r.read(0.5, True) == "on" and r.failsafe_why == "no RC input for 0.5 s"
    r = radio()
    r.signal = False
    r.override({3: 1500 * US})
    r.read(1.0, True)                                       # the GCS's overrides are input
    assert r.read(2.98, True) is None and r.read(3.0, True) == "on"
    assert r.failsafe_why == "no RC input for 2 s"


def test_it_never_trips_with_fs_thr_enable_zero_and_clears_when_set_to_zero():
    r = radio(FS_THR_ENABLE=0)
    r.override({3: 900 * US})
    assert all(r.read(0.02 * k, True) is None for k in range(10)) and not r.failsafe
    r = radio()
    r.override({3: 900 * US})
    [r.read(0.02 * k, True) for k in range(3)]
    r.params.set("FS_THR_ENABLE", 0, persist=False)
    assert r.read(0.1, True) == "off"


def test_nothing_trips_before_input_was_seen_unless_armed():
    r = radio()
    r.signal = False                                        # no pulses from boot
    assert r.read(1.0, False) is None and not r.failsafe
    assert r.read(1.02, True) == "on"


def test_the_gcs_failsafe_clears_the_overrides_without_rc_loss():
    r = radio()
    r.override({3: 1500 * US})
    r.read(0.0, True)
    r.clear_overrides()
    assert r.read(0.02, True) is None and not r.overridden and not r.pilot and not r.failsafe
