"""Reference model: the seed's generalised-coordinate equations (2.3)-(2.6), corrected per ERRATA
(docs/thesis.md).

q = [X, Y, Z, a, b, phi, theta, psi];  load at X_cm + R [a, b, zeta - r_pen], zeta = -sqrt(L^2-a^2-b^2)
(ERRATA 5/6);  u = A(q) qdot = [Xdot_cm, Xdot_pen, omega_B] with the full 9x8 A (ERRATA 8);
D = diag(M, M, M, m, m, m, Ixx, Iyy, Izz) with m = m_pen in the load's kinetic energy (ERRATA 4);
M(q) = A^T D A,  k = A^T D Adot qdot + (Adot - G)^T D A qdot,  Q = A^T (f_a + f_g),
M qddot + k = Q.

Sign of k: with KE = 1/2 u^T D u and u = A qdot, d/dt dKE/dqdot = Adot^T D u + A^T D (Adot qdot + A qddot)
and dKE/dq = G^T D u (G = d(A qdot)/dq), so Euler-Lagrange gives exactly (2.5) with a plus sign. The
test suite checks this numerically too (d/dt KE = qdot^T Q for the reference's own qddot).

Written independently of ``physics/`` (sympy, symbolic Jacobians, lambdified); only the physical
constants come from :class:`physics.params.PlantParams`.
"""
from __future__ import annotations

import functools

import numpy as np
import sympy as sp


def kinematics():
    """The symbols and the kinematics of the corrected (2.3)-(2.6): ``q``, ``L``, ``r_pen``, the rotation
    ``R``, the canister's position ``xpen`` and the velocity map ``A`` (9x8); shared with the winch's
    reference (physics_winch_ref.py), which prescribes L(t)."""
    X, Y, Z, a, b, ph, th, ps = sp.symbols("X Y Z a b phi theta psi", real=True)
    q = sp.Matrix([X, Y, Z, a, b, ph, th, ps])
    L, rpen = sp.symbols("L r_pen", positive=True)
    cf, sf, ct, st, cp, spp = sp.cos(ph), sp.sin(ph), sp.cos(th), sp.sin(th), sp.cos(ps), sp.sin(ps)
    R = sp.Matrix([[cp * ct, cp * st * sf - spp * cf, cp * st * cf + spp * sf],
                   [spp * ct, spp * st * sf + cp * cf, spp * st * cf - cp * sf],
                   [-st, ct * sf, ct * cf]])
    Tinv = sp.Matrix([[1, 0, -st], [0, cf, sf * ct], [0, -sf, cf * ct]])
    zeta = -sp.sqrt(L ** 2 - a ** 2 - b ** 2)
    xpen = sp.Matrix([X, Y, Z]) + R * sp.Matrix([a, b, zeta - rpen])
    A = sp.zeros(9, 8)
    A[0:3, 0:3] = sp.eye(3)
    A[3:6, :] = xpen.jacobian(q)
    A[6:9, 5:8] = Tinv
    return q, L, rpen, R, xpen, A


@functools.lru_cache(maxsize=None)
def _build():
    q, L, rpen, R, xpen, A = kinematics()
    dA = [sp.diff(A, qi) for qi in q]          # dA/dq_j, 8 matrices 9x8
    args = (list(q), L, rpen)
    f_A = sp.lambdify(args, A, "numpy")
    f_dA = sp.lambdify(args, dA, "numpy")
    f_xpen = sp.lambdify(args, xpen, "numpy")
    f_R = sp.lambdify(args, R, "numpy")
    return f_A, f_dA, f_xpen, f_R


