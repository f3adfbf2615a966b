"""Arming rules as units (autopilot.arming): the pre-arm reasons a GCS shows, and the auto-disarm."""
from __future__ import annotations

import math

import pytest

from autopilot.arming import BOOT_READY_S, LANDED_DISARM_S, auto_disarm, auto_disarm_due, prearm_failure
from autopilot.flight import Phase
from autopilot.modes import Mode, make_modes
from autopilot.params import ParamStore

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
