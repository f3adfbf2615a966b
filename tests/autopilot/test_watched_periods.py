"""Watched navigation periods (Vehicle.advance, autopilot.watch): while the navigation tick
has nothing to do, the periods after it run in one call of the loop, which stops where a rule's bound
is left. It must be the same flight as one call per period, whatever happens in it."""
from __future__ import annotations

import collections
import math

import numpy as np
import pytest

import autopilot.loop as loop
import autopilot.watch as L
from autopilot.flight import Phase
from autopilot.interface import PositionTarget
from autopilot.layout import E, OUT, SH
from autopilot.watch import NW
from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from autopilot.vehicle import Vehicle
from physics import layout as Lx


@pytest.fixture
def reasons(monkeypatch):
    """The WATCH_* codes that ended the watched runs of the flights in the test (0: ran to the end)."""
    seen: collections.Counter = collections.Counter()
    run = loop.ControlLoop._run

    def counting(self, k, sh, watch=None):
        done = run(self, k, sh, watch)
        if watch is not None:
            seen[int(watch[NW.WHY])] += 1
        return done

    monkeypatch.setattr(loop.ControlLoop, "_run", counting)
    return seen


NOISY = ("environment: {preset: thesis, noise: {power: 0.005, sample_time: 0.1}}\n"
         "params: {SENS_LATENCY: 3}\n")


def _traced(watched: bool, step: float, config_path, seen):
    """A vehicle (watched or not), its trace and ``fly(seconds)``: advancing ``step`` s at a time, each
    step's ``seen(vehicle)`` appended to the trace."""
    v = build_vehicle(controller="adrc", config_path=config_path)
    v.watch_periods = watched
    trace = []

    def fly(seconds):
        for _ in range(int(round(seconds / step))):
            v.advance(step)
            trace.append(seen(v))
    return v, trace, fly


def _flight(watched: bool, step: float, config_path=None):
    """Advancing ``step`` s at a time: ground, an auto-disarm, a take-off, a hover and a leg across the geofence with the battery's
    voltage threshold and capacity limit in reach, a descent, a forced disarm in the air (the fall, the
    touchdown, the snatches), the ground again. After each step (several navigation periods),
    what a user sees: the plant state, the truth, the mode, phase, failsafes and every message."""
    v, trace, fly = _traced(watched, step, config_path, lambda v: (
        v.time_s, v.loop.state.as_array().tolist(), v.truth, v.mode.value, v.flight.phase, sorted(v.failsafes),
        [(e.kind, e.text) for e in v.drain_events()], v.armed))

    fly(2.0)
    for name, value in dict(BATT_LOW_VOLT=12.35, BATT_CRT_VOLT=0, BATT_FS_LOW_ACT=0, BATT_CAPACITY=1000,
                            BATT_LOW_MAH=970, BATT_CRT_MAH=0, FENCE_ENABLE=1, FENCE_RADIUS=30,
                            FENCE_ACTION=4, DISARM_DELAY=3).items():
        v.params.set(name, value, persist=False)
    v.set_mode(Mode.GUIDED)
    assert v.arm().ok
    fly(4.0)                                     # armed on the ground, no take-off: auto-disarm
    assert not v.armed
    assert v.arm().ok and v.takeoff(5.0).ok
    fly(8.0)
    v.params.set("CTRL_TYPE", 0, persist=False)   # PD-ADRC -> PID in the hover (a controller switch)
    fly(2.0)
    assert v.set_position_target(PositionTarget(pos_enu=(45.0, 0.0, 7.0))).ok
    fly(25.0)
    v.set_mode(Mode.GUIDED)
    assert v.set_position_target(PositionTarget(pos_enu=(0.0, 0.0, 3.5))).ok
    fly(20.0)
    assert v.disarm(force=True).ok
    fly(8.0)
    return v, trace


@pytest.mark.parametrize("step,noisy", [(0.5, False), (0.1, False), (0.5, True)],
                         ids=["0.5s", "0.1s", "0.5s-plant-noise-latency"])
