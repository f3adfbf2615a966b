"""Conservation laws: energy with no drag, momentum through the slack->taut jerk, a cable that never
pushes, and contact states that stay put."""
import numpy as np
import pytest

from physics import Environment, Plant, State, rotation_matrix
from physics.dynamics import derivatives
from physics.events import impulse_taut
from physics.geometry import rotation
from physics import layout as Lx
from physics_helpers import no_drag_params, raw_tension


def _tumbling_launch(plant: Plant) -> State:
    """Motors off, thrown straight up at 49 m/s (back at the start height after 10 s), quad tumbling
    (rates up to 3 rad/s) and the load swinging at ~1.8 m/s relative to the attachment; cable taut."""
    eul = (0.3, -0.2, 0.5)
    R = rotation_matrix(*eul)
    att = np.array([0.0, 0.0, 10.0]) + R @ [0, 0, -plant.params.cable_r_pen]
    d = np.array([0.12, -0.08, 0.0])
    d[2] = -np.sqrt(plant.params.cable_length ** 2 - d[0] ** 2 - d[1] ** 2)
    s = State.make(pos=(0, 0, 10.0), vel=(0.3, -0.2, 49.0), euler=eul, omega=(2.0, -1.5, 3.0),
                   load_pos=att + d, load_vel=(0.3 - 1.5, -0.2 + 1.0, 49.0), taut=True)
    x = s.as_array()
    impulse_taut(x, plant._p, R, plant._water)   # remove the radial relative velocity: a consistent taut state
    return State(0.0, x)


def _internal_energy(plant: Plant, s: State) -> float:
    """Kinetic energy relative to the centre of mass (uniform gravity does no internal work)."""
    P = plant.params
    M, m = P.vehicle_mass, P.canister_mass
    vcm = (M * s.vel + m * s.load_vel) / (M + m)
    w = s.omega
    return (0.5 * M * np.sum((s.vel - vcm) ** 2) + 0.5 * m * np.sum((s.load_vel - vcm) ** 2)
            + 0.5 * (P.vehicle_ixx * w[0] ** 2 + P.vehicle_iyy * w[1] ** 2 + P.vehicle_izz * w[2] ** 2))


@pytest.fixture(scope="module")
def free_plant():
    return Plant(no_drag_params(), environment=Environment())


def test_energy_drift_tumbling_free_flight(free_plant):
    """Total energy (plant.energy) over 10 s of a ballistic, tumbling, swinging flight.

    Bound: |dE| < 1e-8 E_int, with E_int ~0.3 J the energy of the internal motion (swing + spin;
    the ballistic CM motion is integrated exactly by RK4, being quadratic in t). RK4's global error
    scales as (w dt)^4 ~ (10 rad/s * 1 ms)^4 = 1e-8 per unit of the fastest phase; measured ~1e-10.
    A first-order slip (a missing term in the tension, a projection that dissipates) gives >=1e-4."""
    p = free_plant
    s = _tumbling_launch(p)
    E0, Eint = p.energy(s), _internal_energy(p, s)
    assert Eint > 0.1
    worst = 0.0
    for _ in range(100):
        s = p.steps(s, np.zeros(4), 100)
        assert s.taut
        worst = max(worst, abs(p.energy(s) - E0))
    assert abs(s.t - 10.0) < 1e-9 and abs(s.pos[2] - 10.0) < 0.5
    print(f"energy drift over 10 s: {worst:.2e} J = {worst / Eint:.2e} of E_int, {worst / E0:.1e} of E")
    assert worst < 1e-8 * Eint


