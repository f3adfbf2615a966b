"""Index layouts of every flat vector the flight controller's numba kernels work on (one place).

Each layout is a named tuple of offsets made by :func:`physics.layout.layout` (``SIZE`` = the vector's
length); numba reads a module-level named tuple as compile-time constants, so ``S[SC.YAWT]`` compiles
to a fixed index. Python code (views for tests and reports, the loop) reads the same names.

Controller state ``S`` and gains ``G`` are a common part (:data:`SC`, :data:`GC`: what every controller
has, used by the shared pieces in :mod:`autopilot.control.common`) followed by the controller's own part
(:data:`SPID`/:data:`GPID`, :data:`SADRC`/:data:`GADRC`, :data:`SLQR`/:data:`GLQR`; their first field ``COMMON`` spans the common
part, so their offsets are absolute). Units and frames as everywhere inside: SI, ENU world, FLU body,
ZYX Euler angles; "has" fields are 1.0/0.0 flags saying whether the value before them is set.
"""
# slung-sitl: kernel source
from __future__ import annotations

from collections import namedtuple

from physics.layout import layout


def flag_bits(name: str, *names: str):
    """A named tuple of bit masks (1, 2, 4, ...) for the fields ``names`` of a flags word."""
    return namedtuple(name, names)(*(1 << i for i in range(len(names))))


# ---- the estimate (the sensors step's output, what the controller knows) ------------------------
E = layout(
    "E",
    ("T", 1),          # s, time of the measurement
    ("POS", 3),        # m, ENU
    ("VEL", 3),        # m/s, ENU
    ("EUL", 3),        # rad, (phi, theta, psi)
    ("OMG", 3),        # rad/s, body (p, q, r)
    ("VBUS", 1),       # V available to the motors (measured)
    ("MASS", 1),       # kg hanging on the cable (if HAS_MASS)
    ("HAS_MASS", 1),
    ("ROT", 4),        # rad/s, rotor speeds 1..4 (ESC telemetry, if HAS_ROT)
    ("HAS_ROT", 1),
    ("LOAD_W", 1),     # N, apparent weight of the hanging load: its weight minus the buoyancy the
    ("HAS_LOAD_W", 1), #    canister's depth (pressure) sensor implies (if HAS_LOAD_W)
    ("LREL", 3),       # m, ENU: the load's position relative to the cable's attachment point (the
    ("LVREL", 3),      # m/s   canister's own GPS/IMU against the quad's), and its rate
    ("HAS_LREL", 1),
)

# ---- the set-point: values, and the flags word saying which are given -----------------------------
SP = layout(
    "SP",
    ("POS", 3),        # m, ENU position target
    ("VEL", 3),        # m/s, velocity target / feed-forward
    ("ACC", 3),        # m/s^2, acceleration feed-forward
    ("YAW", 1),        # rad, psi_d
    ("YAW_RATE", 1),   # rad/s
    ("ATT", 2),        # rad, (phi_d, theta_d): attitude mode (X/Y loops off)
    ("TILT", 1),       # rad, tilt limit overriding ANGLE_MAX
    ("THRUST", 1),     # N, the vertical force flown instead of the altitude loop's (a pilot's throttle)
)
SPF = flag_bits("SPF", "POS", "VEL", "ACC", "YAW", "YAW_RATE", "ATT", "TILT", "THRUST")

# ---- a controller step's output -----------------------------------------------------------------
OUT = layout(
    "OUT",
    ("VOLTS", 4),      # V, motors 1..4
    ("U", 4),          # U1 (N), U2..U4 (N m) commanded
    ("ATT_D", 3),      # rad, desired (phi, theta, psi)
)

# ---- one position loop (PIDx, PIDy, the PID's PIDz): state and gains -------------------------------
LS = layout("LS", ("I", 1), ("TGT", 1), ("HAS_TGT", 1))   # integrator (m/s^2), virtual target (m)
LG = layout("LG", ("KP", 1), ("KI", 1), ("KD", 1), ("IMAX", 1), ("UMAX", 1), ("LEASH", 1))

