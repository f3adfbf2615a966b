"""The failsafe module on its own: when each failsafe trips (ArduPilot's battery rules, the fence, the
GCS link) and what it does in each mode (autopilot.failsafe.respond). Simulation time passed in."""
from __future__ import annotations

import pytest

from autopilot.failsafe import ACTIONS, Action, Failsafes, Situation, Trip, apply, respond
from autopilot.failsafe import action as failsafe_action
from autopilot.modes import Mode, mode_class
from autopilot.params import ParamStore
from mission.status import Result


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


def test_fence_trips_once_clears_inside_and_trips_again_twenty_metres_out():
    """ArduCopter's circle: a breach at the radius (here less the canister's reach: none in this
    monitor), not again while out, cleared once back inside; the backup fence 20 m beyond where it
    breached trips afresh; the ceiling; nothing with FENCE_ENABLE 0."""
    fs, _ = monitor(FENCE_ENABLE=1, FENCE_RADIUS=50, FENCE_ACTION=4)
    home = (0.0, 0.0, 0.0)
    assert fs.fence(True, (49.0, 0.0, 5.0), home) is None
    trip = fs.fence(True, (51.0, 0.0, 5.0), home)
    assert trip.name == "fence" and trip.action == Action.BRAKE and trip.notice == "Circle fence breached"
    assert trip.what == "Circle fence breached (51.0 m from home, FENCE_RADIUS 50 m)"
    assert fs.fence(True, (70.0, 0.0, 5.0), home) is None and "fence" in fs.active     # once
    assert fs.fence(True, (71.5, 0.0, 5.0), home).notice == "Circle fence breached"   # 20 m past 51 m
    assert fs.fence(True, (49.0, 0.0, 5.0), home) is None and "fence" not in fs.active  # back inside
    assert fs.fence(True, (0.0, 0.0, 61.0), home).what.endswith("FENCE_ALT_MAX 60 m)")
    assert monitor()[0].fence(True, (1e4, 0.0, 0.0), home) is None       # FENCE_ENABLE 0


def test_fence_more_than_100_m_out_lands_and_on_the_ground_disarms():
    fs, p = monitor(FENCE_ENABLE=1, FENCE_RADIUS=50, FENCE_ACTION=1)
    trip = fs.fence(True, (151.0, 0.0, 5.0), (0.0, 0.0, 0.0))          # 101 m outside
    assert trip.action == Action.LAND and "more than 100 m" in trip.what
    r = respond(Trip("fence", "f", Action.RTL), sit(Mode.LOITER, flying=False), p)
    assert r.disarm and r.disarm_why == "fence breach"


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


def sit(mode=Mode.GUIDED, flying=True, mission=False, sampling=False, water=False, landing=None, pilot=None,
        battery_lands=False):
    return Situation(mode=mode, flying=flying, mission_active=mission, sampling_mission=sampling, over_water=water,
                     landing=(mode == Mode.LAND) if landing is None else landing,
                     autopilot_mode=mode_class(mode).is_autopilot if pilot is None else not pilot,
                     battery_lands=battery_lands)


P = ParamStore()                     # FS_OPTIONS 16: continue in pilot-controlled modes on GCS loss
NO_OPTIONS = ParamStore(overrides={"FS_OPTIONS": 0})
LANDING_GOES_ON = ParamStore(overrides={"FS_OPTIONS": 8})
AUTO_GOES_ON = ParamStore(overrides={"FS_OPTIONS": 2})
RTL_CHAIN = (Mode.RTL, Mode.LAND)