class SeedReference:
    """Numerical evaluation of the corrected (2.3)-(2.6) for a :class:`PlantParams`."""

    def __init__(self, params, gyro: bool = True, rotor_reaction: bool = True):
        self.p = params
        self.gyro = gyro
        self.rotor_reaction = rotor_reaction
        P = params
        self.D = np.diag([P.vehicle_mass] * 3 + [P.canister_mass] * 3
                         + [P.vehicle_ixx, P.vehicle_iyy, P.vehicle_izz])
        self.L = P.cable_length
        self.rpen = P.cable_r_pen

    # -- kinematics ------------------------------------------------------------------------------
    def A(self, q):
        return np.array(_build()[0](list(q), self.L, self.rpen), dtype=np.result_type(np.asarray(q), float))

    def dA(self, q):
        return [np.array(m, dtype=float) for m in _build()[1](list(q), self.L, self.rpen)]

    def load_pos(self, q):
        return np.array(_build()[2](list(q), self.L, self.rpen), dtype=float).reshape(3)

    def R(self, q):
        return np.array(_build()[3](list(q), self.L, self.rpen), dtype=float)

    def u(self, q, qd):
        return self.A(q) @ qd

    def mass_matrix(self, q):
        A = self.A(q)
        return A.T @ self.D @ A

    def k_vector(self, q, qd):
        A = self.A(q)
        dA = self.dA(q)
        Adot = sum(dA[j] * qd[j] for j in range(8))
        G = np.column_stack([dA[j] @ qd for j in range(8)])   # G = d(A qdot)/dq
        return A.T @ self.D @ Adot @ qd + (Adot - G).T @ self.D @ A @ qd

    # -- forces ----------------------------------------------------------------------------------
    def motor_accel(self, omega_rotors, volts):
        """(1.13) as written in ERRATA §2 (independent implementation)."""
        P = self.p
        n, eta, R_, ke, km, d = (P.motor_gear_ratio, P.motor_efficiency, P.motor_resistance,
                                 P.motor_ke, P.motor_km, P.vehicle_drag_factor)
        om = np.asarray(omega_rotors, float)
        return (-(ke * km * eta * n ** 2 / R_) * om - d * om ** 2 + (km * eta * n / R_) * np.asarray(volts)) / P.j_tp

    def generalised_force(self, q, qd, omega_rotors, volts, f_extra=None):
        """Q = A^T (f_a + f_g). f_a: thrust R e3 U1, body torques U2..U4 (+ gyro, + rotor reaction)."""
        P = self.p
        b, d, l, g = P.vehicle_thrust_factor, P.vehicle_drag_factor, P.vehicle_arm_length, P.vehicle_gravity
        o2 = np.asarray(omega_rotors, float) ** 2
        U1 = b * o2.sum()
        U2 = l * b * (o2[3] - o2[1])
        U3 = l * b * (o2[2] - o2[0])
        U4 = d * (-o2[0] + o2[1] - o2[2] + o2[3])
        R = self.R(q)
        A = self.A(q)
        w = A[6:9] @ qd                                   # body rates
        om = np.asarray(omega_rotors, float)
        om_r = om[0] - om[1] + om[2] - om[3]
        tau = np.array([U2, U3, U4])
        if self.gyro:
            tau = tau + P.j_tp * om_r * np.array([-w[1], w[0], 0.0])
        if self.rotor_reaction:
            dom = self.motor_accel(om, volts)
            tau = tau + np.array([0.0, 0.0, -P.j_tp * (dom[0] - dom[1] + dom[2] - dom[3])])
        f_a = np.concatenate([U1 * R[:, 2], np.zeros(3), tau])
        if f_extra is not None:
            f_a = f_a + f_extra
        f_g = np.array([0, 0, -P.vehicle_mass * g, 0, 0, -P.canister_mass * g, 0, 0, 0.0])
        return A.T @ (f_a + f_g)

    def qdd(self, q, qd, omega_rotors, volts, f_extra=None):
        M = self.mass_matrix(q)
        return np.linalg.solve(M, self.generalised_force(q, qd, omega_rotors, volts, f_extra)
                               - self.k_vector(q, qd))

    def udot(self, q, qd, qdd):
        """Accelerations in the production's variables: [quad accel, load accel, omega-dot]."""
        dA = self.dA(q)
        Adot = sum(dA[j] * qd[j] for j in range(8))
        return self.A(q) @ qdd + Adot @ qd
