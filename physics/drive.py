"""The drive train, battery to thrust: the battery's open-circuit voltage and terminal voltage under
load, the motors (the seed's (1.13) with ERRATA 13-15) and each rotor's thrust with the terms beyond the
seed (ground effect, axial inflow: ``physics.rotor``; submersion). numba kernels called by
:func:`physics.dynamics.derivatives` (the inlined ones take scalars and tuples: see its module's note).
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

import numpy as np

from physics.jit import kernel
from physics.layout import P
from physics.rotor import ground_effect, inflow_factor

# LiPo open-circuit voltage per cell against state of charge (typical discharge curve).
_SOC = np.array([0.0, 0.05, 0.10, 0.20, 0.40, 0.60, 0.80, 0.90, 1.00])
_OCV = np.array([3.27, 3.61, 3.69, 3.73, 3.80, 3.87, 3.99, 4.07, 4.20])


@kernel
def ocv(soc, cells):
    s = min(max(soc, 0.0), 1.0)
    for i in range(1, _SOC.shape[0]):
        if s <= _SOC[i]:
            f = (s - _SOC[i - 1]) / (_SOC[i] - _SOC[i - 1])
            return cells * (_OCV[i - 1] + f * (_OCV[i] - _OCV[i - 1]))
    return cells * _OCV[-1]


@kernel(inline="always")
def _bus_voltage(e0, rint, ke, ng, rm, V, om):
    """Terminal voltage (V) of the battery (open-circuit ``e0``, internal resistance ``rint``) under the
    power the motors (back-EMF constant ke, gear ng, winding resistance rm) draw at the commanded
    voltages ``V`` (4-tuple) and rotor speeds ``om`` (4-tuple)."""
    pwr = 0.0
    for i in range(4):
        vi = min(max(V[i], 0.0), e0)
        im = (vi - ke * ng * om[i]) / rm
        if im > 0.0:
            pwr += vi * im
    disc = e0 * e0 - 4.0 * rint * pwr
    return 0.5 * (e0 + math.sqrt(disc)) if disc > 0.0 else 0.5 * e0


@kernel(inline="always")
def _motor(p, om, vi):
    """Motor (1.13) with ERRATA 13-15 at rotor speed ``om`` and applied voltage ``vi``:
    (J_TP dOmega/dt without the rotor's water torque, motor current A)."""
    ke, km, eta, ng, rm = p[P.KE], p[P.KM], p[P.ETA], p[P.NG], p[P.RM]
    im = (vi - ke * ng * om) / rm
    torque = -(ke * km * eta * ng * ng / rm) * om - p[P.D] * om * om + (km * eta * ng / rm) * vi
    return torque, im


@kernel(inline="always")
def _rotor_thrusts(b, l, ge_on, in_on, Rr, ground, inflow, om, rel_air, pq, R, qz, zsurf, frame, fw):
    """Thrust of each rotor (N) and the inputs U1..U3 (thrust N, roll and pitch torques N m): the seed's
    mixer b Omega^2, or per rotor with ground effect, axial inflow (air velocity relative to the body
    ``rel_air``, world) and submersion (``fw``: each propeller's wetted share while the ``frame`` is in
    water). ``b``: thrust coefficient, ``l``: arm, ``Rr``: rotor radius, ``ground``: the ground-effect
    model's (rotor spacing d, 0 for each rotor alone; body coefficient K_b), ``inflow``: the inflow
    model's (k, theta, C_T0); ``om``: rotor speeds, ``pq``: body rates (p, q), ``qz``: the CM's height,
    ``zsurf``: what is below the rotors."""
    om1, om2, om3, om4 = om
    pr, qr = pq
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = R
    s1, s2, s3, s4 = om1 * om1, om2 * om2, om3 * om3, om4 * om4
    T1 = b * s1
    T2 = b * s2
    T3 = b * s3
    T4 = b * s4
    if not (ge_on or in_on or frame):
        return T1, T2, T3, T4, b * (s1 + s2 + s3 + s4), l * b * (s4 - s2), l * b * (s3 - s1)
    ra0, ra1, ra2 = rel_air
    vbz = R02 * ra0 + R12 * ra1 + R22 * ra2    # body z of the air velocity relative to the body, R^T (v - w)
    if ge_on:   # rotor k at l (c_k, s_k, 0): height above the surface under the CM
        gd, gk = ground
        T1 *= ground_effect(qz + R20 * l - zsurf, Rr, gd, gk)
        T2 *= ground_effect(qz - R21 * l - zsurf, Rr, gd, gk)
        T3 *= ground_effect(qz - R20 * l - zsurf, Rr, gd, gk)
        T4 *= ground_effect(qz + R21 * l - zsurf, Rr, gd, gk)
    if in_on:   # axial velocity of rotor k: v_bz + (w x r_k)_z = v_bz + p r_y - q r_x
        ik, ith, ict0 = inflow
        T1 *= inflow_factor(vbz - qr * l, om1, Rr, ik, ith, ict0)
        T2 *= inflow_factor(vbz - pr * l, om2, Rr, ik, ith, ict0)
        T3 *= inflow_factor(vbz + qr * l, om3, Rr, ik, ith, ict0)
        T4 *= inflow_factor(vbz + pr * l, om4, Rr, ik, ith, ict0)
    if frame:
        fw1, fw2, fw3, fw4 = fw
        T1 *= 1.0 - fw1
        T2 *= 1.0 - fw2
        T3 *= 1.0 - fw3
        T4 *= 1.0 - fw4
    return T1, T2, T3, T4, T1 + T2 + T3 + T4, l * (T4 - T2), l * (T3 - T1)