# ---- controller gains G: the frame's nominal constants and the common gains, then each controller's --
GC = layout(
    "GC",
    ("MASS", 1), ("G", 1), ("ARM", 1), ("B", 1), ("D", 1), ("KE", 1), ("KM", 1), ("ETA", 1),
    ("GEAR", 1), ("RES", 1), ("JTP", 1),
    ("KV", 1),         # N m/V, motor torque per volt at stall (K_M eta N / R)
    ("KW", 1),         # N m s, back-EMF damping (K_E K_M eta N^2 / R)
    ("MOT_FF", 1),     # CTRL_MOT_FF
    ("MAX_TILT", 1),   # rad (ANGLE_MAX)
    ("LOAD_MASS", 1),  # kg, CTRL_LOAD_MASS
    ("LEASH", 1),      # m, CTRL_LEASH (climb-rate mode's virtual altitude target)
    ("LX", LG.SIZE),   # position loop x
    ("LY", LG.SIZE),   # position loop y
)
GPID = layout(
    "GPID",
    ("COMMON", GC.SIZE),
    ("LZ", LG.SIZE),   # altitude loop
    ("KP", 3), ("KI", 3), ("KD", 3), ("IMAX", 3),   # attitude PIDs (roll, pitch, yaw)
    ("RMAX", 3),       # rad/s, limits on the implied rate demand (kp/kd) e (CTRL_RATE_*_MAX)
)
GADRC = layout(
    "GADRC",
    ("COMMON", GC.SIZE),
    ("K1", 4), ("K2", 4), ("TD", 4),   # per channel phi, theta, psi, Z
    ("RMAX", 4),       # rate-demand limits (x2d)
    ("ESO_IN", 1),     # ADRC_ESO_IN
    ("B0Z", 1),        # ADRC_B0_Z parameter (0: 1/M_tot)
    ("VFF", 1),        # ADRC_VFF: reference-velocity feed-forward fraction in the PDs
)
GLQR = layout(
    "GLQR",
    ("COMMON", GC.SIZE),
    ("KH", 8),         # horizontal axes' LQR gain row (autopilot.control.lqr)
    ("KZ", 4),         # Z row
    ("KPSI", 4),       # yaw row
    ("IMAX", 1),       # integrator limit (m s, rad s)
)

# ---- one LESO channel (autopilot.control.eso) ---------------------------------------------------
ESO = layout(
    "ESO",
    ("X2", 1), ("X3", 1),            # estimates x2^, x3^
    ("YP", 1), ("HAS_YP", 1),        # previous measurement
    ("B0", 1), ("METHOD", 1),        # input gain, discretisation (0 Euler, 1 ZOH)
    ("P11", 1), ("P12", 1), ("P21", 1), ("P22", 1),   # Phi
    ("G11", 1), ("G12", 1), ("G21", 1), ("G22", 1),   # Gamma (u column G11, G21)
    ("B0REF", 1), ("G11REF", 1), ("G21REF", 1),       # b0 and u column Gamma was computed with
    ("TS", 1),                       # s, sample time of Phi/Gamma (0: not discretised)
)

