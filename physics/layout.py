"""Index layout of the plant's flat state vector and parameter vector (internal to ``physics``).

Outside ``physics/`` the state is addressed only through :class:`physics.state.State`'s named fields.
"""
# --- state vector ------------------------------------------------------------------------------
POS = 0        # quad CM position, ENU world, m (3)
VEL = 3        # quad CM velocity, m/s (3)
EUL = 6        # ZYX Euler angles phi, theta, psi, rad (3)
OMG = 9        # body rates p, q, r (FLU), rad/s (3)
ROT = 12       # rotor speeds Omega_1..4, rad/s (4)
LPOS = 16      # load (canister centre) position, m (3)
LVEL = 19      # load velocity, m/s (3)
FILL = 22      # water in the canister, m^3
CHG = 23       # battery charge drawn, C
NRG = 24       # battery energy drawn, J
TAUT = 25      # 1 = cable taut (rigid-rod branch), 0 = slack (mode flag, not integrated)
LANDED = 26    # 1 = quad resting on the ground (mode flag)
LREST = 27     # 1 = canister stuck by static friction on the ground (mode flag)
NX = 28
N_INTEGRATED = 25  # entries 0..24 are integrated; 25.. are mode flags

# --- auxiliary outputs of the derivative function ------------------------------------------------
A_TENSION = 0
A_U1 = 1
A_VBUS = 2
A_IBAT = 3
A_SUBFRAC = 4
A_BUOY = 5
A_SF = 6       # quad specific force in body frame (3): what an accelerometer reads
A_LIFT = 9     # net upward force on the (landed) quad besides the ground, N
A_LOADGND = 10  # normal force of the ground on the load, N
A_LOADFH = 11   # horizontal force on the load besides ground friction, N (magnitude)
A_SURF = 12     # water surface height under the load (nan if not over water)
A_GROUND = 13   # ground height under the quad
A_VM = 14       # applied motor voltages (4)
A_IMOT = 18     # motor currents (4)
NAUX = 22

# --- parameter vector --------------------------------------------------------------------------
_P_NAMES = [
    "M", "G", "L_ARM", "IXX", "IYY", "IZZ", "B", "D",
    "KE", "KM", "ETA", "NG", "RM", "JTP",
    "K_AIR", "RHO_AIR", "CD_LOAD_AIR",
    "L_CABLE", "R_PEN",
    "M_SHELL", "R_LOAD", "CD_LOAD", "A_INLET", "CD_INLET", "V_INT",
    "RHO_W",
    "CELLS", "CAP_C", "R_INT",
    "H_LEG", "K_GND", "MU_GND", "GROUND_Z",
    "HOLD_QUAD", "HOLD_ATT", "ADDED_MASS", "ROTOR_REACTION", "GYRO",
]
for _i, _n in enumerate(_P_NAMES):
    globals()["P_" + _n] = _i
NP = len(_P_NAMES)

# --- environment vector (two fluid laws: wind then current) -------------------------------------
# per law: t_on, speed0, (A, w, phase) x3, az0, (A, w, phase) x3, polar
LAW_LEN = 22
E_WIND = 0
E_CUR = LAW_LEN
NE = 2 * LAW_LEN
