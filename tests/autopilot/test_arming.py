"""Arming rules as units (autopilot.arming): the pre-arm reasons a GCS shows (the RC checks too), and the
auto-disarm."""
from __future__ import annotations

import math

import pytest

from autopilot.arming import (BOOT_READY_S, LANDED_DISARM_S, auto_disarm, auto_disarm_due, prearm_failure, rc_failure,
                              throttle_failure)
from autopilot.flight import Phase
from autopilot.modes import Mode, make_modes
from autopilot.params import ParamStore
from autopilot.pilot import demand
from autopilot.rc import Radio

MODES = make_modes()


@pytest.fixture
def params():
    return ParamStore()


def why(params, t=5.0, landed=True, mode=Mode.GUIDED, volts=12.4, batt_fs=False, crashed=""):
    return prearm_failure(t, landed, MODES[mode], params, volts, batt_fs, crashed)


def test_an_armable_vehicle_has_no_reason(params):
    assert why(params) == ""
    for m in (Mode.LOITER, Mode.ALT_HOLD):
        assert why(params, mode=m) == ""


def test_each_reason_is_named(params):
    assert why(params, crashed="ditched") == "PreArm: the vehicle has crashed (ditched)"
    assert why(params, t=BOOT_READY_S / 2) == "PreArm: waiting for the estimator to converge"
    assert why(params, landed=False) == "PreArm: not landed"
    assert why(params, mode=Mode.AUTO) == "Arm: mode AUTO not armable"
    assert why(params, mode=Mode.RTL) == "Arm: mode RTL not armable"
    assert why(params, volts=10.5).startswith("PreArm: battery 10.50 V below BATT_ARM_VOLT 10.80 V")
    assert why(params, batt_fs=True) == "PreArm: battery failsafe active"


def test_arming_check_zero_skips_the_battery_not_the_rest(params):
    params.set("ARMING_CHECK", 0, persist=False)
    assert why(params, volts=9.0) == "" and why(params, batt_fs=True) == ""
    assert why(params, landed=False) == "PreArm: not landed"


def test_auto_disarm_after_a_landing_and_without_a_takeoff():
    assert auto_disarm(10.0, Phase.LAND, None, 0.0, 10.0) == ""                 # not landed
    assert auto_disarm(10.0, Phase.LAND, 10.0 - LANDED_DISARM_S / 2, 0.0, 10.0) == ""
    assert auto_disarm(10.0, Phase.LAND, 10.0 - 2 * LANDED_DISARM_S, 0.0, 10.0) == "landed"
    # on the ground without a take-off: DISARM_DELAY after both the touch-down and the arming
    assert auto_disarm(20.0, Phase.IDLE, 0.0, 15.0, 10.0) == ""
    assert auto_disarm(26.0, Phase.IDLE, 0.0, 15.0, 10.0) == "auto-disarm: no take-off"
    assert auto_disarm(1e6, Phase.IDLE, 0.0, 15.0, 0.0) == ""                    # DISARM_DELAY 0: never
    assert auto_disarm(1e6, Phase.HOLD, 0.0, 15.0, 10.0) == ""


def test_the_auto_disarm_falls_due_when_it_acts():
    due = auto_disarm_due(Phase.IDLE, 3.0, 15.0, 10.0)
    assert due == 25.0
    assert auto_disarm(due - 1e-6, Phase.IDLE, 3.0, 15.0, 10.0) == ""
    assert auto_disarm(due + 1e-6, Phase.IDLE, 3.0, 15.0, 10.0) != ""
    assert auto_disarm_due(Phase.HOLD, 3.0, 15.0, 10.0) == math.inf
    assert auto_disarm_due(Phase.IDLE, None, 15.0, 10.0) == math.inf
    assert auto_disarm_due(Phase.IDLE, 3.0, 15.0, 0.0) == math.inf


# ---- RC: ARMING_CHECK's RC bit (ArduCopter's rc_checks_copter_sub, pilot_throttle_checks, arm_checks) ----

def read(r, t=0.0, **pulses_us):
    r.override({int(k[2:]): v * 1e-6 for k, v in pulses_us.items()})
    r.read(t, False)
    return r


def test_sitls_receiver_passes_the_rc_checks(params):
    assert rc_failure(read(Radio(params)), params) == ""


def test_the_rc_checks_name_the_stick_and_its_parameter(params):
    params.set("RC2_MIN", 1350, persist=False)
    assert rc_failure(read(Radio(params)), params) == "PreArm: Pitch radio min too high (RC2_MIN 1350 us)"
    params.set("RC2_MIN", 1000, persist=False)
    params.set("RC4_MAX", 1650, persist=False)
    assert rc_failure(read(Radio(params)), params) == "PreArm: Yaw radio max too low (RC4_MAX 1650 us)"
    params.set("RC4_MAX", 2000, persist=False)
    params.set("RC1_TRIM", 2100, persist=False)
    assert rc_failure(read(Radio(params)), params) == "PreArm: Roll radio trim above max (RC1_TRIM 2100 us)"


def test_a_throttle_below_fs_thr_value_and_the_radio_failsafe_refuse_arming(params):
    r = read(Radio(params), ch3=950)
    assert rc_failure(r, params) == "PreArm: Throttle below Failsafe (950 us, FS_THR_VALUE 975 us)"
    for k in range(1, 4):
        r.read(0.02 * k, False)                       # three reads below: the radio failsafe
    assert r.failsafe and rc_failure(r, params) == "PreArm: Radio failsafe on"
    params.set("ARMING_CHECK", 0, persist=False)
    assert rc_failure(r, params) == ""
    params.set("ARMING_CHECK", 64, persist=False)     # the RC bit alone
    assert rc_failure(r, params) == "PreArm: Radio failsafe on"


def test_arming_with_the_throttle_up_is_refused_but_not_for_a_gcs_in_guided(params):
    up = demand(read(Radio(params), ch3=1700).sticks(), params)
    mid = demand(read(Radio(params), ch3=1500).sticks(), params)
    low = demand(read(Radio(params), ch3=1000).sticks(), params)
    assert throttle_failure(up, MODES[Mode.LOITER], params) == "Arm: Throttle too high"
    assert throttle_failure(mid, MODES[Mode.LOITER], params) == ""
    assert throttle_failure(mid, MODES[Mode.STABILIZE], params) == "Arm: Throttle too high"   # manual: at zero
    assert throttle_failure(low, MODES[Mode.STABILIZE], params) == ""
    assert throttle_failure(up, MODES[Mode.GUIDED], params) == ""
    assert throttle_failure(None, MODES[Mode.STABILIZE], params) == ""                       # no pilot


def test_the_auto_disarm_waits_while_the_pilot_holds_the_throttle_up():
    assert auto_disarm(20.0, Phase.IDLE, 5.0, 0.0, 10.0, throttle_low=False) == ""
    assert auto_disarm(20.0, Phase.IDLE, 5.0, 0.0, 10.0, throttle_low=True) == "auto-disarm: no take-off"
    assert auto_disarm_due(Phase.IDLE, 5.0, 0.0, 10.0, throttle_low=False) == math.inf