def test_watched_periods_fly_the_same_flight_as_one_call_per_period(reasons, step, noisy, tmp_path):
    cfg = None
    if noisy:
        cfg = tmp_path / "noisy.yaml"
        cfg.write_text(NOISY)
    a, ta = _flight(True, step, cfg)
    watched = dict(reasons)
    reasons.clear()
    b, tb = _flight(False, step, cfg)
    assert not reasons                           # the reference flight ran no watched period
    assert len(ta) == len(tb)
    for x, y in zip(ta, tb):
        assert x == y, f"the flights part at t = {y[0]:.2f} s"
    assert np.array_equal(a.loop.state.as_array(), b.loop.state.as_array())
    assert a.recorder.rows == b.recorder.rows and a.recorder.phases == b.recorder.phases   # (the last flight's)
    texts = " | ".join(t for r in ta for _, t in r[6])
    assert a.loop.controller.switches and a.loop.controller.switches == b.loop.controller.switches
    for what in ("no take-off", "BATT_LOW_MAH", "Circle fence breached", "Fence breach cleared", "Hard landing",
                 "Cable snatch"):
        assert what in texts
    # the runs were watched, and stopped where the rules' bounds were left (the recorder's 10 Hz
    # samples are due in flight; the capacity limit and the tip-over: test_each_bound_...)
    # (with the plant's noise the voltage wanders across its threshold: most stops are for it)
    required = {L.WATCH_DUE, L.WATCH_VOLTS, L.WATCH_TAKEOFF} | (set() if noisy else {L.WATCH_FENCE, L.WATCH_LANDED,
                                                                                      L.WATCH_EVENTS})
    assert required <= set(watched), watched
    assert watched.get(0, 0) > 0


def _hover(watched: bool, fence_type: int = 7, fence=()):
    """Hovering at 12 m in GUIDED, the geofence on (30 m, 60 m up, BRAKE; ``fence``: its items uploaded),
    0.1 s per advance."""
    v = build_vehicle(controller="adrc")
    v.watch_periods = watched
    assert v.set_fence(list(fence)).ok
    for name, value in dict(FENCE_ENABLE=1, FENCE_RADIUS=30, FENCE_ACTION=4, FENCE_TYPE=fence_type).items():
        v.params.set(name, value, persist=False)
    v.advance(2.0)
    v.set_mode(Mode.GUIDED)
    assert v.arm().ok and v.takeoff(12.0).ok
    for _ in range(200):
        v.advance(0.1)
    assert v.flight.phase == "hold" and not v.failsafes
    return v


@pytest.mark.parametrize("change", ["attribute", "command", "parameter"])
def test_what_changed_between_two_watched_calls_acts_at_the_next_boundary(monkeypatch, change):
    """A quiet hover runs one navigation tick per call and watches the rest; a change made between two
    calls (an attribute set from outside, a command, a parameter) acts at the next call's first
    boundary, as it does with one call per period: here the home moved 40 m off (the geofence trips),
    a landing, the fence's ceiling lowered under the vehicle."""
    ticks = collections.Counter()
    nav = Vehicle._navigate

    def counting(self):
        ticks[self.watch_periods] += 1
        nav(self)

    monkeypatch.setattr(Vehicle, "_navigate", counting)

    def fly(watched):
        v = _hover(watched)
        ticks.clear()
        for _ in range(5):
            v.advance(0.1)
        quiet = ticks[watched]
        h = v.home
        if change == "attribute":
            v.home = (h[0] + 40.0, h[1], h[2])
        elif change == "command":
            assert v.land().ok
        else:
            v.params.set("FENCE_ALT_MAX", 10.0, persist=False)
        trace = []
        for _ in range(20):
            v.advance(0.1)
            trace.append((v.time_s, v.loop.state.as_array().tolist(), v.mode.value, v.flight.phase,
                          sorted(v.failsafes), [(e.kind, e.text) for e in v.drain_events()]))
        return quiet, trace

    quiet, ta = fly(True)
    assert quiet == 5                            # the quiet hover's calls ran one navigation tick each
    quiet, tb = fly(False)
    assert quiet == 25
    assert ta == tb
    first = ta[0]
    if change == "command":
        assert first[3] == "land"
    else:
        assert "fence" in first[4], first        # at the first call after the change