@pytest.mark.parametrize("trip,s,params,modes,outcome", [
    (Trip("battery_low", "b", Action.RTL), sit(), P, RTL_CHAIN, "RTL"),
    (Trip("battery_low", "b", Action.RTL), sit(Mode.AUTO, mission=True, sampling=True), P, RTL_CHAIN, "RTL"),
    (Trip("battery_low", "b", Action.RTL), sit(flying=False), P, (), "no action on the ground"),
    (Trip("battery_low", "b", Action.NONE), sit(), P, (), "reported only"),
    (Trip("battery_critical", "b", Action.LAND), sit(water=True), P, (Mode.RTL, Mode.LAND),   # (LAND: if RTL refuses)
     "RTL (over water: RTL instead of LAND)"),
    (Trip("battery_critical", "b", Action.LAND), sit(Mode.RTL), P, (Mode.LAND,), "LAND"),          # escalates an RTL
    # ArduCopter: a failsafe interrupts a landing unless FS_OPTIONS bit 3 (8) says continue
    (Trip("battery_low", "b", Action.RTL), sit(Mode.LAND), P, RTL_CHAIN, "RTL"),
    (Trip("battery_low", "b", Action.RTL), sit(Mode.LAND), LANDING_GOES_ON, (),
     "LAND (already in LAND) (continuing the landing: FS_OPTIONS)"),
    (Trip("gcs", "g", Action.RTL), sit(Mode.RTL, landing=True), LANDING_GOES_ON, (Mode.LAND,),
     "LAND (continuing the landing: FS_OPTIONS)"),
    (Trip("gcs", "g", Action.RTL), sit(Mode.LAND, battery_lands=True), P, (),
     "LAND (already in LAND) (continuing the landing: battery failsafe)"),
    (Trip("fence", "f", Action.BRAKE), sit(Mode.AUTO, mission=True), P, (Mode.BRAKE, Mode.LAND), "BRAKE"),
    (Trip("fence", "f", Action.RTL), sit(Mode.LAND), NO_OPTIONS, (), "RTL (already in LAND)"),   # the fence never interrupts a landing
    (Trip("gcs", "g", Action.CONTINUE), sit(Mode.AUTO, mission=True), P, (), "continuing the mission"),
    (Trip("gcs", "g", Action.CONTINUE), sit(Mode.GUIDED), P, RTL_CHAIN, "RTL"),
    (Trip("gcs", "g", Action.RTL), sit(Mode.AUTO, mission=True, sampling=True), P, (),
     "continuing the mission (SAMPLE_FS_GCS 0)"),
    (Trip("gcs", "g", Action.NONE), sit(Mode.AUTO, mission=True, sampling=True), P, (), "reported only"),
    (Trip("gcs", "g", Action.RTL), sit(Mode.AUTO, mission=True, sampling=False), P, RTL_CHAIN, "RTL"),
    (Trip("gcs", "g", Action.RTL), sit(Mode.AUTO, mission=True), AUTO_GOES_ON, (), "continuing the mission (FS_OPTIONS)"),
    (Trip("gcs", "g", Action.RTL), sit(Mode.LOITER), P, (), "continuing in LOITER (FS_OPTIONS: pilot-controlled mode)"),
    (Trip("gcs", "g", Action.RTL), sit(Mode.LOITER), NO_OPTIONS, RTL_CHAIN, "RTL"),
    (Trip("battery_low", "b", Action.RTL), sit(Mode.LOITER), P, RTL_CHAIN, "RTL"),   # the option is the GCS's only
    (Trip("gcs", "g", Action.SMART_RTL), sit(), P, (Mode.SMART_RTL, Mode.RTL, Mode.LAND), "SMART_RTL"),
    (Trip("gcs", "g", Action.SMART_RTL_LAND), sit(water=True), P, (Mode.SMART_RTL, Mode.RTL, Mode.LAND), "SMART_RTL"),
    (Trip("gcs", "g", Action.AUTO_LAND_START), sit(), P, (Mode.AUTO_RTL, Mode.RTL, Mode.LAND), "AUTO_RTL"),
    (Trip("gcs", "g", Action.BRAKE), sit(Mode.RTL), P, (Mode.BRAKE, Mode.LAND), "BRAKE"),
])
def test_respond_decides_per_situation(trip, s, params, modes, outcome):
    r = respond(trip, s, params)
    assert (r.modes, r.outcome) == (modes, outcome)
    assert not r.disarm
    assert r.critical == (bool(modes) or "(already in" in outcome)