# ---- controller state S: the common part, then each controller's ------------------------------------
SC = layout(
    "SC",
    ("LX", LS.SIZE), ("LY", LS.SIZE),   # position loops x, y
    ("OM", 4),         # rad/s, the controller's motor model (what the rotors do)
    ("OMP", 4),        # rad/s, previous commanded speeds (motor feed-forward)
    ("YAWT", 1), ("HAS_YAWT", 1),       # rad, yaw target
    ("LU", 4),         # last commanded U
    ("LUA", 4),        # last achieved U (after mixer / voltage saturation)
    ("LV", 4),         # V, last voltages
    ("PEND", 4), ("HAS_PEND", 1),       # U the next step matches exactly (bumpless start)
    ("SATX", 1), ("SATY", 1),           # sign the x/y loops could not follow (tilt limit)
    ("ZTGT", 1), ("HAS_ZTGT", 1),       # m, virtual altitude target (climb-rate mode)
    ("PREP_DT", 1),    # s, the control period the controller is prepared for (0: not prepared)
)
SPID = layout(
    "SPID",
    ("COMMON", SC.SIZE),
    ("LZ", LS.SIZE),   # altitude loop
    ("IATT", 3),       # N m, attitude integrators
    ("SATATT", 3),     # sign each torque could not be delivered in
    ("SATZ", 1),       # sign the collective could not be delivered in
    ("MTOT", 1),       # kg, mass used by the last step
)
SADRC = layout(
    "SADRC",
    ("COMMON", SC.SIZE),
    ("ESO", 4 * ESO.SIZE),   # phi, theta, psi, Z
    ("X2D", 4),        # rate demands
    ("CC", 1),         # max(cos phi cos theta, 0.5) of the last step
    ("BZ", 1),         # Z channel's b0 of the last step
    ("UPREV", 3),      # N m, torques fed to the attitude LESOs
    ("UZP", 1),        # N, vertical force fed to the Z LESO
    ("TS", 1),         # s, sample time of the discretisation
)
SLQR = layout(
    "SLQR",
    ("COMMON", SC.SIZE),
    ("IX", 1), ("IY", 1), ("IZ", 1), ("IPSI", 1),   # integrals of the position / yaw errors (world)
)

# ---- the target shaper (autopilot.navigator) ------------------------------------------------------
# The speed/acceleration-limited target, then the input shaper (ZV / ZVD at the pendulum frequency) over
# the target's horizontal motion: its configuration, its output (the reference the controller tracks)
# and a ring buffer of the target's recent horizontal history, which runs from HIST to the vector's end
# (HCAP samples of 4: x, y, vx, vy; the vector's length is SH.SIZE + 4 (HCAP - 1)).
SH = layout(
    "SH",
    ("POS", 3), ("VEL", 3),    # m, m/s: the target (speed- and acceleration-limited)
    ("GOAL", 3),               # m, position goal
    ("VGOAL", 3),              # m/s, velocity goal
    ("MODE", 1),               # 0 go to the goal, 1 velocity goal
    ("REF", 3), ("REF_VEL", 3),  # m, m/s: the input-shaped target (x, y shaped; z = the target's)
    ("WANT", 1),               # the shaper asked for: 0 off, 1 ZV, 2 ZVD (SWING_SHAPE)
    ("KIND", 1),               # the shaper in force (WANT is adopted while the history is still)
    ("LEN", 1),                # m, the pendulum length the autopilot knows (cable + attachment offset)
    ("ZETA", 1),               # damping ratio of the pendulum the impulses are designed for
    ("PERIOD", 1),             # s, the damped pendulum period of the last tick's impulses
    ("HEAD", 1),               # ring: slot of the newest sample
    ("FILLED", 1),             # ring: samples held (<= HCAP; 1 after a reset)
    ("STILL", 1),              # ring: samples since the target last moved horizontally
    ("HCAP", 1),               # ring: capacity, samples
    ("HIST", 4),               # ring: slot 0 (x, y, vx, vy); slot i at HIST + 4 i
)

