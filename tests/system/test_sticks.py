"""The pilot's sticks on the real vehicle (plant, controllers, the modes), through the VehicleAPI's RC
overrides in simulation time: ALT_HOLD, LOITER, POSHOLD, STABILIZE flown by stick, the pilot's take-off
and landing, the land detector with the throttle up, RC loss, the flight-mode and auxiliary switches,
SMART_RTL and CIRCLE, the load felt under a pilot, and a sampling dip flown by sticks alone with each
controller."""
from __future__ import annotations

import math

import pytest

from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from test_vehicle import fly_until, texts

US = 1e-6
CENTRE = {1: 1500, 2: 1500, 3: 1500, 4: 1500}


def sticks(v, **ch):
    """Override channels in µs (``ch3=1700``; 0 releases); the rest as they are."""
    assert v.rc_override({int(k[2:]): u * US for k, u in ch.items()}).ok


def centred(v):
    sticks(v, **{f"ch{k}": u for k, u in CENTRE.items()})


def armed_on_the_ground(mode=Mode.LOITER, controller="pid", **params):
    v = build_vehicle(controller=controller)
    for k, val in params.items():
        v.params.set(k, val, persist=False)
    v.advance(1.0)
    centred(v)
    assert v.set_mode(mode).ok
    v.advance(0.1)
    assert v.arm().ok
    return v


def alt(v):
    return float(v.loop.estimate.pos[2]) - v.home[2]


def airborne(mode=Mode.LOITER, controller="pid", height=6.0, **params):
    """Taken off by the throttle in LOITER to ``height`` m, then in ``mode``, sticks centred."""
    v = armed_on_the_ground(Mode.LOITER, controller, **params)
    sticks(v, ch3=1900)
    assert fly_until(v, lambda v: alt(v) > height, 20)
    sticks(v, ch3=1500)
    v.advance(3.0)
    assert v.set_mode(mode).ok
    texts(v)
    return v


def test_alt_hold_climbs_on_the_throttle_holds_at_mid_stick_and_descends_below():
    v = airborne(Mode.ALT_HOLD)
    sticks(v, ch3=1700)                            # MAVProxy's `rc 3 1700`
    z0 = alt(v)
    v.advance(5.0)
    climbed = alt(v) - z0
    assert 2.0 < climbed < 5 * 0.64 + 0.5, climbed   # (1700 - 1030) / 970 above the dead zone: 0.64 m/s
    sticks(v, ch3=1500)                            # `rc 3 1500`: holds
    v.advance(2.0)
    z1 = alt(v)
    v.advance(5.0)
    assert abs(alt(v) - z1) < 0.2
    sticks(v, ch3=1200)
    v.advance(3.0)
    assert alt(v) < z1 - 2.0
    assert v.mode == Mode.ALT_HOLD and v.armed


def test_the_lean_sticks_tilt_the_vehicle_and_centred_it_levels():
    v = airborne(Mode.ALT_HOLD)
    sticks(v, ch1=1760)                            # roll right, half stick: 15 deg
    v.advance(1.5)
    phi = math.degrees(v.loop.estimate.euler[0])
    assert 12.0 < phi < 18.0, phi
    sticks(v, ch1=1500)
    v.advance(2.0)
    assert abs(math.degrees(v.loop.estimate.euler[0])) < 3.0


def test_loiter_flies_the_stick_forward_of_the_nose_brakes_and_holds():
    v = airborne(Mode.LOITER)
    psi = float(v.loop.estimate.euler[2])
    p0 = v.loop.estimate.pos.copy()
    sticks(v, ch2=1300)                            # pitch forward
    v.advance(6.0)
    d = v.loop.estimate.pos - p0
    ahead = d[0] * math.cos(psi) + d[1] * math.sin(psi)
    across = -d[0] * math.sin(psi) + d[1] * math.cos(psi)
    assert ahead > 8.0 and abs(across) < 1.0, (ahead, across)
    sticks(v, ch2=1500)
    assert fly_until(v, lambda v: v.flight.phase == "hold", 15)     # braked, holding
    v.advance(3.0)
    p1 = v.loop.estimate.pos.copy()
    v.advance(5.0)
    assert math.dist(p1[:2], v.loop.estimate.pos[:2]) < 0.3 and v.mode == Mode.LOITER