def test_terminate_stops_the_motors_in_flight_only():
    r = respond(Trip("battery_critical", "b", Action.TERMINATE), sit(), P)
    assert r.disarm and r.modes == () and r.outcome == "TERMINATE: motors stopped" and r.critical
    assert not respond(Trip("battery_critical", "b", Action.TERMINATE), sit(flying=False), P).disarm


@pytest.mark.parametrize("name,value,action", [
    ("FS_GCS_ENABLE", 2, Action.RTL), ("FS_GCS_ENABLE", 6, Action.AUTO_LAND_START), ("FS_GCS_ENABLE", 7, Action.BRAKE),
    ("BATT_FS_LOW_ACT", 5, Action.TERMINATE), ("BATT_FS_CRT_ACT", 6, Action.AUTO_LAND_START),
    ("BATT_FS_CRT_ACT", 7, Action.BRAKE), ("FENCE_ACTION", 3, Action.SMART_RTL),
])
def test_arducopters_values_are_accepted_with_its_meaning(name, value, action):
    p = ParamStore()
    assert p.set(name, value) == value          # QGC offers 0..7: the table no longer refuses them
    assert failsafe_action(p, name) == action


class _Ctx:
    """What apply() touches of the vehicle: change_mode (refusing SMART_RTL and AUTO_RTL, as this vehicle
    does without a path or a landing sequence), say, disarm_now."""

    def __init__(self, refused=(Mode.SMART_RTL, Mode.AUTO_RTL)):
        self.refused, self.mode, self.texts, self.disarmed = refused, Mode.GUIDED, [], None

    def change_mode(self, mode):
        if mode in self.refused:
            return Result.denied(f"Mode change to {mode.value} failed")
        self.mode = mode
        return Result.accepted()

    def say(self, text, severity=None):
        self.texts.append(text)

    def disarm_now(self, why):
        self.disarmed = why


@pytest.mark.parametrize("action,mode,text", [
    (Action.SMART_RTL, Mode.RTL, "SmartRTL Unavailable, Trying RTL Mode"),
    (Action.SMART_RTL_LAND, Mode.LAND, "SmartRTL Unavailable, Using Land Mode"),
    (Action.AUTO_LAND_START, Mode.RTL, "Trying RTL Mode"),
    (Action.BRAKE, Mode.BRAKE, None),
    (Action.RTL, Mode.RTL, None),
])
def test_apply_flies_the_first_mode_of_the_chain_that_accepts(action, mode, text):
    v = _Ctx()
    apply(respond(Trip("gcs", "g", action), sit(), P), v)
    assert v.mode == mode and v.texts == ([text] if text else []) and v.disarmed is None


def test_apply_terminates():
    v = _Ctx()
    apply(respond(Trip("battery_critical", "b", Action.TERMINATE), sit(), P), v)
    assert v.disarmed == "failsafe: terminate" and v.mode == Mode.GUIDED


def test_sample_fs_gcs_one_flies_rtl_in_a_sampling_mission():
    p = ParamStore(overrides={"SAMPLE_FS_GCS": 1})
    r = respond(Trip("gcs", "GCS link lost", Action.LAND), sit(Mode.AUTO, mission=True, sampling=True, water=True), p)
    assert r.mode == Mode.RTL and r.outcome == "RTL"


def test_fence_type_chooses_the_circle_and_the_ceiling():
    home = (0.0, 0.0, 0.0)
    circle_only, _ = monitor(FENCE_ENABLE=1, FENCE_RADIUS=50, FENCE_TYPE=2)
    assert circle_only.fence(True, (0.0, 0.0, 500.0), home) is None          # no ceiling
    assert circle_only.fence(True, (51.0, 0.0, 5.0), home).what.startswith("Circle fence breached (51.0 m")
    ceiling_only, _ = monitor(FENCE_ENABLE=1, FENCE_RADIUS=50, FENCE_TYPE=1)
    assert ceiling_only.fence(True, (500.0, 0.0, 5.0), home) is None          # no circle
    trip = ceiling_only.fence(True, (500.0, 0.0, 61.0), home)
    assert trip.what.endswith("FENCE_ALT_MAX 60 m)")
    assert ceiling_only.fence(True, (500.0, 0.0, 59.0), home) is None and "fence" not in ceiling_only.active
    none, _ = monitor(FENCE_ENABLE=1, FENCE_RADIUS=50, FENCE_TYPE=4)            # polygons only: none uploaded
    assert none.fence(True, (1e4, 0.0, 1e3), home) is None


