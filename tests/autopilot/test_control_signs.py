"""The signs of every controller's feedback, as a pilot would see them (issue 31: a sign no test pinned):
each controller moves the quad toward a small step in x, y, z and yaw, the x step's response mirrors the
y step's (a sign of one axis flipped breaks the symmetry), attitude mode rolls the way asked, the
estimate it is fed is the truth (ideal sensors: position, attitude, rates and the canister's offset and
rate from the cable's attachment point, computed here from the state), and a constant disturbance
torque is pushed back against. Short flights (well under a second each), so that they also serve as the
fast battery of ``tests/physics/sign_sweep.py`` in pure Python."""
import math

import numpy as np
import pytest

from autopilot.control import SensorConfig, Sensors
from flight_util import HOME, Setpoint, constant_torque_env, make
from physics import rotation_matrix

KINDS = ["PID", "ADRC", "LQR"]
T_STEP = 0.6            # s of each step flight


def _fly(kind, sp, seconds=T_STEP, **kw):
    h = make(kind, **kw)
    xs = []
    for _ in range(int(seconds * 500)):
        h.tick(sp)
        xs.append(np.r_[h.state.pos, h.state.euler])
    return np.array(xs)


@pytest.mark.parametrize("kind", KINDS)
def test_steps_in_x_and_y_mirror_each_other_and_move_toward_the_target(kind):
    dx = _fly(kind, Setpoint(pos=HOME + [0.1, 0.0, 0.0], yaw=0.0))
    dy = _fly(kind, Setpoint(pos=HOME + [0.0, 0.1, 0.0], yaw=0.0))
    assert dx[-1, 0] > 0.0015 and dy[-1, 1] > 0.0015, (dx[-1], dy[-1])         # toward the target
    assert np.all(dx[:, 0] < 0.15) and np.all(dy[:, 1] < 0.15)                  # and not past it by far
    # x forward is pitch nose down (theta > 0), y left is roll right-side down (phi < 0)
    assert dx[50:, 4].max() > 1e-3 and dy[50:, 3].min() < -1e-3
    # mirror: the x step's x(t) and theta(t) are the y step's y(t) and -phi(t) (Ixx, Iyy differ by 1e-4)
    assert dx[:, 0] == pytest.approx(dy[:, 1], rel=2e-3, abs=2e-6)
    assert dx[:, 4] == pytest.approx(-dy[:, 3], rel=2e-3, abs=2e-6)
    assert np.abs(dx[:, 1]).max() < 1e-6 and np.abs(dy[:, 0]).max() < 1e-6      # no cross-talk


@pytest.mark.parametrize("kind", KINDS)
def test_a_climb_and_a_yaw_step_go_the_way_asked(kind):
    up = _fly(kind, Setpoint(pos=HOME + [0.0, 0.0, 0.1], yaw=0.0))
    assert 0.003 < up[-1, 2] - HOME[2] < 0.15 and np.all(up[:, 2] - HOME[2] > -0.01)
    down = _fly(kind, Setpoint(pos=HOME - [0.0, 0.0, 0.1], yaw=0.0))
    assert (up[:, 2] - HOME[2]) == pytest.approx(HOME[2] - down[:, 2], rel=0.2, abs=2e-3)
    yaw = _fly(kind, Setpoint(pos=HOME.copy(), yaw=0.2))
    assert 0.03 < yaw[-1, 5] < 0.3
    yaw_n = _fly(kind, Setpoint(pos=HOME.copy(), yaw=-0.2))
    assert yaw[:, 5] == pytest.approx(-yaw_n[:, 5], rel=1e-3, abs=1e-6)


@pytest.mark.parametrize("kind", KINDS)
def test_attitude_mode_rolls_and_pitches_the_way_asked(kind):
    r = _fly(kind, Setpoint(attitude=(0.05, -0.03), pos=HOME.copy()), seconds=0.4)
    assert 0.008 < r[-1, 3] < 0.08 and -0.05 < r[-1, 4] < -0.005
    assert r[-1, 3] / 0.05 == pytest.approx(r[-1, 4] / -0.03, rel=0.05)          # the same law on both axes


def test_ideal_sensors_report_the_state_and_the_canister_from_the_attachment_point():
    h = make("PID")
    s = h.state.replace(pos=(1.0, -2.0, 3.0), vel=(0.3, -0.2, 0.1), euler=(0.1, -0.15, 0.7),
                        omega=(0.4, -0.3, 0.2), load_pos=(1.05, -2.08, 2.72), load_vel=(0.2, 0.1, -0.1))
    sens = Sensors(h.plant, SensorConfig.ideal())
    e = sens.measure(s, h.volts).vector()
    from autopilot.layout import E
    R = rotation_matrix(*s.euler)
    sB = np.array([0.0, 0.0, -0.05])
    att, vatt = s.pos + R @ sB, s.vel + R @ np.cross(s.omega, sB)
    assert e[E.POS:E.POS + 3] == pytest.approx(s.pos) and e[E.VEL:E.VEL + 3] == pytest.approx(s.vel)
    assert e[E.EUL:E.EUL + 3] == pytest.approx(s.euler) and e[E.OMG:E.OMG + 3] == pytest.approx(s.omega)
    assert e[E.LREL:E.LREL + 3] == pytest.approx(s.load_pos - att, abs=1e-12)
    assert e[E.LVREL:E.LVREL + 3] == pytest.approx(s.load_vel - vatt, abs=1e-12)


@pytest.mark.parametrize("kind", KINDS)
def test_a_disturbance_torque_is_pushed_back_against(kind):
    """A constant disturbance on the three angular accelerations (the plant's held 'noise', 2 rad/s^2
    sd, seeded: 0.69, 1.64, 0.66 rad/s^2): every controller leans against it, so over 0.6 s the attitude
    stays within 1.4 deg of level (unopposed: 17 deg) and ends within 0.5 deg of it."""
    h = make(kind, env=constant_torque_env(2.0))
    d = np.asarray(h.plant.noise_at(0.0))
    assert np.all(np.abs(d) > 0.5)
    sp = Setpoint(pos=HOME.copy(), yaw=0.0)
    att = []
    for _ in range(300):
        h.tick(sp)
        att.append(h.state.euler.copy())
    att = np.array(att)
    assert np.abs(att[:, :2]).max() < 0.025 and np.abs(att[-50:, :2]).max() < 0.008, np.abs(att).max(axis=0)
    assert np.abs(att[:, 2]).max() < 0.02