def test_poshold_leans_on_the_sticks_then_brakes_and_holds():
    v = airborne(Mode.POSHOLD)
    sticks(v, ch1=1700)
    v.advance(3.0)
    speed = math.hypot(*v.loop.estimate.vel[:2])
    assert speed > 2.0 and v.flight.attitude is not None
    sticks(v, ch1=1500)
    assert fly_until(v, lambda v: v.flight.phase == "hold", 20)
    v.advance(3.0)
    p = v.loop.estimate.pos.copy()
    v.advance(4.0)
    assert math.dist(p[:2], v.loop.estimate.pos[:2]) < 0.3


def test_stabilize_flies_the_throttle_itself():
    v = airborne(Mode.STABILIZE)
    assert v.flight.thrust is not None or v.pilot is not None
    sticks(v, ch3=1500)
    v.advance(1.0)
    z = alt(v)
    sticks(v, ch3=1800)                            # more throttle than the hover: climbs ...
    v.advance(2.0)
    assert alt(v) > z + 1.0
    sticks(v, ch3=1300)                            # ... less: descends; no altitude is held
    v.advance(2.0)
    assert v.loop.estimate.vel[2] < -0.5 and v.mode == Mode.STABILIZE


def test_the_pilot_takes_off_on_the_throttle_lands_and_the_land_detector_waits_for_the_throttle():
    v = armed_on_the_ground(Mode.LOITER, DISARM_DELAY=3)
    v.advance(6.0)                                 # the throttle at mid on the ground: no auto-disarm
    assert v.armed and v.landed
    sticks(v, ch3=1800)
    assert fly_until(v, lambda v: alt(v) > 2.0, 10)
    assert "Takeoff complete at" in " ".join(texts(v)) or v.flight.phase in ("takeoff", "fly", "hold")
    sticks(v, ch3=1100)                            # down
    assert fly_until(v, lambda v: v.landed and v.flight.phase == "idle", 20)
    sticks(v, ch3=1500)                            # throttle up again on the ground: stays armed
    v.advance(5.0)
    assert v.armed
    sticks(v, ch3=1000)                            # throttle at its bottom: DISARM_DELAY later, disarmed
    assert fly_until(v, lambda v: not v.armed, 6.0)


def test_without_a_pilot_loiter_on_the_ground_disarms_as_before():
    v = build_vehicle(controller="pid")
    v.params.set("DISARM_DELAY", 3, persist=False)
    v.advance(1.0)
    assert v.arm().ok
    assert fly_until(v, lambda v: not v.armed, 5.0)


def test_arming_with_the_throttle_up_is_refused():
    v = build_vehicle(controller="pid")
    v.advance(1.0)
    sticks(v, ch3=1800)
    v.advance(0.1)
    r = v.arm()
    assert not r.ok and r.reason == "Arm: Throttle too high"
    sticks(v, ch3=900)
    v.advance(0.1)
    r = v.arm()
    assert not r.ok and r.reason.startswith(("PreArm: Throttle below Failsafe", "PreArm: Radio failsafe on"))


@pytest.mark.parametrize("fs_thr,mode", [(1, Mode.RTL), (5, Mode.LAND), (0, Mode.LOITER)])
def test_rc_loss_flies_fs_thr_enables_action(fs_thr, mode):
    v = airborne(Mode.LOITER, FS_THR_ENABLE=fs_thr)
    sticks(v, ch2=1300)
    v.advance(1.0)
    v.rc_override_timeout([1, 2, 3, 4])            # the GCS's stream stopped: RC_OVERRIDE_TIME lapsed
    v.advance(0.1)
    msgs = texts(v)
    assert v.mode == mode, msgs
    if fs_thr:
        assert any(m.startswith("Radio Failsafe: RC override of channels 1, 2, 3, 4 stopped for RC_OVERRIDE_TIME 3 s")
                   for m in msgs), msgs
        assert "radio" in v.failsafes
        centred(v)                                 # the pilot is back
        v.advance(0.2)
        assert "Radio Failsafe Cleared" in texts(v) and "radio" not in v.failsafes
    else:
        v.advance(3.0)                             # no failsafe: no pilot, so LOITER holds
        assert v.flight.phase == "hold" and not v.failsafes