# ---- the sensors step (autopilot.control.sensors): its configuration, then its state -----------------
SN = layout(
    "SN",
    ("NOISY", 1),      # 1: add the noises below (drawn per tick from the sensors' generator)
    ("BATT_NOISE", 1), # V, sd
    ("BATT_EVERY", 1), # ticks between battery-voltage refreshes
    ("PAYLOAD", 1),    # 1: the estimate carries the hanging mass
    ("ROTORS", 1),     # 1: the estimate carries the rotor speeds
    ("LATENCY", 1),    # ticks
    ("M_SHELL", 1),    # kg, the canister's empty mass
    ("RHO", 1),        # kg/m^3, water density
    ("BIAS", 3),       # rad/s, gyro bias
    ("SCALE", 12),     # sd of the white noise on pos (3), vel (3), euler (3), omega (3)
    ("K", 1),          # ticks measured since the reset
    ("VBAT", 1), ("HAS_VBAT", 1),   # V, the battery voltage last refreshed
    ("QN", 1),         # estimates pushed into the latency queue since the reset
    ("BUOY", 1),       # N, the canister's buoyancy at the last refresh (its depth sensor)
    # the navigation filter's errors (autopilot.ekf: GPS, baro or compass faults), added to the
    # measurement while EST is 1 (0: none, the estimate is the noisy truth above)
    ("EST", 1),        # 1: add the errors below
    ("EST_DT", 1),     # s, the control period they grow over
    ("EST_DR", 1),     # 1: dead reckoning: the velocity error grows with EB, the position error with it
    ("EP", 3),         # m, ENU: position error
    ("EV", 3),         # m/s, ENU: velocity error
    ("EB", 3),         # m/s^2, ENU: the accelerometer bias left uncorrected (dead reckoning)
    ("EPR", 3),        # m/s, ENU: position drift of a height source (SIM_BARO_DRIFT)
    ("EPSI", 1),       # rad, yaw error
    ("EPSIR", 1),      # rad/s, its rate (the gyro's z bias, no compass)
    ("EFRZ", 1),       # 1: no aiding: the horizontal position held at EFZ, its velocity 0 (EKF3 AID_NONE)
    ("EFZ", 2),        # m, ENU x/y of the held position
)

# ---- the control loop's kernel (autopilot.loop): what the caller commands, and its in/out slots ------
CMD = layout(
    "CMD",
    ("GIVEN", 1),      # 1: the caller's set-point (SP, GIVEN_FLAGS) every tick; 0: the vehicle's below
    ("GIVEN_FLAGS", 1),
    ("ARMED", 1),      # 0: motors off
    ("IDLE", 1),       # 1: idle voltage while landed (armed, before take-off)
    ("IDLE_VOLTS", 1), # V
    ("ALT_HOLD", 1),   # 1: level attitude, altitude held (X/Y loops off)
    ("SWING", 1),      # 1/s, anti-swing gain on the canister's relative velocity
    ("V_XY", 1), ("V_UP", 1), ("V_DN", 1), ("A_XY", 1),   # the shaper's limits, m/s and m/s^2
    ("YAW", 1), ("HAS_YAW", 1),            # rad
    ("YAW_RATE", 1), ("HAS_YAW_RATE", 1),  # rad/s
    ("ROLL", 1), ("PITCH", 1),             # rad, the attitude with ALT_HOLD (GUIDED's attitude targets)
    ("TEST", 1),       # 1: the motor test: the voltages TEST_V on the ground, whatever else is asked
    ("TEST_V", 4),     # V, each motor's (our numbering)
    ("A_Z", 1),        # m/s^2, the shaper's vertical acceleration limit (PILOT_ACCEL_Z under a pilot)
    ("THRUST", 1), ("HAS_THRUST", 1),      # N, a pilot's throttle as the vertical force (STABILIZE)
    ("RC", 14),        # s, what RC channels 1..14 read (for the onboard log's RCIN; the ticks do not use it)
)
IO = layout(
    "IO",
    ("T", 1),          # s, plant time
    ("PHASE", 1),      # 0: at the start of a tick; 1: sensed (and switched), the controller step next
    ("MODE", 1),       # the tick's mode: 0 motors off, 1 idle, 2 flying (controller)
    ("FLAGS", 1),      # the tick's set-point flags
    ("ACTIVE", 1), ("WANT", 1),   # controller slots: stepping, asked for
    ("SWITCHED", 1), ("SW_T", 1), # a switch was done (at estimate time SW_T, s)
    ("NEED_PREP", 1),  # stopped: the active controller must be prepared for the period
    ("DONE", 1),       # ticks completed
    ("NAV_T", 1),      # s, the last navigation boundary a watched run passed (nan: none; its state
                       #    and plant outputs are the loop's snapshot, see autopilot.watch.watched_ticks)
)
