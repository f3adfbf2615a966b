"""The production plant (Newton-Euler, closed-form tension) against the corrected seed model (2.3)-(2.6).

Tolerance: both sides are exact models evaluated in double precision; what separates them is rounding
in the reference's 8x8 solve (condition number of A^T D A ~1e4 for these masses and inertias) and in
the lambdified trigonometry, i.e. ~1e-12 relative. We require 1e-9 of the acceleration scale
(max(1, |qdd|_inf)): three orders of margin over rounding, yet any modelling slip (an attachment on the
wrong side of the CM, m_pen vs M_q in the load's KE, a gyro sign, a dropped omega x (omega x s) term)
moves the accelerations by >=1e-4 relative and fails.
"""
import numpy as np
import pytest

from physics import Environment, Plant, State, rotation_matrix
from physics_helpers import no_drag_params
from physics_seed_ref import SeedReference

REL = 1e-9


def _Tinv(eul):
    ph, th, _ = eul
    return np.array([[1, 0, -np.sin(th)], [0, np.cos(ph), np.sin(ph) * np.cos(th)],
                     [0, -np.sin(ph), np.cos(ph) * np.cos(th)]])


def _T(eul):
    ph, th = eul[0], eul[1]
    c, s, t, ct = np.cos(ph), np.sin(ph), np.tan(th), np.cos(th)
    return np.array([[1, s * t, c * t], [0, c, -s], [0, s / ct, c / ct]])


def _skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def random_case(rng, ref: SeedReference):
    L = ref.L
    rad = 0.8 * L * np.sqrt(rng.uniform())
    ang = rng.uniform(0, 2 * np.pi)
    q = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(8, 12),
                  rad * np.cos(ang), rad * np.sin(ang),
                  rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), rng.uniform(-np.pi, np.pi)])
    qd = np.concatenate([rng.uniform(-2, 2, 3), rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 3)])
    rotors = rng.uniform(150, 300, 4)
    volts = rng.uniform(5.0, 11.0, 4)
    return q, qd, rotors, volts


def production_state(ref: SeedReference, q, qd, rotors) -> State:
    u = ref.u(q, qd)
    return State.make(pos=q[:3], vel=qd[:3], euler=q[5:8], omega=_Tinv(q[5:8]) @ qd[5:8],
                      rotor_speeds=rotors, load_pos=ref.load_pos(q), load_vel=u[3:6], taut=True)


def production_qdd(plant: Plant, state: State, volts, rpen):
    """Convert the production derivative (quad accel, omega-dot, load accel) into q-double-dot."""
    dx = plant.derivatives(0.0, state, volts)
    eul, w, wd = state.euler, state.omega, dx.omega
    # Euler angles: Theta_dot = T(Theta) w  =>  Theta_ddot = T wd + Tdot w (Tdot by complex step, exact)
    thd = _T(eul) @ w
    h = 1e-30
    Tdot = np.imag(_T(eul.astype(complex) + 1j * h * thd)) / h
    eul_dd = _T(eul) @ wd + Tdot @ w
    # a, b: load relative to the CM in body axes, rho_B = R^T (x_p - X) = [a, b, zeta - r_pen]
    R = rotation_matrix(*eul)
    rho, rhod, rhodd = state.load_pos - state.pos, state.load_vel - state.vel, dx.load_vel - dx.vel
    W, Wd = _skew(w), _skew(wd)
    rhoB_dd = R.T @ rhodd - 2 * W @ R.T @ rhod + (W @ W - Wd) @ R.T @ rho
    return np.concatenate([dx.vel, rhoB_dd[:2], eul_dd]), dx


@pytest.fixture(scope="module")
def ref_and_plant():
    params = no_drag_params()
    return params, Plant(params, environment=Environment())