def test_a_throttle_below_fs_thr_value_in_flight_is_the_radio_failsafe_and_on_the_ground_disarms():
    v = airborne(Mode.ALT_HOLD)
    sticks(v, ch3=950)
    v.advance(0.2)
    msgs = texts(v)
    assert v.mode == Mode.RTL and any(m.startswith("Radio Failsafe: throttle 950 us below FS_THR_VALUE 975 us")
                                      for m in msgs), msgs
    v = armed_on_the_ground(Mode.LOITER)
    sticks(v, ch3=950)
    v.advance(0.2)
    msgs = texts(v)
    assert not v.armed and any(m.startswith("Radio Failsafe - Disarming") for m in msgs), msgs


def test_the_flight_mode_switch_and_the_rtl_and_land_switches():
    v = airborne(Mode.LOITER)
    sticks(v, ch5=1425)                            # MAVProxy's `switch 3`: FLTMODE3 (SITL's RTL)
    v.advance(0.1)
    assert v.mode == Mode.LOITER                   # debounced: 200 ms
    v.advance(0.3)
    assert v.mode == Mode.RTL
    sticks(v, ch5=1685)                            # `switch 5`: LOITER
    v.advance(0.4)
    assert v.mode == Mode.LOITER
    v.params.set("RC8_OPTION", 18, persist=False)  # LAND switch (SITL's ch8 idles HIGH at 1800: no action at boot)
    sticks(v, ch8=1900)
    v.advance(0.4)
    assert v.mode == Mode.LAND
    sticks(v, ch8=1000)                            # LOW while in LAND: back to the mode switch's mode
    v.advance(0.7)
    assert v.mode == Mode.LOITER


def test_a_gripper_switch_releases_the_canister():
    v = airborne(Mode.LOITER, RC9_OPTION=19)
    sticks(v, ch9=1900)                            # HIGH: grab (it holds already)
    v.advance(0.4)
    sticks(v, ch9=1100)                            # LOW: release
    v.advance(1.5)
    assert "Gripper load released" in texts(v)
    assert v.loop.plant.load_released


