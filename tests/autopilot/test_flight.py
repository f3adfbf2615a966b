"""Both controllers fly the default vehicle on the real plant (ERRATA physics): hover, steps in
each axis, wind and a full canister, a constant disturbance torque, switching in flight.
Sim time only, seeded generators. Numbers in docs/control.md."""
import numpy as np
import pytest

from autopilot.control import SensorConfig, SwitchingController
from autopilot.control.common import Frame
from autopilot.loop import ControlLoop
from flight_util import HOME, Setpoint, constant_torque_env, make, step_metrics

KINDS = ["PID", "ADRC", "LQR"]
FULL = 0.5e-3   # m^3 of water: 0.49 kg, canister 0.59 kg in all


@pytest.mark.parametrize("kind", KINDS)
def test_hover_holds_with_realistic_sensors(kind):
    h = make(kind, sensors=SensorConfig.from_params(), seed=3)
    r = h.run(lambda t: Setpoint(pos=HOME), 10.0, record=10)
    err = np.abs(r["pos"] - HOME)
    assert err[:, :2].max() < 0.03 and err[:, 2].max() < 0.03
    assert np.abs(r["euler"][:, 2]).max() < 0.02


@pytest.mark.parametrize("kind", KINDS)
def test_hover_in_thesis_wind_with_full_canister(kind):
    h = make(kind, env="thesis", fill=FULL)
    r = h.run(lambda t: Setpoint(pos=HOME), 10.0, record=10)
    err = np.abs(r["pos"] - HOME)
    assert err.max() < 0.06                      # the 3.5 m/s gust arrives at t = 0
    assert err[r["t"] > 6.0].max() < 0.03        # and is trimmed out by the integrators


# (axis, step, settle time s into 5 %, max overshoot) per controller
STEPS = {   # measured (docs/control.md, tuned defaults): PID 2.4 / 2.4 / 4.3 / 1.1 s, 9 / 9 / 42 / 8 %: the
    # tuner (on the flown plant, whose rotor inflow damps heave) gave its Z loop a strong integrator; a bare
    # 1 m climb overshoots (the vehicle's target shaper limits climbs to WPNAV_SPEED_UP)
    "PID": {"x": (1.0, 3.0, 0.12), "y": (1.0, 3.0, 0.12), "z": (1.0, 4.8, 0.45), "yaw": (1.0, 1.5, 0.12)},
    # ADRC 5.6 / 5.6 / 1.0 / 1.5 s, 9 / 9 / 5 / 11 %
    "ADRC": {"x": (1.0, 6.5, 0.12), "y": (1.0, 6.5, 0.12), "z": (1.0, 1.5, 0.07), "yaw": (1.0, 2.0, 0.15)},
    # LQR 6.1 / 6.1 / 5.4 / 3.4 s, no overshoot (its integrators' slow tail)
    "LQR": {"x": (1.0, 6.5, 0.05), "y": (1.0, 6.5, 0.05), "z": (1.0, 6.0, 0.05), "yaw": (1.0, 3.8, 0.05)},
}


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("axis", ["x", "y", "z", "yaw"])
def test_step_settles(kind, axis):
    size, t_settle, max_over = STEPS[kind][axis]
    h = make(kind)
    pos = HOME.copy()
    yaw = None
    if axis == "yaw":
        yaw = size
    else:
        pos["xyz".index(axis)] += size
    sp = Setpoint(pos=pos, yaw=yaw)
    r = h.run(lambda t: sp, 10.0, record=5)
    if axis == "yaw":
        y, y0 = r["euler"][:, 2], 0.0
    else:
        y, y0 = r["pos"][:, "xyz".index(axis)], HOME["xyz".index(axis)]
    over, ts, final = step_metrics(r["t"], y, y0, y0 + size)
    assert over <= max_over, f"overshoot {over:.2%}"
    assert ts <= t_settle, f"settling {ts:.2f} s"
    # the other axes stay put
    others = [i for i in range(3) if axis == "yaw" or i != "xyz".index(axis)]
    assert np.abs(r["pos"][:, others] - HOME[others]).max() < 0.1