def test_a_ceiling_only_fence_is_watched_as_flown():
    """FENCE_TYPE 1 (the ceiling alone): 40 m off home is inside it, so the watch has no circle bound;
    a climb through the ceiling (FENCE_ALT_MAX 20 m) inside a watched 1 s call stops the run at the
    tick it crosses, as one call per period trips it."""
    def fly(watched):
        v = _hover(watched, fence_type=1)
        h = v.home
        v.home = (h[0] - 40.0, h[1], h[2])
        assert v.set_position_target(PositionTarget(pos_enu=(0.0, 0.0, 30.0))).ok     # (under 60 m)
        v.params.set("FENCE_ALT_MAX", 20.0, persist=False)                            # then lowered
        trace = []
        for _ in range(12):
            v.advance(1.0)
            trace.append((v.time_s, v.loop.state.as_array().tolist(), v.mode.value, sorted(v.failsafes),
                          [(e.kind, e.text) for e in v.drain_events()]))
        return trace

    ta, tb = fly(True), fly(False)
    assert ta == tb
    texts = [t for r in ta for _, t in r[4]]
    assert any("above home" in t for t in texts) and not any("from home" in t for t in texts), texts


def test_a_polygon_fence_is_watched_as_flown(reasons):
    """FENCE_TYPE 4 | 8 (the uploaded zones and the floor), report only: a climbing leg from 12 to 20 m
    through an exclusion square and out of the inclusion square around home, watched, is the same
    flight as one call per period: the floor enables itself on the way up (FENCE_ALT_MIN 15 m +
    FENCE_MARGIN), each zone breaches and clears at the same tick."""
    from mission.geofence import GeoFence, Zone, numbered
    o = build_vehicle().origin

    def sq(e0, n0, size, inclusion):
        return Zone(inclusion, tuple(o.to_geodetic(e, n, 0.0)[:2] for e, n in
                                     ((e0, n0), (e0 + size, n0), (e0 + size, n0 + size), (e0, n0 + size))))
    items = GeoFence(numbered((sq(-30, -30, 60, True), sq(8, -3, 6, False)))).items()

    def fly(watched):
        v = _hover(watched, fence_type=4, fence=items)
        for name, value in dict(FENCE_ACTION=0, FENCE_ALT_MIN=15.0, FENCE_TYPE=4 | 8).items():
            v.params.set(name, value, persist=False)                 # the floor: on from 17 m up
        assert v.set_position_target(PositionTarget(pos_enu=(40.0, 0.0, 20.0))).ok
        trace = []
        for _ in range(25):
            v.advance(1.0)
            trace.append((v.time_s, v.loop.state.as_array().tolist(), v.mode.value, sorted(v.failsafes),
                          [(e.kind, e.text) for e in v.drain_events()]))
        return trace + [v.recorder.messages]        # (each message with the time it was said)

    ta = fly(True)
    watched = dict(reasons)
    tb = fly(False)
    assert ta == tb
    texts = [t for r in ta[:-1] for _, t in r[4]]
    assert texts.count("Polygon fence breached") == 2 and texts.count("Fence breach cleared") == 1, texts
    assert "Min Alt fence enabled (auto enable)" in texts
    assert watched.get(L.WATCH_FENCE, 0) >= 3, watched        # entering, leaving, and out of the inclusion zone


def test_the_floor_enabling_itself_is_watched_as_flown():
    """The floor (FENCE_TYPE 8) waits until the vehicle is FENCE_MARGIN above FENCE_ALT_MIN: a climb
    through that height in a watched call enables it at the tick it is crossed, as one call per period
    does (the message's time says which tick), and a descent below the floor breaches it there too."""
    def fly(watched):
        v = _hover(watched, fence_type=1)
        for name, value in dict(FENCE_ACTION=0, FENCE_ALT_MIN=14.3, FENCE_TYPE=1 | 8).items():
            v.params.set(name, value, persist=False)
        assert v.set_position_target(PositionTarget(pos_enu=(0.0, 0.0, 20.0))).ok
        for _ in range(12):
            v.advance(1.0)
        assert v.set_position_target(PositionTarget(pos_enu=(0.0, 0.0, 12.0))).ok
        for _ in range(12):
            v.advance(1.0)
        return [m for m in v.recorder.messages if "fence" in m[2]], v.loop.state.as_array().tolist()

    (ma, sa), (mb, sb) = fly(True), fly(False)
    assert ma == mb and sa == sb
    assert [m[2] for m in ma] == ["Min Alt fence enabled (auto enable)", "Min Alt fence breached",
                                  "Failsafe: Min Alt fence breached (14.3 m above home, FENCE_ALT_MIN 14.3 m): reported only"]


