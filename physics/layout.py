"""Index layouts of the flat vectors the numba kernels work on, and the helper that makes them.

A layout is a named tuple of offsets built by :func:`layout` from ``(name, length)`` pairs, plus ``SIZE``
(the vector's length). numba reads a module-level named tuple as compile-time constants, so a kernel
writes ``x[X.VEL + 2]`` and compiles to a fixed index; Python code reads the same names. This module
holds the plant's layouts (internal to ``physics``: outside it the state is addressed through
:class:`physics.state.State`'s named fields); ``autopilot.layout`` holds the flight controller's.
"""
# slung-sitl: kernel source
from __future__ import annotations

from collections import namedtuple


def layout(name: str, *fields: tuple[str, int]):
    """A named tuple ``name`` whose field ``F`` is the offset of ``F`` in a vector made of ``fields``
    (``(F, length)`` in order) and whose ``SIZE`` is the total length."""
    names, offsets, i = [], [], 0
    for field, n in fields:
        if n < 1:
            raise ValueError(f"{name}.{field}: length {n} must be >= 1")
        names.append(field)
        offsets.append(i)
        i += n
    return namedtuple(name, names + ["SIZE"])(*offsets, i)


def lengths(lay) -> dict[str, int]:
    """``{field: length}`` of a layout made by :func:`layout` (for views and tests)."""
    d = lay._asdict()
    names = list(d)
    return {f: d[names[k + 1]] - d[f] for k, f in enumerate(names[:-1])}


# --- the plant's state vector -------------------------------------------------------------------
X = layout(
    "X",
    ("POS", 3),      # quad CM position, ENU world, m
    ("VEL", 3),      # quad CM velocity, m/s
    ("EUL", 3),      # ZYX Euler angles phi, theta, psi, rad
    ("OMG", 3),      # body rates p, q, r (FLU), rad/s
    ("ROT", 4),      # rotor speeds Omega_1..4, rad/s
    ("LPOS", 3),     # load (canister centre) position, m
    ("LVEL", 3),     # load velocity, m/s
    ("FILL", 1),     # water in the canister, m^3
    ("CHG", 1),      # battery charge drawn, C
    ("NRG", 1),      # battery energy drawn, J
    ("TAUT", 1),     # 1 = cable taut (rigid-rod branch), 0 = slack (mode flag, not integrated)
    ("LANDED", 1),   # 1 = quad resting on the ground (mode flag)
    ("LREST", 1),    # 1 = canister stuck by static friction on the ground (mode flag)
)
N_INTEGRATED = X.TAUT  # entries before the mode flags are integrated

# --- auxiliary outputs of the derivative function ------------------------------------------------
AUX = layout(
    "AUX",
    ("TENSION", 1),  # cable tension, N (negative: the cable would push)
    ("U1", 1),       # total thrust, N
    ("VBUS", 1),     # battery terminal voltage, V
    ("IBAT", 1),     # battery current, A
    ("SUBFRAC", 1),  # submerged volume fraction of the canister
    ("BUOY", 1),     # buoyancy, N
    ("SF", 3),       # quad specific force in body frame: what an accelerometer reads, m/s^2
    ("LIFT", 1),     # net upward force on the (landed) quad besides the ground, N
    ("LOADGND", 1),  # normal force of the ground on the load, N
    ("LOADFH", 1),   # force on the load along the ground besides friction, N (magnitude; flat: horizontal)
    ("LOADVT", 1),   # speed of the load along the ground, m/s (flat ground: horizontal)
    ("LOADFLAT", 1), # 1 if the load touches flat ground (or nothing), 0 on a bank or a wall
    ("SURF", 1),     # water surface height under the load (nan if not over water), m
    ("GROUND", 1),   # ground height under the quad, m
    ("VM", 4),       # applied motor voltages, V
    ("IMOT", 4),     # motor currents, A
    ("THRUST", 4),   # thrust of each rotor, N (ground effect, inflow and submersion included)
    ("QSURF", 1),    # water surface height under the quad (nan if not over water), m
    ("TERRAIN", 1),  # solid ground height under the quad (the pool bottom over water), m
    ("QFH", 1),      # horizontal force on the quad besides the ground, N (magnitude)
    ("FRAME_SUB", 1),   # submerged fraction of the frame's volume (0..1)
    ("FRAME_BUOY", 1),  # buoyancy of the frame, N
    ("LEGLOAD", 1),  # total normal force of the ground on the quad's contact points, N
    ("NCONTACT", 1), # number of the quad's contact points touching the ground
    ("WIND", 3),     # the wind at the time (uniform in space), m/s ENU
    # ---- event registers: written only by the step (physics.integrator, physics.events), never by the
    # derivatives; they persist across calls in the plant's aux vector (Plant.events / Plant.clear_events)
    ("TD_N", 1),     # landings so far (ground contact after > events.BOUNCE_T s airborne; bounces belong to it)
    ("TD_V", 1),     # the last landing's largest touchdown speed, m/s (vertical, downwards positive)
    ("TD_F", 1),     # the last landing's peak total leg load, N
    ("TD_HARD", 1),  # 1 once a touchdown exceeded contact.hard_landing_speed or _load
    ("TD_ON", 1),    # 1 while the quad touches the ground (episode flag)
    ("TD_LAST", 1),  # simulation time the quad last touched the ground, s
    ("SN_N", 1),     # snatches so far (slack -> taut)
    ("SN_F", 1),     # the last snatch's peak tension, N (rigid cable: equivalent peak)
    ("SN_J", 1),     # the last snatch's impulse, N s (rigid cable; 0 for the elastic one)
    ("SN_ON", 1),    # 1 while the cable is taut (episode flag)
    ("DITCHED", 1),  # 1 once the quad's frame touched the water (or, seed contact, landed on it)
    ("DITCH_T", 1),  # simulation time of that, s
    ("EV_INIT", 1),  # 1 after the first step: the episode flags know the state (the first step counts nothing)
)
EV_FIRST = AUX.TD_N  # the event registers are AUX[EV_FIRST:]

