"""Reference model for the winch: the seed's Lagrangian (physics_seed_ref) with the cable's length a
prescribed function of time, L(t), with L, L_dot, L_ddot given at the instant.

q = [X, Y, Z, a, b, phi, theta, psi] as in the seed; the load sits at X_cm + R [a, b, zeta - r_pen] with
zeta = -sqrt(L(t)^2 - a^2 - b^2), so its position depends on time explicitly (a rheonomic constraint):

    u = A(q, L) qdot + B(q, L) L_dot,       B = [0; d x_pen / dL; 0]   (9)
    KE = 1/2 u^T D u,   dKE/dqdot = A^T D u,   dKE/dq_j = u^T D (dA/dq_j qdot + dB/dq_j L_dot)
    d/dt dKE/dqdot = A_dot^T D u + A^T D (A qddot + A_dot qdot + B_dot L_dot + B L_ddot)
    A_dot = sum_j dA/dq_j qdot_j + dA/dL L_dot,   B_dot likewise

and Euler-Lagrange with the generalised forces of the seed (virtual displacements at fixed time, so
Q = A^T (f_a + f_g) as before) gives

    A^T D A qddot = Q - A_dot^T D u - A^T D (A_dot qdot + B_dot L_dot + B L_ddot) + G^T D u,
    G = [dA/dq_j qdot + dB/dq_j L_dot]_j.

The Coriolis term 2 L_dot theta_dot of the variable-length pendulum is in A^T D B_dot L_dot and in
A_dot's dA/dL L_dot (the load's velocity grows with L); nothing here is written in the production's
Newton-Euler variables. Symbolic Jacobians with sympy, lambdified; only the constants come from
PlantParams.
"""
from __future__ import annotations

import functools

import numpy as np
import sympy as sp

from physics_seed_ref import SeedReference, kinematics


@functools.lru_cache(maxsize=None)
def _build():
    q, L, rpen, _R, xpen, A = kinematics()
    B = sp.zeros(9, 1)
    B[3:6, 0] = sp.diff(xpen, L)
    args = (list(q), L, rpen)
    f = [sp.lambdify(args, e, "numpy") for e in
         (A, [sp.diff(A, qi) for qi in q], sp.diff(A, L), B, [sp.diff(B, qi) for qi in q], sp.diff(B, L), xpen)]
    return f


class WinchReference(SeedReference):
    """The corrected (2.3)-(2.6) with L = L(t) prescribed (L, L_dot, L_ddot per call)."""

    def _parts(self, q, L):
        f = _build()
        args = (list(q), L, self.rpen)
        A = np.array(f[0](*args), dtype=float)
        dA = [np.array(m, dtype=float) for m in f[1](*args)]
        dAL = np.array(f[2](*args), dtype=float)
        B = np.array(f[3](*args), dtype=float).reshape(9)
        dB = [np.array(m, dtype=float).reshape(9) for m in f[4](*args)]
        dBL = np.array(f[5](*args), dtype=float).reshape(9)
        return A, dA, dAL, B, dB, dBL

    def at(self, L: float) -> "WinchReference":
        self.L = float(L)        # the seed reference's A, load_pos and generalised_force read self.L
        return self

    def load_pos(self, q):
        return np.array(_build()[6](list(q), self.L, self.rpen), dtype=float).reshape(3)

    def u_winch(self, q, qd, Ld):
        A, _, _, B, _, _ = self._parts(q, self.L)
        return A @ qd + B * Ld

    def qdd_winch(self, q, qd, Ld, Ldd, omega_rotors, volts):
        A, dA, dAL, B, dB, dBL = self._parts(q, self.L)
        D = self.D
        u = A @ qd + B * Ld
        Adot = sum(dA[j] * qd[j] for j in range(8)) + dAL * Ld
        Bdot = sum(dB[j] * qd[j] for j in range(8)) + dBL * Ld
        G = np.column_stack([dA[j] @ qd + dB[j] * Ld for j in range(8)])
        Q = self.generalised_force(q, qd, omega_rotors, volts)
        rhs = Q - Adot.T @ D @ u - A.T @ D @ (Adot @ qd + Bdot * Ld + B * Ldd) + G.T @ D @ u
        qdd = np.linalg.solve(A.T @ D @ A, rhs)
        udot = A @ qdd + Adot @ qd + Bdot * Ld + B * Ldd
        return qdd, udot