def _state():
    """A watch with every bound open and a state inside it: landed flag 0, no events, level."""
    W = np.zeros(NW.SIZE)
    W[NW.PERIOD] = 10
    W[NW.T_DUE] = math.inf
    W[NW.V_LOW], W[NW.V_CRT] = 10.5, 10.0
    W[NW.CHG_MAX] = 100.0
    W[NW.DH_MIN], W[NW.DH_MAX], W[NW.DZ_MIN], W[NW.DZ_MAX] = -math.inf, 30.0, -math.inf, 60.0
    W[NW.FZ:NW.FZ + 3] = (0.0, 0.0, math.inf)
    W[NW.TIP] = 1.0
    W[NW.ATT_ERR] = math.radians(30.0)
    W[NW.SR:NW.SR + 4] = (0.0, 0.0, 0.0, math.inf)
    x = np.zeros(Lx.X.SIZE)
    aux = np.zeros(Lx.AUX.SIZE)
    aux[Lx.AUX.VBUS] = 12.0
    est = np.zeros(E.SIZE)
    return W, x, aux, est


OUT0 = np.zeros(OUT.SIZE)     # the controller's output at a boundary: level desired attitude
SH0 = np.zeros(SH.SIZE)       # the target shaper there: at the origin


def test_each_bound_of_the_watch_stops_the_run():
    W, x, aux, est = _state()
    assert L._watch_broken(W, 1.0, x, aux, est, OUT0, SH0) == 0
    cases = {
        L.WATCH_DUE: lambda W, x, aux, est: W.__setitem__(NW.T_DUE, 1.0 + 5e-10),
        L.WATCH_VOLTS: lambda W, x, aux, est: aux.__setitem__(Lx.AUX.VBUS, 10.4),
        L.WATCH_CHARGE: lambda W, x, aux, est: x.__setitem__(Lx.X.CHG, 100.5),
        L.WATCH_FENCE: lambda W, x, aux, est: est.__setitem__(slice(E.POS, E.POS + 2), (25.0, 20.0)),
        L.WATCH_LANDED: lambda W, x, aux, est: x.__setitem__(Lx.X.LANDED, 1.0),
        L.WATCH_EVENTS: lambda W, x, aux, est: aux.__setitem__(Lx.AUX.SN_N, 1.0),
        L.WATCH_TIP: lambda W, x, aux, est: (aux.__setitem__(Lx.AUX.LEGLOAD, 5.0),
                                             x.__setitem__(Lx.X.EUL, 1.2)),
        # a velocity target's envelope (z_lo, z_hi, r_max): the target below its floor
        L.WATCH_ENVELOPE: lambda W, x, aux, est: W.__setitem__(slice(NW.ENV, NW.ENV + 4), (1.0, 0.5, 100.0, 50.0)),
        # SMART_RTL's path would take a point: the estimate 2 m from its last one (SRTL_ACCURACY 2)
        L.WATCH_PATH: lambda W, x, aux, est: (W.__setitem__(slice(NW.SR, NW.SR + 4), (1.0, 2.0, 3.0, 2.0)),
                                              est.__setitem__(slice(E.POS, E.POS + 3), (1.0, 2.0, 5.0))),
    }
    for why, change in cases.items():
        W, x, aux, est = _state()
        change(W, x, aux, est)
        assert L._watch_broken(W, 1.0, x, aux, est, OUT0, SH0) == why, why
    # a voltage back above its threshold is a change too; so is the height above home
    W, x, aux, est = _state()
    W[NW.V_LOW_BELOW] = 1.0
    assert L._watch_broken(W, 1.0, x, aux, est, OUT0, SH0) == L.WATCH_VOLTS
    W, x, aux, est = _state()
    est[E.POS + 2] = 61.0
    assert L._watch_broken(W, 1.0, x, aux, est, OUT0, SH0) == L.WATCH_FENCE
    W, x, aux, est = _state()
    W[NW.DZ_MIN] = 2.0                            # under the floor
    assert L._watch_broken(W, 1.0, x, aux, est, OUT0, SH0) == L.WATCH_FENCE
    W, x, aux, est = _state()
    W[NW.FZ:NW.FZ + 3] = (3.0, 4.0, 4.99)        # farther from where the zones were checked than their clearance
    assert L._watch_broken(W, 1.0, x, aux, est, OUT0, SH0) == L.WATCH_FENCE
    W[NW.FZ + 2] = 5.01
    assert L._watch_broken(W, 1.0, x, aux, est, OUT0, SH0) == 0
    W, x, aux, est = _state()
    W[NW.SR:NW.SR + 4] = (1.0, 2.0, 3.0, 2.0)
    est[E.POS:E.POS + 3] = (1.0, 2.0, 4.99)       # closer to the path's last point than SRTL_ACCURACY
    assert L._watch_broken(W, 1.0, x, aux, est, OUT0, SH0) == 0
    W, x, aux, est = _state()
    W[NW.ENV:NW.ENV + 4] = (1.0, -0.5, 30.0, 50.0)    # the target inside its envelope
    est[E.POS + 2] = 30.9
    assert L._watch_broken(W, 1.0, x, aux, est, OUT0, SH0) == 0
    est[E.POS + 2] = 31.1                         # a landing's step would lift the target above it
    assert L._watch_broken(W, 1.0, x, aux, est, OUT0, SH0) == L.WATCH_ENVELOPE
    W, x, aux, est = _state()
    x[Lx.X.EUL] = 1.2                             # tilted in the air is no tip-over
    assert L._watch_broken(W, 1.0, x, aux, est, OUT0, SH0) == 0
    # the crash check: the estimate's thrust axis 31 deg off the desired one (29 deg: inside)
    for deg, why in ((29.0, 0), (31.0, L.WATCH_ATTITUDE)):
        W, x, aux, est = _state()
        out = OUT0.copy()
        out[OUT.ATT_D + 1] = math.radians(10.0)
        est[E.EUL + 1] = math.radians(10.0 + deg)
        assert L._watch_broken(W, 1.0, x, aux, est, out, SH0) == why, deg