@pytest.mark.parametrize("kind", KINDS)
def test_full_canister_step(kind):
    h = make(kind, fill=FULL)
    sp = Setpoint(pos=HOME + [0.5, 0.0, 0.5])
    r = h.run(lambda t: sp, 8.0, record=5)
    assert np.abs(r["pos"][-1] - sp.pos).max() < 0.03
    assert r["cable_angle"].max() < 0.5 and np.all(r["taut"] > 0)


@pytest.mark.parametrize("kind", KINDS)
def test_constant_disturbance_torque_rejected(kind):
    """Attitude mode (X/Y loops off), a held angular-acceleration disturbance of ~2 rad/s^2 per axis
    (I w ~ 0.016 N m). PID: integral action; ADRC has none: x3^ cancels it."""
    h = make(kind, env=constant_torque_env(2.0), seed=1)
    w = h.plant.noise_at(0.0)
    assert np.abs(w).min() > 0.5                  # the disturbance is really there
    sp = Setpoint(pos=HOME, attitude=(0.0, 0.0), yaw=0.0)
    r = h.run(lambda t: sp, 4.0, record=5)
    late = r["t"] > 3.0
    # the LQR has integral action on position and yaw only: in attitude mode a constant torque leaves a
    # steady (bounded) roll/pitch error
    assert np.abs(r["euler"][late]).max() < (0.02 if kind == "LQR" else 0.005)
    if kind == "ADRC":
        est = h.controller.eso
        # x3^ ~ the disturbance (Euler-angle accelerations = w at hover)
        assert est[0].x3 == pytest.approx(w[0], abs=0.3)
        assert est[1].x3 == pytest.approx(w[1], abs=0.3)


def test_pd_only_cannot_reject_the_disturbance():
    # the same check with the PID's integrators off fails: steady error = tau / kp
    h = make("PID", env=constant_torque_env(2.0), seed=1, PID_I_ROLL=0.0, PID_I_PITCH=0.0, PID_I_YAW=0.0)
    r = h.run(lambda t: Setpoint(pos=HOME, attitude=(0.0, 0.0), yaw=0.0), 4.0, record=5)
    assert np.abs(r["euler"][r["t"] > 3.0]).max() > 0.005


def _swing_after(kind, axis, deg=10.0, until=6.0):
    """Hovering at HOME with the empty canister let go at ``deg`` from the vertical along world ``axis``
    ("x" or "y"): the largest swing (deg) in each second of the flight."""
    import math
    h = make(kind)
    s = h.state
    a, L = math.radians(deg), 0.25
    off = np.zeros(3)
    off["xy".index(axis)] = L * math.sin(a)
    off[2] = -L * math.cos(a)
    h.reset(s.replace(load_pos=s.pos + np.array([0.0, 0.0, -0.05]) + off))
    sp = Setpoint(pos=HOME.copy(), vel=np.zeros(3), acc=np.zeros(3), yaw=0.0)
    sw = []
    for _ in range(int(until * 500)):
        h.tick(sp)
        d = h.state.load_pos - h.state.pos
        sw.append(math.degrees(math.atan2(math.hypot(d[0], d[1]), -d[2])))
    sw = np.array(sw)
    return [float(sw[k * 500:(k + 1) * 500].max()) for k in range(int(until))]


def test_every_controller_damps_a_swing_alike_on_both_axes_and_the_lqr_fastest():
    """A canister let go at 10 deg beside the hovering quad: every controller damps the swing, the same
    along x as along y (a sign of one axis' feedback flipped breaks the symmetry: the LQR's swing feedback
    on one axis reversed leaves 1.9 deg after 5 s there instead of 1.0), and the LQR, which feeds the swing
    back, fastest (after 5 s: PID 2.1, PD-ADRC 4.9, LQR 1.8 deg)."""
    late = {}
    for kind in KINDS:
        x, y = _swing_after(kind, "x"), _swing_after(kind, "y")
        assert x == pytest.approx(y, rel=0.03, abs=0.05), (kind, x, y)
        assert x[-1] < 0.65 * x[0] and all(b < a for a, b in zip(x[1:], x[2:])), (kind, x)
        late[kind] = x[-1]
    assert late["LQR"] < 2.0 and late["LQR"] < 0.9 * min(late["PID"], late["ADRC"]), late