# --- parameter vector (PlantParams.vector) -------------------------------------------------------
P = layout(
    "P",
    ("M", 1), ("G", 1), ("L_ARM", 1), ("IXX", 1), ("IYY", 1), ("IZZ", 1), ("B", 1), ("D", 1),
    ("KE", 1), ("KM", 1), ("ETA", 1), ("NG", 1), ("RM", 1), ("JTP", 1),
    ("K_AIR", 1), ("RHO_AIR", 1), ("CD_LOAD_AIR", 1),
    ("L_CABLE", 1), ("R_PEN", 1),
    ("M_SHELL", 1), ("R_LOAD", 1), ("CD_LOAD", 1), ("A_INLET", 1), ("CD_INLET", 1), ("V_INT", 1),
    ("RHO_W", 1),
    ("CELLS", 1), ("CAP_C", 1), ("R_INT", 1),
    ("H_LEG", 1), ("K_GND", 1), ("MU_GND", 1), ("GROUND_Z", 1),
    ("HOLD_QUAD", 1), ("HOLD_ATT", 1), ("ADDED_MASS", 1), ("ROTOR_REACTION", 1), ("GYRO", 1),
    ("JGYRO", 1),                    # inertia of the gyroscopic and rotor-reaction torques, kg m^2
    ("ROTOR_R", 1), ("GROUND_EFFECT", 1),                      # rotor radius, switch
    ("GE_SPACING", 1), ("GE_KB", 1),  # ground effect: adjacent rotors' spacing (0: each rotor alone), body K_b
    ("INFLOW", 1), ("INFLOW_K", 1), ("INFLOW_TH", 1), ("INFLOW_CT0", 1),  # switch, sigma a/4, 2 theta0/3, C_T0
    ("ROTOR_DRAG", 1),               # rotor drag coefficient k_rd, N s/(m rad)
    ("WATER_GROUND", 1),             # 1: a water surface is ground for the quad (seed contact)
    ("FRAME_V", 1), ("FRAME_H", 1), ("FRAME_CDA", 1), ("ROTOR_WATER", 1),
    ("LEGS", 1), ("K_LEG", 1), ("C_LEG", 1), ("R_FOOT", 1), ("H_TOP", 1), ("C_SLIP", 1),
    ("HARD_V", 1), ("HARD_F", 1),
    ("CABLE_ELASTIC", 1), ("K_CABLE", 1), ("C_CABLE", 1),
    ("DT", 1),                       # the fixed integration step, s
    ("LOAD_FREE", 1),                # 1: the load is detached (gripper released, cable parted): no cable
)

# --- one fluid law (FluidLaw.pack): t_on, speed0, (A, w, phase) x3, az0, (A, w, phase) x3, polar ----
LAW = layout("LAW", ("T_ON", 1), ("SPEED", 1), ("SPEED_SINES", 9), ("AZ", 1), ("AZ_SINES", 9), ("POLAR", 1))
# --- environment vector: the wind law, then the current law ----------------------------------------
ENV = layout("ENV", ("WIND", LAW.SIZE), ("CUR", LAW.SIZE))
# --- one row of the water-body table (environment._pack_water): bottom height, bank run per rise
# (cot of the bank angle, 0 = vertical), the box outside which the ground is flat ------------------
# (the ground_z side)
# and N_INNER boxes inside the waterline farther than the bank's reach from it, where the ground is the
# flat bottom: (x0, x1, y0, y1) each from IBOX + 4 j; an empty one has x0 > x1)
N_INNER = 9
WB = layout("WB", ("BOT", 1), ("COT", 1), ("X0", 1), ("X1", 1), ("Y0", 1), ("Y1", 1), ("IBOX", 4 * N_INNER))