def test_constraint_projection_does_not_spoil_energy(free_plant):
    """The per-step projection in rk4_step (_impulse_taut) against plain RK4 on the same derivatives.

    Plain RK4 lets |d| - L drift; the projection removes it. The energy error with projection must
    stay of the order of plain RK4's (bound: 3x plain RK4's error + 1e-12 J), and each projection
    changes the energy by at most 1e-12 J (it moves the load by the integration error, ~1e-13 m)."""
    p = free_plant
    s0 = _tumbling_launch(p)
    E0 = p.energy(s0)
    x = s0.as_array()
    a = np.zeros(Lx.AUX.SIZE)
    nz = np.zeros(3)
    V = np.zeros(4)
    dt = p.dt
    R = np.empty((3, 3))

    def f(t, x):
        dx = np.zeros(Lx.X.SIZE)
        derivatives(t, x, V, p._p, p._env, p._water, nz, dx, a)
        return dx

    t = 0.0
    xp = x.copy()  # plain RK4 + projection applied by hand (energy change of each projection logged)
    worst_proj = 0.0
    for _ in range(3000):
        k1 = f(t, x); k2 = f(t + dt / 2, x + dt / 2 * k1); k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        k1 = f(t, xp); k2 = f(t + dt / 2, xp + dt / 2 * k1); k3 = f(t + dt / 2, xp + dt / 2 * k2)
        k4 = f(t + dt, xp + dt * k3)
        xp = xp + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        e_before = p.energy(State(t, xp))
        rotation(xp[Lx.X.EUL], xp[Lx.X.EUL + 1], xp[Lx.X.EUL + 2], R)
        impulse_taut(xp, p._p, R, p._water)
        worst_proj = max(worst_proj, abs(p.energy(State(t, xp)) - e_before))
        t += dt
    plain = abs(p.energy(State(t, x)) - E0)
    prod = abs(p.energy(p.steps(s0, V, 3000)) - E0)
    sB = np.array([0, 0, -p.params.cable_r_pen])
    s_plain = State(t, x)
    drift = abs(np.linalg.norm(s_plain.load_pos - s_plain.pos - rotation_matrix(*s_plain.euler) @ sB)
                - p.params.cable_length)
    print(f"3 s: plain RK4 dE={plain:.2e} J (|d|-L drift {drift:.1e} m), production dE={prod:.2e} J, "
          f"largest single projection dE={worst_proj:.1e} J")
    assert worst_proj < 1e-12
    assert prod < 3 * plain + 1e-12


def _momentum(P, s):
    return P.vehicle_mass * s.vel + (P.canister_mass + P.water_density * s.fill_volume) * s.load_vel


def _angular_momentum_cm(P, s):
    M, m = P.vehicle_mass, P.canister_mass
    cm = (M * s.pos + m * s.load_pos) / (M + m)
    vcm = _momentum(P, s) / (M + m)
    I = np.diag([P.vehicle_ixx, P.vehicle_iyy, P.vehicle_izz])
    return (M * np.cross(s.pos - cm, s.vel - vcm) + m * np.cross(s.load_pos - cm, s.load_vel - vcm)
            + rotation_matrix(*s.euler) @ I @ s.omega)