@pytest.mark.parametrize("gyro_and_reaction", [True, False])
def test_production_matches_seed_generalised_model(ref_and_plant, gyro_and_reaction):
    params, plant = ref_and_plant
    plant.set_option("gyro", gyro_and_reaction)
    plant.set_option("rotor_reaction", gyro_and_reaction)
    ref = SeedReference(params, gyro=gyro_and_reaction, rotor_reaction=gyro_and_reaction)
    rng = np.random.default_rng(20240601)
    worst = 0.0
    try:
        for _ in range(25):
            q, qd, rotors, volts = random_case(rng, ref)
            state = production_state(ref, q, qd, rotors)
            qdd_ref = ref.qdd(q, qd, rotors, volts)
            qdd_prod, dx = production_qdd(plant, state, volts, params.cable_r_pen)
            scale = max(1.0, np.max(np.abs(qdd_ref)))
            err = np.max(np.abs(qdd_prod - qdd_ref)) / scale
            worst = max(worst, err)
            assert err < REL, (err, qdd_ref, qdd_prod)
            # the same in the production's own variables (quad accel, load accel, omega-dot)
            ud = ref.udot(q, qd, qdd_ref)
            prod = np.concatenate([dx.vel, dx.load_vel, dx.omega])
            assert np.max(np.abs(prod - ud)) < REL * max(1.0, np.max(np.abs(ud)))
    finally:
        plant.set_option("gyro", True)
        plant.set_option("rotor_reaction", True)
    print(f"seed model vs production: worst relative q-ddot error {worst:.2e}")


def test_gyro_and_reaction_terms_matter(ref_and_plant):
    """The comparison can fail: a reference without the gyro/reaction torques disagrees with the full
    production model by far more than the tolerance (so the test above exercises those terms)."""
    params, plant = ref_and_plant
    ref_without = SeedReference(params, gyro=False, rotor_reaction=False)
    rng = np.random.default_rng(7)
    q, qd, rotors, volts = random_case(rng, ref_without)
    state = production_state(ref_without, q, qd, rotors)
    qdd_prod, _ = production_qdd(plant, state, volts, params.cable_r_pen)
    qdd_ref = ref_without.qdd(q, qd, rotors, volts)
    assert np.max(np.abs(qdd_prod - qdd_ref)) / max(1.0, np.max(np.abs(qdd_ref))) > 1e-4


def test_seed_model_with_air_drag_in_S(seed_params):
    """ERRATA 8: S rows 1-3 carry the quad's air drag (4.2); the load's air drag enters rows 4-6."""
    params = seed_params
    plant = Plant(params, environment=Environment())
    ref = SeedReference(params)
    rng = np.random.default_rng(99)
    for _ in range(10):
        q, qd, rotors, volts = random_case(rng, ref)
        state = production_state(ref, q, qd, rotors)
        v, vp = state.vel, state.load_vel
        area = np.pi * params.canister_radius ** 2
        f_extra = np.concatenate([
            params.air_quad_drag * np.linalg.norm(v) * (-v),
            0.5 * params.air_load_cd * params.air_density * area * np.linalg.norm(vp) * (-vp),
            np.zeros(3)])
        qdd_ref = ref.qdd(q, qd, rotors, volts, f_extra)
        qdd_prod, _ = production_qdd(plant, state, volts, params.cable_r_pen)
        assert np.max(np.abs(qdd_prod - qdd_ref)) < REL * max(1.0, np.max(np.abs(qdd_ref)))


def test_reference_k_sign_is_lagrangian(seed_params):
    """Check the reference's k (2.5) itself against Euler-Lagrange done numerically: with
    KE(q, qd) = 1/2 qd^T M(q) qd, d/dt dKE/dqd - dKE/dq = M qdd + Mdot qd - grad_q KE, so
    k must equal Mdot qd - grad_q KE. Mdot and grad_q KE by complex step (exact to rounding).
    (The power identity qd.k = 1/2 qd.Mdot qd cannot see the sign of the (Adot - G)^T term, since
    (Adot - G) qd = 0; this component-wise check does: flipping it gives errors of O(|k|).)"""
    ref = SeedReference(seed_params)
    rng = np.random.default_rng(3)
    h = 1e-30
    for _ in range(5):
        q, qd, _, _ = random_case(rng, ref)
        qc = q.astype(complex)
        Mdot = np.imag(ref.mass_matrix(qc + 1j * h * qd)) / h
        grad = np.array([np.imag(0.5 * qd @ ref.mass_matrix(qc + 1j * h * np.eye(8)[j]) @ qd) / h
                         for j in range(8)])
        k_el = Mdot @ qd - grad
        k = ref.k_vector(q, qd)
        assert np.max(np.abs(k - k_el)) < 1e-10 * max(1.0, np.max(np.abs(k_el))), (k, k_el)
        assert np.max(np.abs(k_el)) > 1e-2  # non-trivial case
