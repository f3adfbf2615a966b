"""The quad's body against the ground and the water: compliant contact points (feet, arm ends, top) and the
frame's buoyancy and drag when it ditches. numba kernels called by ``physics.dynamics.derivatives`` only
when the quad is near the ground or the water (docs/physics.md, "Landing contact" and "Ditching").

Body-frame geometry (FLU, plus layout of ERRATA §1): foot k under arm k at (r_f c_k, r_f s_k, -h_leg),
motor pod k at (l c_k, l s_k, 0), the top point at (0, 0, h_top), with (c_k, s_k) = (1, 0), (0, -1),
(-1, 0), (0, 1) for motors 1 front, 2 right, 3 rear, 4 left.
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

from physics.jit import kernel
from physics.layout import P, X
from physics.terrain import terrain

N_POINTS = 9    # 4 feet, 4 motor pods, the top
FRAME_HUB_SHARE = 0.6   # share of the frame's volume and drag area at the hub (the rest: the motor pods)


@kernel(inline="always")
def arm_dir(k):
    """(c, s): direction of arm k (0..3: motors 1 front, 2 right, 3 rear, 4 left) in the body frame."""
    if k == 0:
        return 1.0, 0.0
    if k == 1:
        return 0.0, -1.0
    if k == 2:
        return -1.0, 0.0
    return 0.0, 1.0


@kernel(inline="always")
def contact_force(pen, nx, ny, nz, vx, vy, vz, k, c, mu, c_slip):
    """Penalty contact: normal force fn = k pen - c v_n (>= 0: the ground never pulls) along the normal
    n, Coulomb friction min(mu fn, c_slip |v_t|) against the tangential velocity v_t (viscously
    regularised below mu fn / c_slip). Returns (fx, fy, fz, fn), N, world frame."""
    vn = vx * nx + vy * ny + vz * nz
    fn = k * pen - c * vn
    if fn < 0.0:
        fn = 0.0
    tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
    tn = math.sqrt(tx * tx + ty * ty + tz * tz)
    fx, fy, fz = fn * nx, fn * ny, fn * nz
    if tn > 1e-12:
        ff = min(mu * fn, c_slip * tn)
        fx = fx - ff * tx / tn
        fy = fy - ff * ty / tn
        fz = fz - ff * tz / tn
    return fx, fy, fz, fn


@kernel
def quad_contacts(x, p, R00, R01, R02, R10, R11, R12, R20, R21, R22, water):
    """Ground forces on the quad's nine contact points (spring-damper ``contact.leg_stiffness`` /
    ``leg_damping`` with friction ``contact.friction``). Returns (F world N, torque body N m, total
    normal force N, points touching)."""
    pos0, pos1, pos2 = x[X.POS], x[X.POS + 1], x[X.POS + 2]
    v0, v1, v2 = x[X.VEL], x[X.VEL + 1], x[X.VEL + 2]
    pr, qr, rr = x[X.OMG], x[X.OMG + 1], x[X.OMG + 2]
    k, c, mu, cs = p[P.K_LEG], p[P.C_LEG], p[P.MU_GND], p[P.C_SLIP]
    gz = p[P.GROUND_Z]
    F0 = F1 = F2 = T0 = T1 = T2 = 0.0
    load = 0.0
    n = 0
    for i in range(N_POINTS):
        if i < 4:
            ca, sa = arm_dir(i)
            bx, by, bz = p[P.R_FOOT] * ca, p[P.R_FOOT] * sa, -p[P.H_LEG]
        elif i < 8:
            ca, sa = arm_dir(i - 4)
            bx, by, bz = p[P.L_ARM] * ca, p[P.L_ARM] * sa, 0.0
        else:
            bx, by, bz = 0.0, 0.0, p[P.H_TOP]
        px = pos0 + R00 * bx + R01 * by + R02 * bz
        py = pos1 + R10 * bx + R11 * by + R12 * bz
        pz = pos2 + R20 * bx + R21 * by + R22 * bz
        pen, nx, ny, nz, _zt, _zs, _clear = terrain(px, py, pz, 0.0, 0.0, water, gz)
        if pen <= 0.0:
            continue
        # velocity of the point: v + R (w x b)
        wb0, wb1, wb2 = qr * bz - rr * by, rr * bx - pr * bz, pr * by - qr * bx
        vx = v0 + R00 * wb0 + R01 * wb1 + R02 * wb2
        vy = v1 + R10 * wb0 + R11 * wb1 + R12 * wb2
        vz = v2 + R20 * wb0 + R21 * wb1 + R22 * wb2
        fx, fy, fz, fn = contact_force(pen, nx, ny, nz, vx, vy, vz, k, c, mu, cs)
        if fn <= 0.0:
            continue
        n += 1
        load += fn
        F0 += fx
        F1 += fy
        F2 += fz
        # torque b x (R^T f) in the body frame
        fb0 = R00 * fx + R10 * fy + R20 * fz
        fb1 = R01 * fx + R11 * fy + R21 * fz
        fb2 = R02 * fx + R12 * fy + R22 * fz
        T0 += by * fb2 - bz * fb1
        T1 += bz * fb0 - bx * fb2
        T2 += bx * fb1 - by * fb0
    return F0, F1, F2, T0, T1, T2, load, n


@kernel
def frame_hydro(x, p, R00, R01, R02, R10, R11, R12, R20, R21, R22, zs, cx, cy, cz):
    """Buoyancy and drag of the frame in water (surface at ``zs``, current (cx, cy, cz)). The closed
    volume ``frame.volume`` (and drag area ``frame.water_cda``) is FRAME_HUB_SHARE at the hub and the
    rest shared by the four motor pods, each a slab ``frame.height`` tall about its centre, wet by the
    fraction f of its height below the surface: buoyancy rho g V f up, drag 1/2 rho CdA f |u| u with u
    the water's velocity relative to the element. Returns (F world N, torque body N m, f of the pods
    1..4, wet fraction of the whole volume, buoyancy N)."""
    g, rho = p[P.G], p[P.RHO_W]
    H = p[P.FRAME_H]
    pos2 = x[X.POS + 2]
    v0, v1, v2 = x[X.VEL], x[X.VEL + 1], x[X.VEL + 2]
    pr, qr, rr = x[X.OMG], x[X.OMG + 1], x[X.OMG + 2]
    F0 = F1 = F2 = T0 = T1 = T2 = 0.0
    f1 = f2 = f3 = f4 = 0.0
    wet = 0.0
    buoy = 0.0
    for e in range(5):
        if e == 0:
            share, bx, by = FRAME_HUB_SHARE, 0.0, 0.0
        else:
            ca, sa = arm_dir(e - 1)
            share, bx, by = 0.25 * (1.0 - FRAME_HUB_SHARE), p[P.L_ARM] * ca, p[P.L_ARM] * sa
        ze = pos2 + R20 * bx + R21 * by
        f = min(max((zs - (ze - 0.5 * H)) / H, 0.0), 1.0)
        if e == 1:
            f1 = f
        elif e == 2:
            f2 = f
        elif e == 3:
            f3 = f
        elif e == 4:
            f4 = f
        if f <= 0.0:
            continue
        wet += share * f
        b = rho * g * p[P.FRAME_V] * share * f
        buoy += b
        wb0, wb1, wb2 = -rr * by, rr * bx, pr * by - qr * bx      # w x (bx, by, 0)
        ux = cx - (v0 + R00 * wb0 + R01 * wb1 + R02 * wb2)
        uy = cy - (v1 + R10 * wb0 + R11 * wb1 + R12 * wb2)
        uz = cz - (v2 + R20 * wb0 + R21 * wb1 + R22 * wb2)
        kd = 0.5 * rho * p[P.FRAME_CDA] * share * f * math.sqrt(ux * ux + uy * uy + uz * uz)
        fx, fy, fz = kd * ux, kd * uy, kd * uz + b
        F0 += fx
        F1 += fy
        F2 += fz
        fb0 = R00 * fx + R10 * fy + R20 * fz
        fb1 = R01 * fx + R11 * fy + R21 * fz
        fb2 = R02 * fx + R12 * fy + R22 * fz
        T0 += by * fb2
        T1 += -bx * fb2
        T2 += bx * fb1 - by * fb0
    return F0, F1, F2, T0, T1, T2, f1, f2, f3, f4, wet, buoy


def body_clearance(x, y, z, params, water, headings: int = 16) -> float:
    """The smallest clearance (m; negative: they would touch) between a level quad with its CM at (x, y, z)
    and the ground with its banks (not the water: the frame in water is a ditching): its propellers, each
    a sphere of the rotor radius about a motor pod (``vehicle.arm_length`` from the CM at its height), and
    its feet (``contact.leg_spread`` out, ``vehicle.leg_height`` down), at ``headings`` yaw angles (any
    heading: a GCS's target does not fix it). Python, for the vehicle's checks of a target or a sample
    point near a shore (``water``: the plant's water table)."""
    p = params
    worst = math.inf
    for k in range(headings):
        a = 2.0 * math.pi * k / headings
        c, s = math.cos(a), math.sin(a)
        for r, dz, rad in ((p.vehicle_arm_length, 0.0, p.rotor_radius), (p.contact_leg_spread, -p.vehicle_leg_height, 0.0)):
            pen = terrain(x + r * c, y + r * s, z + dz, rad, 2.0, water, p.contact_ground_z)[0]
            worst = min(worst, -pen)
    return float(worst)