def test_slack_to_taut_jerk_conserves_momentum(free_plant):
    """Load thrown away from the quad on a slack cable (2.7 m/s apart); motors off, so the only
    external force is gravity. Over the step where the cable snaps taut, the total linear momentum
    changes by exactly the gravity impulse -(M+m) g dt (tolerance 1e-12 N s: rounding on ~0.3 N s).
    The jerk is inelastic (energy drops), ends with no radial relative velocity, and the quad gets
    the rotational kick of an impulse applied below its CM."""
    p = free_plant
    P = p.params
    eul = (0.1, -0.05, 0.3)
    pos = np.array([0.0, 0.0, 10.0])
    att = pos + rotation_matrix(*eul) @ [0, 0, -P.cable_r_pen]
    s = State.make(pos=pos, vel=(0.2, 0.0, 0.5), euler=eul, omega=(0.3, 0.2, -0.1),
                   load_pos=att + [0.05, 0.03, -0.15], load_vel=(0.8, -0.3, -2.0), taut=False)
    snapped = False
    for _ in range(500):
        nxt = p.step(s, np.zeros(4))
        if nxt.taut and not s.taut:
            snapped = True
            g_imp = np.array([0, 0, -(P.vehicle_mass + P.canister_mass) * P.vehicle_gravity * p.dt])
            dp = _momentum(P, nxt) - _momentum(P, s) - g_imp
            assert np.max(np.abs(dp)) < 1e-12, dp
            assert p.energy(nxt) < p.energy(s) - 0.1          # inelastic: ~0.29 J lost
            n = nxt.load_pos - (nxt.pos + rotation_matrix(*nxt.euler) @ [0, 0, -P.cable_r_pen])
            assert abs(np.linalg.norm(n) - P.cable_length) < 1e-12
            # the quad's rotational kick is the impulse's moment about the CM: I dw = s_B x R^T J
            J = P.vehicle_mass * (nxt.vel - s.vel) - g_imp * P.vehicle_mass / (P.vehicle_mass + P.canister_mass)
            I = np.diag([P.vehicle_ixx, P.vehicle_iyy, P.vehicle_izz])
            kick = I @ (nxt.omega - s.omega)
            expect = np.cross([0, 0, -P.cable_r_pen], rotation_matrix(*nxt.euler).T @ J)
            assert np.linalg.norm(J) > 0.1 and np.linalg.norm(kick) > 1e-3
            assert np.linalg.norm(kick - expect) < 0.01 * np.linalg.norm(expect), (kick, expect)
            # angular momentum about the CM: the impulse is internal and along the cable, and the
            # kernel locates the instant |d| = L inside the step, so it is conserved to rounding
            # (resolving the snap at the step's end instead moved it by 5e-3 relative)
            dL = np.linalg.norm(_angular_momentum_cm(P, nxt) - _angular_momentum_cm(P, s))
            assert dL < 1e-9 * np.linalg.norm(_angular_momentum_cm(P, s))
            # and the centre of mass stays on its parabola (no position jump at the snap)
            M, m = P.vehicle_mass, P.canister_mass
            cm = lambda st: (M * st.pos + m * st.load_pos) / (M + m)
            vcm = _momentum(P, s) / (M + m)
            expect = cm(s) + vcm * p.dt + 0.5 * np.array([0, 0, -P.vehicle_gravity]) * p.dt ** 2
            assert np.max(np.abs(cm(nxt) - expect)) < 1e-12
            break
        assert np.linalg.norm(nxt.load_pos - nxt.pos) < 0.4
        s = nxt
    assert snapped


def test_cable_never_pushes_in_a_varied_flight():
    """Random motor pulses (0..11 V, new every 50 ms) in the thesis wind, quad tumbling, 4 s from
    100 m: every returned taut state has tension >= 0 (the kernel switches a pushing cable to slack),
    and the flight does go slack and snap taut again (so the transitions are exercised)."""
    p = Plant(environment="thesis", rng=np.random.default_rng(1))
    s, _ = p.trim_hover(pos=(0, 0, 100.0))
    rng = np.random.default_rng(5)
    n_slack = n_snap = 0
    prev_taut = True
    V = np.zeros(4)
    for k in range(4000):
        if k % 50 == 0:
            V = rng.uniform(0.0, 11.0, 4)
        s = p.step(s, V)
        if s.taut:
            assert raw_tension(p, s, V) >= 0.0
            assert p.outputs(s, V).tension >= 0.0
            n_snap += not prev_taut
        else:
            n_slack += 1
            assert np.linalg.norm(p.outputs(s).cable_length) <= p.params.cable_length + 1e-12
        prev_taut = s.taut
    assert s.pos[2] > 20.0
    assert n_slack > 10 and n_snap >= 1, (n_slack, n_snap)


def test_slack_load_flies_ballistically(free_plant):
    """Quad held; load whirled upward fast enough that the cable would have to push near the top:
    it goes slack and then follows the free-fall parabola exactly (no drag), never beyond L."""
    p = Plant(no_drag_params(), environment=Environment(), hold_quad=True)
    P = p.params
    pos = np.array([0.0, 0.0, 5.0])
    att = pos + [0, 0, -P.cable_r_pen]
    s = State.make(pos=pos, load_pos=att + [P.cable_length, 0, 0], load_vel=(0, 0, 2.0), taut=True)
    for _ in range(200):
        s = p.step(s, np.zeros(4))
        if not s.taut:
            break
    assert not s.taut
    s0 = s
    for k in range(1, 60):
        s = p.step(s, np.zeros(4))
        if s.taut:
            break
        t = k * p.dt
        expect = s0.load_pos + s0.load_vel * t + 0.5 * np.array([0, 0, -P.vehicle_gravity]) * t * t
        assert np.max(np.abs(s.load_pos - expect)) < 1e-12
        assert np.linalg.norm(s.load_pos - att) <= P.cable_length + 1e-12