def test_draws_given_back_are_the_next_ones():
    from autopilot.control import SensorConfig, Sensors
    from physics import Plant

    plant = Plant()
    s = Sensors(plant, SensorConfig(gyro_noise=0.01), rng=np.random.default_rng(3))
    ref = Sensors(plant, SensorConfig(gyro_noise=0.01), rng=np.random.default_rng(3))
    first = s.draw(50).copy()
    s.give_back(30)
    again = s.draw(40).copy()
    want = ref.draw(90)
    assert np.array_equal(first[:20 * 13], want[:20 * 13]) and np.array_equal(again, want[20 * 13:60 * 13])
    with pytest.raises(ValueError):
        s.give_back(1000)


def test_an_attribute_set_while_a_run_is_under_way_is_not_lost():
    """A script's thread may set an attribute while the vehicle's thread is inside a watched run: the
    run's verdict must not resume the watch over it (here the home moved 40 m off: the geofence
    trips at the next boundary after the run)."""
    v = _hover(True)
    fly = v.loop.fly
    poked = []

    def poking(*args, **kwargs):
        if not poked:
            poked.append(v.time_s)
            h = v.home
            v.home = (h[0] + 40.0, h[1], h[2])   # (as another thread would, mid-run)
        return fly(*args, **kwargs)

    v.loop.fly = poking
    v.advance(0.1)
    assert poked and not v.failsafes
    v.advance(0.02)
    assert "fence" in v.failsafes


FAULTS = """\
faults:
  - mode: LOITER
    after: 3
    gps: "off"
"""