# ---- the radio (throttle) failsafe: ArduCopter's failsafe_radio_on_event --------------------------

def radio(mode=Mode.LOITER, flying=True, landing=False, armed=True, throttle_zero=False, battery_lands=False):
    return Situation(mode=mode, flying=flying, mission_active=mode == Mode.AUTO, sampling_mission=False,
                     over_water=False, landing=landing, autopilot_mode=mode_class(mode).is_autopilot,
                     battery_lands=battery_lands, armed=armed, manual_throttle=mode_class(mode).manual_throttle,
                     throttle_zero=throttle_zero)


RC_AUTO = ParamStore(overrides={"FS_OPTIONS": 1})
RC_GUIDED = ParamStore(overrides={"FS_OPTIONS": 4})


@pytest.mark.parametrize("action,s,params,modes,announce,disarm", [
    (Action.RTL, radio(), P, RTL_CHAIN, "Radio Failsafe", False),
    (Action.LAND, radio(Mode.ALT_HOLD), P, (Mode.LAND,), "Radio Failsafe", False),
    (Action.SMART_RTL, radio(), P, (Mode.SMART_RTL, Mode.RTL, Mode.LAND), "Radio Failsafe", False),
    (Action.RTL, radio(flying=False), P, (), "Radio Failsafe - Disarming", True),           # on the ground
    (Action.RTL, radio(flying=False, armed=False), P, (), "Radio Failsafe - Disarming", False),
    (Action.RTL, radio(Mode.STABILIZE, throttle_zero=True), P, (), "Radio Failsafe - Disarming", True),
    (Action.RTL, radio(Mode.ALT_HOLD, throttle_zero=True), P, RTL_CHAIN, "Radio Failsafe", False),
    (Action.RTL, radio(Mode.LAND, landing=True, battery_lands=True), P, (),
     "Radio + Battery Failsafe - Continuing Landing", False),
    (Action.RTL, radio(Mode.LAND, landing=True), LANDING_GOES_ON, (), "Radio Failsafe - Continuing Landing", False),
    (Action.RTL, radio(Mode.LAND, landing=True), P, RTL_CHAIN, "Radio Failsafe", False),
    (Action.RTL, radio(Mode.AUTO), RC_AUTO, (), "Radio Failsafe - Continuing Auto", False),
    (Action.RTL, radio(Mode.AUTO), P, RTL_CHAIN, "Radio Failsafe", False),
    (Action.RTL, radio(Mode.GUIDED), RC_GUIDED, (), "Radio Failsafe - Continuing Guided Mode", False),
    (Action.RTL, radio(Mode.GUIDED), RC_AUTO, RTL_CHAIN, "Radio Failsafe", False),
    (Action.RTL, radio(Mode.RTL), P, (), "Radio Failsafe", False),                          # already in RTL
])
def test_the_radio_failsafe_does_what_arducopter_does(action, s, params, modes, announce, disarm):
    r = respond(Trip("radio", "no RC input for 0.5 s", action), s, params)
    assert (r.modes, r.announce, r.disarm) == (modes, announce, disarm)
    if disarm:
        assert r.disarm_why == "radio failsafe"


def test_the_radio_failsafe_trips_once_until_regained_with_fs_thr_enables_action():
    fs, p = monitor(FS_THR_ENABLE=5)
    trip = fs.radio_lost("throttle 900 us below FS_THR_VALUE 975 us")
    assert trip.name == "radio" and trip.action == Action.LAND and "radio" in fs.active
    assert fs.radio_lost("again") is None
    assert fs.radio_regained() and not fs.radio_regained() and "radio" not in fs.active