def test_smart_rtl_retraces_the_path_and_lands_where_it_armed():
    v = airborne(Mode.LOITER)
    sticks(v, ch2=1200)                            # 20 m forward ...
    v.advance(5.0)
    sticks(v, ch2=1500, ch1=1800)                  # ... then to the right
    v.advance(5.0)
    sticks(v, ch1=1500)
    v.advance(4.0)
    corner = v.smart_rtl.points[len(v.smart_rtl.points) // 2]
    assert v.set_mode(Mode.SMART_RTL).ok
    track = []
    ok = fly_until(v, lambda v: track.append(tuple(v.loop.estimate.pos)) or not v.armed, 90)
    assert ok and math.dist(v.loop.estimate.pos[:2], v.home[:2]) < 1.0
    assert min(math.dist(p[:2], corner[:2]) for p in track) < 2.0          # by the way it came


def test_circle_circles_at_circle_radius_with_the_nose_in():
    v = airborne(Mode.LOITER)
    psi = float(v.loop.estimate.euler[2])
    p = v.loop.estimate.pos
    centre = (p[0] + 10.0 * math.cos(psi), p[1] + 10.0 * math.sin(psi))
    assert v.set_mode(Mode.CIRCLE).ok
    v.advance(15.0)
    r = []
    for _ in range(100):
        v.advance(0.1)
        q = v.loop.estimate.pos
        r.append(math.hypot(q[0] - centre[0], q[1] - centre[1]))
        bearing = math.atan2(centre[1] - q[1], centre[0] - q[0])
        assert abs(math.remainder(v.loop.estimate.euler[2] - bearing, 2 * math.pi)) < math.radians(15)
    assert 9.0 < min(r) and max(r) < 11.0, (min(r), max(r))


def _after_a_pitch_pulse(mode, controller):
    """A forward stick pulse of 1.5 s, then the sticks centred: (the canister's swing, the pitch) every
    navigation period of the 12 s after the release, deg."""
    v = airborne(mode, controller)
    sticks(v, ch2=1250)
    v.advance(1.5)
    sticks(v, ch2=1500)
    swing, pitch = [], []
    for _ in range(600):
        v.advance(0.02)
        swing.append(math.degrees(v.telemetry().swing_angle))
        pitch.append(math.degrees(v.loop.estimate.euler[1]))
    return swing, pitch


@pytest.mark.parametrize("controller", ["pid", "adrc", "lqr"])
def test_manual_flight_feels_the_load_and_loiter_brakes_its_swing_out(controller):
    """Flown by the lean (ALT_HOLD, STABILIZE), the canister swings on after the sticks are centred and
    its swing shows in the attitude the controller holds level; LOITER, whose stick is a velocity through
    the input shaper, brakes it out. Measured (8 .. 12 s after the release, ALT_HOLD / LOITER): PID
    10.3 / 0.5 deg, LQR 11.5 / 0.6 deg, PD-ADRC 7.2 / 4.0 deg (the re-tuned PD-ADRC of issue 31 damps a
    LOITER stop's swing slowest: 6.5 deg at 5 .. 8 s)."""
    late = {}
    for mode in (Mode.ALT_HOLD, Mode.STABILIZE):
        swing, pitch = _after_a_pitch_pulse(mode, controller)
        lean = slice(50, 400)                       # 1 .. 8 s after the release
        assert max(swing[lean]) > 8.0, (mode, max(swing[lean]))
        assert max(pitch[lean]) - min(pitch[lean]) > 1.0, (mode, max(pitch[lean]) - min(pitch[lean]))
        late[mode] = max(swing[400:])
    swing, _ = _after_a_pitch_pulse(Mode.LOITER, controller)
    assert max(swing[400:]) < min(6.0, 0.75 * min(late.values())), (max(swing[400:]), late)


@pytest.mark.parametrize("controller", ["pid", "adrc", "lqr"])
def test_a_sampling_dip_flown_by_the_sticks_alone_in_loiter(controller):
    """Climb, out over the pond (its shore 15.5 m west of home: 20 m), down until the canister is in the
    water, hold while it fills, climb, back over the shore: the pilot watching the telemetry a GCS shows
    (the canister's wet fraction, its fill, the rangefinder)."""
    v = armed_on_the_ground(Mode.LOITER, controller)
    sticks(v, ch3=1850)
    assert fly_until(v, lambda v: alt(v) > 5.0, 20)
    sticks(v, ch3=1500)
    v.advance(2.0)
    x0 = float(v.loop.estimate.pos[0])
    sticks(v, ch2=1350)                            # the nose is west: pitch forward, out over the water
    assert fly_until(v, lambda v: x0 - v.loop.estimate.pos[0] > 17.0, 30)
    sticks(v, ch2=1500)
    assert fly_until(v, lambda v: v.flight.phase == "hold", 20)
    assert v._over_water(v.loop.estimate.pos)
    sticks(v, ch3=1250)                            # down, then slowly once the canister is close
    assert fly_until(v, lambda v: v.telemetry().range_down < 1.0, 20)
    sticks(v, ch3=1390)                            # 9 cm/s
    assert fly_until(v, lambda v: v.telemetry().submerged_fraction > 0.1, 30, step=0.02)
    sticks(v, ch3=1500)                            # in the water: hold while it fills; when the fill
    lowest, fill = 1.0, 0.0                        # slows (the cable holds it up), a touch lower
    for _ in range(90):
        v.advance(1.0)
        t = v.telemetry()
        lowest = min(lowest, t.range_down)
        if t.fill_ml > 100.0:
            break
        if t.fill_ml - fill < 1.0 and t.range_down > 0.22:
            sticks(v, ch3=1390)
            v.advance(0.4)
            sticks(v, ch3=1500)
        fill = t.fill_ml
    assert v.telemetry().fill_ml > 100.0, v.telemetry().fill_ml
    assert v.armed and not v.crash.crashed and lowest > 0.12, lowest     # the frame stayed dry
    sticks(v, ch3=1800)                            # climb out
    assert fly_until(v, lambda v: alt(v) > 5.0, 20)
    sticks(v, ch3=1500, ch2=1650)                  # and back over the shore
    assert fly_until(v, lambda v: v.loop.estimate.pos[0] > x0 - 3.0, 40)
    sticks(v, ch2=1500)
    assert fly_until(v, lambda v: v.flight.phase == "hold", 20)
    t = v.telemetry()
    assert t.fill_ml > 100.0 and not v._over_water(t.pos_enu) and v.armed and not v.crash.crashed