def test_landed_quad_and_resting_canister_stay_put(seed_params):
    """20 s on the ground, motors off: nothing moves (1e-9 m), no energy gain (1e-9 J), flags hold."""
    p = Plant(seed_params)
    s0 = p.on_ground()
    s = s0
    E0 = p.energy(s0)
    for _ in range(200):
        s = p.steps(s, np.zeros(4), 100)
        assert np.max(np.abs(s.pos - s0.pos)) < 1e-9
        assert np.max(np.abs(s.load_pos - s0.load_pos)) < 1e-9
        assert np.max(np.abs(s.load_vel)) < 1e-9 and np.max(np.abs(s.vel)) < 1e-12
        assert p.energy(s) <= E0 + 1e-9
    assert s.landed and s.load_resting
    o = p.outputs(s)
    assert o.landed and o.load_on_ground and o.tension == 0.0


def test_canister_dropped_on_ground_settles(seed_params):
    """A canister dropped from 10 cm with a slack cable (quad landed) lands, stops bouncing and latches
    at rest on the ground at the spring's static sag (m g / k = 49 um), within 0.1 mm, losing energy."""
    p = Plant(seed_params)
    P = p.params
    s = p.on_ground(load_offset=(-0.15, 0.0))
    s = s.replace(load_pos=s.load_pos + [0, 0, 0.1], load_resting=False)
    E0 = p.energy(s)
    s = p.steps(s, np.zeros(4), 3000)
    assert s.load_resting and s.landed
    z_rest = P.contact_ground_z + P.canister_radius - P.canister_mass * P.vehicle_gravity / P.contact_load_stiffness
    assert abs(s.load_pos[2] - z_rest) < 1e-4
    assert p.energy(s) < E0


def test_snap_on_a_step_boundary_far_from_the_origin_is_located():
    """A slack cable reaching its length exactly at a step's start (|d| = L within +-3e-13 m, where
    rounding decides the side) 0, 1 and 3 km from the origin, the canister 1.4 m/s away from the quad:
    after the step the canister is where a 100 times finer step puts it (1e-9 m: no teleport) and the
    energy lost is the inelastic jerk's (1e-9 relative). Before, the jerk fell to the end of the step
    there: 0.13 mm off and 1.4 % too little energy lost at 1 km."""
    P = no_drag_params()
    fine = no_drag_params(integration={"dt": 1e-5})
    p, pf = Plant(P, environment=Environment()), Plant(fine, environment=Environment())
    eul = (0.05, -0.03, 0.2)
    n = np.array([0.3, -0.2, -0.93])
    n /= np.linalg.norm(n)
    for x0 in (0.0, 1000.0, 3000.0):
        pos = np.array([x0, 0.7 * x0, 20.0])
        att = pos + rotation_matrix(*eul) @ [0, 0, -P.cable_r_pen]
        for eps in np.linspace(-3e-13, 3e-13, 7):
            s = State.make(pos=pos, vel=(0.1, 0.0, 0.2), euler=eul, omega=(0.1, 0.05, 0.0),
                           load_pos=att + (P.cable_length + eps) * n, load_vel=np.array([0.1, 0.0, 0.2]) + 1.4 * n,
                           taut=False)
            a, ref = p.step(s, np.zeros(4)), pf.steps(s, np.zeros(4), 100)
            assert a.taut and ref.taut
            assert np.linalg.norm(a.load_pos - ref.load_pos) < 1e-9, (x0, eps)
            lost, lost_ref = p.energy(s) - p.energy(a), pf.energy(s) - pf.energy(ref)
            assert lost > 0.08 and lost == pytest.approx(lost_ref, rel=1e-9), (x0, eps)