def _fault_flight(watched: bool, scenario_text: str, motor: bool = False):
    """GUIDED take-off, LOITER; the fault file's GPS loss 3 s later (the EKF failsafe lands the vehicle);
    or (``motor``) a hover with a motor failing: the fall, the crash check. 0.5 s per advance."""
    import yaml
    from autopilot.scenario import Scenario
    v = build_vehicle(controller="adrc", faults=Scenario.from_data(yaml.safe_load(scenario_text)))
    v.watch_periods = watched
    trace = []

    def fly(seconds):
        for _ in range(int(round(seconds / 0.5))):
            v.advance(0.5)
            trace.append((v.time_s, v.loop.state.as_array().tolist(), v.mode.value, v.flight.phase,
                          sorted(v.failsafes), [(e.kind, e.text) for e in v.drain_events()], v.armed,
                          v.nav_status()))
    fly(1.0)
    v.set_mode(Mode.GUIDED)
    assert v.arm().ok and v.takeoff(6.0).ok
    fly(8.0)
    if motor:
        v.params.set("SIM_ENGINE_FAIL", 1, persist=False)       # ArduPilot's motor 1 (right) dead
        fly(6.0)
        return trace
    v.set_mode(Mode.LOITER)
    fly(30.0)
    return trace


@pytest.mark.parametrize("motor", [False, True], ids=["gps-loss", "motor-failure"])
def test_a_flight_with_faults_is_the_same_watched_or_not(motor):
    """While a fault is in force (the navigation filter dead-reckoning, the EKF check counting, a motor
    dead) the navigation watch does not run: the flight is the one of one call per period."""
    ta = _fault_flight(True, FAULTS, motor)
    tb = _fault_flight(False, FAULTS, motor)
    assert len(ta) == len(tb)
    for x, y in zip(ta, tb):
        assert x == y, f"the flights part at t = {y[0]:.2f} s"
    texts = " | ".join(t for r in ta for _, t in r[5])
    if motor:
        assert "Crash:" in texts
    else:
        assert "EKF variance" in texts and "EKF Failsafe: changed to LAND Mode" in texts


def _pilot_flight(watched: bool, step: float):
    """A pilot's flight by the sticks (RC overrides between calls, as the bridge hands them over): the
    throttle take-off in LOITER, a stick forward and its brake, the centred hover, ALT_HOLD's lean, the
    flight-mode switch, a lapsed override (the radio failsafe's RTL) with the sticks back, and SMART_RTL
    on the path the watch sampled; what a user sees after each step."""
    v = build_vehicle(controller="pid")
    v.watch_periods = watched
    us = 1e-6
    trace = []

    def fly(seconds):
        for _ in range(int(round(seconds / step))):
            v.advance(step)
            trace.append((v.time_s, v.loop.state.as_array().tolist(), v.mode.value, v.flight.phase,
                          sorted(v.failsafes), [(e.kind, e.text) for e in v.drain_events()], v.armed,
                          list(v.smart_rtl.points)))

    fly(1.0)
    v.rc_override({1: 1500 * us, 2: 1500 * us, 3: 1500 * us, 4: 1500 * us})
    fly(0.5)
    assert v.arm().ok
    fly(2.0)
    v.rc_override({3: 1850 * us})
    fly(5.0)
    v.rc_override({3: 1500 * us, 2: 1300 * us})
    fly(3.0)
    v.rc_override({2: 1500 * us})
    fly(8.0)                                     # brakes, then holds: watched
    v.set_mode(Mode.ALT_HOLD)
    v.rc_override({1: 1650 * us})
    fly(2.0)
    v.rc_override({1: 1500 * us})
    fly(3.0)
    v.rc_override({5: 1685 * us})                # the mode switch: FLTMODE5 (LOITER), debounced
    fly(2.0)
    v.rc_override_timeout([1, 2, 3, 4])          # the stream stops: RC loss, RTL
    fly(3.0)
    v.rc_override({1: 1500 * us, 2: 1500 * us, 3: 1500 * us, 4: 1500 * us})
    fly(1.0)
    assert v.set_mode(Mode.SMART_RTL).ok
    fly(12.0)
    return v, trace


