"""Rotor aerodynamics beyond U1 = b sum Omega^2: ground (and water-surface) effect of a multirotor and
thrust against axial inflow. Scalar numba kernels, inlined into ``physics.dynamics.derivatives`` and callable from Python
(the tests check them against their formulas). Sources and numbers: docs/physics.md, "Rotor aerodynamics".
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

from physics.jit import kernel


@kernel(inline="always")
def ground_effect(z, radius, spacing, kb):
    """Thrust ratio T / T_free of a rotor of a quadrotor at the height ``z`` (m) above the surface below it
    (ground or water), Sanchez-Cuevas, Heredia & Ollero (2017), eq. (4): the rotor's own image (Cheeseman &
    Bennett 1955), the images of its two neighbours at ``spacing`` d (the distance between adjacent rotor
    axes) and of the opposite rotor at sqrt(2) d, and the lift of the fountain between the rotors on the
    body (``kb`` K_b, measured 2 for a quadrotor):

        T / T_free = 1 / (1 - (R/4z)^2 - R^2 z / (d^2 + 4 z^2)^(3/2) - (R^2/2) z / (2 d^2 + 4 z^2)^(3/2)
                            - 2 K_b R^2 z / (2 d^2 + 4 z^2)^(3/2))

    ``spacing`` 0: the rotor alone (Cheeseman & Bennett, 1 / (1 - (R/4z)^2)). Held at z = R / 2 below that
    (the formulas are singular near R / 4 and not meant for z < R / 2)."""
    zz = max(z, 0.5 * radius)
    q = radius / (4.0 * zz)
    s = q * q
    if spacing > 0.0:
        r2z = radius * radius * zz
        d2 = spacing * spacing
        z2 = 4.0 * zz * zz
        near = d2 + z2                    # a neighbour's image, d away
        far = 2.0 * d2 + z2               # the opposite rotor's image and the body, sqrt(2) d away
        s += r2z / (near * math.sqrt(near)) + (0.5 + 2.0 * kb) * r2z / (far * math.sqrt(far))
    return 1.0 / (1.0 - s)


@kernel(inline="always")
def inflow_ct(lam_c, k, th):
    """Thrust coefficient (T = C_T rho pi R^2 (Omega R)^2) of a fixed-pitch rotor at the axial inflow
    ratio lam_c = V_c / (Omega R) (V_c > 0: climbing through the air; < 0: air coming up through the
    disc). Blade element with uniform inflow, C_T = k (th - lam_c - lam_i) (k = sigma a / 4,
    th = 2 theta_0 / 3), and momentum theory, C_T = 2 lam_i (lam_c + lam_i), solved together in closed
    form (Leishman 2006, ch. 2-3). Never negative (a windmilling rotor is not modelled)."""
    bq = 2.0 * lam_c + k
    disc = bq * bq + 8.0 * k * (th - lam_c)
    if disc < 0.0:
        return 0.0
    li = (-bq + math.sqrt(disc)) / 4.0
    return max(k * (th - lam_c - li), 0.0)


@kernel(inline="always")
def inflow_factor(v_climb, omega, radius, k, th, ct0):
    """T / (b Omega^2) at the axial velocity ``v_climb`` (m/s, along the rotor axis, relative to the
    air) and rotor speed ``omega`` (rad/s): inflow_ct(lam_c) / C_T0. Descents faster than the hover
    induced velocity (the vortex-ring state, where momentum theory fails) are held at its value."""
    if omega < 1.0:
        return 1.0
    lam = v_climb / (omega * radius)
    lam_h = math.sqrt(0.5 * ct0)
    if lam < -lam_h:
        lam = -lam_h
    return inflow_ct(lam, k, th) / ct0
