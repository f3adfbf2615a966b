"""The winch: the cable's length l(t) a state of the plant, driven by a drum (speed loop, rate limit,
length limits, stall tension, brake), against an independent reference and closed forms
(docs/physics.md, "The winch")."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from physics import ConfigError, Environment, Plant, PlantParams, State, rotation_matrix
from physics import layout as Lx
from physics_helpers import no_drag_params, raw_tension
from physics_winch_ref import WinchReference
from test_physics_seed_model import _Tinv, production_qdd, random_case

REL = 1e-9
TAU = 0.1


def winch_params(**extra) -> PlantParams:
    """A winch on a plant with no drag at all (the cable's own air drag off too)."""
    w = {"enabled": 1, "max_length": 100.0, "min_length": 0.05}
    w.update(extra.pop("winch", {}))
    c = {"air_cd": 0.0}
    c.update(extra.pop("cable", {}))
    return no_drag_params(winch=w, cable=c, **extra)


def hanging(plant: Plant, L: float, z: float = 30.0, theta: float = 0.0, thd: float = 0.0, ldot: float = 0.0):
    """The quad at (0, 0, z) (held or trimmed), the canister on l = L at angle theta in x (rate thd)."""
    s, v = plant.trim_hover(pos=(0.0, 0.0, z))
    att = s.pos + np.array([0.0, 0.0, -plant.params.cable_r_pen])
    n = np.array([math.sin(theta), 0.0, -math.cos(theta)])
    t = np.array([math.cos(theta), 0.0, math.sin(theta)])
    s = s.replace(load_pos=att + L * n, load_vel=ldot * n + L * thd * t, line_length=L, line_speed=ldot,
                  winch_brake=ldot == 0.0, winch_setpoint=ldot)
    return s, v


# ---- the equations against the Lagrangian with l(t) prescribed ----------------------------------------

def test_production_matches_the_lagrangian_with_a_prescribed_length():
    """25 random states (tumbling quad, swinging canister, l from 0.25 to 20 m, dl/dt and the drum's
    set-point within +-1 m/s): the production's accelerations equal the sympy Lagrangian's with
    l, dl/dt and d2l/dt2 = (set-point - dl/dt)/tau prescribed, to 1e-9 of the acceleration scale."""
    params = winch_params()
    plant = Plant(params, environment=Environment())
    ref = WinchReference(params)
    rng = np.random.default_rng(29)
    worst = 0.0
    for _ in range(25):
        L = float(np.exp(rng.uniform(np.log(0.25), np.log(20.0))))
        ref.at(L)
        q, qd, rotors, volts = random_case(rng, ref)
        q[2] += 25.0                  # (the canister clear of the ground on 20 m of cable)
        Ld, wset = rng.uniform(-1.0, 1.0, 2)
        Ldd = (wset - Ld) / params.winch_time_constant
        u = ref.u_winch(q, qd, Ld)
        state = State.make(pos=q[:3], vel=qd[:3], euler=q[5:8], omega=_Tinv(q[5:8]) @ qd[5:8],
                           rotor_speeds=rotors, load_pos=ref.load_pos(q), load_vel=u[3:6], taut=True,
                           line_length=L, line_speed=Ld, winch_setpoint=wset)
        qdd_ref, ud = ref.qdd_winch(q, qd, Ld, Ldd, rotors, volts)
        qdd_prod, dx = production_qdd(plant, state, volts, params.cable_r_pen)
        assert dx.line_length == Ld and abs(dx.line_speed - Ldd) < 1e-12 * max(1.0, abs(Ldd))
        scale = max(1.0, np.max(np.abs(qdd_ref)))
        err = np.max(np.abs(qdd_prod - qdd_ref)) / scale
        worst = max(worst, err)
        assert err < REL, (L, Ld, err)
        prod = np.concatenate([dx.vel, dx.load_vel, dx.omega])
        assert np.max(np.abs(prod - ud)) < REL * max(1.0, np.max(np.abs(ud)))
    print(f"winch Lagrangian vs production: worst relative q-ddot error {worst:.2e}")


def test_the_comparison_sees_the_moving_length():
    """The reference with l held (dl/dt = d2l/dt2 = 0) disagrees with the production on a moving line by
    far more than the tolerance: the test above exercises the moving-length terms."""
    params = winch_params()
    plant = Plant(params, environment=Environment())
    ref = WinchReference(params).at(3.0)
    rng = np.random.default_rng(3)
    q, qd, rotors, volts = random_case(rng, ref)
    u = ref.u_winch(q, qd, 0.7)
    state = State.make(pos=q[:3], vel=qd[:3], euler=q[5:8], omega=_Tinv(q[5:8]) @ qd[5:8], rotor_speeds=rotors,
                       load_pos=ref.load_pos(q), load_vel=u[3:6], taut=True, line_length=3.0, line_speed=0.7,
                       winch_setpoint=0.7)
    qdd_prod, _ = production_qdd(plant, state, volts, params.cable_r_pen)
    qdd_held, _ = ref.qdd_winch(q, qd, 0.0, 0.0, rotors, volts)
    assert np.max(np.abs(qdd_prod - qdd_held)) / max(1.0, np.max(np.abs(qdd_held))) > 1e-3


@pytest.mark.parametrize("ldot", [-0.8, 0.5])
def test_the_cable_force_is_radial_and_its_tension_the_variable_length_pendulums(ldot):
    """Fixed pivot, at a state: the canister's tangential acceleration is gravity's alone, -g sin(theta)
    (the cable pulls only along itself), and the tension is m (g cos(theta) + l theta'^2 - l''), to 1e-12."""
    params = winch_params(winch={"time_constant": TAU})
    plant = Plant(params, environment=Environment(), hold_quad=True)
    L, th, thd, wset = 2.0, 0.4, 0.9, 0.3
    s, _ = hanging(plant, L, theta=th, thd=thd, ldot=ldot)
    s = s.replace(winch_setpoint=wset)
    dx = plant.derivatives(0.0, s, np.zeros(4))
    t_hat = np.array([math.cos(th), 0.0, math.sin(th)])
    g, m = params.vehicle_gravity, params.canister_mass
    assert abs(dx.load_vel @ t_hat + g * math.sin(th)) < 1e-12
    lddot = (wset - ldot) / TAU
    assert abs(raw_tension(plant, s) - m * (g * math.cos(th) + L * thd ** 2 - lddot)) < 1e-12


def test_the_swing_while_reeling_in_has_the_coriolis_term():
    """Fixed pivot, the canister swinging 0.3 rad on 3 m while the drum reels in at 0.5 m/s: the swing
    angle follows l theta'' = -g sin(theta) - 2 l' theta' with l(t) the drum's (solved apart, to 1e-7 rad
    over 4 s); the same without the Coriolis term 2 l' theta' is off by more than 0.01 rad (the swing
    grows as the line shortens)."""
    params = winch_params(winch={"time_constant": TAU})
    plant = Plant(params, environment=Environment(), hold_quad=True)
    g = params.vehicle_gravity
    s, v = hanging(plant, 3.0, theta=0.3)
    plant.winch(-0.5)
    n = 4000
    th = np.empty(n)
    for k in range(n):
        s = plant.steps(s, v, 1)
        d = s.load_pos - (s.pos + np.array([0.0, 0.0, -params.cable_r_pen]))
        th[k] = math.atan2(d[0], -d[2])
    t = plant.dt * np.arange(1, n + 1)

    def f(coriolis):
        def rhs(_t, y):
            L, Ld, a, ad = y
            return [Ld, (-0.5 - Ld) / TAU, ad, (-g * math.sin(a) - coriolis * 2.0 * Ld * ad) / L]
        return solve_ivp(rhs, (0, t[-1]), [3.0, 0.0, 0.3, 0.0], t_eval=t, rtol=1e-12, atol=1e-13,
                         method="DOP853").y[2]

    assert np.max(np.abs(th - f(1.0))) < 1e-7
    assert np.max(np.abs(th - f(0.0))) > 1e-2
    assert np.max(np.abs(th[-700:])) > 0.33          # the swing grew from 0.3 rad


# ---- energy, periods --------------------------------------------------------------------------------

def test_energy_bookkeeping_includes_the_winchs_work():
    """Fixed pivot, no drag, rigid cable, the canister swinging 0.3 rad while the drum pays out 0.5 m/s,
    reels in 0.4 m/s and pays out again (never braking: the brake's stop of a < 1 mm/s line is a tiny
    inelastic jerk, ~1e-8 J): the mechanical energy changes by exactly the winch's
    work -integral(T dl/dt) (to 1e-9 J over 12 s, while that work is ~1 J and the energy's swings ~5 J)."""
    params = winch_params()
    plant = Plant(params, environment=Environment(), hold_quad=True)
    s, v = hanging(plant, 2.0, theta=0.3)
    E0 = plant.energy(s)
    worst, swing = 0.0, 0.0
    for rate, n in ((0.5, 3000), (-0.4, 5000), (0.3, 3000)):
        plant.winch(rate)
        for _ in range(n):
            s = plant.steps(s, v, 1)
            assert s.taut
            worst = max(worst, abs(plant.energy(s) - E0 - s.winch_work))
            swing = max(swing, abs(plant.energy(s) - E0))
    print(f"winch work {s.winch_work:.4f} J, energy change up to {swing:.3f} J, bookkeeping error {worst:.1e} J")
    assert abs(s.winch_work) > 0.2 and swing > 1.0
    assert worst < 1e-9


@pytest.mark.parametrize("L", [0.25, 1.0, 5.0, 20.0])
def test_pendulum_period_at_the_winchs_lengths(L):
    """Quad held, the drum braked at l (the plant's cable.length stays 0.25 m: the length is the state's):
    the small swing's period is 2 pi sqrt(l/g) (1 + th0^2/16 + 11 th0^4/3072) to 1e-6."""
    params = winch_params()
    plant = Plant(params, environment=Environment(), hold_quad=True)
    th0 = 0.05
    s, v = hanging(plant, L, theta=th0)
    T0 = 2.0 * math.pi * math.sqrt(L / params.vehicle_gravity)
    n = int(4.2 * T0 / plant.dt)
    ts, xs = np.empty(n), np.empty(n)
    for k in range(n):
        s = plant.steps(s, v, 1)
        ts[k], xs[k] = s.t, s.load_pos[0] - s.pos[0]
    i = np.where((xs[:-1] < 0) & (xs[1:] >= 0))[0]
    tc = ts[i] - xs[i] * (ts[i + 1] - ts[i]) / (xs[i + 1] - xs[i])
    assert len(tc) >= 3
    T = float(np.mean(np.diff(tc)))
    Tc = T0 * (1 + th0 ** 2 / 16 + 11 * th0 ** 4 / 3072)
    print(f"l = {L} m: T = {T:.6f} s, 2 pi sqrt(l/g) = {T0:.6f} s, error {(T - Tc) / Tc:.1e}")
    assert abs(T - Tc) / Tc < 1e-6
    assert s.line_length == L


# ---- the drum ---------------------------------------------------------------------------------------

def _run(plant, s, v, n, setpoints=None):
    ls, vs = np.empty(n), np.empty(n)
    for k in range(n):
        s = plant.steps(s, v, 1)
        ls[k], vs[k] = s.line_length, s.line_speed
        if setpoints is not None:
            setpoints.append(s.winch_setpoint)
    return s, ls, vs


def test_the_drums_speed_loop_and_rate_limit():
    """From the brake, a 0.6 m/s payout follows the first-order lag: dl/dt = 0.6 (1 - e^(-t/tau)),
    l = l0 + 0.6 (t - tau (1 - e^(-t/tau))) (to 1e-9); a 5 m/s command is held to winch.rate_max."""
    params = winch_params(winch={"time_constant": TAU, "rate_max": 1.0})
    plant = Plant(params, environment=Environment(), hold_quad=True)
    s, v = hanging(plant, 1.0)
    plant.winch(0.6)
    s, ls, vs = _run(plant, s, v, 1000)
    t = plant.dt * np.arange(1, 1001)
    assert np.max(np.abs(vs - 0.6 * (1 - np.exp(-t / TAU)))) < 1e-9
    assert np.max(np.abs(ls - (1.0 + 0.6 * (t - TAU * (1 - np.exp(-t / TAU)))))) < 1e-9
    assert s.taut and not s.winch_brake
    plant.winch(5.0)
    s, ls, vs = _run(plant, s, v, 1000)
    assert abs(vs[-1] - 1.0) < 1e-4 and np.max(vs) <= 1.0 + 1e-12


@pytest.mark.parametrize("out", [True, False])
def test_the_drum_stops_at_its_ends(out):
    """Paying out at 1 m/s towards winch.max_length (reeling in towards min_length), the drum approaches
    the end critically damped (tau l'' + l' = (end - l)/(4 tau)), as the ODE solved apart (to 1e-7 m),
    never passes it, then stops (within 4 tau 1 mm/s = 0.4 mm) and brakes there."""
    params = winch_params(winch={"time_constant": TAU, "max_length": 3.0, "min_length": 0.5}, cable={"length": 2.0})
    plant = Plant(params, environment=Environment(), hold_quad=True)
    s, v = hanging(plant, 2.0)
    rate, end = (1.0, 3.0) if out else (-1.0, 0.5)
    plant.winch(rate)
    sp = []
    s, ls, vs = _run(plant, s, v, 4000, sp)
    t = plant.dt * np.arange(1, 4001)

    def f(_t, y):
        u = min(rate, (end - y[0]) / (4 * TAU)) if out else max(rate, (end - y[0]) / (4 * TAU))
        return [y[1], (u - y[1]) / TAU]

    sol = solve_ivp(f, (0, t[-1]), [2.0, 0.0], t_eval=t, rtol=1e-12, atol=1e-13, method="DOP853")
    stop = int(np.argmax(np.array(sp) == 0.0))       # the step whose start found it at the end
    assert stop > 1000
    assert np.max(np.abs(ls[:stop] - sol.y[0][:stop])) < 1e-7
    assert (np.max(ls) <= end + 1e-12) if out else (np.min(ls) >= end - 1e-12)
    assert s.winch_brake and abs(s.line_length - end) < 4e-4 and s.taut


def test_the_brake_holds_the_line():
    """A stop command: the line decelerates with the speed loop, the brake engages below 1 mm/s, and then
    the length stays exactly put while the canister swings (the winch does no more work)."""
    params = winch_params()
    plant = Plant(params, environment=Environment(), hold_quad=True)
    s, v = hanging(plant, 1.0, theta=0.2)
    plant.winch(0.5)
    s = plant.steps(s, v, 1000)
    plant.winch(0.0)
    s = plant.steps(s, v, 700)            # 0.5 e^(-0.7/0.1) = 0.46 mm/s: braked
    assert s.winch_brake and s.line_speed == 0.0
    L, W = s.line_length, s.winch_work
    for _ in range(20):
        s = plant.steps(s, v, 100)
        assert s.line_length == L and s.winch_work == W and s.taut
    assert plant.outputs(s).winch_braked


def _reel_in(max_tension):
    params = winch_params(winch={"time_constant": TAU, "max_tension": max_tension})
    plant = Plant(params, environment=Environment(), hold_quad=True)
    s, v = hanging(plant, 2.0)
    plant.winch(-0.3)
    s = plant.steps(s, v, 500)
    return plant, s, v


def test_reeling_in_against_more_than_the_stall_tension_stops_and_brakes():
    """Starting to reel in at 0.3 m/s pulls m (g + 0.3/tau) = 1.28 N. With winch.max_tension 10 % above
    that the drum reels in; 10 % below it stalls at once, brakes, holds, and stays stalled (latched)
    until the command changes; a new (gentler) command re-arms it."""
    m, g = PlantParams.from_seed().canister_mass, PlantParams.from_seed().vehicle_gravity
    peak = m * (g + 0.3 / TAU)
    plant, s, v = _reel_in(1.1 * peak)
    assert s.line_length < 2.0 - 0.1 and not plant.outputs(s).winch_stalled
    plant, s, v = _reel_in(0.9 * peak)
    o = plant.outputs(s)
    assert o.winch_stalled and s.winch_brake and s.line_length > 2.0 - 1e-3
    plant.clear_events()             # (the stall is the drum's state, not an event record)
    s = plant.steps(s, v, 500)
    assert plant.outputs(s).winch_stalled and s.winch_brake and s.line_length > 2.0 - 1e-3
    plant.winch(-0.05)               # m (g + 0.5) = 1.03 N < 0.9 peak = 1.15 N
    s = plant.steps(s, v, 1000)
    assert not plant.outputs(s).winch_stalled and s.line_length < 2.0 - 0.02


# ---- slack, snap, elastic -----------------------------------------------------------------------------

def test_paying_out_faster_than_the_canister_falls_slackens_then_snaps():
    """Quad held, the drum spun up with tau = 20 ms (l'' = 50 m/s^2 > g): the cable goes slack at once,
    the canister falls free, and the line snaps taut again when its speed settles: at the snap
    |d| = l(t) and the pair's radial relative velocity is dl/dt (to 1e-12), a snatch is recorded."""
    params = winch_params(winch={"time_constant": 0.02})
    plant = Plant(params, environment=Environment(), hold_quad=True)
    s, v = hanging(plant, 1.0)
    plant.winch(1.0)
    s = plant.steps(s, v, 2)
    assert not s.taut and plant.outputs(s).tension == 0.0
    n0 = plant.events().snatches
    for _ in range(2000):
        nxt = plant.steps(s, v, 1)
        if nxt.taut and not s.taut:
            break
        s = nxt
    assert nxt.taut and plant.events().snatches == n0 + 1 and plant.events().snatch_impulse > 0.0
    d = nxt.load_pos - (nxt.pos + np.array([0.0, 0.0, -params.cable_r_pen]))
    assert abs(np.linalg.norm(d) - nxt.line_length) < 1e-12
    assert abs(d @ nxt.load_vel / np.linalg.norm(d) - nxt.line_speed) < 1e-12


def _momentum(P, s):
    return P.vehicle_mass * s.vel + P.canister_mass * s.load_vel


def test_the_snap_onto_a_line_being_reeled_in_conserves_momentum():
    """Free quad, motors off, the canister thrown away from it on a slack cable that the drum reels in at
    0.5 m/s: over the snap's step the momentum changes by the gravity impulse alone (1e-12 N s), the
    jerk leaves the radial relative velocity at dl/dt (not 0) and the load on |d| = l(t)."""
    params = winch_params(winch={"time_constant": TAU})
    plant = Plant(params, environment=Environment())
    eul = (0.1, -0.05, 0.3)
    pos = np.array([0.0, 0.0, 10.0])
    R = rotation_matrix(*eul)
    att = pos + R @ [0, 0, -params.cable_r_pen]
    s = State.make(pos=pos, vel=(0.2, 0.0, 0.5), euler=eul, omega=(0.3, 0.2, -0.1),
                   load_pos=att + [0.3, 0.2, -0.6], load_vel=(0.8, -0.3, -2.0), taut=False,
                   line_length=1.0, line_speed=-0.5, winch_setpoint=-0.5)
    plant.winch(-0.5)
    for _ in range(1000):
        nxt = plant.step(s, np.zeros(4))
        if nxt.taut and not s.taut:
            break
        s = nxt
    assert nxt.taut
    g_imp = np.array([0, 0, -(params.vehicle_mass + params.canister_mass) * params.vehicle_gravity * plant.dt])
    assert np.max(np.abs(_momentum(params, nxt) - _momentum(params, s) - g_imp)) < 1e-12
    R = rotation_matrix(*nxt.euler)
    d = nxt.load_pos - (nxt.pos + R @ [0, 0, -params.cable_r_pen])
    n = d / np.linalg.norm(d)
    va = nxt.vel + R @ np.cross(nxt.omega, [0, 0, -params.cable_r_pen])
    assert abs(np.linalg.norm(d) - nxt.line_length) < 1e-12
    assert abs(n @ (nxt.load_vel - va) - nxt.line_speed) < 1e-12 and nxt.line_speed < -0.4


def test_the_elastic_cable_on_a_moving_length():
    """Elastic cable (EA = 2 kN), quad held: braked at l = 5 m the canister settles stretched by m g l / EA
    (2.45 mm, stiffness EA/l: to 1 %); paying out steadily at 0.5 m/s the tension is m g and the damping
    acts on the stretch's rate n.d' - l' only, so the stretch stays m g l / EA at the growing l (to 1 %),
    not (m g + c l') l / EA (25 % more)."""
    params = winch_params(cable={"elastic": 1}, winch={"min_length": 0.25})
    plant = Plant(params, environment=Environment(), hold_quad=True)
    s, v = hanging(plant, 5.0)
    s = plant.steps(s, v, 1500)
    m, g = params.canister_mass, params.vehicle_gravity
    stretch = plant.outputs(s).cable_length - 5.0
    assert abs(stretch - m * g * 5.0 / params.cable_ea) < 0.01 * m * g * 5.0 / params.cable_ea
    plant.winch(0.5)
    s = plant.steps(s, v, 2000)
    o = plant.outputs(s)
    assert abs(o.tension - m * g) < 0.01 * m * g
    assert abs(s.line_speed - 0.5) < 1e-6 and s.line_length > 5.9
    expect = m * g * s.line_length / params.cable_ea
    assert abs((o.cable_length - s.line_length) - expect) < 0.01 * expect


def test_a_braked_winch_is_the_fixed_cable_bit_for_bit():
    """The winch fitted but braked at cable.length: 3 s of a free quad on pulsed motors with the canister
    swinging, slackening and snapping taut are the same bits as without the winch (rigid and elastic;
    the cable's own air drag, which only the winch's long lines have, off)."""
    rng = np.random.default_rng(5)
    pulses = rng.uniform(0.0, 11.0, (60, 4))
    for cable in ({}, {"elastic": 1}):
        states = []
        for winch in (0, 1):
            params = no_drag_params(cable=dict(cable, air_cd=0.0), winch={"enabled": winch})
            plant = Plant(params, environment=Environment())
            s, v = plant.trim_hover(pos=(0, 0, 20))
            s = s.replace(load_vel=(1.5, -0.5, 1.2))
            out = []
            for V in pulses:
                s = plant.steps(s, V, 50)
                out.append(s.as_array()[:Lx.WINCH_FIRST])
            states.append(np.array(out))
            if winch:
                assert plant.events().snatches > 0
        assert np.array_equal(states[0], states[1])


# ---- input ------------------------------------------------------------------------------------------

def test_winch_input_and_parameters_are_checked():
    with pytest.raises(ValueError, match="no winch fitted"):
        Plant(no_drag_params()).winch(0.5)
    plant = Plant(winch_params())
    for bad in (math.nan, math.inf):
        with pytest.raises(ValueError, match="not a finite number"):
            plant.winch(bad)
    with pytest.raises(ConfigError, match="winch.max_length"):
        winch_params(winch={"max_length": 10.0}, cable={"length": 12.0})
    with pytest.raises(ConfigError, match="winch.min_length"):
        winch_params(winch={"min_length": 0.5})
    with pytest.raises(ConfigError, match="shortest winch length"):
        no_drag_params(winch={"enabled": 1, "min_length": 0.01}, cable={"elastic": 1})
    # a NaN that reaches the kernel (its parameter vector written directly) is a stop, not a crash
    s, v = hanging(plant, 1.0)
    plant._p[Lx.P.WINCH_CMD] = math.nan
    s = plant.steps(s, v, 10)
    assert s.winch_brake and s.line_length == 1.0 and np.all(np.isfinite(s.as_array()))


# ---- the cable's air drag -------------------------------------------------------------------------------

def _in_wind(plant, L, theta, wind):
    s, v = hanging(plant, L, theta=theta)
    return s, plant.derivatives(0.0, s, np.zeros(4))


@pytest.mark.parametrize("surface", [None, 0.5])
def test_the_cables_air_drag(surface):
    """Quad held, the line at rest at 0.3 rad on 10 m in a 3 m/s wind along +x (the canister's own drag
    off): the canister's tangential acceleration is -g sin(theta) + (1/2)(1/2 rho C_d d (U cos theta)^2 l_dry)/m,
    half the line's cross-flow drag at each end (to 1e-12); with the lower half of the line under water
    only the dry half feels the air."""
    from physics import FluidLaw, box_water

    params = winch_params(cable={"air_cd": 1.2}, air={"load_cd": 0.0})
    L, th, U = 10.0, 0.3, 3.0
    z = 30.0
    water = ()
    if surface is not None:     # the surface halfway down the line
        att_z = z - params.cable_r_pen
        water = [box_water(-50, 50, -50, 50, surface_z=att_z - surface * L * math.cos(th), bottom_z=-10.0)]
    env = Environment(wind=FluidLaw(speed=U, azimuth_deg=0.0, polar_deg=90.0), water=tuple(water))
    plant = Plant(params, environment=env, hold_quad=True)
    s, _ = hanging(plant, L, z=z, theta=th)
    s = s.replace(winch_brake=True)
    dx = plant.derivatives(0.0, s, np.zeros(4))
    t_hat = np.array([math.cos(th), 0.0, math.sin(th)])
    m, g = params.canister_mass, params.vehicle_gravity
    dry = L if surface is None else (1 - surface) * L
    cda = 0.5 * params.air_density * params.cable_air_cd * params.cable_diameter
    expect = -g * math.sin(th) + 0.5 * cda * (U * math.cos(th)) ** 2 * dry / m
    if surface is not None:     # the canister under water: buoyancy and added mass, no air; the tangent only
        return _tangent_under_water(plant, s, dx, t_hat, cda, U, th, dry, params)
    assert abs(dx.load_vel @ t_hat - expect) < 1e-12
    print(f"10 m line at 3 m/s: its drag {2 * 0.5 * cda * (U * math.cos(th)) ** 2 * dry:.4f} N")


def _tangent_under_water(plant, s, dx, t_hat, cda, U, th, dry, params):
    """The same state with the cable's drag off: the difference of the tangential accelerations is the
    dry half's share alone (the canister's water forces cancel out)."""
    p0 = winch_params(cable={"air_cd": 0.0}, air={"load_cd": 0.0})
    plant0 = Plant(p0, environment=plant.environment, hold_quad=True)
    dx0 = plant0.derivatives(0.0, s, np.zeros(4))
    meff = params.canister_mass + 0.5 * params.water_density * params.canister_volume
    share = 0.5 * cda * (U * math.cos(th)) ** 2 * dry
    assert abs((dx.load_vel - dx0.load_vel) @ t_hat - share / meff) < 1e-12