@pytest.mark.parametrize("step", [0.5, 0.1])
def test_a_pilots_flight_is_the_same_watched_or_not(reasons, step):
    a, ta = _pilot_flight(True, step)
    watched = sum(reasons.values())
    assert reasons[L.WATCH_PATH] > 0, reasons     # (the stick's leg and the lean: the path took points)
    reasons.clear()
    b, tb = _pilot_flight(False, step)
    assert not reasons
    assert len(ta) == len(tb)
    for x, y in zip(ta, tb):
        assert x == y, f"the flights part at t = {y[0]:.2f} s"
    texts = " | ".join(t for r in ta for _, t in r[5])
    assert "Radio Failsafe: RC override" in texts and "Radio Failsafe Cleared" in texts
    modes = [r[2] for r in ta]
    assert {"LOITER", "ALT_HOLD", "RTL", "SMART_RTL"} <= set(modes)
    assert watched > 0 and len(a.smart_rtl.points) == 0 and len(ta[-1][7]) == 0


def _landing_flight(watched: bool, step: float, config_path=None):
    """Two landings advancing ``step`` s at a time: LAND from 6 m where the vehicle is (no landing
    point: the target is not pulled) to the touch-down and the disarm, then a take-off, a leg 8 m east
    and an RTL whose final LAND has home's x/y as its landing point; what a user sees after each step."""
    v, trace, fly = _traced(watched, step, config_path, lambda v: (
        v.time_s, v.loop.state.as_array().tolist(), v.mode.value, v.flight.phase, v.shaper.vector.tolist(),
        [(e.kind, e.text) for e in v.drain_events()], v.armed))

    fly(2.0)
    v.params.set("RTL_ALT", 600, persist=False)
    v.set_mode(Mode.GUIDED)
    assert v.arm().ok and v.takeoff(6.0).ok
    fly(10.0)
    assert v.set_mode(Mode.LAND).ok
    fly(30.0)
    assert not v.armed
    v.set_mode(Mode.GUIDED)
    assert v.arm().ok and v.takeoff(6.0).ok
    fly(10.0)
    assert v.set_position_target(PositionTarget(pos_enu=(8.0, 0.0, 6.0))).ok
    fly(8.0)
    assert v.set_mode(Mode.RTL).ok
    fly(60.0)
    return v, trace


@pytest.mark.parametrize("step,noisy", [(0.5, False), (0.1, False), (0.5, True)],
                         ids=["0.5s", "0.1s", "0.5s-plant-noise-latency"])
def test_a_landing_is_watched_and_flies_as_one_call_per_period(monkeypatch, step, noisy, tmp_path):
    """A landing's descent runs in watched calls (its step at each boundary in the kernel:
    autopilot.landing.land_step) and lands exactly where one call per period does."""
    cfg = None
    if noisy:          # (the plant's noise and the sensors' latency; the thesis preset's wind: below)
        cfg = tmp_path / "noisy.yaml"
        cfg.write_text("environment: {noise: {power: 0.005, sample_time: 0.1}}\nparams: {SENS_LATENCY: 3}\n")
    landing_watches = []
    watch = Vehicle._watch

    def counting(self):
        w = watch(self)
        if w is not None and self.flight.phase == Phase.LAND and not self.landed:
            landing_watches.append(bool(w[NW.LAND_ARG + 3]))     # with a landing point?
        return w
    monkeypatch.setattr(Vehicle, "_watch", counting)
    a, ta = _landing_flight(True, step, cfg)
    b, tb = _landing_flight(False, step, cfg)
    assert len(ta) == len(tb)
    for x, y in zip(ta, tb):
        assert x == y, f"the flights part at t = {y[0]:.2f} s"
    assert a.recorder.rows == b.recorder.rows
    texts = " | ".join(t for r in ta for _, t in r[5])
    assert texts.count("Disarming") >= 2 or texts.count("disarm") >= 2, texts
    assert not a.armed and not b.armed
    assert len(landing_watches) >= 10 and all(landing_watches)     # (each landing has its point)
