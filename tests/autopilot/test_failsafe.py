"""The failsafe module on its own: when each failsafe trips (ArduPilot's battery rules, the fence, the
GCS link) and what it does in each mode (autopilot.failsafe.respond). Simulation time passed in."""
from __future__ import annotations

import pytest

from autopilot.failsafe import ACTIONS, Action, Failsafes, Situation, Trip, respond
from autopilot.modes import Mode
from autopilot.params import ParamStore


def monitor(**overrides):
    p = ParamStore(overrides=overrides)
    return Failsafes(p), p


def trips_over(fs, volts, mah=0.0):
    """Feed a voltage profile (function of t) at 50 Hz for 10 s; the (t, trip) pairs."""
    out = []
    for k in range(500):
        t = k / 50
        trip = fs.battery(t, volts(t), mah)
        if trip is not None:
            out.append((t, trip))
    return out


def test_low_voltage_trips_after_batt_low_timer():
    fs, _ = monitor(BATT_LOW_TIMER=3)
    got = trips_over(fs, lambda t: 10.3 if t >= 1.0 else 12.4)
    assert len(got) == 1
    t, trip = got[0]
    assert t == 4.02                                       # more than 3 s after the first low sample (1.0 s)
    assert trip.name == "battery_low" and trip.action == Action.RTL        # BATT_FS_LOW_ACT 2
    assert trip.what == "battery 10.30 V below BATT_LOW_VOLT 10.5 V"
    assert fs.battery_failsafe and "battery_low" in fs.active


def test_a_sag_shorter_than_the_timer_is_ignored():
    fs, _ = monitor(BATT_LOW_TIMER=3)
    assert trips_over(fs, lambda t: 10.3 if 1.0 <= t < 3.5 else 12.4) == []
    assert not fs.battery_failsafe


def test_timer_zero_disables_the_voltage_test_not_the_capacity_test():
    fs, p = monitor(BATT_LOW_TIMER=0)
    assert trips_over(fs, lambda t: 9.0) == []
    used = p["BATT_CAPACITY"] - p["BATT_LOW_MAH"] + 1.0
    trip = fs.battery(11.0, 12.0, used)
    assert trip is not None and trip.name == "battery_low"
    assert trip.what == "battery 299 mAh left, below BATT_LOW_MAH 300 mAh"


def test_capacity_acts_at_once_and_critical_escalates_only():
    fs, p = monitor()
    cap = p["BATT_CAPACITY"]
    assert fs.battery(0.0, 12.4, cap - 299.0).name == "battery_low"     # no timer for mAh
    assert fs.battery(0.02, 12.4, cap - 299.0) is None                  # latched
    crit = fs.battery(0.04, 12.4, cap - 99.0)
    assert crit.name == "battery_critical" and crit.action == Action.LAND   # BATT_FS_CRT_ACT 1
    assert fs.battery(0.06, 12.4, cap - 299.0) is None                  # never back down to "low"
    assert fs.active == {"battery_low", "battery_critical"}


def test_fence_trips_once_and_rearms_inside_ninety_percent():
    fs, _ = monitor(FENCE_ENABLE=1, FENCE_RADIUS=50, FENCE_ACTION=4)
    home = (0.0, 0.0, 0.0)
    assert fs.fence(True, (49.0, 0.0, 5.0), home) is None
    trip = fs.fence(True, (51.0, 0.0, 5.0), home)
    assert trip.name == "fence" and trip.action == Action.BRAKE and "FENCE_RADIUS 50 m" in trip.what
    assert fs.fence(True, (60.0, 0.0, 5.0), home) is None                # once
    assert fs.fence(True, (46.0, 0.0, 5.0), home) is None and "fence" in fs.active
    assert fs.fence(True, (44.0, 0.0, 5.0), home) is None and "fence" not in fs.active
    assert fs.fence(True, (0.0, 0.0, 61.0), home).what.endswith("FENCE_ALT_MAX 60 m)")
    assert monitor()[0].fence(True, (1e4, 0.0, 0.0), home) is None       # FENCE_ENABLE 0


def test_gcs_loss_trips_once_until_regained():
    fs, _ = monitor(FS_GCS_ENABLE=5)
    assert fs.gcs_lost() == Trip("gcs", "GCS link lost", Action.LAND)
    assert fs.gcs_lost() is None
    assert fs.gcs_regained() and not fs.gcs_regained()
    assert fs.gcs_lost() is not None


def test_every_value_of_an_action_parameter_has_a_meaning():
    p = ParamStore()
    for name, table in ACTIONS.items():
        d = p.definition(name)
        assert sorted(table) == list(range(int(d.min), int(d.max) + 1)), name


def sit(mode=Mode.GUIDED, flying=True, mission=False, sampling=False, water=False):
    return Situation(mode=mode, flying=flying, mission_active=mission, sampling_mission=sampling, over_water=water)


P = ParamStore()


@pytest.mark.parametrize("trip,s,mode,outcome", [
    (Trip("battery_low", "b", Action.RTL), sit(), Mode.RTL, "RTL"),
    (Trip("battery_low", "b", Action.RTL), sit(Mode.AUTO, mission=True, sampling=True), Mode.RTL, "RTL"),
    (Trip("battery_low", "b", Action.RTL), sit(flying=False), None, "no action on the ground"),
    (Trip("battery_low", "b", Action.NONE), sit(), None, "reported only"),
    (Trip("battery_critical", "b", Action.LAND), sit(water=True), Mode.RTL, "RTL (over water: RTL instead of LAND)"),
    (Trip("battery_critical", "b", Action.LAND), sit(Mode.RTL), Mode.LAND, "LAND"),          # escalates an RTL
    (Trip("battery_low", "b", Action.RTL), sit(Mode.LAND), None, "RTL (already in LAND)"),   # never interrupts a landing
    (Trip("fence", "f", Action.BRAKE), sit(Mode.AUTO, mission=True), Mode.BRAKE, "BRAKE"),
    (Trip("gcs", "g", Action.CONTINUE), sit(Mode.AUTO, mission=True), None, "continuing the mission"),
    (Trip("gcs", "g", Action.CONTINUE), sit(Mode.GUIDED), Mode.RTL, "RTL"),
    (Trip("gcs", "g", Action.RTL), sit(Mode.AUTO, mission=True, sampling=True), None,
     "continuing the mission (SAMPLE_FS_GCS 0)"),
    (Trip("gcs", "g", Action.NONE), sit(Mode.AUTO, mission=True, sampling=True), None, "reported only"),
    (Trip("gcs", "g", Action.RTL), sit(Mode.AUTO, mission=True, sampling=False), Mode.RTL, "RTL"),
])
def test_respond_decides_per_mode(trip, s, mode, outcome):
    r = respond(trip, s, P)
    assert (r.mode, r.outcome) == (mode, outcome)
    assert r.critical == (mode is not None or outcome.endswith("(already in LAND)"))


def test_sample_fs_gcs_one_flies_rtl_in_a_sampling_mission():
    p = ParamStore(overrides={"SAMPLE_FS_GCS": 1})
    r = respond(Trip("gcs", "GCS link lost", Action.LAND), sit(Mode.AUTO, mission=True, sampling=True, water=True), p)
    assert r.mode == Mode.RTL and r.outcome == "RTL"