@pytest.mark.parametrize("kind", KINDS)
def test_attitude_mode_roll_sign(kind):
    """phi_d = +0.1 rad with X/Y loops off: the vehicle rolls to +0.1 and accelerates to -y (FLU)."""
    h = make(kind)
    r = h.run(lambda t: Setpoint(pos=HOME, attitude=(0.1, 0.0)), 2.0, record=5)
    assert r["euler"][-1, 0] == pytest.approx(0.1, abs=0.02)          # (PID: 0.087, its integrator's tail)
    assert r["vel"][-1, 1] < -0.5 and abs(r["vel"][-1, 0]) < 0.1
    assert abs(r["pos"][-1, 2] - HOME[2]) < 0.05


@pytest.mark.parametrize("kind", KINDS)
def test_velocity_mode(kind):
    h = make(kind)
    r = h.run(lambda t: Setpoint(vel=np.array([0.5, 0.0, 0.2])), 10.0, record=5)
    assert r["vel"][-1] == pytest.approx([0.5, 0.0, 0.2], abs=0.03)


@pytest.mark.parametrize("first", [0, 1])
def test_switch_in_flight_does_not_jump(first):
    h0 = make("PID")
    sc = SwitchingController(Frame.from_plant(), initial=first)
    h = ControlLoop(h0.plant, sc, h0.sensors)
    h.reset(h0.state, volts=h0.volts)           # the trim state and voltages
    sp = Setpoint(pos=HOME + [0.5, -0.3, 0.3], yaw=0.3)
    volts, pos = [], []

    def on_tick(hh):
        volts.append(hh.last_output.voltages.copy())
        pos.append(hh.state.pos)
        k = len(volts)
        if k in (600, 1200):        # switch at 1.2 s and back at 2.4 s, mid-manoeuvre
            sc.select(1 - sc.active)

    h.run(lambda t: sp, 5.0, record=False, on_tick=on_tick)
    assert [n for _, n in sc.switches] == (["ADRC", "PID"] if first == 0 else ["PID", "ADRC"])
    dv = np.abs(np.diff(np.array(volts), axis=0)).max(axis=1)
    typical = np.percentile(dv[100:], 99)
    for k in (600, 1200):
        assert dv[k - 1] < max(3 * typical, 0.05), (k, dv[k - 3:k + 2], typical)
    dp = np.linalg.norm(np.diff(np.array(pos), axis=0), axis=1)
    assert dp.max() < 0.01
    assert np.abs(np.array(pos)[-1] - sp.pos).max() < 0.1


@pytest.mark.parametrize("order", [(0, 2, 1), (1, 2, 0)])
def test_switch_to_and_from_the_lqr_in_flight_does_not_jump(order):
    """CTRL_TYPE 2 (LQR) is switchable in flight like the others: PID/ADRC -> LQR -> the third,
    mid-manoeuvre, without a voltage jump, and the set-point is still reached."""
    h0 = make("PID")
    sc = SwitchingController(Frame.from_plant(), initial=order[0])
    h = ControlLoop(h0.plant, sc, h0.sensors)
    h.reset(h0.state, volts=h0.volts)
    sp = Setpoint(pos=HOME + [0.5, -0.3, 0.3], yaw=0.3)
    volts = []

    def on_tick(hh):
        volts.append(hh.last_output.voltages.copy())
        if len(volts) == 600:
            sc.select(order[1])
        elif len(volts) == 1200:
            sc.select(order[2])

    h.run(lambda t: sp, 8.0, record=False, on_tick=on_tick)
    names = {0: "PID", 1: "ADRC", 2: "LQR"}
    assert [n for _, n in sc.switches] == [names[order[1]], names[order[2]]]
    dv = np.abs(np.diff(np.array(volts), axis=0)).max(axis=1)
    typical = np.percentile(dv[100:], 99)
    for k in (600, 1200):
        assert dv[k - 1] < max(3 * typical, 0.05), (k, dv[k - 3:k + 2], typical)
    assert np.abs(h.state.pos - sp.pos).max() < 0.1
